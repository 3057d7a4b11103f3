//! `xrudder campaign`: shards merge to the single-machine bytes, a killed run resumes to the
//! same bytes and leaves no half-written output, mismatched shards are refused, a finished
//! slice is skipped, and bad campaign files are refused before any run (exit 2, file and key).
//!
//! The campaigns are small copies of `campaigns/smoke.toml` (short runs) written into a
//! temporary directory that points at the shipped scenarios.

mod common;

use std::path::{Path, PathBuf};

use common::{describe, run, spawn, temp_dir, workspace_root};

/// A campaign of `samples` Latin-hypercube samples × 2 scenarios × 2 controllers × 2
/// allocators with a fault factor, flying `duration_s` per run.
fn campaign_text(samples: u32, duration_s: f64, seed: u32) -> String {
    let ws = workspace_root();
    let s = |n: &str| ws.join("scenarios").join(n).display().to_string();
    format!(
        r#"name = "test"
scenarios = ["{}", "{}"]
controllers = ["lqr", "pid"]
allocators = ["pseudo-inverse", "failure-aware"]
duration_s = {duration_s}
settle_s = 5.0

[sampling]
method = "latin-hypercube"
samples = {samples}
seed = {seed}

[[factors]]
name = "hydro"
group = "hydrodynamics"
perturbation = "scale"
distribution = "uniform"
low = 0.8
high = 1.2

[[factors]]
name = "fault"
levels = [{{ name = "healthy" }}, {{ name = "stuck", fins = [2], mode = "stuck", angle_deg = -5.0, time_s = 2.0 }}]

[[criteria]]
metric = "heading_iae_deg_s"
relative_to = "pseudo-inverse"
margin = 0.01
floor = 0.1
"#,
        s("paper-heading.toml"),
        s("remus-depth-heading.toml")
    )
}

