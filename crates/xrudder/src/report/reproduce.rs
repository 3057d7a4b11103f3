//! `xrudder reproduce`: every figure of the paper from the shipped scenarios, on both
//! presets, and the reproduction table of math.md section 8 with our measured figures.
//! `docs/paper-reproduction.md` is this module's output, not hand-written.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use xrudder_core::allocation::Method;

use crate::error::Result;
use crate::evaluate::compare::{compare, specs, Comparison};
use crate::output::Staging;
use crate::report::analyze::{analyze, VehicleAnalysis};
use crate::sim::controllers::{design_scenario, ControllerKind, L1_SIGMA_H};
use crate::sim::record::Series;
use crate::sim::scenario::Scenario;

/// The presets the reproduction runs on.
pub const PRESETS: [&str; 2] = ["paper-literal", "paper-corrected"];

/// Measured figures of one preset.
#[derive(Debug, Clone)]
pub struct PresetResults {
    /// Preset name.
    pub preset: String,
    /// paper-heading.toml with LQR, L1AC, MRAC.
    pub heading: Comparison,
    /// paper-depth.toml.
    pub depth: Comparison,
    /// lake-heading.toml.
    pub lake_heading: Comparison,
    /// lake-depth.toml.
    pub lake_depth: Comparison,
    /// Frequency analysis.
    pub analysis: VehicleAnalysis,
}

/// Everything `reproduce` measured.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// Per preset.
    pub presets: Vec<PresetResults>,
    /// fin-failure.toml (paper-corrected), LQR and L1AC × pseudo-inverse and failure-aware.
    pub fin_failure: Comparison,
}

/// The comparison, or an error naming the scenario and the first failed run: the paper's
/// claims compare named runs, so a reproduction with a refused design or a diverged run is
/// not a reproduction (exit 1), never a table with a missing run's place taken by another.
fn complete(scn: &Scenario, c: Comparison) -> Result<Comparison> {
    match c.failures().first() {
        None => Ok(c),
        Some((name, why)) => Err(crate::error::Error::Numerical(format!(
            "{}: the {name} run failed ({why}); the reproduction needs every run",
            scn.source.display()
        ))),
    }
}

fn run_name(c: &Comparison, name: &str) -> usize {
    c.runs
        .iter()
        .position(|(s, _, _)| s.name == name)
        .unwrap_or(0)
}

fn series<'a>(c: &'a Comparison, run: &str) -> &'a Series {
    c.runs[run_name(c, run)].1.log.series()
}

fn extra<'a>(c: &'a Comparison, run: &str, name: &str) -> &'a [f64] {
    c.runs[run_name(c, run)]
        .1
        .log
        .extra(name)
        .unwrap_or_default()
}

fn metric<'a>(c: &'a Comparison, run: &str) -> &'a crate::evaluate::metrics::Metrics {
    &c.runs[run_name(c, run)].2
}

/// Time after `t0` at which `y` first reaches `level` going in the direction of `up`.
fn crossing(t: &[f64], y: &[f64], t0: f64, level: f64) -> f64 {
    t.iter()
        .zip(y)
        .find(|(t, y)| **t >= t0 && **y >= level)
        .map(|(t, _)| *t - t0)
        .unwrap_or(f64::NAN)
}

/// A scenario in the paper's pinned configuration ([`crate::sim::scenario::ParsedScenario::paper_configuration`]:
/// the paper plant, no reference shaping, axis-priority saturation), whatever its file says
/// of them: the reproduction keeps the paper's physics and autopilot.
fn paper_plant(path: &std::path::Path, preset: Option<&str>) -> Result<Scenario> {
    Scenario::parse(path, preset)?.paper_configuration().build()
}

