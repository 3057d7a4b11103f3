//! MCAP run logs (cargo feature `mcap`): the same rows as the CSV, in the ROS 2 profile of
//! MCAP (the storage rosbag2 uses by default and Foxglove opens), so ROS 2 tools read a run
//! without converting it.
//!
//! The file has one schema and one channel ([`TOPIC`]): one message per log row, of the type
//! [`SCHEMA_NAME`], whose definition ([`row_definition`], schema encoding `ros2msg`) has one
//! `float64` field per CSV column, named as the column, in the CSV's order (the base columns,
//! then the controller's extra ones; the flags and counts are 0/1 and whole numbers, as in
//! the CSV). Messages are CDR-encoded ([`encode_row`]). A message's log and publish times are
//! the row's simulated time in nanoseconds ([`log_time_ns`]); nothing in the file comes from
//! the wall clock (the header's library string is fixed, no creation time is written), so a
//! run gives the same bytes every time. docs/logs.md describes the layout.
//!
//! The container (records, chunks, indexes, CRCs, summary) is written by the `mcap` crate,
//! uncompressed (its compression features are off); the CDR of a row is written here: a
//! message of only `float64` fields is the 4-byte encapsulation header (`00 01 00 00`, CDR
//! little-endian) followed by the values, each already at an 8-byte offset from the end of
//! the header, so no padding rule ever applies (OMG DDS-XTypes 1.3, section 7.4, XCDR version 1
//! alignment).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::output::AtomicFile;
use crate::sim::log::LogSink;
use crate::sim::record::{Record, COLUMNS, N_COLUMNS};

/// The channel (topic) of the log rows.
pub const TOPIC: &str = "/xrudder/log";
/// The ROS 2 message type of a row.
pub const SCHEMA_NAME: &str = "xrudder_msgs/msg/Row";
/// The MCAP profile of the file.
pub const PROFILE: &str = "ros2";
/// The header's library string (the crate's version, no date or host).
pub const LIBRARY: &str = concat!("xrudder ", env!("CARGO_PKG_VERSION"));
/// The CDR encapsulation header: representation CDR_LE, no options.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// The `ros2msg` definition of a row: a comment line, then `float64 NAME` for every base
/// column and every name of `extra_names`. A name ROS 2 does not accept as a field name
/// (lower-case letter first, then lower-case letters, digits and single underscores, no
/// underscore at the end) is an error.
pub fn row_definition(extra_names: &[&str]) -> Result<String> {
    let mut s = String::from(
        "# One xrudder log row: the CSV's columns in its order, in logged units (docs/logs.md).\n",
    );
    for name in COLUMNS
        .iter()
        .map(|c| c.name)
        .chain(extra_names.iter().copied())
    {
        if !ros_field_name(name) {
            return Err(Error::Numerical(format!(
                "MCAP log: the column {name:?} is not a valid ROS 2 field name"
            )));
        }
        s.push_str("float64 ");
        s.push_str(name);
        s.push('\n');
    }
    Ok(s)
}

/// Whether `name` is a valid ROS 2 message field name.
fn ros_field_name(name: &str) -> bool {
    let b = name.as_bytes();
    !b.is_empty()
        && b[0].is_ascii_lowercase()
        && b.iter()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == b'_')
        && !name.contains("__")
        && !name.ends_with('_')
}

/// Append the CDR encoding of a row of `values` (all `float64`) to `out`.
pub fn encode_row(out: &mut Vec<u8>, values: &[f64]) {
    out.reserve(CDR_LE_HEADER.len() + 8 * values.len());
    out.extend_from_slice(&CDR_LE_HEADER);
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// A row's simulated time `time_s` as MCAP's log time, ns (rounded to the nearest ns). A
/// negative, non-finite or too large time (beyond 2⁶⁴ ns, 584 years) is an error.
pub fn log_time_ns(time_s: f64) -> Result<u64> {
    let ns = (time_s * 1e9).round();
    if ns.is_finite() && ns >= 0.0 && ns < u64::MAX as f64 {
        Ok(ns as u64)
    } else {
        Err(Error::Numerical(format!(
            "MCAP log: the time {time_s} s cannot be a log time"
        )))
    }
}

/// Where a [`McapSink`] writes: a file through an [`AtomicFile`] (put in place by the
/// sink's [`LogSink::finish`]) or memory (`std::io::Cursor<Vec<u8>>`).
pub trait McapTarget: std::io::Write + std::io::Seek {
    /// Called once the file is complete.
    fn complete(&mut self) -> Result<()>;
}

impl McapTarget for AtomicFile {
    fn complete(&mut self) -> Result<()> {
        self.commit().map(|_| ())
    }
}

impl McapTarget for std::io::Cursor<Vec<u8>> {
    fn complete(&mut self) -> Result<()> {
        Ok(())
    }
}

/// A sink that writes the rows as an MCAP file (see the module's description). To a file
/// ([`McapSink::create`]) it writes through an [`AtomicFile`]: the file appears at its path
/// only when the run finished; a failed run leaves any previous file intact.
pub struct McapSink<W: McapTarget = AtomicFile> {
    path: PathBuf,
    writer: Option<::mcap::Writer<W>>,
    done: Option<W>,
    channel: u16,
    width: usize,
    sequence: u32,
    row: Vec<f64>,
    data: Vec<u8>,
}

impl<W: McapTarget> std::fmt::Debug for McapSink<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapSink")
            .field("path", &self.path)
            .field("rows", &self.sequence)
            .finish()
    }
}

