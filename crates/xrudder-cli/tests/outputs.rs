//! All-or-nothing outputs: every command writes into a staging directory and renames its
//! files into place only when it succeeded; `outputs.json` lists what each group of
//! commands wrote, so a later run removes its own stale files and never a user's; Ctrl-C
//! (SIGINT) and SIGTERM end a command with 130 / 143 and leave the earlier outputs intact.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use common::{describe, run_within, temp_dir, workspace_root};

const LIMIT: Duration = Duration::from_secs(120);

/// A sandbox: copies of the shipped vehicles and of the scenarios cut to 2 s.
struct Sandbox(PathBuf);

impl Sandbox {
    fn new(tag: &str) -> Self {
        let d = temp_dir("xrudder-outputs", tag);
        let ws = workspace_root();
        for sub in ["vehicles", "scenarios"] {
            std::fs::create_dir_all(d.join(sub)).expect("create sandbox dir");
            for e in std::fs::read_dir(ws.join(sub)).expect("read shipped dir") {
                let p = e.expect("dir entry").path();
                if p.extension().is_none_or(|x| x != "toml") {
                    continue;
                }
                let text = std::fs::read_to_string(&p).expect("read shipped file");
                let text: Vec<String> = text
                    .lines()
                    .map(|l| {
                        if l.starts_with("duration_s") {
                            "duration_s = 2.0".to_string()
                        } else {
                            l.to_string()
                        }
                    })
                    .collect();
                std::fs::write(d.join(sub).join(p.file_name().unwrap()), text.join("\n"))
                    .expect("write sandbox file");
            }
        }
        Sandbox(d)
    }

    fn scenario(&self, name: &str) -> String {
        self.0.join("scenarios").join(name).display().to_string()
    }

    fn out(&self) -> PathBuf {
        self.0.join("out")
    }
}

