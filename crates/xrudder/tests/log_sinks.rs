//! The log sinks on real runs: the CSV size estimate against the shipped runs, and the
//! streamed CSV (whole and decimated) against the in-memory log's bytes.

mod common;

use xrudder::sim::controllers::ControllerKind;
use xrudder::sim::controllers::{design_scenario, extra_columns, simulate_into, simulate_with};
use xrudder::sim::log::{csv_size_estimate, decimated_rows, CsvSink, Decimate, Log};

#[test]
fn the_size_estimate_of_shipped_runs_and_streaming_against_memory() {
    let dir = std::env::temp_dir().join(format!("xrudder-est-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (file, kind) in [
        ("paper-heading.toml", ControllerKind::Lqr),
        ("fin-failure.toml", ControllerKind::L1ac),
        ("paper-depth.toml", ControllerKind::Mrac),
        ("remus-depth-heading.toml", ControllerKind::Mrac),
    ] {
        let mut scn = common::scenario(file, None);
        let d = design_scenario(&scn).unwrap();
        // The whole shipped run against the estimate: measured 0.67 (remus-depth-heading,
        // MRAC) to 1.06 (paper-depth, L1AC) over every shipped scenario and controller.
        let run = simulate_with(&scn, &d, kind).unwrap();
        let extra = extra_columns(kind);
        let names: Vec<&str> = extra.iter().map(String::as_str).collect();
        let est = csv_size_estimate(run.log.len(), &names);
        let ratio = run.log.to_csv().len() as f64 / est as f64;
        assert!((0.6..=1.1).contains(&ratio), "{file}: {ratio}");

        // Streamed (whole and one row in 7): the bytes of the memory log.
        scn.timing.duration_s = 20.0;
        let csv = simulate_with(&scn, &d, kind).unwrap().log.to_csv();
        let path = dir.join("run.csv");
        let mut sink = CsvSink::create(&path).unwrap();
        simulate_into(&scn, &d, kind, &mut sink).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), csv, "{file}");
        let mut sink = Decimate::new(CsvSink::create(&path).unwrap(), 7);
        simulate_into(&scn, &d, kind, &mut sink).unwrap();
        let mut mem = Decimate::new(Log::new(), 7);
        simulate_into(&scn, &d, kind, &mut mem).unwrap();
        let mem = mem.into_inner();
        assert_eq!(mem.len(), decimated_rows(201, 7));
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            mem.to_csv(),
            "{file}"
        );
        // Every 7th row of the whole log, and its last.
        let whole: Vec<&str> = csv.lines().skip(1).collect();
        let kept: Vec<&str> = (0..201).step_by(7).chain([200]).map(|i| whole[i]).collect();
        let mem_csv = mem.to_csv();
        assert_eq!(mem_csv.lines().skip(1).collect::<Vec<_>>(), kept, "{file}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
