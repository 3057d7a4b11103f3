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