/// Run everything and stage the figures and reports in `st` (`<preset>/<scenario>/`,
/// `<preset>/analysis/`); they are in place once `st` is committed.
pub fn reproduce(scenarios_dir: &Path, st: &mut Staging) -> Result<Reproduction> {
    let all = [
        ControllerKind::Lqr,
        ControllerKind::L1ac,
        ControllerKind::Mrac,
    ];
    let mut presets = Vec::new();
    for p in PRESETS {
        let load = |name: &str| paper_plant(&scenarios_dir.join(name), Some(p));
        let mut run = |name: &str| -> Result<Comparison> {
            let scn = load(name)?;
            let c = complete(&scn, compare(&scn, &specs(&all, &[]))?)?;
            c.write(
                &scn,
                st,
                &format!("{p}/{}", name.trim_end_matches(".toml")),
                true,
            )?;
            Ok(c)
        };
        let heading = run("paper-heading.toml")?;
        let depth = run("paper-depth.toml")?;
        let lake_heading = run("lake-heading.toml")?;
        let lake_depth = run("lake-depth.toml")?;
        let scn = load("paper-heading.toml")?;
        let d = design_scenario(&scn)?;
        let analysis = analyze(&d, (0.1, 0.1))?;
        analysis.write(&scn.vehicle, st, &format!("{p}/analysis"))?;
        presets.push(PresetResults {
            preset: p.to_string(),
            heading,
            depth,
            lake_heading,
            lake_depth,
            analysis,
        });
    }
    let scn = paper_plant(
        &scenarios_dir.join("fin-failure.toml"),
        Some("paper-corrected"),
    )?;
    let fin_failure = complete(
        &scn,
        compare(
            &scn,
            &specs(
                &[ControllerKind::Lqr, ControllerKind::L1ac],
                &[Method::PseudoInverse, Method::FailureAware],
            ),
        )?,
    )?;
    fin_failure.write(&scn, st, "paper-corrected/fin-failure", true)?;
    Ok(Reproduction {
        presets,
        fin_failure,
    })
}

/// One row of the table: (measured text on each preset, reproduces on each preset).
struct Row {
    claim: &'static str,
    paper: &'static str,
    cells: Vec<(String, bool)>,
    note: &'static str,
}

