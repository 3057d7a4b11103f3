//! Run several controllers (and allocators) on one scenario and seed, and turn the runs into
//! the files a paper needs: CSVs, `metrics.json`, `metrics.csv`, figures and an HTML report.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use xrudder_core::allocation::Method;

use crate::error::{Error, Result};
use crate::evaluate::metrics::{metrics, Metrics, METRIC_NAMES};
use crate::report::plot::{Figure, Panel, Series, PALETTE};
use crate::sim::controllers::{
    design_scenario, simulate_with, ControllerKind, L1_SIGMA_H, L1_SIGMA_V,
};
use crate::sim::log::write_file;
use crate::sim::record::Series as LogSeries;
use crate::sim::runner::Run;
use crate::sim::scenario::Scenario;

/// One run of a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Name used for files and legends (`lqr`, `l1ac`, `lqr+failure-aware`, …).
    pub name: String,
    /// Controller.
    pub kind: ControllerKind,
    /// Allocation method, overriding the scenario's.
    pub method: Option<Method>,
}

/// The name of an allocation method as written in files.
pub fn method_name(m: Method) -> &'static str {
    match m {
        Method::PseudoInverse => "pseudo-inverse",
        Method::Weighted => "weighted",
        Method::Redistributed => "redistributed",
        Method::FailureAware => "failure-aware",
    }
}

/// Every combination of controllers × allocation methods (names get `+method` only when more
/// than one method is compared).
pub fn specs(kinds: &[ControllerKind], methods: &[Method]) -> Vec<RunSpec> {
    let mut v = Vec::new();
    for k in kinds {
        if methods.is_empty() {
            v.push(RunSpec {
                name: k.name().to_string(),
                kind: *k,
                method: None,
            });
        }
        for m in methods {
            let name = if methods.len() > 1 {
                format!("{}+{}", k.name(), method_name(*m))
            } else {
                k.name().to_string()
            };
            v.push(RunSpec {
                name,
                kind: *k,
                method: Some(*m),
            });
        }
    }
    v
}

/// A finished comparison.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Runs in the order asked for, with their metrics.
    pub runs: Vec<(RunSpec, Run, Metrics)>,
}

/// Run every spec on `scn` (same scenario, same seed, same designs).
pub fn compare(scn: &Scenario, specs: &[RunSpec]) -> Result<Comparison> {
    let d = design_scenario(scn)?;
    let fault = scn.faults.first().map(|f| f.time_s);
    let mut runs = Vec::with_capacity(specs.len());
    for s in specs {
        let mut sc = scn.clone();
        if let Some(m) = s.method {
            sc.allocation.method = m;
        }
        let run = simulate_with(&sc, &d, s.kind)?;
        let m = metrics(&run.log, fault);
        runs.push((s.clone(), run, m));
    }
    Ok(Comparison { runs })
}

fn json_number(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

impl Comparison {
    /// `metrics.json`: controller name → metric name → value (null when undefined).
    pub fn metrics_json(&self) -> serde_json::Value {
        let mut top = serde_json::Map::new();
        for (s, _, m) in &self.runs {
            let mut o = serde_json::Map::new();
            for (k, v) in METRIC_NAMES.iter().zip(m.values()) {
                o.insert((*k).to_string(), json_number(v));
            }
            top.insert(s.name.clone(), serde_json::Value::Object(o));
        }
        serde_json::Value::Object(top)
    }

    /// `metrics.csv`: one row per run.
    pub fn metrics_csv(&self) -> String {
        let mut s = String::from("controller,");
        s.push_str(&METRIC_NAMES.join(","));
        s.push('\n');
        for (spec, _, m) in &self.runs {
            s.push_str(&spec.name);
            for v in m.values() {
                let _ = write!(s, ",{v}");
            }
            s.push('\n');
        }
        s
    }

    /// The metric table as aligned text.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let w = self
            .runs
            .iter()
            .map(|(r, _, _)| r.name.len())
            .max()
            .unwrap_or(8)
            .max(10);
        let _ = write!(s, "{:<38}", "metric");
        for (r, _, _) in &self.runs {
            let _ = write!(s, " {:>w$}", r.name);
        }
        s.push('\n');
        for (i, name) in METRIC_NAMES.iter().enumerate() {
            let _ = write!(s, "{name:<38}");
            for (_, _, m) in &self.runs {
                let v = m.values()[i];
                if v.is_finite() {
                    let _ = write!(s, " {v:>w$.4}");
                } else {
                    let _ = write!(s, " {:>w$}", "-");
                }
            }
            s.push('\n');
        }
        s
    }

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
        figs
    }

    /// Write every run's CSV, `metrics.json`, `metrics.csv` and the figures (PNG and SVG) to
    /// `dir`; with `report`, also `report.html`. Returns the files written.
    pub fn write(&self, scn: &Scenario, dir: &Path, report: bool) -> Result<Vec<PathBuf>> {
        std::fs::create_dir_all(dir).map_err(|error| Error::Output {
            file: dir.to_path_buf(),
            error,
        })?;
        let mut files = Vec::new();
        for (s, run, _) in &self.runs {
            let p = dir.join(format!("{}.csv", s.name));
            run.log.write_csv(&p)?;
            files.push(p);
        }
        let json = serde_json::to_string_pretty(&self.metrics_json())
            .map_err(|e| Error::Numerical(e.to_string()))?;
        files.push(write_file(&dir.join("metrics.json"), json.as_bytes())?);
        files.push(write_file(
            &dir.join("metrics.csv"),
            self.metrics_csv().as_bytes(),
        )?);
        let figs = self.figures(scn);
        let mut svgs = Vec::new();
        for (stem, f) in &figs {
            let (png, svg) = f
                .save(dir, stem)
                .map_err(|e| Error::Numerical(e.to_string()))?;
            files.push(png.clone());
            files.push(svg);
            svgs.push((stem.clone(), png));
        }
        if report {
            let html = self.report_html(scn, &figs)?;
            files.push(write_file(&dir.join("report.html"), html.as_bytes())?);
        }
        Ok(files)
    }

    /// One self-contained HTML page: scenario, preset, metric table, figures inline (PNG as
    /// base64), no network access needed.
    pub fn report_html(&self, scn: &Scenario, figs: &[(String, Figure)]) -> Result<String> {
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
            "<h2>Metrics</h2><p>Definitions: docs/metrics.md.</p><table><tr><th>metric</th>"
        );
        for (s, _, _) in &self.runs {
            let _ = write!(h, "<th>{}</th>", esc(&s.name));
        }
        h.push_str("</tr>\n");
        for (i, name) in METRIC_NAMES.iter().enumerate() {
            let _ = write!(h, "<tr><td>{name}</td>");
            for (_, _, m) in &self.runs {
                let v = m.values()[i];
                if v.is_finite() {
                    let _ = write!(h, "<td>{v:.4}</td>");
                } else {
                    h.push_str("<td>-</td>");
                }
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n<h2>Figures</h2>\n");
        for (stem, f) in figs {
            let png = f
                .to_png_bytes()
                .map_err(|e| Error::Numerical(e.to_string()))?;
            let _ = writeln!(
                h,
                "<figure><img alt=\"{stem}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
                crate::report::plot::base64(&png),
                esc(&f.title)
            );
        }
        h.push_str("</body></html>\n");
        Ok(h)
    }
}
