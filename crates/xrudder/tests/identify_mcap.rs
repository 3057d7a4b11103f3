//! MCAP run logs as input to identify (feature `mcap`): the MCAP and the CSV of one run read
//! into the same `FlightLog` bit for bit; a truncated, empty, foreign or wrongly typed file is
//! an error naming the file and what is wrong, never a panic.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use xrudder::evaluate::identify::log::mcap_input;
use xrudder::evaluate::identify::{ColumnMap, FlightLog};
use xrudder::sim::controllers::{design_scenario, simulate_with, ControllerKind};
use xrudder::sim::mcap_log::{encode_row, log_bytes, row_definition, SCHEMA_NAME, TOPIC};

fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
}

fn assert_same_log(a: &FlightLog, b: &FlightLog, what: &str) {
    assert!(same(&a.time_s, &b.time_s), "{what}: time");
    assert_eq!(a.fins_rad.len(), b.fins_rad.len(), "{what}: fins");
    for (i, (x, y)) in a.fins_rad.iter().zip(&b.fins_rad).enumerate() {
        assert!(same(x, y), "{what}: fins row {i}");
    }
    for (c, (x, y)) in a.meas.iter().zip(&b.meas).enumerate() {
        assert!(same(x, y), "{what}: channel {c}");
    }
    assert_eq!(a.sigma, b.sigma, "{what}: sigma");
}

/// A run's log (20 s) as CSV text and MCAP bytes.
fn run(file: &str, kind: ControllerKind) -> (String, Vec<u8>) {
    let mut scn = common::scenario(file, None);
    scn.timing.duration_s = 20.0;
    let d = design_scenario(&scn).unwrap();
    let log = simulate_with(&scn, &d, kind).unwrap().log;
    (log.to_csv(), log_bytes(&log).unwrap())
}