fn write_campaign(dir: &Path, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join("campaign.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn campaign(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let mut v: Vec<&std::ffi::OsStr> = vec!["campaign".as_ref()];
    v.extend_from_slice(args);
    run(v)
}

/// Every file of a campaign directory but the list of outputs (which records the command
/// line), by name.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file() && p.file_name().unwrap() != "outputs.json")
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn shards_merge_to_the_bytes_of_one_run() {
    let dir = temp_dir("xrudder-campaign", "shards");
    let c = write_campaign(&dir, &campaign_text(2, 8.0, 1));
    let whole = dir.join("whole");
    let o = campaign(&[c.as_os_str(), "--out".as_ref(), whole.as_os_str()]);
    assert!(o.status.success(), "{}", describe(&o));
    let want = outputs(&whole);
    let names: Vec<&str> = want.iter().map(|(n, _)| n.as_str()).collect();
    assert!(names.contains(&"runs.csv") && names.contains(&"summary.json"));
    // 2 samples x 2 scenarios x 2 controllers x 2 allocators, and the header.
    let runs = String::from_utf8(
        want.iter()
            .find(|(n, _)| n == "runs.csv")
            .unwrap()
            .1
            .clone(),
    )
    .unwrap();
    assert_eq!(runs.lines().count(), 1 + 16);
    for n in [1u32, 2, 3, 7] {
        let mut shards = Vec::new();
        for k in 1..=n {
            let d = dir.join(format!("s{n}-{k}"));
            let o = campaign(&[
                c.as_os_str(),
                "--out".as_ref(),
                d.as_os_str(),
                "--shard".as_ref(),
                format!("{k}/{n}").as_ref(),
                "--threads".as_ref(),
                "1".as_ref(),
            ]);
            assert!(o.status.success(), "shard {k}/{n}: {}", describe(&o));
            shards.push(d);
        }
        let merged = dir.join(format!("m{n}"));
        let mut args: Vec<&std::ffi::OsStr> = vec!["merge".as_ref()];
        args.extend(shards.iter().map(|d| d.as_os_str()));
        args.push("--out".as_ref());
        args.push(merged.as_os_str());
        let o = campaign(&args);
        assert!(o.status.success(), "merge of {n}: {}", describe(&o));
        let got = outputs(&merged);
        assert_eq!(
            got.iter().map(|(n, _)| n).collect::<Vec<_>>(),
            names.iter().collect::<Vec<_>>()
        );
        for ((name, a), (_, b)) in want.iter().zip(&got) {
            assert!(
                a == b,
                "{name} of the merge of {n} shards differs from the single run"
            );
        }
        if n == 3 {
            // A missing shard and a shard given twice are refused.
            let o = campaign(&[
                "merge".as_ref(),
                shards[0].as_os_str(),
                shards[1].as_os_str(),
                "--out".as_ref(),
                dir.join("bad").as_os_str(),
            ]);
            assert_eq!(o.status.code(), Some(1), "{}", describe(&o));
            assert!(
                String::from_utf8_lossy(&o.stderr).contains("shard 3/3 is missing"),
                "{}",
                describe(&o)
            );
            let o = campaign(&[
                "merge".as_ref(),
                shards[0].as_os_str(),
                shards[0].as_os_str(),
                shards[1].as_os_str(),
                "--out".as_ref(),
                dir.join("bad").as_os_str(),
            ]);
            assert!(
                String::from_utf8_lossy(&o.stderr).contains("given twice"),
                "{}",
                describe(&o)
            );
        }
    }
    // A shard of another campaign (its sampling seed changed) is refused.
    let other = write_campaign(&dir.join("other"), &campaign_text(2, 8.0, 2));
    let o2 = dir.join("o2");
    let o = campaign(&[
        other.as_os_str(),
        "--out".as_ref(),
        o2.as_os_str(),
        "--shard".as_ref(),
        "2/2".as_ref(),
    ]);
    assert!(o.status.success(), "{}", describe(&o));
    let o = campaign(&[
        "merge".as_ref(),
        dir.join("s2-1").as_os_str(),
        o2.as_os_str(),
        "--out".as_ref(),
        dir.join("bad2").as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", describe(&o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("not a shard of the same campaign"), "{e}");
    assert!(!dir.join("bad2").join("runs.csv").exists());
    // A finished slice is skipped on a rerun, and flown again with --force.
    let o = campaign(&[c.as_os_str(), "--out".as_ref(), whole.as_os_str()]);
    assert!(o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("already holds this slice"),
        "{}",
        describe(&o)
    );
    let o = campaign(&[
        c.as_os_str(),
        "--out".as_ref(),
        whole.as_os_str(),
        "--force".as_ref(),
    ]);
    assert!(o.status.success(), "{}", describe(&o));
    assert_eq!(outputs(&whole), want);
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(unix)]
#[test]
fn a_killed_run_leaves_no_output_and_resumes_to_the_same_bytes() {
    let dir = temp_dir("xrudder-campaign", "resume");
    let c = write_campaign(&dir, &campaign_text(6, 15.0, 1));
    let whole = dir.join("whole");
    let o = campaign(&[c.as_os_str(), "--out".as_ref(), whole.as_os_str()]);
    assert!(o.status.success(), "{}", describe(&o));
    let want = outputs(&whole);
    let out = dir.join("killed");
    let mut child = spawn([
        "campaign".as_ref(),
        c.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--threads".as_ref(),
        "1".as_ref(),
    ]);
    // Kill it once it has done some units but not all (24 units of 2 runs).
    let done = out.join(".campaign-partial").join("done.txt");
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(&done).map_or(0, |t| t.lines().count());
        if n >= 4 {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the campaign finished before it could be killed"
        );
        assert!(t0.elapsed().as_secs() < 120, "no progress in 120 s");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let lines = std::fs::read_to_string(&done).unwrap().lines().count();
    assert!(lines < 25, "it finished before the kill ({lines} lines)");
    // Nothing half-written in place: no runs.csv, no summary.
    assert!(!out.join("runs.csv").exists());
    assert!(!out.join("summary.json").exists());
    // A rerun without --resume refuses to overwrite the unfinished state.
    let o = campaign(&[c.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(1), "{}", describe(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--resume"),
        "{}",
        describe(&o)
    );
    let o = campaign(&[
        c.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--resume".as_ref(),
    ]);
    assert!(o.status.success(), "{}", describe(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("resumed"),
        "{}",
        describe(&o)
    );
    assert_eq!(
        outputs(&out),
        want,
        "the resumed run differs from the uninterrupted one"
    );
    assert!(!out.join(".campaign-partial").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bad campaign: exit 2, stderr names the file and the key, nothing is flown.
fn refused(tag: &str, from: &str, to: &str, key: &str) {
    let dir = temp_dir("xrudder-campaign-bad", tag);
    let text = campaign_text(2, 8.0, 1);
    assert!(text.contains(from), "{from}");
    let c = write_campaign(&dir, &text.replacen(from, to, 1));
    let out = dir.join("out");
    let o = campaign(&[c.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{tag}: {}", describe(&o));
    assert!(e.contains(&c.display().to_string()), "{tag}: {e}");
    assert!(e.contains(key), "{tag}: wants `{key}` in {e}");
    assert!(
        !out.join(".campaign-partial").exists(),
        "{tag}: a run started"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_campaign_files_are_refused_before_any_run() {
    refused(
        "unknown-key",
        "settle_s = 5.0",
        "settle_s = 5.0\nsettle = 3",
        "settle",
    );
    refused(
        "unknown-quantity",
        "group = \"hydrodynamics\"",
        "quantity = \"hydrodynamics.y_vv\"",
        "factors[0].quantity",
    );
    refused(
        "unknown-group",
        "group = \"hydrodynamics\"",
        "group = \"hydro\"",
        "factors[0].group",
    );
    refused(
        "empty-range",
        "low = 0.8\nhigh = 1.2",
        "low = 1.2\nhigh = 1.2",
        "factors[0].high",
    );
    refused(
        "no-values",
        "distribution = \"uniform\"\nlow = 0.8\nhigh = 1.2",
        "values = []",
        "factors[0].values",
    );
    refused(
        "singular-covariance",
        "[[criteria]]",
        "[[correlated]]\nname = \"id\"\nquantities = [\"hydrodynamics.y_uv\", \"hydrodynamics.n_uv\"]\nperturbation = \"absolute\"\nmean = [0.0, 0.0]\ncovariance = [[1.0, 2.0], [2.0, 4.0]]\n\n[[criteria]]",
        "correlated[0].covariance",
    );
    refused(
        "unknown-metric",
        "metric = \"heading_iae_deg_s\"",
        "metric = \"heading_iae\"",
        "criteria[0].metric",
    );
    refused(
        "twin-not-flown",
        "allocators = [\"pseudo-inverse\", \"failure-aware\"]",
        "allocators = [\"failure-aware\"]",
        "criteria[0].relative_to",
    );
    refused(
        "bad-fin",
        "fins = [2]",
        "fins = [5]",
        "factors[1].levels[1].fins[0]",
    );
    refused(
        "fault-after-end",
        "time_s = 2.0",
        "time_s = 20.0",
        "factors[1].levels[1].time_s",
    );
}
