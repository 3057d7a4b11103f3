//! Long runs: `simulate` streams its rows (memory stays flat, same bytes as the in-memory
//! log), `--log-every N` (rows 0, N, 2N, … and the last; metrics from every row), the
//! expected-size check against the free disk space, and progress on a non-terminal stderr
//! (plain lines; none with `--quiet`).
//!
//! No test here depends on wall time: progress is forced on by `XRUDDER_PROGRESS_S=0`
//! (no delay, no interval) and otherwise kept off by a delay no test run can reach.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use common::{describe, temp_dir, workspace_root, BIN};

/// A temporary directory removed on drop.
struct Tmp(PathBuf);

impl Tmp {
    fn new(tag: &str) -> Tmp {
        let d = temp_dir("xrudder-long", tag);
        std::fs::create_dir_all(&d).expect("create temp dir");
        Tmp(d)
    }

    fn path(&self, sub: &str) -> PathBuf {
        self.0.join(sub)
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The binary, from the workspace root, with the progress delay out of reach unless the
/// test sets `XRUDDER_PROGRESS_S` itself.
fn xrudder(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args)
        .current_dir(workspace_root())
        .env("XRUDDER_PROGRESS_S", "1000000")
        .stdin(Stdio::null());
    c
}

fn output(mut c: Command) -> Output {
    c.output().expect("run xrudder")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A copy of a shipped scenario in `dir` with its lines starting with a key replaced
/// (`("duration_s", "600.0")`) and the vehicle path made absolute.
fn scenario_copy(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let ws = workspace_root();
    let text = std::fs::read_to_string(ws.join("scenarios").join(name)).expect("read scenario");
    let vehicles = ws.join("vehicles");
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            for (key, value) in edits {
                if l.starts_with(&format!("{key} ")) || l.starts_with(&format!("{key}=")) {
                    return format!("{key} = {value}");
                }
            }
            l.replace("../vehicles", s(&vehicles))
        })
        .collect();
    let p = dir.join(name);
    std::fs::write(&p, out.join("\n")).expect("write scenario");
    p
}

