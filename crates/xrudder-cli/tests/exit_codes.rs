//! The exit-code contract (README, "Exit codes"): 0 the command did its job (failed runs in a
//! batch are results, recorded with their reason), 1 a refusal that needs the built model, 2
//! invalid input, 3 under `--strict` when any run failed.

mod common;

use std::path::PathBuf;

fn tmp(tag: &str) -> PathBuf {
    common::temp_dir("xrudder-exit", tag)
}

/// The sampled-data L1 predictor needs Ts = T: with Ts = T/2 the L1 design is refused while
/// LQR and MRAC design and run.
const REFUSE_L1: [&str; 4] = ["--l1-predictor", "sampled", "--l1-ts", "0.05"];

fn args<'a>(head: &[&'a str], out: &'a str) -> Vec<&'a str> {
    let mut v = head.to_vec();
    v.extend(REFUSE_L1);
    v.extend(["--out", out]);
    v
}

#[test]
fn compare_records_a_refused_design_and_still_writes_the_other_runs() {
    let dir = tmp("compare");
    let out = dir.to_str().unwrap();
    let (code, stdout, stderr) =
        common::run_text(args(&["compare", "scenarios/paper-heading.toml"], out));
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(
        stdout.contains("FAILED l1ac: design refused") && stdout.contains("sampled-data"),
        "{stdout}"
    );
    assert!(dir.join("lqr.csv").is_file() && dir.join("mrac.csv").is_file());
    assert!(!dir.join("l1ac.csv").exists());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["l1ac"]["status"], "failed");
    assert!(m["l1ac"]["failure"]
        .as_str()
        .unwrap()
        .contains("design refused"));
    assert_eq!(m["lqr"]["status"], "completed");
    let csv = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",status,failure"));
    assert!(!csv.contains("NaN"), "{csv}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn strict_turns_a_failed_run_into_exit_3_after_writing_everything() {
    let dir = tmp("strict");
    let out = dir.to_str().unwrap();
    let mut a = vec!["--strict"];
    a.extend(args(&["compare", "scenarios/paper-heading.toml"], out));
    let (code, stdout, stderr) = common::run_text(a);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    assert!(stderr.contains("--strict: 1 run(s) failed"), "{stderr}");
    assert!(dir.join("metrics.json").is_file() && dir.join("lqr.csv").is_file());
    // The flag is global: after the subcommand too; and a run without failures exits 0.
    let (code, _, stderr) = common::run_text([
        "compare",
        "scenarios/paper-heading.toml",
        "--controllers",
        "lqr",
        "--strict",
        "--out",
        out,
    ]);
    assert_eq!(code, 0, "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn montecarlo_counts_failed_cases_and_strict_exits_3() {
    let dir = tmp("mc");
    let out = dir.to_str().unwrap();
    let head = ["montecarlo", "scenarios/paper-heading.toml", "--runs", "2"];
    let (code, stdout, stderr) = common::run_text(args(&head, out));
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("FAILED l1ac: 2 of 2 runs"), "{stdout}");
    // Undefined metrics are counted: no fault in this scenario, and no l1ac run completed.
    let line = |ctrl: &str| {
        stdout
            .lines()
            .find(|l| l.starts_with("depth_max_deviation_after_fault_m") && l.contains(ctrl))
            .unwrap_or_else(|| panic!("{stdout}"))
            .to_string()
    };
    assert!(line(" lqr ").ends_with("no fault: 2 / 2"), "{stdout}");
    assert!(line(" l1ac ").ends_with("no fault: 0 / 0"), "{stdout}");
    let summary = std::fs::read_to_string(dir.join("montecarlo-summary.csv")).unwrap();
    assert!(
        summary.contains("\nlqr,depth_max_deviation_after_fault_m,2,0,0,2,no fault,,,,\n")
            && summary.contains("\nl1ac,pitch_max_deg,2,2,0,0,undefined,,,,\n"),
        "{summary}"
    );
    let csv = std::fs::read_to_string(dir.join("montecarlo.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.contains(",l1ac,")).count(), 2);
    assert_eq!(
        csv.lines()
            .filter(|l| l.contains(",l1ac,") && l.contains(",failed,"))
            .count(),
        2
    );
    assert!(!csv.contains("NaN"), "{csv}");
    let mut a = vec!["--strict"];
    a.extend(args(&head, out));
    let (code, _, stderr) = common::run_text(a);
    assert_eq!(code, 3, "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_of_a_refused_design_is_exit_1_naming_the_file_and_other_controllers_still_run() {
    let dir = tmp("sim");
    let out = dir.to_str().unwrap();
    let head = [
        "simulate",
        "scenarios/paper-heading.toml",
        "--controller",
        "l1ac",
    ];
    let (code, stdout, stderr) = common::run_text(args(&head, out));
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    assert!(
        stderr.contains("scenarios/paper-heading.toml") && stderr.contains("design was refused"),
        "{stderr}"
    );
    assert!(!dir.join("l1ac.csv").exists());
    // LQR does not need the L1 design: it runs.
    let head = [
        "simulate",
        "scenarios/paper-heading.toml",
        "--controller",
        "lqr",
    ];
    let (code, stdout, stderr) = common::run_text(args(&head, out));
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("saturated steps:") && stdout.contains("rejected inputs:"));
    assert!(!stdout.contains("RUN FAILED"));
    let _ = std::fs::remove_dir_all(&dir);
}