/// An MCAP file with one channel of the given schema, topic and messages.
fn mcap_file(schema: &str, encoding: &str, topic: &str, def: &str, msgs: &[Vec<u8>]) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let s = w.add_schema(schema, encoding, def.as_bytes()).unwrap();
    let c = w.add_channel(s, topic, "cdr", &BTreeMap::new()).unwrap();
    for (i, m) in msgs.iter().enumerate() {
        let t = i as u64 * 100_000_000;
        let h = mcap::records::MessageHeader {
            channel_id: c,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&h, m).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn err(bytes: &[u8], name: &str) -> String {
    let p = Path::new(name);
    match mcap_input::parse(bytes, p, None) {
        Ok(_) => panic!("{name}: read without an error"),
        Err(e) => {
            let s = e.to_string();
            assert!(s.starts_with(name), "the error names the file: {s}");
            s
        }
    }
}

#[test]
fn the_mcap_and_the_csv_of_a_run_give_the_same_flight_log() {
    let dir = std::env::temp_dir().join(format!("xrudder-idmcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (file, kind) in [
        ("paper-heading.toml", ControllerKind::Lqr),
        ("lake-heading.toml", ControllerKind::L1ac),
        ("paper-depth.toml", ControllerKind::Mrac),
    ] {
        let (csv, bytes) = run(file, kind);
        let (c, m) = (dir.join("run.csv"), dir.join("run.mcap"));
        std::fs::write(&c, &csv).unwrap();
        std::fs::write(&m, &bytes).unwrap();
        let a = FlightLog::read(&c, None).unwrap();
        let b = FlightLog::read(&m, None).unwrap();
        assert_eq!(b.source, m);
        assert_eq!(a.time_s.len(), csv.lines().count() - 1, "{file}");
        assert!(a.samples(xrudder::evaluate::identify::Channel::Heading) > 100);
        assert_same_log(&a, &b, file);
        // With an explicit map too (the run CSV's, with a σ).
        let mut map = ColumnMap::run_log();
        map.sigma
            .push((xrudder::evaluate::identify::Channel::Depth, 0.01));
        let a = FlightLog::read(&c, Some(&map)).unwrap();
        let b = FlightLog::read(&m, Some(&map)).unwrap();
        assert_same_log(&a, &b, file);
        assert_eq!(b.sigma[0], Some(0.01));
        // The extension is matched without regard to case.
        let up = dir.join("RUN.MCAP");
        std::fs::write(&up, &bytes).unwrap();
        assert_same_log(&a, &FlightLog::read(&up, Some(&map)).unwrap(), file);
        // The sensor log's map needs columns a run log does not have: the same error as CSV.
        let e = FlightLog::read(&m, Some(&ColumnMap::sensor_log())).unwrap_err();
        assert!(e.to_string().contains("fin1_cmd_deg"), "{e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_truncated_empty_or_foreign_mcap_is_a_clear_error() {
    let (_, bytes) = run("paper-heading.toml", ControllerKind::Lqr);
    assert!(mcap_input::parse(&bytes, Path::new("ok.mcap"), None).is_ok());
    let n = bytes.len();
    // Cut at 300 offsets spread over the file and at each of its last 64 bytes.
    let mut cuts: Vec<usize> = (0..300).map(|i| i * n / 300).collect();
    cuts.extend(n - 64..n);
    for cut in cuts {
        let e = err(&bytes[..cut], "cut.mcap");
        assert!(
            e.contains("truncated")
                || e.contains("empty")
                || e.contains("not an MCAP file")
                || e.contains("has no messages"),
            "cut at {cut} of {n}: {e}"
        );
    }
    assert!(err(&[], "e.mcap").contains("the file is empty"));
    assert!(err(b"time_s,depth_m\n0,1\n", "t.mcap").contains("not an MCAP file"));
    // A flipped byte inside the data: the chunk CRC.
    let mut bad = bytes.clone();
    bad[n / 2] ^= 0x55;
    let e = err(&bad, "flip.mcap");
    assert!(e.contains("truncated or damaged"), "{e}");

    // A row of the right layout on another topic, another schema, another encoding.
    let def = row_definition(&[]).unwrap();
    let fields = def.lines().filter(|l| l.starts_with("float64")).count();
    let mut row = Vec::new();
    encode_row(&mut row, &vec![0.0; fields]);
    let rows = vec![row.clone(); 12];
    let e = err(
        &mcap_file(SCHEMA_NAME, "ros2msg", "/other", &def, &rows),
        "topic.mcap",
    );
    assert!(
        e.contains("no message on this topic") && e.contains("/other"),
        "{e}"
    );
    let e = err(
        &mcap_file("std_msgs/msg/Float64", "ros2msg", TOPIC, &def, &rows),
        "s.mcap",
    );
    assert!(e.contains("schema `std_msgs/msg/Float64`"), "{e}");
    let e = err(
        &mcap_file(SCHEMA_NAME, "jsonschema", TOPIC, &def, &rows),
        "j.mcap",
    );
    assert!(e.contains("(jsonschema)"), "{e}");
    let e = err(
        &mcap_file(SCHEMA_NAME, "ros2msg", TOPIC, "int32 a\n", &rows),
        "i.mcap",
    );
    assert!(e.contains("`int32 a`"), "{e}");
    let e = err(
        &mcap_file(SCHEMA_NAME, "ros2msg", TOPIC, &def, &[]),
        "none.mcap",
    );
    assert!(e.contains("has no messages"), "{e}");
    // A short message, and a big-endian encapsulation header.
    let mut short = rows.clone();
    short[3].truncate(row.len() - 8);
    let e = err(
        &mcap_file(SCHEMA_NAME, "ros2msg", TOPIC, &def, &short),
        "short.mcap",
    );
    assert!(e.contains("message 4") && e.contains("bytes"), "{e}");
    let mut be = rows.clone();
    be[0][1] = 0;
    let e = err(
        &mcap_file(SCHEMA_NAME, "ros2msg", TOPIC, &def, &be),
        "be.mcap",
    );
    assert!(
        e.contains("message 1") && e.contains("encapsulation"),
        "{e}"
    );
    // Rows whose times do not increase (all zero): the table reader's error, by message.
    let e = err(
        &mcap_file(SCHEMA_NAME, "ros2msg", TOPIC, &def, &rows),
        "flat.mcap",
    );
    assert!(e.contains("message 2: time 0 s does not increase"), "{e}");
}