impl Drop for Sandbox {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Every file (with its bytes) and directory below `dir`, hidden ones included.
fn tree(dir: &Path) -> BTreeMap<String, Option<Vec<u8>>> {
    fn walk(base: &Path, dir: &Path, into: &mut BTreeMap<String, Option<Vec<u8>>>) {
        for e in std::fs::read_dir(dir).expect("read dir") {
            let p = e.expect("dir entry").path();
            let rel = p.strip_prefix(base).unwrap().display().to_string();
            if p.is_dir() {
                into.insert(format!("{rel}/"), None);
                walk(base, &p, into);
            } else {
                into.insert(rel, Some(std::fs::read(&p).expect("read file")));
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

fn names(dir: &Path) -> Vec<String> {
    tree(dir).into_keys().collect()
}

/// No staging directory and no temporary file anywhere below `dir`.
fn assert_clean(dir: &Path, out: &std::process::Output) {
    for n in names(dir) {
        assert!(
            !n.contains(".xrudder-staging") && !n.ends_with(".tmp"),
            "{n} left behind in {}:\n{}",
            dir.display(),
            describe(out)
        );
    }
}

fn xr(args: &[&str]) -> std::process::Output {
    run_within(args, LIMIT)
}

fn ok(out: &std::process::Output) {
    assert_eq!(out.status.code(), Some(0), "{}", describe(out));
}

fn manifest(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("outputs.json")).expect("outputs.json written");
    serde_json::from_str(&text).expect("outputs.json is JSON")
}

/// (group, files) of `outputs.json`.
fn groups(dir: &Path) -> Vec<(String, Vec<String>)> {
    manifest(dir)["groups"]
        .as_array()
        .expect("groups")
        .iter()
        .map(|g| {
            let files = g["files"].as_array().expect("files");
            (
                g["group"].as_str().expect("group").to_string(),
                files
                    .iter()
                    .map(|f| f.as_str().unwrap().to_string())
                    .collect(),
            )
        })
        .collect()
}

#[test]
fn a_compare_that_fails_while_writing_leaves_the_earlier_outputs_byte_identical() {
    let sb = Sandbox::new("fail");
    let out = sb.out();
    let o = out.display().to_string();
    let scn = sb.scenario("paper-depth.toml");
    ok(&xr(&[
        "compare",
        &scn,
        "--controllers",
        "lqr",
        "--report",
        "--out",
        &o,
    ]));
    // A directory of the user's stands where the second run's l1ac.csv goes.
    std::fs::create_dir_all(out.join("l1ac.csv")).unwrap();
    std::fs::write(out.join("l1ac.csv").join("keep.txt"), "mine").unwrap();
    let before = tree(&out);
    let r = xr(&["compare", &scn, "--controllers", "lqr,l1ac", "--out", &o]);
    assert_eq!(r.status.code(), Some(1), "{}", describe(&r));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains(&out.join("l1ac.csv").display().to_string()),
        "{err}"
    );
    assert_eq!(
        tree(&out),
        before,
        "the earlier outputs changed:\n{}",
        describe(&r)
    );
    assert_clean(&out, &r);
}

#[test]
fn a_second_compare_removes_the_first_ones_extra_files_and_never_a_users_file() {
    let sb = Sandbox::new("stale");
    let out = sb.out();
    let o = out.display().to_string();
    let scn = sb.scenario("paper-depth.toml");
    ok(&xr(&[
        "compare",
        &scn,
        "--controllers",
        "lqr,mrac",
        "--report",
        "--out",
        &o,
    ]));
    assert!(out.join("mrac.csv").is_file() && out.join("report.html").is_file());
    std::fs::write(out.join("notes.txt"), "my notes").unwrap();
    let r = xr(&["compare", &scn, "--controllers", "lqr", "--out", &o]);
    ok(&r);
    assert!(!out.join("mrac.csv").exists(), "stale mrac.csv kept");
    assert!(!out.join("report.html").exists(), "stale report.html kept");
    assert!(out.join("lqr.csv").is_file());
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "my notes"
    );
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("mrac.csv") && err.contains("report.html"),
        "the removal is not told: {err}"
    );
    let g = groups(&out);
    assert_eq!(g.len(), 1, "{g:?}");
    assert_eq!(g[0].0, "compare");
    assert!(g[0].1.contains(&"lqr.csv".to_string()));
    assert!(!g[0].1.iter().any(|f| f == "mrac.csv" || f == "notes.txt"));
    assert_clean(&out, &r);
}

#[test]
fn simulate_lqr_then_mrac_into_one_directory_keeps_both() {
    let sb = Sandbox::new("simulate");
    let out = sb.out();
    let o = out.display().to_string();
    let scn = sb.scenario("paper-heading.toml");
    ok(&xr(&["simulate", &scn, "--controller", "lqr", "--out", &o]));
    let lqr = std::fs::read(out.join("lqr.csv")).unwrap();
    let r = xr(&["simulate", &scn, "--controller", "mrac", "--out", &o]);
    ok(&r);
    assert_eq!(std::fs::read(out.join("lqr.csv")).unwrap(), lqr);
    assert!(out.join("mrac.csv").is_file());
    assert_eq!(
        groups(&out),
        [
            ("simulate lqr".to_string(), vec!["lqr.csv".to_string()]),
            ("simulate mrac".to_string(), vec!["mrac.csv".to_string()]),
        ]
    );
    // The same simulate again replaces only its own file.
    ok(&xr(&["simulate", &scn, "--controller", "lqr", "--out", &o]));
    assert!(out.join("mrac.csv").is_file());
    assert_eq!(names(&out), ["lqr.csv", "mrac.csv", "outputs.json"]);
    assert_clean(&out, &r);
}

#[test]
fn outputs_json_is_deterministic_and_lists_what_the_command_wrote() {
    let sb = Sandbox::new("deterministic");
    let out = sb.out();
    let o = out.display().to_string();
    let scn = sb.scenario("fin-failure.toml");
    let args = [
        "compare",
        &scn,
        "--controllers",
        "lqr",
        "--allocations",
        "pseudo-inverse,failure-aware",
        "--report",
        "--out",
        &o,
    ];
    ok(&xr(&args));
    let first = tree(&out);
    ok(&xr(&args));
    assert_eq!(tree(&out), first, "a rerun is not byte-identical");
    let m = manifest(&out);
    assert_eq!(m["format"], "xrudder-outputs-1");
    let g = &m["groups"][0];
    assert_eq!(g["group"], "compare");
    let want: Vec<String> = args.iter().map(|a| a.to_string()).collect();
    assert_eq!(g["args"], serde_json::json!(want));
    let files: Vec<String> = groups(&out).remove(0).1;
    let mut sorted = files.clone();
    sorted.sort();
    assert_eq!(files, sorted, "files are not sorted");
    // Exactly the files in the directory, apart from the list itself.
    let on_disk: Vec<String> = names(&out)
        .into_iter()
        .filter(|n| n != "outputs.json")
        .collect();
    assert_eq!(files, on_disk);
    // No time of day or wall time in it.
    let text = std::fs::read_to_string(out.join("outputs.json")).unwrap();
    assert!(!text.contains("wall") && !text.contains("time"), "{text}");
}

#[test]
fn analyze_and_montecarlo_write_their_lists_too() {
    let sb = Sandbox::new("others");
    let out = sb.out();
    let o = out.display().to_string();
    let veh =
        sb.0.join("vehicles/paper-xrudder.toml")
            .display()
            .to_string();
    ok(&xr(&["analyze", &veh, "--out", &o]));
    let scn = sb.scenario("paper-heading.toml");
    let r = xr(&[
        "montecarlo",
        &scn,
        "--runs",
        "2",
        "--controllers",
        "lqr",
        "--threads",
        "1",
        "--out",
        &o,
    ]);
    ok(&r);
    let g = groups(&out);
    assert_eq!(g.len(), 2, "{g:?}");
    assert_eq!(g[0].0, "analyze");
    assert!(g[0].1.contains(&"analysis.json".to_string()));
    assert!(g[0].1.contains(&"bode-vertical.png".to_string()));
    assert_eq!(
        g[1],
        (
            "montecarlo".to_string(),
            vec![
                "montecarlo-summary.csv".to_string(),
                "montecarlo.csv".to_string()
            ]
        )
    );
    assert_clean(&out, &r);
}

#[test]
fn a_malformed_outputs_json_is_refused_with_exit_1_naming_it_and_nothing_is_touched() {
    let sb = Sandbox::new("malformed");
    let out = sb.out();
    let o = out.display().to_string();
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(
        out.join("outputs.json"),
        "{\"format\": \"xrudder-outputs-1\", \"groups\": [",
    )
    .unwrap();
    std::fs::write(out.join("lqr.csv"), "an earlier lqr.csv").unwrap();
    let before = tree(&out);
    let scn = sb.scenario("paper-depth.toml");
    for args in [
        vec!["simulate", &scn, "--out", &o],
        vec!["compare", &scn, "--controllers", "lqr", "--out", &o],
    ] {
        let r = xr(&args);
        assert_eq!(r.status.code(), Some(1), "{}", describe(&r));
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(
            err.contains(&out.join("outputs.json").display().to_string()),
            "{err}"
        );
        assert!(r.stdout.is_empty(), "the command ran: {}", describe(&r));
        assert_eq!(tree(&out), before);
    }
}

/// Start `args`, wait until its staging directory exists in `out` (it is then at work), send
/// `signal` and return the output.
#[cfg(unix)]
fn interrupt(args: &[&str], out: &Path, signal: libc::c_int) -> std::process::Output {
    let mut child = common::spawn(args);
    let t0 = std::time::Instant::now();
    let staging = || {
        std::fs::read_dir(out).is_ok_and(|d| {
            d.flatten().any(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with(".xrudder-staging-")
            })
        })
    };
    while !staging() {
        if child.try_wait().expect("poll").is_some() {
            let o = child.wait_with_output().unwrap();
            panic!("ended before it could be interrupted:\n{}", describe(&o));
        }
        assert!(t0.elapsed() < LIMIT, "no staging directory appeared");
        std::thread::sleep(Duration::from_millis(10));
    }
    // Well inside the run.
    std::thread::sleep(Duration::from_millis(300));
    let pid = libc::pid_t::try_from(child.id()).expect("pid");
    // SAFETY: sends a signal to the child this test started (still running: not waited for).
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let t1 = std::time::Instant::now();
    loop {
        if child.try_wait().expect("poll").is_some() {
            return child.wait_with_output().unwrap();
        }
        if t1.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!("did not end after the signal:\n{}", describe(&o));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[cfg(unix)]
#[test]
fn ctrl_c_during_montecarlo_exits_130_and_keeps_the_earlier_outputs() {
    let sb = Sandbox::new("sigint");
    let out = sb.out();
    let o = out.display().to_string();
    let short = sb.scenario("lake-heading.toml");
    ok(&xr(&[
        "montecarlo",
        &short,
        "--runs",
        "2",
        "--threads",
        "1",
        "--out",
        &o,
    ]));
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let before = tree(&out);
    // The shipped 90 s scenario: 100,000 seeds take far longer than the test waits.
    let long = workspace_root().join("scenarios/lake-heading.toml");
    let long = long.display().to_string();
    let r = interrupt(
        &["montecarlo", &long, "--runs", "100000", "--out", &o],
        &out,
        libc::SIGINT,
    );
    assert_eq!(r.status.code(), Some(130), "{}", describe(&r));
    assert!(r.stderr.is_empty(), "{}", describe(&r));
    assert_eq!(tree(&out), before, "{}", describe(&r));
    assert_clean(&out, &r);
}

#[cfg(unix)]
#[test]
fn sigterm_during_a_long_simulate_exits_143_and_leaves_no_output_directory() {
    let sb = Sandbox::new("sigterm");
    let out = sb.out();
    let o = out.display().to_string();
    let scn = sb.0.join("scenarios/long.toml");
    let text = std::fs::read_to_string(sb.0.join("scenarios/paper-heading.toml")).unwrap();
    std::fs::write(
        &scn,
        text.replace("duration_s = 2.0", "duration_s = 100000.0"),
    )
    .unwrap();
    let scn = scn.display().to_string();
    let r = interrupt(&["simulate", &scn, "--out", &o], &out, libc::SIGTERM);
    assert_eq!(r.status.code(), Some(143), "{}", describe(&r));
    // The output directory did not exist: the command created it and removed it again.
    assert!(!out.exists(), "{:?} left behind", names(&out));
}
