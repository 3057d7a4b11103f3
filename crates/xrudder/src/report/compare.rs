//! A comparison for people: its figures (PNG and SVG), the files of a `compare` run
//! (`<run>.csv`, `metrics.json`, `metrics.csv`, figures) and the self-contained
//! `report.html`. The runs and their metrics are [`crate::evaluate::compare`]'s.

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::evaluate::compare::{method_name, Comparison};
use crate::evaluate::metrics::{METRIC_DOCS, METRIC_NAMES};
use crate::output::Staging;
use crate::report::plot::{Figure, Panel, Series, PALETTE};
use crate::sim::controllers::{ControllerKind, L1_SIGMA_H, L1_SIGMA_V};
use crate::sim::log_format::LogFormat;
use crate::sim::record::Series as LogSeries;
use crate::sim::scenario::Scenario;

impl Comparison {
    fn series(&self, i: usize) -> &LogSeries {
        self.runs[i].1.log.series()
    }

    /// A controller's extra column of run `i` (empty if the controller has none).
    fn extra(&self, i: usize, name: &str) -> Vec<f64> {
        self.runs[i].1.log.extra(name).unwrap_or_default().to_vec()
    }

    /// The figures: responses (paper Figs. 6, 10, 12, 15), rudder commands (7, 11, 13, 17),
    /// L1 estimates (8, 9) and speeds (14, 16). Returns (file stem, figure).
    pub fn figures(&self, scn: &Scenario) -> Vec<(String, Figure)> {
        let title = |what: &str| {
            format!(
                "{}: {what} ({}{})",
                scn.name,
                scn.vehicle.name,
                scn.vehicle
                    .preset
                    .as_ref()
                    .map(|p| format!(", {p}"))
                    .unwrap_or_default()
            )
        };
        let t = |i: usize| self.series(i).time_s().to_vec();
        let mut figs = Vec::new();
        let lines = |column: fn(&LogSeries) -> &[f64], scale: f64| -> Vec<Series> {
            (0..self.runs.len())
                .map(|i| {
                    Series::new(
                        self.runs[i].0.name.clone(),
                        t(i),
                        column(self.series(i)).iter().map(|v| v * scale).collect(),
                        i % PALETTE.len(),
                    )
                })
                .collect()
        };
        let with_cmd = |mut p: Panel, cmd: fn(&LogSeries) -> &[f64]| {
            if !self.runs.is_empty() {
                let c = cmd(self.series(0)).to_vec();
                p = p.series(Series::new("command", t(0), c, 6).dashed());
            }
            p
        };
        let mut heading = Panel::new("Heading", "time (s)", "heading (deg)");
        for s in lines(LogSeries::heading_deg, 1.0) {
            heading = heading.series(s);
        }
        let mut depth = Panel::new("Depth", "time (s)", "depth (m, down)");
        for s in lines(LogSeries::depth_m, 1.0) {
            depth = depth.series(s);
        }
        let mut pitch = Panel::new("Pitch", "time (s)", "pitch (deg, nose up)");
        for s in lines(LogSeries::pitch_deg, 1.0) {
            pitch = pitch.series(s);
        }
        figs.push((
            "response".to_string(),
            Figure::new(title("heading, depth and pitch"))
                .panel(with_cmd(heading, LogSeries::heading_cmd_deg))
                .panel(with_cmd(depth, LogSeries::depth_cmd_m))
                .panel(pitch),
        ));
        let mut dr = Panel::new("Virtual rudder command", "time (s)", "delta_r (deg)");
        for s in lines(LogSeries::delta_r_deg, 1.0) {
            dr = dr.series(s);
        }
        let mut ds = Panel::new("Virtual stern-plane command", "time (s)", "delta_s (deg)");
        for s in lines(LogSeries::delta_s_deg, 1.0) {
            ds = ds.series(s);
        }
        let mut fig = Figure::new(title("rudder commands")).panel(dr).panel(ds);
        for i in 0..self.runs.len() {
            let mut p = Panel::new(
                format!("Fin commands, {}", self.runs[i].0.name),
                "time (s)",
                "fin angle (deg)",
            );
            for (f, fin) in self.series(i).fin_deg().into_iter().enumerate() {
                p = p.series(Series::new(format!("fin {}", f + 1), t(i), fin.to_vec(), f));
            }
            fig = fig.panel(p);
        }
        figs.push(("rudder".to_string(), fig));
        for i in 0..self.runs.len() {
            if self.runs[i].0.kind != ControllerKind::L1ac {
                continue;
            }
            let mut h = Panel::new(
                "Horizontal-plane estimates",
                "time (s)",
                "sigma_h (B_um basis)",
            );
            for (k, name) in L1_SIGMA_H.into_iter().enumerate() {
                h = h.series(Series::new(name, t(i), self.extra(i, name), k));
            }
            let mut v = Panel::new(
                "Vertical-plane estimates",
                "time (s)",
                "sigma_v (B_um basis)",
            );
            for (k, name) in L1_SIGMA_V.into_iter().enumerate() {
                v = v.series(Series::new(name, t(i), self.extra(i, name), k));
            }
            let stem = format!("l1-estimates-{}", self.runs[i].0.name.replace('+', "-"));
            figs.push((
                stem,
                Figure::new(title(&format!(
                    "L1 disturbance estimates, {}",
                    self.runs[i].0.name
                )))
                .panel(h)
                .panel(v),
            ));
        }
        let mut surge = Panel::new("Surge speed", "time (s)", "u (m/s)");
        for s in lines(LogSeries::surge_mps, 1.0) {
            surge = surge.series(s);
        }
        let mut sway = Panel::new("Sway speed", "time (s)", "v (m/s)");
        for s in lines(LogSeries::sway_mps, 1.0) {
            sway = sway.series(s);
        }
        figs.push((
            "speed".to_string(),
            Figure::new(title("surge and sway speed"))
                .panel(surge)
                .panel(sway),
        ));
        let wps = &scn.guidance.waypoints;
        if !wps.is_empty() {
            // A mission: the track over the ground with the planned path, and the cross-track
            // error.
            let mut track = Panel::new("Track", "east (m)", "north (m)");
            track = track.series(
                Series::new(
                    "waypoints",
                    wps.iter().map(|w| w.east_m).collect(),
                    wps.iter().map(|w| w.north_m).collect(),
                    6,
                )
                .dashed(),
            );
            for i in 0..self.runs.len() {
                let sr = self.series(i);
                track = track.series(Series::new(
                    self.runs[i].0.name.clone(),
                    sr.y_m().to_vec(),
                    sr.x_m().to_vec(),
                    i % PALETTE.len(),
                ));
            }
            let mut xt = Panel::new(
                "Cross-track error",
                "time (s)",
                "cross-track (m, starboard)",
            );
            for s in lines(LogSeries::cross_track_m, 1.0) {
                xt = xt.series(s);
            }
            figs.push((
                "track".to_string(),
                Figure::new(title("track and cross-track error"))
                    .panel(track)
                    .panel(xt),
            ));
        }
        figs
    }

