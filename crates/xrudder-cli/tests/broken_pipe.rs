//! Integration tests of the `xrudder` CLI writing to a closed pipe
//! (`xrudder design V.toml | head -1`).
//!
//! Contract: every command whose stdout is closed before it writes ends quietly, killed by
//! SIGPIPE (status 141 = 128 + 13 in the shell, like `cat` or `ls`): nothing on stderr, no
//! panic ("failed printing to stdout: Broken pipe", exit 101).
//!
//! Each test spawns the binary with stdout a pipe whose read end is closed before the child
//! starts, so the first write fails. The runs are kept short (one seed, scenarios cut to 1 s) and write
//! under a fresh temporary directory.
#![cfg(unix)]

mod common;

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};

use common::workspace_root;

/// SIGPIPE's number on Linux and the BSDs.
const SIGPIPE: i32 = 13;

/// Runs the binary with `args` from the workspace root, its stdout a pipe closed at once, and
/// checks it was ended by SIGPIPE with nothing on stderr.
fn assert_quiet_on_closed_pipe(args: &[&str]) {
    // The read end is closed before the child starts: no race with a fast child that
    // would otherwise fill the pipe's buffer before the test closed it.
    let child = common::spawn_with_closed_stdout(args);
    let out = child.wait_with_output().expect("wait for xrudder");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.signal(),
        Some(SIGPIPE),
        "xrudder {args:?}: status {:?}, stderr:\n{stderr}",
        out.status
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("Broken pipe"),
        "xrudder {args:?}: stderr:\n{stderr}"
    );
    assert!(stderr.is_empty(), "xrudder {args:?}: stderr:\n{stderr}");
}

/// A fresh temporary directory, removed on drop.
struct Tmp(PathBuf);

impl Tmp {
    fn new(tag: &str) -> Tmp {
        let d = common::temp_dir("xrudder-broken-pipe", tag);
        std::fs::create_dir_all(&d).expect("create temp dir");
        Tmp(d)
    }
    fn path(&self, sub: &str) -> String {
        self.0.join(sub).display().to_string()
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[test]
fn design_text_and_json() {
    assert_quiet_on_closed_pipe(&["design", "vehicles/paper-xrudder.toml"]);
    assert_quiet_on_closed_pipe(&["design", "vehicles/paper-xrudder.toml", "--json"]);
}

#[test]
fn simulate() {
    let t = Tmp::new("simulate");
    assert_quiet_on_closed_pipe(&[
        "simulate",
        "scenarios/paper-heading.toml",
        "--out",
        &t.path("out"),
    ]);
}

#[test]
fn compare() {
    let t = Tmp::new("compare");
    assert_quiet_on_closed_pipe(&[
        "compare",
        "scenarios/paper-heading.toml",
        "--controllers",
        "lqr",
        "--out",
        &t.path("out"),
    ]);
}

#[test]
fn analyze() {
    let t = Tmp::new("analyze");
    assert_quiet_on_closed_pipe(&[
        "analyze",
        "vehicles/paper-xrudder.toml",
        "--out",
        &t.path("out"),
    ]);
}

#[test]
fn montecarlo() {
    let t = Tmp::new("montecarlo");
    assert_quiet_on_closed_pipe(&[
        "montecarlo",
        "scenarios/paper-heading.toml",
        "--runs",
        "1",
        "--controllers",
        "lqr",
        "--threads",
        "1",
        "--out",
        &t.path("out"),
    ]);
}

/// Copies the shipped vehicles and the scenarios `reproduce` runs into `dir`, each scenario
/// cut to 1 s (the output is not looked at, only how the process ends).
fn short_scenarios(dir: &Path) -> PathBuf {
    let ws = workspace_root();
    std::fs::create_dir_all(dir.join("vehicles")).expect("create vehicles dir");
    std::fs::create_dir_all(dir.join("scenarios")).expect("create scenarios dir");
    for entry in std::fs::read_dir(ws.join("vehicles")).expect("read vehicles") {
        let p = entry.expect("dir entry").path();
        // Vehicle files only (vehicles/geometry/ holds estimate's inputs).
        if !p.is_file() {
            continue;
        }
        std::fs::copy(&p, dir.join("vehicles").join(p.file_name().unwrap())).expect("copy");
    }
    for entry in std::fs::read_dir(ws.join("scenarios")).expect("read scenarios") {
        let p = entry.expect("dir entry").path();
        if p.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&p).expect("read scenario");
            let short: String = text
                .lines()
                .map(|l| {
                    if l.starts_with("duration_s") {
                        "duration_s = 1.0".to_string()
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n");
            std::fs::write(dir.join("scenarios").join(p.file_name().unwrap()), short)
                .expect("write scenario");
        }
    }
    dir.join("scenarios")
}

#[test]
fn reproduce() {
    let t = Tmp::new("reproduce");
    let scenarios = short_scenarios(&t.0);
    assert_quiet_on_closed_pipe(&[
        "reproduce",
        "--scenarios",
        &scenarios.display().to_string(),
        "--out",
        &t.path("out"),
    ]);
}

#[test]
fn bench_quick() {
    // `bench` prints the machine line before timing anything, so it ends at once.
    assert_quiet_on_closed_pipe(&["bench", "--quick"]);
}
