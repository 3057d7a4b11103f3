//! The campaign report (report/campaign.rs) on a hand-made manifest and `runs.csv`: every
//! figure listed, the group and envelope rows in report.html, identical bytes on two calls,
//! Spearman's correlation against hand-computed values, clear errors on bad files.

use std::path::{Path, PathBuf};

use xrudder::evaluate::campaign::plan::metric_names;
use xrudder::evaluate::campaign::results::{summarise, Manifest, MANIFEST_FORMAT};
use xrudder::report::campaign::{files, spearman};

fn manifest(name: &str, controllers: &[&str], search: Option<[f64; 3]>) -> Manifest {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    Manifest {
        format: MANIFEST_FORMAT.into(),
        xrudder: "test".into(),
        campaign: name.into(),
        hash: "0123456789abcdef0123456789abcdef".into(),
        runs: 8,
        runs_per_cell: 1,
        units: 8,
        limit: None,
        shard: None,
        scenarios: s(&["s1", "s2"]),
        controllers: s(controllers),
        allocators: s(&["pinv"]),
        factor_columns: s(&["mass_scale"]),
        level_factors: Vec::new(),
        criteria: s(&["heading"]),
        method: if search.is_some() { "search" } else { "grid" }.into(),
        redesign: false,
        search,
    }
}

/// One row: `metrics` are (name, value) of the metrics set (the others empty); `failed` the
/// failed criteria (a run that did not fly has no metric set).
fn row(
    index: u64,
    scenario: &str,
    controller: &str,
    factor: f64,
    metrics: &[(&str, f64)],
    failed: &[&str],
) -> String {
    let mut f: Vec<String> = vec![
        index.to_string(),
        scenario.into(),
        index.to_string(),
        "7".into(),
        controller.into(),
        "pinv".into(),
        factor.to_string(),
    ];
    for name in metric_names() {
        f.push(
            metrics
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, v)| v.to_string())
                .unwrap_or_default(),
        );
    }
    f.push("false".into()); // lost_control
    f.push("false".into()); // tracking_degraded
    f.push(String::new()); // first_violation
    f.push(failed.is_empty().to_string());
    f.push(failed.join(";"));
    f.push(if failed.contains(&"design-refused") {
        "refused".into()
    } else {
        String::new()
    });
    f.join(",")
}

fn write_runs(dir: &Path, m: &Manifest, rows: &[String]) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("runs.csv");
    let mut text = m.header();
    for r in rows {
        text.push_str(r);
        text.push('\n');
    }
    std::fs::write(&p, text).unwrap();
    p
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("xrudder-camprep-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The key metrics of a flown run with factor `f`: pitch rises with it, the heading IAE
/// falls, the rest is scattered.
fn flown(f: f64, settled: f64) -> Vec<(&'static str, f64)> {
    vec![
        ("heading_max_settled_deg", settled),
        ("depth_max_settled_m", 0.1 + 0.01 * (7.0 * f).sin()),
        ("heading_iae_deg_s", 30.0 - 10.0 * f),
        ("depth_iae_m_s", 5.0),
        ("pitch_max_deg", 2.0 * f),
    ]
}

#[test]
fn spearman_hand_cases() {
    // Measured error 0 in all three cases (debug build); 1e-15 allows a few ulps.
    // No ties: d = (-1, 1, -1, 1, 0), ρ = 1 − 6·4/(5·24) = 0.8.
    let r = spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[2.0, 1.0, 4.0, 3.0, 5.0]);
    assert!((r - 0.8).abs() < 1e-15, "{r}");
    // A tie: ranks of y (1, 2.5, 2.5, 4), ρ = 4.5/√(5·4.5) = √0.9.
    let r = spearman(&[10.0, 20.0, 30.0, 40.0], &[1.0, 2.0, 2.0, 3.0]);
    assert!((r - 0.9_f64.sqrt()).abs() < 1e-15, "{r}");
    // Reversed order, a NaN pair skipped: ρ = −1.
    let r = spearman(&[1.0, f64::NAN, 2.0, 3.0], &[9.0, 1.0, 8.0, 7.0]);
    assert!((r + 1.0).abs() < 1e-15, "{r}");
    // Constant side, or fewer than three pairs: undefined.
    assert!(spearman(&[1.0, 2.0, 3.0], &[4.0, 4.0, 4.0]).is_nan());
    assert!(spearman(&[1.0, 2.0], &[1.0, 2.0]).is_nan());
}

