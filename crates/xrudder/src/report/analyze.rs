//! `xrudder analyze`: the paper's Fig. 5 (Bode of G1, G2, Gd per plane), L1 norms and the
//! stability condition, written as PNG, SVG, CSV and `analysis.json`.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde_json::json;

use crate::design::margins::{design_margins, margins_json, margins_text, LoopMargins};
use crate::error::{Error, Result};
use crate::evaluate::analysis::{analyze_plane, attenuation_db, BodeTable, PlaneAnalysis};
use crate::output::Staging;
use crate::report::plot::{Figure, Panel, Series};
use crate::sim::controllers::Designs;
use crate::vehicle::params::Vehicle;

/// Analysis of both planes of a vehicle.
#[derive(Debug, Clone)]
pub struct VehicleAnalysis {
    /// Vertical and horizontal plane analyses with their Bode tables.
    pub planes: Vec<(PlaneAnalysis, BodeTable)>,
    /// Attenuation |1 − C(jω)| of a matched disturbance relative to LQR at 0.01, 0.03, 0.1, 1 rad/s, dB.
    pub attenuation_db: Vec<(f64, f64)>,
    /// Margins of every plane and controller ([`VehicleAnalysis::with_margins`]); empty
    /// unless asked for, and then left out of the text and JSON (`reproduce` has none).
    pub margins: Vec<LoopMargins>,
}

/// Analyse both planes' L1 designs for Lipschitz bounds `(L_matched, L_unmatched)`.
pub fn analyze(d: &Designs, lipschitz: (f64, f64)) -> Result<VehicleAnalysis> {
    let e = |err: crate::evaluate::analysis::AnalysisError| Error::Numerical(err.to_string());
    let v = analyze_plane(&d.l1.0, "vertical", lipschitz).map_err(e)?;
    let h = analyze_plane(&d.l1.1, "horizontal", lipschitz).map_err(e)?;
    let attenuation = [0.01, 0.03, 0.1, 1.0]
        .iter()
        .map(|w| (*w, attenuation_db(&d.l1.0.config, *w)))
        .collect();
    Ok(VehicleAnalysis {
        planes: vec![v, h],
        attenuation_db: attenuation,
        margins: Vec::new(),
    })
}

fn column<'a>(t: &'a BodeTable, name: &str) -> Option<&'a Vec<f64>> {
    t.iter().find(|(n, _)| n == name).map(|(_, v)| v)
}

impl VehicleAnalysis {
    /// The analysis with the gain, phase, delay and disk margins of every plane and
    /// controller of `d` ([`design_margins`]; LQR at the controller period `control_dt_s`).
    pub fn with_margins(mut self, d: &Designs, control_dt_s: f64) -> Self {
        self.margins = design_margins(&d.lqr, &d.l1, &d.mrac, control_dt_s);
        self
    }

    /// `analysis.json`.
    pub fn json(&self, veh: &Vehicle) -> serde_json::Value {
        let mut j = json!({
            "vehicle": veh.name,
            "preset": veh.preset,
            "planes": self.planes.iter().map(|(p, _)| serde_json::to_value(p).unwrap_or(serde_json::Value::Null)).collect::<Vec<_>>(),
            "matched_attenuation_vs_lqr_db": self.attenuation_db.iter().map(|(w, a)| json!({"w_radps": w, "db": a})).collect::<Vec<_>>(),
        });
        if !self.margins.is_empty() {
            if let Some(o) = j.as_object_mut() {
                o.insert("margins".into(), margins_json(&self.margins));
            }
        }
        j
    }

