//! The shipped campaign files (campaigns/*.toml, campaigns/envelopes/*.toml) parse, check and
//! plan: `xrudder campaign FILE --check` exits 0 and prints the expected run count, and
//! every envelope file is a search. Dry runs only: nothing is flown (scripts/robustness.sh
//! flies them, outside CI).

mod common;

use std::path::{Path, PathBuf};

use common::{run_text, workspace_root};

/// The campaign files of `dir` (sorted), but the issue-12 fault grid, which `xrudder
/// faultgrid` reads and which is not a campaign file.
fn campaign_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter(|p| p.file_name().is_some_and(|n| n != "fault-grid.toml"))
        .collect();
    v.sort();
    v
}

/// The first line of `campaign --check` of `file`, after checking that it exits 0.
fn dry_run(file: &Path) -> String {
    let (code, out, err) = run_text(["campaign".as_ref(), file.as_os_str(), "--check".as_ref()]);
    assert_eq!(
        code,
        0,
        "{} --check: exit {code}\n{out}\n{err}",
        file.display()
    );
    out.lines().next().unwrap_or_default().to_string()
}

#[test]
fn every_shipped_campaign_file_plans() {
    let root = workspace_root();
    let files = campaign_files(&root.join("campaigns"));
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    // The grids' sizes follow from their factors: fin-failures 121 levels (4 fins x 15 faults
    // x 2 ways of learning of it, and no fault) x 4 scenarios x 5 controllers x 3 allocators;
    // model-uncertainty 9 x 3 x 3 samples, sea-states 5 x 4 x 3, each x 4 x 5.
    let expected = [
        ("fin-failures", 7260),
        ("model-uncertainty", 1620),
        ("model-uncertainty-each", 1280),
        ("sea-states", 1200),
        ("smoke", 60),
    ];
    for (name, _) in expected {
        assert!(
            names.iter().any(|n| n == name),
            "campaigns/{name}.toml is missing (found {names:?})"
        );
    }
    for (f, name) in files.iter().zip(&names) {
        let line = dry_run(f);
        let runs = expected.iter().find(|e| e.0 == name).map(|e| e.1);
        match runs {
            Some(runs) => assert!(
                line.starts_with(&format!("campaign {name}: {runs} runs (")),
                "campaigns/{name}.toml: {line}"
            ),
            None => assert!(line.starts_with("campaign "), "{}: {line}", f.display()),
        }
    }
}

#[test]
fn every_envelope_file_is_a_one_factor_search() {
    let root = workspace_root();
    let files = campaign_files(&root.join("campaigns/envelopes"));
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    for g in [
        "hydrodynamics",
        "added-mass",
        "mass",
        "fin-lift",
        "actuator-rate",
        "measurement-delay",
        "current",
        "waves",
    ] {
        assert!(
            names.iter().any(|n| n == g),
            "campaigns/envelopes/{g}.toml is missing (found {names:?})"
        );
    }
    for f in &files {
        // The loader refuses a search with any other factor; a search's plan is counted in
        // units of one side of one scenario x controller, and its runs are an upper bound:
        // 4 scenarios x 5 controllers x 2 sides x (nominal + end + 7 bisections).
        let (code, out, err) = run_text(["campaign".as_ref(), f.as_os_str(), "--check".as_ref()]);
        assert_eq!(code, 0, "{}: exit {code}\n{out}\n{err}", f.display());
        assert!(
            out.contains("this slice: 360 runs at most in 40 units"),
            "{}: not a 4-scenario, 5-controller search of 7 steps:\n{out}",
            f.display()
        );
        let text = std::fs::read_to_string(f).unwrap();
        assert_eq!(
            text.matches("[[factors]]").count(),
            1,
            "{}: one factor",
            f.display()
        );
        assert!(
            text.contains("\n[search]\n"),
            "{}: no [search]",
            f.display()
        );
    }
}