fn yes(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

impl Reproduction {
    fn rows(&self) -> Vec<Row> {
        let mut rows = Vec::new();
        let per = |f: &dyn Fn(&PresetResults) -> (String, bool)| {
            self.presets.iter().map(f).collect::<Vec<_>>()
        };
        rows.push(Row {
            claim: "Depth 5 → 6 m at 3 kn done in about 10 s (LQR)",
            paper: "Fig. 10",
            cells: per(&|p| {
                let s = metric(&p.depth, "lqr").depth_settling_s;
                (format!("settles (±5 %) in {s:.1} s"), (7.0..=14.0).contains(&s))
            }),
            note: "math.md 1: the literal stern-plane derivative bv2 = −0.1143 leaves the pitch authority too small; the corrected ×10 value gives the paper's timing.",
        });
        rows.push(Row {
            claim: "L1AC's depth response is slower than LQR's (C(s) delay)",
            paper: "Fig. 10, text: 1–2 s",
            cells: per(&|p| {
                let t = series(&p.depth, "lqr").time_s();
                let (a, b) = (series(&p.depth, "lqr").depth_m(), series(&p.depth, "l1ac").depth_m());
                let l10 = crossing(t, b, 5.0, 5.1) - crossing(t, a, 5.0, 5.1);
                let l90 = crossing(t, b, 5.0, 5.9) - crossing(t, a, 5.0, 5.9);
                (format!("lag {l10:.1} s at 10 %, {l90:+.1} s at 90 %"), l10 > 0.0 && l90 > 0.0)
            }),
            note: "Counted as reproduced only if L1AC is later at 90 % too. On paper-corrected the lag is there at the start only (one control period): with the 25° limit both controllers saturate for about a second and L1AC, whose command stays larger afterwards, arrives at 90 % earlier than LQR. On the linear model without saturation L1AC lags by 0.7 s (tests/l1_behaviour.rs), as the paper says.",
        });
        rows.push(Row {
            claim: "L1AC's stern-plane command is a low-passed LQR command",
            paper: "Fig. 11",
            cells: per(&|p| {
                let a = series(&p.depth, "lqr").delta_s_deg();
                let b = series(&p.depth, "l1ac").delta_s_deg();
                let k = series(&p.depth, "lqr").time_s().iter().position(|t| *t > 5.0).unwrap_or(0);
                (format!("first command after the step {:.1}° vs LQR {:.1}°", b[k], a[k]), b[k].abs() < a[k].abs())
            }),
            note: "The reference enters through C(s) K_g (eq. 21), so the L1 command starts at 1 − e^{−ωT} = 18 % of the LQR's step.",
        });
        rows.push(Row {
            claim: "Disturbance estimates ≈ 0 in steady flight, non-zero while turning",
            paper: "Figs. 8, 9",
            cells: per(&|p| {
                let t = series(&p.heading, "l1ac").time_s();
                let s = extra(&p.heading, "l1ac", L1_SIGMA_H[1]);
                let before = t.iter().zip(s).filter(|(t, _)| **t < 4.95).map(|(_, s)| s.abs()).fold(0.0, f64::max);
                let during = t.iter().zip(s).filter(|(t, _)| **t > 5.0 && **t < 15.0).map(|(_, s)| s.abs()).fold(0.0, f64::max);
                (format!("peak σ̂_h2 {before:.1e} before, {during:.3} during the turn"), during > 100.0 * before.max(1e-12))
            }),
            note: "Non-zero during the turn from the coupling and from the sampled-data difference between the predictor (continuous A_m) and the held LQR feedback (docs/l1ac.md).",
        });
        rows.push(Row {
            claim: "Heading 0 → 60° at 5 m: L1AC keeps depth and pitch closer than LQR",
            paper: "Fig. 6",
            cells: per(&|p| {
                let (a, b) = (metric(&p.heading, "lqr"), metric(&p.heading, "l1ac"));
                (
                    format!("depth ±{:.3} vs ±{:.3} m, pitch {:.2}° vs {:.2}°", b.depth_max_deviation_m, a.depth_max_deviation_m, b.pitch_max_deg, a.pitch_max_deg),
                    b.depth_max_deviation_m < a.depth_max_deviation_m && b.pitch_max_deg < a.pitch_max_deg,
                )
            }),
            note: "L1AC first, LQR second. The coupling comes from the nonlinear model (Munk moment, roll, fin sharing); it is small on this vehicle (centimetres).",
        });
        rows.push(Row {
            claim: "In a current LQR leaves ≈ 10° of heading error, L1AC none",
            paper: "Fig. 15",
            cells: per(&|p| {
                let (a, b) = (metric(&p.lake_heading, "lqr"), metric(&p.lake_heading, "l1ac"));
                (
                    format!("steady error {:.1}° (LQR) vs {:.2}° (L1AC)", a.heading_steady_error_deg, b.heading_steady_error_deg),
                    (7.0..=13.0).contains(&a.heading_steady_error_deg.abs()) && b.heading_steady_error_deg.abs() < 1.5,
                )
            }),
            note: "lake-heading.toml: the cross current is chosen for this (docs/scenarios.md); the LQR error is K_v v_over-ground / K_ψ (tests/environment.rs checks it against that prediction).",
        });
        rows.push(Row {
            claim: "L1AC moves the rudder more and loses more speed",
            paper: "Figs. 13, 14, 17",
            cells: per(&|p| {
                let (a, b) = (metric(&p.lake_heading, "lqr"), metric(&p.lake_heading, "l1ac"));
                (
                    format!(
                        "rudder variation {:.0}° vs {:.0}°, mean speed {:.3} vs {:.3} m/s",
                        b.rudder_total_variation_deg, a.rudder_total_variation_deg, b.mean_speed_mps, a.mean_speed_mps
                    ),
                    b.rudder_total_variation_deg > a.rudder_total_variation_deg && b.mean_speed_mps < a.mean_speed_mps,
                )
            }),
            note: "L1AC first. Needs sensor noise (the 1/Ts adaptation gain amplifies it), waves and fin drag in surge, all in lake-heading.toml.",
        });
        rows.push(Row {
            claim: "Disturbances at 0.01–0.1 rad/s strongly suppressed",
            paper: "Fig. 5",
            cells: per(&|p| {
                let a = &p.analysis.attenuation_db;
                let at = |w: f64| a.iter().find(|(x, _)| (*x - w).abs() < 1e-12).map(|(_, v)| *v).unwrap_or(f64::NAN);
                (format!("{:.1} dB at 0.01, {:.1} dB at 0.1 rad/s", at(0.01), at(0.1)), at(0.01) < -40.0 && at(0.1) < -20.0)
            }),
            note: "Matched disturbance relative to LQR, |1 − C(jω)|; Bode plots in <preset>/analysis/.",
        });
        rows
    }

    /// The reproduction document (Markdown).
    pub fn markdown(&self, command: &str) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Reproducing Yuan et al. (2023)\n");
        let _ = writeln!(
            s,
            "Generated by `{command}`; every number below comes from that run (nonlinear 6-DOF model, the shipped scenarios, seed from each scenario file). Do not edit by hand. Claims from `docs/math.md` section 8; presets from math.md section 1. Figures and HTML reports are written next to the generated copy of this file (`<preset>/<scenario>/report.html`).\n"
        );
        let _ = write!(s, "| claim | paper |");
        for p in &self.presets {
            let _ = write!(s, " {} | reproduces |", p.preset);
        }
        s.push_str("\n|---|---|");
        for _ in &self.presets {
            s.push_str("---|---|");
        }
        s.push('\n');
        let rows = self.rows();
        for r in &rows {
            let _ = write!(s, "| {} | {} |", r.claim, r.paper);
            for (text, ok) in &r.cells {
                let _ = write!(s, " {text} | {} |", yes(*ok));
            }
            s.push('\n');
        }
        s.push_str("\nNotes:\n\n");
        for r in &rows {
            let _ = writeln!(s, "- *{}*: {}", r.claim, r.note);
        }
        let _ = writeln!(
            s,
            "\n## Beyond the paper: a stuck fin (paper-corrected, `scenarios/fin-failure.toml`)\n"
        );
        let _ = writeln!(s, "Fin 1 sticks at +10° at t = 8 s during the 60° turn.\n");
        let _ = writeln!(s, "| run | max depth error after the failure (m) | steady depth error (m) | steady heading error (°) |\n|---|---|---|---|");
        for (spec, _, m) in &self.fin_failure.runs {
            let _ = writeln!(
                s,
                "| {} | {:.3} | {:.4} | {:.2} |",
                spec.name,
                m.depth_max_deviation_after_fault_m,
                m.depth_steady_error_m,
                m.heading_steady_error_deg
            );
        }
        let _ = writeln!(s, "\n## Metrics per scenario\n");
        for p in &self.presets {
            for (name, c) in [
                ("paper-heading", &p.heading),
                ("paper-depth", &p.depth),
                ("lake-heading", &p.lake_heading),
                ("lake-depth", &p.lake_depth),
            ] {
                let _ = writeln!(
                    s,
                    "### {} / {name}\n\n```text\n{}```\n",
                    p.preset,
                    c.paper_table()
                );
            }
            let _ = writeln!(
                s,
                "### {} / frequency analysis\n\n```text\n{}```\n",
                p.preset,
                p.analysis.text()
            );
        }
        s
    }

    /// Stage `paper-reproduction.md` in `st` (and `doc`, if given, replaced after the output
    /// directory's files when `st` is committed).
    pub fn write_markdown(
        &self,
        st: &mut Staging,
        doc: Option<&Path>,
        command: &str,
    ) -> Result<Vec<PathBuf>> {
        let md = self.markdown(command);
        let mut files = vec![st.write("paper-reproduction.md", md.as_bytes())?];
        if let Some(d) = doc {
            files.push(st.write_external(d, md.as_bytes())?);
        }
        Ok(files)
    }
}