    /// Stage every run's CSV, `metrics.json`, `metrics.csv`, `segments.csv` and the figures (PNG and SVG) in
    /// `st`, under `dir` (relative to its output directory, `""` for the top); with
    /// `report`, also `report.html`. Returns the files' final paths (they are in place once
    /// `st` is committed).
    pub fn write(
        &self,
        scn: &Scenario,
        st: &mut Staging,
        dir: &str,
        report: bool,
    ) -> Result<Vec<PathBuf>> {
        self.write_as(scn, st, dir, report, LogFormat::Csv)
    }

    /// [`Comparison::write`] with each run's log in `format` (`NAME.csv` or `NAME.mcap`);
    /// the other files do not depend on it.
    pub fn write_as(
        &self,
        scn: &Scenario,
        st: &mut Staging,
        dir: &str,
        report: bool,
        format: LogFormat,
    ) -> Result<Vec<PathBuf>> {
        let rel = |name: &str| {
            if dir.is_empty() {
                name.to_string()
            } else {
                format!("{dir}/{name}")
            }
        };
        let mut files = Vec::new();
        for (s, run, _) in &self.runs {
            let bytes = format.log_bytes(&run.log)?;
            let name = format!("{}.{}", s.name, format.extension());
            files.push(st.write(&rel(&name), &bytes)?);
        }
        let json = serde_json::to_string_pretty(&self.metrics_json())
            .map_err(|e| Error::Numerical(e.to_string()))?;
        files.push(st.write(&rel("metrics.json"), json.as_bytes())?);
        files.push(st.write(&rel("metrics.csv"), self.metrics_csv().as_bytes())?);
        files.push(st.write(&rel("segments.csv"), self.segments_csv().as_bytes())?);
        let figs = self.figures(scn);
        let mut rendered = Vec::with_capacity(figs.len());
        for (stem, f) in &figs {
            let saved = f.save_staged(st, dir, stem)?;
            files.push(saved.png_path);
            files.push(saved.svg_path);
            rendered.push((stem.clone(), f.title.clone(), saved.png));
        }
        if report {
            let html = self.report_html(scn, &rendered)?;
            files.push(st.write(&rel("report.html"), html.as_bytes())?);
        }
        Ok(files)
    }