#[test]
fn sampled_campaign_report() {
    let m = manifest("hand", &["lqr", "pid"], None);
    let dir = tmp("sampled");
    let rows = vec![
        row(0, "s1", "lqr", 0.9, &flown(0.9, 1.0), &[]),
        row(1, "s1", "pid", 0.9, &flown(0.9, 2.0), &[]),
        row(2, "s1", "lqr", 1.1, &flown(1.1, 1.5), &[]),
        row(3, "s1", "pid", 1.1, &flown(1.1, 9.0), &["heading"]),
        row(4, "s2", "lqr", 1.0, &flown(1.0, f64::NAN), &[]),
        row(5, "s2", "pid", 1.0, &[], &["design-refused"]),
        row(6, "s2", "lqr", 1.2, &flown(1.2, 0.5), &[]),
        row(7, "s2", "pid", 1.2, &flown(1.2, 3.0), &[]),
    ];
    let runs = write_runs(&dir, &m, &rows);
    let s = summarise(&m, &runs).unwrap();
    assert_eq!((s.runs, s.successes), (8, 6));
    let out = files(&m, &s, &runs).unwrap();
    let names: Vec<&str> = out.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "success-rate.png",
            "success-rate.svg",
            "cdf.png",
            "cdf.svg",
            "sensitivity.png",
            "sensitivity.svg",
            "report.html"
        ]
    );
    for (n, b) in &out {
        if n.ends_with(".png") {
            assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{n}");
        } else if n.ends_with(".svg") {
            assert!(std::str::from_utf8(b).unwrap().contains("<svg"), "{n}");
        }
    }
    let html = String::from_utf8(out.last().unwrap().1.clone()).unwrap();
    assert!(html.contains("<h1>xrudder campaign: hand</h1>"));
    assert!(html.contains("Campaign hash 0123456789ab, 8 runs, 6 successes (75.0 %)."));
    // Every group, in the manifest's order; s1/pid failed the heading criterion once, s2/pid
    // had its design refused.
    let g = |s: &str, c: &str, rest: &str| {
        format!("<tr><td>{s}</td><td>{c}</td><td>pinv</td>{rest}</tr>")
    };
    let groups = [
        g("s1", "lqr", "<td>2</td><td>2</td><td>100.0 %</td><td style=\"text-align:left\">-</td><td>0</td>"),
        g("s1", "pid", "<td>2</td><td>1</td><td>50.0 %</td><td style=\"text-align:left\">heading: 1</td><td>0</td>"),
        g("s2", "lqr", "<td>2</td><td>2</td><td>100.0 %</td><td style=\"text-align:left\">-</td><td>0</td>"),
        g("s2", "pid", "<td>2</td><td>1</td><td>50.0 %</td><td style=\"text-align:left\">design-refused: 1</td><td>0</td>"),
        g("all", "lqr", "<td>4</td><td>4</td><td>100.0 %</td><td style=\"text-align:left\">-</td><td>0</td>"),
        g("all", "pid", "<td>4</td><td>2</td><td>50.0 %</td><td style=\"text-align:left\">design-refused: 1, heading: 1</td><td>0</td>"),
    ];
    let mut at = 0;
    for r in &groups {
        let i = html[at..]
            .find(r.as_str())
            .unwrap_or_else(|| panic!("{r} missing or out of order"));
        at += i + r.len();
    }
    // Seven runs flew; pitch is 2 × the factor (ρ = +1 over 7), the heading IAE falls with it
    // (ρ = −1), the settled heading is undefined in one flown run (n = 6).
    assert!(html.contains("<td>+1.000 (n = 7) (plotted)</td>"), "{html}");
    assert!(html.contains("<td>-1.000 (n = 7) (plotted)</td>"));
    assert!(html.contains("(n = 6)"));
    assert!(
        html.contains("<td>- (n = 7)</td>"),
        "a constant metric is undefined"
    );
    assert!(!html.contains("<h2>Envelope</h2>"));
    // Self-contained: every image is a data: URI.
    assert_eq!(html.matches("<img ").count(), 3);
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 3);
    // Deterministic.
    assert_eq!(out, files(&m, &s, &runs).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn search_campaign_envelope() {
    let m = manifest("env", &["lqr"], Some([0.5, 1.0, 1.5]));
    let dir = tmp("search");
    // Nominal succeeds, the low end fails, 0.75 succeeds; the high end succeeds.
    let rows = vec![
        row(0, "s1", "lqr", 1.0, &flown(1.0, 1.0), &[]),
        row(1, "s1", "lqr", 0.5, &flown(0.5, 9.0), &["heading"]),
        row(2, "s1", "lqr", 0.75, &flown(0.75, 2.0), &[]),
        row(3, "s1", "lqr", 1.5, &flown(1.5, 1.0), &[]),
    ];
    let runs = write_runs(&dir, &m, &rows);
    let s = summarise(&m, &runs).unwrap();
    assert_eq!(s.envelope.len(), 1);
    let out = files(&m, &s, &runs).unwrap();
    let names: Vec<&str> = out.iter().map(|(n, _)| n.as_str()).collect();
    assert!(names.contains(&"envelope.png") && names.contains(&"envelope.svg"));
    let html = String::from_utf8(out.last().unwrap().1.clone()).unwrap();
    assert!(html.contains(
        "<tr><td>1</td><td>s1</td><td>lqr</td><td>pinv</td><td>mass_scale</td><td>0.5000 to 1.5000</td><td>0.5000</td><td>0.7500</td><td>1.0000</td><td>1.5000</td><td>-</td></tr>"
    ), "{html}");
    assert_eq!(out, files(&m, &s, &runs).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_runs_file_is_an_error() {
    let m = manifest("bad", &["lqr", "pid"], None);
    let dir = tmp("bad");
    let runs = write_runs(&dir, &m, &["0,s1,0,7,lqr,pinv,1.0".into()]);
    let s = summarise(&m, &write_runs(&dir.join("ok"), &m, &[])).unwrap();
    let e = files(&m, &s, &runs).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("fields"), "{e}");
    std::fs::write(&runs, "index,scenario\n").unwrap();
    let e = files(&m, &s, &runs).unwrap_err().to_string();
    assert!(e.contains("line 1") && e.contains("header"), "{e}");
    let missing = dir.join("missing.csv");
    assert!(files(&m, &s, &missing).is_err());
    let unknown = row(0, "s1", "smc", 1.0, &flown(1.0, 1.0), &[]);
    let runs = write_runs(&dir, &m, &[unknown]);
    let e = files(&m, &s, &runs).unwrap_err().to_string();
    assert!(e.contains("not in the manifest"), "{e}");
    // An empty campaign directory still gives a report (the success figure, no data).
    let empty = write_runs(&dir.join("empty"), &m, &[]);
    let out = files(&m, &s, &empty).unwrap();
    let names: Vec<&str> = out.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["success-rate.png", "success-rate.svg", "report.html"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}
