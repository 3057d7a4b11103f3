//! `--log-format csv|mcap` on `simulate` and `compare`: an unknown format and, in a build
//! without the `mcap` feature, `mcap` are usage errors (exit 2, nothing written); with the
//! feature, the run's log is DIR/CONTROLLER.mcap, listed in outputs.json, and no CSV.

mod common;

#[test]
fn an_unknown_log_format_is_a_usage_error() {
    let dir = common::temp_dir("xrudder-logfmt", "unknown");
    let out = dir.to_str().unwrap();
    for cmd in ["simulate", "compare"] {
        let (code, _, stderr) = common::run_text(vec![
            cmd,
            "scenarios/paper-heading.toml",
            "--log-format",
            "xml",
            "--out",
            out,
        ]);
        assert_eq!(code, 2, "{cmd}: {stderr}");
        assert!(stderr.contains("expected csv or mcap"), "{cmd}: {stderr}");
    }
    assert!(!dir.exists());
}

#[test]
fn mcap_logs_or_a_clear_refusal_without_the_feature() {
    let dir = common::temp_dir("xrudder-logfmt", "mcap");
    let out = dir.to_str().unwrap();
    let (code, stdout, stderr) = common::run_text(vec![
        "simulate",
        "scenarios/paper-heading.toml",
        "--log-format",
        "mcap",
        "--out",
        out,
    ]);
    if cfg!(feature = "mcap") {
        assert_eq!(code, 0, "{stdout}\n{stderr}");
        let bytes = std::fs::read(dir.join("lqr.mcap")).unwrap();
        assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
        assert!(!dir.join("lqr.csv").exists());
        let listed = std::fs::read_to_string(dir.join("outputs.json")).unwrap();
        assert!(listed.contains("\"lqr.mcap\""), "{listed}");
        assert!(stdout.contains("lqr.mcap"), "{stdout}");
    } else {
        assert_eq!(code, 2, "{stdout}\n{stderr}");
        assert!(stderr.contains("--features mcap"), "{stderr}");
        assert!(!dir.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn identify_reads_an_mcap_or_says_how_to_build() {
    // A cut MCAP run log: with the feature, a clear error naming the file (exit 2); without
    // it, the refusal says to build with the feature (exit 2). Nothing is written either way.
    let dir = common::temp_dir("xrudder-logfmt", "identify");
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.mcap");
    let mut bytes = b"\x89MCAP0\r\n".to_vec();
    bytes.extend_from_slice(&[0x01, 0x20, 0, 0, 0, 0, 0, 0, 0]);
    std::fs::write(&log, &bytes).unwrap();
    let fit = dir.join("fit.toml");
    let (code, stdout, stderr) = common::run_text(vec![
        "identify",
        "vehicles/paper-xrudder.toml",
        log.to_str().unwrap(),
        "--params",
        "added_mass.y_vdot_kg",
        "--out",
        fit.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{stdout}\n{stderr}");
    assert!(stderr.contains("run.mcap"), "{stderr}");
    if cfg!(feature = "mcap") {
        assert!(stderr.contains("truncated or damaged"), "{stderr}");
    } else {
        assert!(stderr.contains("--features mcap"), "{stderr}");
    }
    assert!(!fit.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