    /// One self-contained HTML page: scenario, preset, metric table, figures inline (PNG as
    /// base64), no network access needed. `figs` are (file stem, title, PNG bytes), the PNGs
    /// as [`Figure::save`] rendered them (each figure is rendered once).
    pub fn report_html(
        &self,
        scn: &Scenario,
        figs: &[(String, String, Vec<u8>)],
    ) -> Result<String> {
        let esc = |s: &str| {
            s.replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;")
        };
        let mut h = String::new();
        let _ = write!(
            h,
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>xrudder: {}</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}th:first-child,td:first-child{{text-align:left}}img{{max-width:100%}}</style></head><body>\n",
            esc(&scn.name)
        );
        let _ = writeln!(h, "<h1>xrudder comparison: {}</h1>", esc(&scn.name));
        let _ = writeln!(h, "<p>{}</p>", esc(&scn.description));
        let _ = writeln!(
            h,
            "<ul><li>scenario file: {}</li><li>vehicle: {} ({})</li><li>preset: {}</li><li>duration {} s, plant step {} s, control period {} s</li><li>allocation: {}</li><li>fin faults: {}</li></ul>",
            esc(&scn.source.display().to_string()),
            esc(&scn.vehicle.name),
            esc(&scn.vehicle.source.display().to_string()),
            esc(scn.vehicle.preset.as_deref().unwrap_or("none")),
            scn.timing.duration_s,
            scn.timing.plant_dt_s,
            scn.timing.control_dt_s,
            method_name(scn.allocation.method),
            scn.faults.len()
        );
        let _ = writeln!(
            h,
            "<h2>Metrics</h2><p>Each metric's definition is in its row; the full definitions are in docs/metrics.md of the xrudder repository.</p><table><tr><th>metric</th>"
        );
        for (s, _, _) in &self.runs {
            let _ = write!(h, "<th>{}</th>", esc(&s.name));
        }
        h.push_str("<th style=\"text-align:left\">definition</th></tr>\n");
        for (i, name) in METRIC_NAMES.iter().enumerate() {
            let _ = write!(h, "<tr><td>{name}</td>");
            for (_, run, m) in &self.runs {
                let v = m.values()[i];
                if run.summary.status.failed() {
                    h.push_str("<td>failed</td>");
                } else if v.is_finite() {
                    let _ = write!(h, "<td>{v:.4}</td>");
                } else {
                    h.push_str("<td>-</td>");
                }
            }
            let _ = writeln!(
                h,
                "<td style=\"text-align:left\">{}</td></tr>",
                esc(METRIC_DOCS[i].trim())
            );
        }
        h.push_str("</table>\n");
        let failures = self.failures();
        if !failures.is_empty() {
            h.push_str("<h2>Failed runs</h2>\n<ul>\n");
            for (name, why) in failures {
                let _ = writeln!(h, "<li><b>{}</b>: {}</li>", esc(name), esc(&why));
            }
            h.push_str("</ul>\n");
        }
        figures_html(
            &mut h,
            figs.iter()
                .map(|(s, t, p)| (s.as_ref(), t.as_ref(), p.as_ref())),
            &esc,
        );
        Ok(h)
    }
}

/// The end of a self-contained report: a "Figures" section with each `(stem, title, png)`
/// embedded as a base64 PNG, its caption escaped by `esc`, and the closing tags (the compare
/// and campaign reports).
pub(crate) fn figures_html<'a>(
    h: &mut String,
    figs: impl IntoIterator<Item = (&'a str, &'a str, &'a [u8])>,
    esc: &dyn Fn(&str) -> String,
) {
    h.push_str("<h2>Figures</h2>\n");
    for (stem, title, png) in figs {
        let _ = writeln!(
            h,
            "<figure><img alt=\"{stem}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
            crate::report::plot::base64(png),
            esc(title)
        );
    }
    h.push_str("</body></html>\n");
}
