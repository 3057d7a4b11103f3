//! MCAP run logs (feature `mcap`): a shipped run written as MCAP decodes, with the `mcap`
//! crate's reader, to the CSV's values bit for bit; two runs give the same bytes; a run that
//! does not finish leaves no file. (The Python readers are checked by scripts/mcap-check.sh.)

mod common;

use xrudder::sim::controllers::{design_scenario, simulate_into, simulate_with, ControllerKind};
use xrudder::sim::log::{Decimate, LogSink};
use xrudder::sim::log_format::LogFormat;
use xrudder::sim::mcap_log::{
    log_bytes, log_time_ns, row_definition, McapSink, LIBRARY, PROFILE, SCHEMA_NAME, TOPIC,
};
use xrudder::sim::record::Record;

/// The CSV's header and rows, parsed.
fn parse_csv(csv: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = csv.lines();
    let names = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (names, rows)
}

/// The messages of an MCAP file: (log time, field names of the schema, values decoded from
/// the CDR).
fn decode(bytes: &[u8]) -> Vec<(u64, Vec<String>, Vec<f64>)> {
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.topic, TOPIC);
        assert_eq!(m.channel.message_encoding, "cdr");
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, SCHEMA_NAME);
        assert_eq!(schema.encoding, "ros2msg");
        let text = std::str::from_utf8(&schema.data).unwrap();
        let fields: Vec<String> = text
            .lines()
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(|l| l.strip_prefix("float64 ").unwrap().to_string())
            .collect();
        assert_eq!(&m.data[..4], &[0, 1, 0, 0], "CDR little-endian header");
        assert_eq!(m.data.len(), 4 + 8 * fields.len());
        let values = m.data[4..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(m.publish_time, m.log_time);
        out.push((m.log_time, fields, values));
    }
    out
}

#[test]
fn a_shipped_run_as_mcap_has_the_csvs_values_and_the_same_bytes_twice() {
    let dir = std::env::temp_dir().join(format!("xrudder-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (file, kind) in [
        ("paper-heading.toml", ControllerKind::Lqr),
        ("lake-heading.toml", ControllerKind::L1ac),
        ("paper-depth.toml", ControllerKind::Mrac),
    ] {
        let mut scn = common::scenario(file, None);
        scn.timing.duration_s = 20.0;
        let d = design_scenario(&scn).unwrap();
        let log = simulate_with(&scn, &d, kind).unwrap().log;
        let (names, rows) = parse_csv(&log.to_csv());

        // Streamed to a file, twice (one of them decimated by 1), and from the memory log.
        let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
        simulate_into(&scn, &d, kind, &mut McapSink::create(&a).unwrap()).unwrap();
        let mut sink = Decimate::new(McapSink::create(&b).unwrap(), 1);
        simulate_into(&scn, &d, kind, &mut sink).unwrap();
        let bytes = std::fs::read(&a).unwrap();
        assert_eq!(bytes, std::fs::read(&b).unwrap(), "{file}: two runs");
        assert_eq!(bytes, log_bytes(&log).unwrap(), "{file}: memory log");
        assert_eq!(bytes, LogFormat::Mcap.log_bytes(&log).unwrap(), "{file}");
        assert!(!dir.join("a.mcap.tmp").exists());

        // The header: ROS 2 profile, the fixed library string, nothing else.
        let first = mcap::read::LinearReader::new(&bytes).unwrap().next();
        match first {
            Some(Ok(mcap::records::Record::Header(h))) => {
                assert_eq!(h.profile, PROFILE);
                assert_eq!(h.library, LIBRARY);
            }
            other => panic!("{file}: first record {other:?}"),
        }
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let stats = summary.stats.unwrap();
        assert_eq!(stats.message_count, rows.len() as u64);
        assert_eq!(stats.channel_count, 1);

        // Every value, to the bit, and the log time is time_s in ns.
        let msgs = decode(&bytes);
        assert_eq!(msgs.len(), rows.len(), "{file}");
        for (i, ((t, fields, values), row)) in msgs.iter().zip(&rows).enumerate() {
            assert_eq!(fields, &names, "{file}");
            assert_eq!(*t, (row[0] * 1e9).round() as u64, "{file} row {i}");
            let same = values
                .iter()
                .zip(row)
                .all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
            assert!(same, "{file} row {i}: {values:?} != {row:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_unfinished_run_leaves_no_file_and_bad_input_is_an_error() {
    let dir = std::env::temp_dir().join(format!("xrudder-mcap-u-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    {
        let mut s = McapSink::create(&path).unwrap();
        s.start(&["a"], 1).unwrap();
        s.push(&Record::default(), &[1.0]).unwrap();
        assert!(dir.join("run.mcap.tmp").exists());
    }
    assert!(!dir.join("run.mcap.tmp").exists());
    assert!(!path.exists());

    // A time the log cannot carry, a column name ROS 2 refuses, a second finish.
    let mut s = McapSink::create(&path).unwrap();
    s.start(&[], 1).unwrap();
    let r = Record {
        time_s: -1.0,
        ..Record::default()
    };
    let e = s.push(&r, &[]).unwrap_err();
    assert!(e.to_string().contains("-1 s"), "{e}");
    assert!(log_time_ns(f64::NAN).is_err());
    assert_eq!(log_time_ns(0.1).unwrap(), 100_000_000);
    assert_eq!(log_time_ns(60.0).unwrap(), 60_000_000_000);
    for bad in ["Gain", "1a", "a__b", "a_", ""] {
        let e = row_definition(&[bad]).unwrap_err();
        assert!(e.to_string().contains("ROS 2 field name"), "{bad}: {e}");
    }
    assert!(s.start(&["Bad"], 1).is_err());
    s.finish().unwrap();
    assert!(s.finish().is_err());
    let _ = std::fs::remove_dir_all(&dir);
}