    /// A text summary.
    pub fn text(&self) -> String {
        let mut s = String::new();
        for (p, _) in &self.planes {
            let _ = writeln!(s, "{} plane ({}):", p.plane, p.filter);
            let _ = writeln!(s, "  ||G_m||_L1 = ||G1|| = {:.6}", p.l1_norm_g_m);
            match p.l1_norm_g_um {
                Some(v) => {
                    let _ = writeln!(s, "  ||G_um||_L1 (book) = {v:.6}");
                }
                None => {
                    let _ = writeln!(s, "  ||G_um||_L1 (book) undefined: {}", p.g_um_note);
                }
            }
            let _ = writeln!(
                s,
                "  ||G_um||_L1 as implemented = {:.6}",
                p.l1_norm_g_um_implemented
            );
            let _ = writeln!(s, "  ||G2||_L1 (paper) = {:.6}", p.l1_norm_g2);
            let _ = writeln!(s, "  ||H_m (1 - C)||_L1 = {:.6}", p.l1_norm_hm_1_minus_c);
            let _ = writeln!(
                s,
                "  ||Gd||_L1 = {:.6} (output row {:.6}, DC gain {:.6})",
                p.l1_norm_gd, p.l1_norm_gd_output, p.gd_dc_gain
            );
            let st = &p.stability;
            let _ = writeln!(
                s,
                "  stability: ||G_m|| L1 + ||G_um|| L2 = {:.6} with L1 = {}, L2 = {}: {} ({})",
                st.lhs,
                st.lipschitz_matched,
                st.lipschitz_unmatched,
                if st.satisfied {
                    "< 1, satisfied"
                } else {
                    ">= 1, NOT satisfied"
                },
                st.note
            );
        }
        let _ = write!(s, "matched disturbance relative to LQR, |1 - C(jw)|:");
        for (w, a) in &self.attenuation_db {
            let _ = write!(s, " {a:.1} dB at {w} rad/s;");
        }
        s.push('\n');
        if !self.margins.is_empty() {
            s.push_str(&margins_text(&self.margins));
        }
        s
    }

    /// The Bode figure of a plane (paper Fig. 5): magnitude and phase of G1, G2 and Gd at
    /// the plane's output.
    pub fn figure(&self, i: usize, title: &str) -> Figure {
        let (p, t) = &self.planes[i];
        let w = column(t, "w_radps").cloned().unwrap_or_default();
        let mut mag = Panel::new(
            format!("{} plane: magnitude at the output", p.plane),
            "frequency (rad/s)",
            "magnitude (dB)",
        )
        .log_x();
        let mut ph = Panel::new(
            format!("{} plane: phase at the output", p.plane),
            "frequency (rad/s)",
            "phase (deg)",
        )
        .log_x();
        let mut k = 0;
        for (name, _) in t.iter() {
            if let Some(stem) = name.strip_suffix("_mag_db") {
                let label = match stem {
                    "gd" => "Gd".to_string(),
                    other => other.replacen('g', "G", 1).replace('_', ","),
                };
                if let Some(m) = column(t, name) {
                    mag = mag.series(Series::new(label.clone(), w.clone(), m.clone(), k));
                }
                if let Some(pv) = column(t, &format!("{stem}_phase_deg")) {
                    ph = ph.series(Series::new(label, w.clone(), pv.clone(), k));
                }
                k += 1;
            }
        }
        Figure::new(title).panel(mag).panel(ph)
    }

    /// Stage `analysis.json`, `bode-<plane>.csv` and `bode-<plane>.png/.svg` in `st`, under
    /// `dir` (relative to its output directory, `""` for the top). Returns the final paths.
    pub fn write(&self, veh: &Vehicle, st: &mut Staging, dir: &str) -> Result<Vec<PathBuf>> {
        let rel = |name: &str| {
            if dir.is_empty() {
                name.to_string()
            } else {
                format!("{dir}/{name}")
            }
        };
        let mut files = Vec::new();
        let j = serde_json::to_string_pretty(&self.json(veh))
            .map_err(|e| Error::Numerical(e.to_string()))?;
        files.push(st.write(&rel("analysis.json"), j.as_bytes())?);
        for (i, (p, t)) in self.planes.iter().enumerate() {
            let mut csv = t
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>()
                .join(",");
            csv.push('\n');
            let rows = t.first().map(|(_, v)| v.len()).unwrap_or(0);
            for r in 0..rows {
                // A zero gain is -inf dB: an empty cell, never `inf` in a CSV.
                let line: Vec<String> = t
                    .iter()
                    .map(|(_, v)| {
                        if v[r].is_finite() {
                            format!("{}", v[r])
                        } else {
                            String::new()
                        }
                    })
                    .collect();
                csv.push_str(&line.join(","));
                csv.push('\n');
            }
            files.push(st.write(&rel(&format!("bode-{}.csv", p.plane)), csv.as_bytes())?);
            let title = format!(
                "{}{}: G1, G2, Gd (paper Fig. 5), {}",
                veh.name,
                veh.preset
                    .as_ref()
                    .map(|s| format!(" ({s})"))
                    .unwrap_or_default(),
                p.filter
            );
            let saved =
                self.figure(i, &title)
                    .save_staged(st, dir, &format!("bode-{}", p.plane))?;
            files.push(saved.png_path);
            files.push(saved.svg_path);
        }
        Ok(files)
    }
}