impl McapSink<AtomicFile> {
    /// A sink writing to `path` (the temporary file and the MCAP header are written now).
    pub fn create(path: &Path) -> Result<Self> {
        McapSink::with_target(AtomicFile::create(path)?, path)
    }
}

impl McapSink<std::io::Cursor<Vec<u8>>> {
    /// A sink writing into memory ([`McapSink::into_bytes`] after the run).
    pub fn in_memory() -> Result<Self> {
        McapSink::with_target(std::io::Cursor::new(Vec::new()), Path::new("(memory)"))
    }

    /// The file's bytes, once [`LogSink::finish`] was called.
    pub fn into_bytes(mut self) -> Option<Vec<u8>> {
        self.done.take().map(std::io::Cursor::into_inner)
    }
}

impl<W: McapTarget> McapSink<W> {
    fn with_target(target: W, path: &Path) -> Result<Self> {
        let writer = ::mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(LIBRARY)
            .compression(None)
            .create(target)
            .map_err(|e| mcap_error(path, e))?;
        Ok(McapSink {
            path: path.to_path_buf(),
            writer: Some(writer),
            done: None,
            channel: 0,
            width: N_COLUMNS,
            sequence: 0,
            row: Vec::new(),
            data: Vec::new(),
        })
    }

    /// The final path (`(memory)` for a sink in memory).
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn writer(&mut self) -> Result<&mut ::mcap::Writer<W>> {
        let path = self.path.clone();
        self.writer.as_mut().ok_or_else(|| Error::Output {
            file: path,
            error: std::io::Error::other("the MCAP log is already finished"),
        })
    }
}

/// An `mcap` crate error while writing `path`.
fn mcap_error(path: &Path, e: ::mcap::McapError) -> Error {
    let error = match e {
        ::mcap::McapError::Io(io) => io,
        other => std::io::Error::other(other.to_string()),
    };
    Error::Output {
        file: path.to_path_buf(),
        error,
    }
}

impl<W: McapTarget> LogSink for McapSink<W> {
    fn start(&mut self, extra_names: &[&'static str], _rows: usize) -> Result<()> {
        let definition = row_definition(extra_names)?;
        let path = self.path.clone();
        let w = self.writer()?;
        let schema = w
            .add_schema(SCHEMA_NAME, "ros2msg", definition.as_bytes())
            .map_err(|e| mcap_error(&path, e))?;
        let channel = w
            .add_channel(schema, TOPIC, "cdr", &BTreeMap::new())
            .map_err(|e| mcap_error(&path, e))?;
        self.channel = channel;
        self.width = N_COLUMNS + extra_names.len();
        self.sequence = 0;
        Ok(())
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        let n_extra = self.width - N_COLUMNS;
        let extra = (0..n_extra).map(|j| extra.get(j).copied().unwrap_or(f64::NAN));
        self.row.clear();
        self.row.extend(record.to_logged().into_iter().chain(extra));
        self.data.clear();
        encode_row(&mut self.data, &self.row);
        let time = log_time_ns(record.time_s)?;
        let header = ::mcap::records::MessageHeader {
            channel_id: self.channel,
            sequence: self.sequence,
            log_time: time,
            publish_time: time,
        };
        let path = self.path.clone();
        let data = std::mem::take(&mut self.data);
        let r = self
            .writer()?
            .write_to_known_channel(&header, &data)
            .map_err(|e| mcap_error(&path, e));
        self.data = data;
        r?;
        self.sequence = self.sequence.wrapping_add(1);
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        let Some(mut w) = self.writer.take() else {
            return Err(Error::Output {
                file: self.path.clone(),
                error: std::io::Error::other("the MCAP log is already finished"),
            });
        };
        w.finish().map_err(|e| mcap_error(&self.path, e))?;
        let mut target = w.into_inner();
        target.complete()?;
        self.done = Some(target);
        Ok(())
    }
}

/// Feed the rows of an in-memory log to `sink`.
fn feed(log: &crate::sim::log::Log, sink: &mut dyn LogSink) -> Result<()> {
    sink.start(log.extra_names(), log.len())?;
    let extra: Vec<&[f64]> = log
        .extra_names()
        .iter()
        .map(|n| log.extra(n).unwrap_or(&[]))
        .collect();
    let mut row = Vec::with_capacity(extra.len());
    for (i, r) in log.records().enumerate() {
        row.clear();
        row.extend(extra.iter().map(|c| c.get(i).copied().unwrap_or(f64::NAN)));
        sink.push(&r, &row)?;
    }
    sink.finish()
}

/// Write an in-memory log as an MCAP file at `path` (the bytes a [`McapSink`] fed the
/// run's rows writes).
pub fn write_log(log: &crate::sim::log::Log, path: &Path) -> Result<()> {
    feed(log, &mut McapSink::create(path)?)
}

/// An in-memory log as MCAP bytes (those of [`write_log`]).
pub fn log_bytes(log: &crate::sim::log::Log) -> Result<Vec<u8>> {
    let mut sink = McapSink::in_memory()?;
    feed(log, &mut sink)?;
    Ok(sink.into_bytes().unwrap_or_default())
}
