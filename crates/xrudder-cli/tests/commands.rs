//! The report commands end to end: `compare`, `analyze`, `simulate --controller l1ac|mrac`.

mod common;

use std::path::PathBuf;

use common::workspace_root as repo;

fn tmp(tag: &str) -> PathBuf {
    common::temp_dir("xrudder-cmd", tag)
}

/// (exit code, stdout, stderr) of the binary run with `args` from the workspace root.
fn run(args: &[&str]) -> (i32, String, String) {
    common::run_text(args.iter().copied())
}

const KEYS: &[&str] = &[
    "heading_overshoot_deg",
    "heading_settling_s",
    "heading_steady_error_deg",
    "heading_max_deviation_deg",
    "depth_overshoot_m",
    "depth_settling_s",
    "depth_steady_error_m",
    "depth_max_deviation_m",
    "pitch_max_deg",
    "rudder_rms_deg",
    "rudder_total_variation_deg",
    "mean_speed_mps",
    "min_speed_mps",
];

#[test]
fn compare_writes_every_file_and_every_metric() {
    // A short version of the paper's heading scenario.
    let dir = tmp("compare");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(repo().join("scenarios/paper-heading.toml"))
        .unwrap()
        .replace("duration_s = 60.0", "duration_s = 15.0")
        .replace(
            "vehicle = \"../vehicles/paper-xrudder.toml\"",
            &format!(
                "vehicle = \"{}\"",
                repo().join("vehicles/paper-xrudder.toml").display()
            ),
        );
    let scn = dir.join("short.toml");
    std::fs::write(&scn, text).unwrap();
    let out = dir.join("out");
    let (code, stdout, stderr) = run(&[
        "compare",
        scn.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--report",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("rudder_total_variation_deg"), "{stdout}");
    for f in [
        "lqr.csv",
        "l1ac.csv",
        "mrac.csv",
        "metrics.json",
        "metrics.csv",
        "segments.csv",
        "response.png",
        "response.svg",
        "rudder.png",
        "rudder.svg",
        "speed.png",
        "speed.svg",
        "l1-estimates-l1ac.png",
        "report.html",
    ] {
        let p = out.join(f);
        assert!(
            p.is_file() && std::fs::metadata(&p).unwrap().len() > 100,
            "{f} missing or empty"
        );
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    for c in ["lqr", "l1ac", "mrac"] {
        for k in KEYS {
            let v = json[c].get(*k).unwrap_or_else(|| panic!("{c}.{k} missing"));
            // Settling is null when the run (15 s here) ends before the output settles.
            let may_be_null = k.ends_with("settling_s")
                || k.ends_with("max_deviation_deg")
                || k.ends_with("max_deviation_m");
            assert!(
                v.is_number() || (may_be_null && v.is_null()),
                "{c}.{k} = {v}"
            );
        }
    }
    // Per command segment: heading 0 (hold) then 0 → 60°, depth one hold segment; the
    // top-level figures are the last segment's.
    for c in ["lqr", "l1ac", "mrac"] {
        let seg = &json[c]["segments"];
        let h = seg["heading"].as_array().unwrap();
        assert_eq!(
            (h.len(), seg["depth"].as_array().unwrap().len()),
            (2, 1),
            "{seg}"
        );
        // The logged command is 60° through radians (59.99999999999999).
        let near = |k: &str, want: f64| (h[1][k].as_f64().unwrap() - want).abs() < 1e-12;
        assert!(
            near("from", 0.0) && near("to", 60.0) && near("step", 60.0),
            "{seg}"
        );
        assert_eq!(h[1]["overshoot"], json[c]["heading_overshoot_deg"]);
        assert_eq!(h[1]["settling_s"], json[c]["heading_settling_s"]);
    }
    let seg_csv = std::fs::read_to_string(out.join("segments.csv")).unwrap();
    assert_eq!(seg_csv.lines().count(), 1 + 3 * 3, "{seg_csv}");
    assert!(seg_csv.contains("\nlqr,heading,deg,1,"), "{seg_csv}");
    // The report is self-contained: figures inline, no external references.
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("data:image/png;base64,")
            && !html.contains("http://")
            && !html.contains("https://")
    );
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_of_allocators_on_the_fin_failure_scenario() {
    let out = tmp("ff");
    let (code, stdout, stderr) = run(&[
        "compare",
        "scenarios/fin-failure.toml",
        "--controllers",
        "lqr",
        "--allocations",
        "pseudo-inverse,failure-aware",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let base = json["lqr+pseudo-inverse"]["depth_max_deviation_after_fault_m"]
        .as_f64()
        .unwrap();
    let fa = json["lqr+failure-aware"]["depth_max_deviation_after_fault_m"]
        .as_f64()
        .unwrap();
    assert!(fa < 0.35 * base, "{fa} vs {base}\n{stdout}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn analyze_writes_bode_tables_and_norms() {
    let out = tmp("analyze");
    let (code, stdout, stderr) = run(&[
        "analyze",
        "vehicles/paper-xrudder.toml",
        "--preset",
        "paper-literal",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("-46.0 dB at 0.01"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("analysis.json")).unwrap()).unwrap();
    assert_eq!(json["planes"].as_array().unwrap().len(), 2);
    assert!(
        json["planes"][0]["l1_norm_g_um"].is_null(),
        "vertical G_um must be undefined (non-minimum phase)"
    );
    assert!(json["planes"][1]["l1_norm_g_um"].as_f64().unwrap() > 0.0);
    let csv = std::fs::read_to_string(out.join("bode-horizontal.csv")).unwrap();
    assert!(csv.starts_with("w_radps,g1_mag_db"));
    assert_eq!(csv.lines().count(), 201);
    for f in [
        "bode-vertical.png",
        "bode-vertical.svg",
        "bode-horizontal.png",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn simulate_l1ac_and_mrac_write_their_columns() {
    for (c, col) in [("l1ac", "sigma_h3"), ("mrac", "theta_norm_h")] {
        let out = tmp(c);
        let (code, stdout, stderr) = run(&[
            "simulate",
            "scenarios/paper-heading.toml",
            "--controller",
            c,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stderr}");
        assert!(stdout.contains("final heading error"));
        let csv = std::fs::read_to_string(out.join(format!("{c}.csv"))).unwrap();
        assert!(csv.lines().next().unwrap().contains(col), "{c}: no {col}");
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn bad_tuning_values_are_refused() {
    // Bad command-line values exit 2, like bad files.
    for (args, want) in [
        (
            &[
                "simulate",
                "scenarios/paper-heading.toml",
                "--controller",
                "l1ac",
                "--l1-ts",
                "0.03",
            ][..],
            "multiple of Ts",
        ),
        (
            &[
                "simulate",
                "scenarios/paper-heading.toml",
                "--l1-bum",
                "sideways",
            ][..],
            "--l1-bum",
        ),
        (
            &[
                "compare",
                "scenarios/paper-heading.toml",
                "--controllers",
                "pi",
            ][..],
            "unknown variant `pi`, expected one of `lqr`, `l1`, `l1ac`, `mrac`, `pid`, `smc`",
        ),
        (
            &[
                "compare",
                "scenarios/fin-failure.toml",
                "--allocations",
                "magic",
            ][..],
            "--allocations",
        ),
    ] {
        let (code, _, stderr) = run(args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(want), "{args:?}: {stderr}");
    }
}

#[test]
fn values_that_would_exhaust_time_or_memory_are_refused() {
    // Each exits 2 naming the flag, before any run: no panic, no hang, no NaN output.
    let mc = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec![
            "montecarlo",
            "scenarios/paper-heading.toml",
            "--out",
            "/nonexistent/out",
        ];
        a.extend_from_slice(extra);
        a
    };
    let sim = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec![
            "simulate",
            "scenarios/paper-heading.toml",
            "--out",
            "/nonexistent/out",
        ];
        a.extend_from_slice(extra);
        a
    };
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            mc(&["--threads", "0"]),
            "--threads must be within [1, 256], got 0",
        ),
        (
            mc(&["--threads", "257"]),
            "--threads must be within [1, 256], got 257",
        ),
        (
            mc(&["--runs", "0"]),
            "--runs must be within [1, 1000000], got 0",
        ),
        (
            mc(&["--runs", "1000001"]),
            "--runs must be within [1, 1000000]",
        ),
        (
            mc(&["--controllers", "lqr,lqr"]),
            "--controllers: lqr is named twice",
        ),
        // `l1` is another name of `l1ac`.
        (
            mc(&["--controllers", "l1,l1ac"]),
            "--controllers: l1ac is named twice",
        ),
        // 1e40 ran for ever in the matrix exponential, 1e80 gave NaN fin commands and exit 0.
        (
            sim(&["--controller", "l1ac", "--l1-bandwidth", "1e40"]),
            "--l1-bandwidth must be within [0.001, 1000] rad/s",
        ),
        (
            sim(&["--controller", "l1ac", "--l1-bandwidth", "1e80"]),
            "--l1-bandwidth",
        ),
        (sim(&["--l1-bandwidth", "NaN"]), "--l1-bandwidth"),
        (sim(&["--l1-bandwidth", "inf"]), "--l1-bandwidth"),
        (sim(&["--l1-bandwidth", "0.0009"]), "--l1-bandwidth"),
        (
            sim(&["--l1-order", "3"]),
            "--l1-order must be 1 or 2, got 3",
        ),
        (
            sim(&["--l1-order", "0"]),
            "--l1-order must be 1 or 2, got 0",
        ),
        (
            sim(&["--mrac-gamma", "1.1e9"]),
            "--mrac-gamma must be within [0, 1000000000]",
        ),
        (
            vec![
                "design",
                "vehicles/paper-xrudder.toml",
                "--l1-bandwidth",
                "1e40",
            ],
            "--l1-bandwidth",
        ),
        (
            vec![
                "compare",
                "scenarios/paper-heading.toml",
                "--controllers",
                "lqr,mrac,lqr",
                "--out",
                "/nonexistent/out",
            ],
            "--controllers: lqr is named twice",
        ),
        (
            vec![
                "compare",
                "scenarios/fin-failure.toml",
                "--allocations",
                "weighted,pseudo-inverse,weighted",
                "--out",
                "/nonexistent/out",
            ],
            "--allocations: weighted is named twice",
        ),
    ];
    for (args, want) in cases {
        let (code, _, stderr) = run(&args);
        assert_eq!(code, 2, "{args:?}: {stderr}");
        assert!(stderr.contains(want), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

/// `design` and `analyze` report the margins of every plane and controller (docs/margins.md):
/// a text block, and `margins` objects with `gain_db`, `phase_deg`, `delay_s`, `disk`.
#[test]
fn design_and_analyze_report_margins() {
    let v = "vehicles/paper-xrudder.toml";
    let (code, text, err) = run(&["design", v]);
    assert_eq!(code, 0, "{err}");
    let block = text
        .split("Margins (")
        .nth(1)
        .unwrap_or_else(|| panic!("no Margins block:\n{text}"));
    for head in [
        "lqr vertical",
        "lqr horizontal",
        "lqr roll",
        "l1ac vertical",
        "l1ac horizontal",
        "mrac vertical",
        "mrac horizontal",
    ] {
        assert!(
            block.contains(&format!("  {head} (")),
            "{head} in:\n{block}"
        );
    }
    let (code, out, err) = run(&["design", v, "--json"]);
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    for (c, p) in [
        ("lqr", "vertical"),
        ("lqr", "horizontal"),
        ("lqr", "roll"),
        ("l1ac", "vertical"),
        ("l1ac", "horizontal"),
        ("mrac", "vertical"),
        ("mrac", "horizontal"),
    ] {
        let m = &json[c][p]["margins"];
        for key in ["gain_db", "phase_deg", "delay_s", "disk"] {
            assert!(m.get(key).is_some(), "{c}.{p}.margins.{key} in {m}");
        }
        assert!(m["disk"]["alpha"].as_f64().unwrap() > 0.0, "{c}.{p}: {m}");
        assert!(m["gain_db"].as_f64().unwrap() > 0.0, "{c}.{p}: {m}");
    }
    // Roll never reaches |L| = 1: no phase crossover, an infinite phase margin, null.
    assert!(json["lqr"]["roll"]["margins"]["phase_deg"].is_null());
    let dir = tmp("margins");
    let (code, text, err) = run(&["analyze", v, "--out", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        text.contains("Margins (") && text.contains("  l1ac horizontal ("),
        "{text}"
    );
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("analysis.json")).unwrap()).unwrap();
    assert_eq!(
        a["margins"]["l1ac"]["vertical"]["phase_deg"],
        json["l1ac"]["vertical"]["margins"]["phase_deg"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}