/// The data lines of a CSV (without the header).
fn rows(csv: &str) -> Vec<&str> {
    csv.lines().skip(1).collect()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The files under `dir`, sorted, as names.
/// Whether a staging directory of a command writing into `dir` holds the new file `name`.
fn staged(dir: &Path, name: &str) -> bool {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .any(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(".xrudder-staging")
                && e.path().join("new").join(name).exists()
        })
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.map(|e| {
                e.expect("dir entry")
                    .file_name()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn log_every_keeps_rows_0_n_2n_and_the_last_and_not_the_summary() {
    let t = Tmp::new("every");
    let full = t.path("full");
    let o = output(xrudder(&[
        "simulate",
        "scenarios/paper-heading.toml",
        "--out",
        s(&full),
    ]));
    assert!(o.status.success(), "{}", describe(&o));
    let full_csv = read(&full.join("lqr.csv"));
    let all = rows(&full_csv);
    assert_eq!(all.len(), 601);
    let header = full_csv.lines().next().unwrap();
    for (n, want) in [
        (7usize, (0..601).step_by(7).chain([600]).collect::<Vec<_>>()),
        (5, (0..601).step_by(5).collect()),
        (600, vec![0, 600]),
        (1_000_000, vec![0, 600]),
        (1, (0..601).collect()),
    ] {
        let dir = t.path(&format!("every-{n}"));
        let d = output(xrudder(&[
            "simulate",
            "scenarios/paper-heading.toml",
            "--log-every",
            &n.to_string(),
            "--out",
            s(&dir),
        ]));
        assert!(d.status.success(), "{}", describe(&d));
        let csv = read(&dir.join("lqr.csv"));
        assert_eq!(csv.lines().next().unwrap(), header, "--log-every {n}");
        let kept: Vec<&str> = want.iter().map(|i| all[*i]).collect();
        assert_eq!(rows(&csv), kept, "--log-every {n}");
        // The summary comes from every row: only the wall-time line may differ.
        let text = |o: &Output| -> Vec<String> {
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .filter(|l| !l.starts_with("wall time") && !l.starts_with("log:"))
                .map(str::to_string)
                .collect()
        };
        assert_eq!(text(&d), text(&o), "--log-every {n}");
        assert!(d.stderr.is_empty(), "{}", describe(&d));
    }
}

#[test]
fn compare_metrics_do_not_depend_on_log_every_and_its_csvs_are_decimated() {
    let t = Tmp::new("cmp");
    let args = |dir: &Path, every: &str| {
        xrudder(&[
            "compare",
            "scenarios/fin-failure.toml",
            "--controllers",
            "lqr,l1ac",
            "--log-every",
            every,
            "--out",
            s(dir),
        ])
    };
    let (a, b) = (t.path("every1"), t.path("every10"));
    let oa = output(args(&a, "1"));
    let ob = output(args(&b, "10"));
    assert!(oa.status.success(), "{}", describe(&oa));
    assert!(ob.status.success(), "{}", describe(&ob));
    for f in ["metrics.json", "metrics.csv"] {
        assert_eq!(read(&a.join(f)), read(&b.join(f)), "{f}");
    }
    let table = |o: &Output| -> Vec<String> {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| !l.starts_with("scenario:") && !l.starts_with("wrote "))
            .map(str::to_string)
            .collect()
    };
    assert_eq!(table(&oa), table(&ob));
    for run in ["lqr", "l1ac"] {
        let (fa, fb) = (
            read(&a.join(format!("{run}.csv"))),
            read(&b.join(format!("{run}.csv"))),
        );
        let all = rows(&fa);
        let want: Vec<&str> = (0..all.len()).step_by(10).map(|i| all[i]).collect();
        assert_eq!(all.len(), 601);
        assert_eq!(rows(&fb), want, "{run}");
    }
    // The figures are drawn from the kept rows: same files, other pictures.
    assert_eq!(listing(&a), listing(&b));
    assert_ne!(
        std::fs::read(a.join("response.svg")).expect("a figure"),
        std::fs::read(b.join("response.svg")).expect("a figure")
    );
}

#[test]
fn the_streamed_csv_is_the_in_memory_logs_bytes() {
    let t = Tmp::new("stream");
    for (file, kind) in [
        ("lake-heading.toml", "l1ac"),
        ("remus-depth-heading.toml", "mrac"),
    ] {
        let scn = scenario_copy(&t.0, file, &[("duration_s", "20.0")]);
        let dir = t.path(kind);
        let o = output(xrudder(&[
            "simulate",
            s(&scn),
            "--controller",
            kind,
            "--out",
            s(&dir),
        ]));
        assert!(o.status.success(), "{}", describe(&o));
        let scenario = xrudder::sim::scenario::Scenario::from_file(&scn, None).expect("load");
        let k: xrudder::sim::controllers::ControllerKind =
            serde_json::from_value(serde_json::json!(kind)).expect("kind");
        let run = xrudder::sim::controllers::simulate(&scenario, k).expect("run");
        assert_eq!(
            read(&dir.join(format!("{kind}.csv"))),
            run.log.to_csv(),
            "{file}"
        );
        assert_eq!(
            listing(&dir),
            vec![format!("{kind}.csv"), "outputs.json".to_string()]
        );
    }
}

/// The child's peak resident set, KiB, and its output (stdout and stderr to null).
#[cfg(target_os = "linux")]
#[allow(clippy::zombie_processes)] // reaped by wait4, which std cannot see
fn peak_rss_kib(mut c: Command) -> (i32, i64) {
    // Linux carries the parent's peak RSS into a child across fork and exec: a child of
    // this test process (whose other tests may have grown it) would report that peak. GNU
    // time forks the command from its own small process, so its figure is the command's.
    let time = Path::new("/usr/bin/time");
    if time.is_file() {
        let out = std::env::temp_dir().join(format!(
            "xrudder-rss-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        let mut t = Command::new(time);
        t.arg("-f").arg("%M").arg("-o").arg(&out);
        t.arg(c.get_program()).args(c.get_args());
        if let Some(d) = c.get_current_dir() {
            t.current_dir(d);
        }
        for (k, v) in c.get_envs() {
            match v {
                Some(v) => t.env(k, v),
                None => t.env_remove(k),
            };
        }
        let st = t
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .expect("run /usr/bin/time");
        let kib: i64 = std::fs::read_to_string(&out)
            .expect("time's output")
            .lines()
            .filter_map(|l| l.trim().parse().ok())
            .next_back()
            .expect("time's %M");
        let _ = std::fs::remove_file(&out);
        return (st.code().unwrap_or(-1), kib);
    }
    c.stdout(Stdio::null()).stderr(Stdio::null());
    let child = c.spawn().expect("spawn xrudder");
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for the call to overwrite.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `pid` is our own child, not yet reaped (std's `Child` is not waited for);
    // `status` and `usage` are valid for writes.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(r, pid, "wait4");
    assert!(libc::WIFEXITED(status), "xrudder did not exit: {status}");
    (libc::WEXITSTATUS(status), usage.ru_maxrss)
}

#[cfg(target_os = "linux")]
#[test]
fn simulate_memory_does_not_grow_with_the_rows() {
    // 6001 rows (one plant step per row, so the run is quick even unoptimised) against 11:
    // the former in-memory log, formatted at the end, added 7.5 MB of peak RSS here (2.2 MB
    // of series and the 5.7 MB CSV text); streamed, the rows add 0.1 MB.
    let t = Tmp::new("rss");
    let short = scenario_copy(
        &t.0,
        "paper-heading.toml",
        &[("duration_s", "1.0"), ("plant_dt_s", "0.1")],
    );
    let long_dir = t.path("long");
    std::fs::create_dir_all(&long_dir).unwrap();
    let long = scenario_copy(
        &long_dir,
        "paper-heading.toml",
        &[("duration_s", "600.0"), ("plant_dt_s", "0.1")],
    );
    let (c0, base) = peak_rss_kib(xrudder(&["simulate", s(&short), "--out", s(&t.path("a"))]));
    let (c1, peak) = peak_rss_kib(xrudder(&["simulate", s(&long), "--out", s(&t.path("b"))]));
    assert_eq!((c0, c1), (0, 0));
    assert_eq!(rows(&read(&t.path("b/lqr.csv"))).len(), 6001);
    assert!(
        peak - base < 4 * 1024,
        "peak RSS {peak} KiB for 6001 rows against {base} KiB for 11"
    );
}

#[test]
fn progress_lines_on_a_pipe_and_none_with_quiet() {
    let t = Tmp::new("progress");
    let long = scenario_copy(
        &t.0,
        "paper-heading.toml",
        &[("duration_s", "300.0"), ("plant_dt_s", "0.1")],
    );
    let dir = t.path("out");
    let mut c = xrudder(&["simulate", s(&long), "--out", s(&dir)]);
    c.env("XRUDDER_PROGRESS_S", "0");
    let o = output(c);
    assert!(o.status.success(), "{}", describe(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let lines: Vec<&str> = err.lines().collect();
    // Every 1024 rows and the last: 1024, 2048 of 3001, then the end.
    assert_eq!(lines.len(), 3, "{err}");
    assert!(
        lines[0].starts_with("simulate: 1024/3001 rows, 34 %, ETA "),
        "{err}"
    );
    assert!(
        lines[1].starts_with("simulate: 2048/3001 rows, 68 %, ETA "),
        "{err}"
    );
    assert!(
        lines[2].starts_with("simulate: 3001/3001 rows, 100 %, done in "),
        "{err}"
    );
    // Each line ends with the rate: `…, ETA 12 s, 98.3 rows/s`.
    assert!(lines.iter().all(|l| {
        let (head, rate) = l.rsplit_once(", ").unwrap_or(("", ""));
        (head.ends_with(" s") || head.ends_with(" min") || head.ends_with(" h"))
            && rate.ends_with(" rows/s")
            && rate
                .trim_end_matches(" rows/s")
                .parse::<f64>()
                .is_ok_and(|r| r > 0.0)
    }));
    let csv = read(&dir.join("lqr.csv"));

    let mut q = xrudder(&["simulate", s(&long), "--out", s(&dir), "--quiet"]);
    q.env("XRUDDER_PROGRESS_S", "0");
    let o = output(q);
    assert!(o.status.success(), "{}", describe(&o));
    assert!(o.stderr.is_empty(), "{}", describe(&o));
    assert_eq!(read(&dir.join("lqr.csv")), csv);

    // compare counts the rows of all its runs; --quiet is global (before the subcommand).
    let mut c = xrudder(&[
        "compare",
        s(&long),
        "--controllers",
        "lqr,mrac",
        "--log-every",
        "50",
        "--out",
        s(&t.path("cmp")),
    ]);
    c.env("XRUDDER_PROGRESS_S", "0");
    let o = output(c);
    assert!(o.status.success(), "{}", describe(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        err.starts_with("compare: 1024/6002 rows, 17 %, ETA "),
        "{err}"
    );
    assert!(err
        .lines()
        .last()
        .unwrap()
        .starts_with("compare: 6002/6002 rows, 100 %, done in "));
    let mut q = xrudder(&["--quiet", "compare", s(&long), "--controllers", "lqr"]);
    q.arg("--out")
        .arg(t.path("cmp-q"))
        .env("XRUDDER_PROGRESS_S", "0");
    let o = output(q);
    assert!(
        o.status.success() && o.stderr.is_empty(),
        "{}",
        describe(&o)
    );
}

#[test]
fn montecarlo_counts_finished_runs() {
    let t = Tmp::new("mc");
    let scn = scenario_copy(&t.0, "paper-heading.toml", &[("duration_s", "2.0")]);
    let args = [
        "montecarlo",
        s(&scn),
        "--runs",
        "3",
        "--controllers",
        "lqr,l1ac",
        "--threads",
        "2",
    ];
    let mut c = xrudder(&args);
    c.arg("--out")
        .arg(t.path("a"))
        .env("XRUDDER_PROGRESS_S", "0");
    let o = output(c);
    assert!(o.status.success(), "{}", describe(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let last = err.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("montecarlo: 6/6 runs, 100 %, done in "),
        "{err}"
    );
    assert!(err.lines().all(|l| l.starts_with("montecarlo: ")), "{err}");
    assert!(err.lines().count() <= 6, "{err}");

    let mut q = xrudder(&args);
    q.arg("--out").arg(t.path("b")).arg("--quiet");
    q.env("XRUDDER_PROGRESS_S", "0");
    let o = output(q);
    assert!(
        o.status.success() && o.stderr.is_empty(),
        "{}",
        describe(&o)
    );
    assert_eq!(
        read(&t.path("a/montecarlo.csv")),
        read(&t.path("b/montecarlo.csv"))
    );
}

/// A scenario of 10¹¹ rows (10⁶ s at a 10 µs controller period): about 95 TB of CSV.
fn huge(dir: &Path) -> PathBuf {
    scenario_copy(
        dir,
        "paper-heading.toml",
        &[
            ("duration_s", "1e6"),
            ("plant_dt_s", "0.00001"),
            ("control_dt_s", "0.00001"),
        ],
    )
}

#[test]
fn an_output_larger_than_the_free_space_is_refused_before_anything_is_written() {
    let t = Tmp::new("disk");
    let scn = huge(&t.0);
    // Into a directory still to be created: refused, nothing created.
    let fresh = t.path("new/deeper");
    let o = output(xrudder(&["simulate", s(&scn), "--out", s(&fresh)]));
    assert_eq!(o.status.code(), Some(1), "{}", describe(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        err.starts_with(&format!(
            "error: {}: the output would take about ",
            fresh.display()
        )),
        "{err}"
    );
    assert!(
        err.contains(" TB, more than the ") && err.contains(" free there"),
        "{err}"
    );
    assert!(err.contains("--log-every"), "{err}");
    assert!(!t.path("new").exists());
    assert!(o.stdout.is_empty(), "{}", describe(&o));

    // Into a directory with an earlier output: left as it was, no temporary file.
    let old = t.path("old");
    std::fs::create_dir_all(&old).unwrap();
    std::fs::write(old.join("lqr.csv"), "earlier").unwrap();
    for args in [
        vec!["simulate", s(&scn), "--out", s(&old)],
        vec!["compare", s(&scn), "--out", s(&old)],
        vec!["compare", s(&scn), "--log-every", "100", "--out", s(&old)],
    ] {
        let o = output(xrudder(&args));
        assert_eq!(o.status.code(), Some(1), "{args:?}\n{}", describe(&o));
        assert_eq!(listing(&old), vec!["lqr.csv".to_string()], "{args:?}");
        assert_eq!(read(&old.join("lqr.csv")), "earlier");
    }
}

#[test]
fn a_large_output_that_fits_is_announced_unless_quiet() {
    // 250,001 rows: about 0.24 GB. The run is killed once the notice is seen (or, quiet,
    // once it has started writing), so the test does not wait for it.
    use std::io::BufRead as _;
    let t = Tmp::new("notice");
    let scn = scenario_copy(
        &t.0,
        "paper-heading.toml",
        &[("duration_s", "25000.0"), ("plant_dt_s", "0.1")],
    );
    let dir = t.path("out");
    let mut child = xrudder(&["simulate", s(&scn), "--out", s(&dir)])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut line = String::new();
    std::io::BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut line)
        .expect("read stderr");
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        line.starts_with("simulate: expected output about 2")
            && line.contains(&format!(" MB in {} (", dir.display()))
            && line.trim_end().ends_with(" free)"),
        "{line}"
    );

    let quiet = t.path("quiet");
    let mut child = xrudder(&["simulate", s(&scn), "--out", s(&quiet), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // The run has started once its CSV exists in the staging directory: nothing was
    // announced before.
    while !staged(&quiet, "lqr.csv.tmp") {
        if let Some(status) = child.try_wait().expect("poll") {
            panic!("ended before writing: {status:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let out = child.wait_with_output().expect("collect");
    assert!(out.stderr.is_empty(), "{}", describe(&out));
}

#[test]
fn log_every_out_of_range_is_a_usage_error() {
    for cmd in ["simulate", "compare"] {
        for (n, want) in [
            ("0", "--log-every must be within [1, 1000000], got 0"),
            (
                "1000001",
                "--log-every must be within [1, 1000000], got 1000001",
            ),
            ("-1", "--log-every"),
            ("1.5", "--log-every"),
        ] {
            let o = output(xrudder(&[
                cmd,
                "scenarios/paper-heading.toml",
                &format!("--log-every={n}"),
                "--out",
                "/nonexistent/never-written",
            ]));
            assert_eq!(o.status.code(), Some(2), "{cmd} {n}\n{}", describe(&o));
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(err.contains(want), "{cmd} {n}: {err}");
        }
    }
}

#[test]
fn work_that_would_keep_more_than_half_the_memory_is_refused() {
    // 10¹¹ rows: even one row in a million of the logs is small, but the metrics keep 40
    // bytes of every row (4 TB a run), and every Monte Carlo thread as much.
    let t = Tmp::new("mem");
    let scn = huge(&t.0);
    let out = t.path("out");
    for (args, want) in [
        (
            vec![
                "compare",
                s(&scn),
                "--log-every",
                "1000000",
                "--out",
                s(&out),
            ],
            "error: compare: the 3 runs of 100000000001 rows would keep about 4.0 TB in memory, \
             more than half of the ",
        ),
        (
            vec![
                "montecarlo",
                s(&scn),
                "--runs",
                "2",
                "--threads",
                "2",
                "--out",
                s(&out),
            ],
            "error: montecarlo: the metrics of 2 runs of 100000000001 rows at a time would keep \
             about 8.0 TB in memory, more than half of the ",
        ),
    ] {
        let o = output(xrudder(&args));
        assert_eq!(o.status.code(), Some(1), "{args:?}\n{}", describe(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.starts_with(want), "{err}");
        assert!(!out.exists(), "{args:?}");
        assert!(o.stdout.is_empty(), "{}", describe(&o));
    }
}

#[cfg(target_os = "linux")]
#[test]
fn a_disk_that_fills_during_the_run_fails_it_and_keeps_the_earlier_csv() {
    // A file-size limit of 64 KiB (RLIMIT_FSIZE, SIGXFSZ ignored) makes a write past it fail
    // with EFBIG mid-run, as a full disk fails with ENOSPC: the same error path.
    use std::os::unix::process::CommandExt as _;
    let t = Tmp::new("full");
    let out = t.path("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("lqr.csv"), "earlier").unwrap();
    let mut c = xrudder(&["simulate", "scenarios/paper-heading.toml", "--out", s(&out)]);
    // SAFETY: only async-signal-safe calls (setrlimit, signal) between fork and exec.
    unsafe {
        c.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: 64 * 1024,
                rlim_max: 64 * 1024,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    let o = output(c);
    assert_eq!(o.status.code(), Some(1), "{}", describe(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: ") && err.contains("lqr.csv"),
        "{err}"
    );
    assert!(err.contains("File too large"), "{err}");
    assert_eq!(read(&out.join("lqr.csv")), "earlier");
    assert_eq!(listing(&out), vec!["lqr.csv".to_string()]);
    assert!(o.stdout.is_empty(), "{}", describe(&o));
}
