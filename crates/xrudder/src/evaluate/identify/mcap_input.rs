//! MCAP run logs as input to identification (cargo feature `mcap`): the file
//! `simulate --log-format mcap` writes (`crate::sim::mcap_log`, docs/logs.md) read back into
//! a [`FlightLog`].
//!
//! The file is read whole with the `mcap` crate's linear reader, chunk CRCs checked, to the
//! end magic, so a truncated or damaged file is an error and not a shorter log. The messages of
//! the topic [`TOPIC`] must be of the schema [`SCHEMA_NAME`] in the `ros2msg` encoding with
//! `cdr` messages; the schema's definition gives the field names (`float64 NAME`, the CSV's
//! columns), and each message's CDR is the little-endian encapsulation header followed by one
//! double per field (the layout of `crate::sim::mcap_log::encode_row`). Those names and values
//! go through the same table reader as the CSV (that of [`FlightLog::parse`]) with the same column
//! maps, so the MCAP and the CSV of one run give the same log to the bit: the CSV holds each
//! value's shortest round-trip digits, which parse back to the same double. Messages of other
//! topics are skipped; an empty file, a file that is not MCAP, no message on [`TOPIC`], another
//! schema, or a message of the wrong size is an error naming the file and what is wrong.

use std::path::Path;
use std::sync::Arc;

use crate::error::{InputError, Result};
use crate::evaluate::identify::log::{Cell, ColumnMap, FlightLog};
use crate::sim::mcap_log::{CDR_LE_HEADER, SCHEMA_NAME, TOPIC};

/// Read the MCAP run log at `path` with the column map `map` (chosen by the field names
/// when `None`, as for a CSV).
///
/// # Errors
///
/// The file cannot be read, is empty, is not MCAP, is truncated or damaged (the `mcap`
/// crate's reason is given); no message is on [`TOPIC`]; the schema of a row is not
/// [`SCHEMA_NAME`] with `float64` fields, or a message is not CDR of that many doubles; and
/// every error of a CSV's rows ([`FlightLog::read`]; messages are counted from 1).
pub fn read(path: &Path, map: Option<&ColumnMap>) -> Result<FlightLog> {
    let bytes = crate::input::read_bytes(path)?;
    parse(&bytes, path, map)
}

/// [`read`] of bytes already read from `path`.
///
/// # Errors
///
/// As [`read`].
pub fn parse(bytes: &[u8], path: &Path, map: Option<&ColumnMap>) -> Result<FlightLog> {
    let bad = |key: &str, reason: String| -> crate::error::Error {
        InputError::invalid(path, key, reason).into()
    };
    if bytes.is_empty() {
        return Err(bad("mcap", "the file is empty".into()));
    }
    if !bytes.starts_with(::mcap::MAGIC) {
        return Err(bad(
            "mcap",
            "not an MCAP file (it does not start with the MCAP magic bytes)".into(),
        ));
    }
    let stream = ::mcap::MessageStream::new_with_options(
        bytes,
        ::mcap::read::Options::ValidateChunkCrcs.into(),
    )
    .map_err(|e| bad("mcap", format!("cannot read the MCAP file: {e}")))?;

    let mut fields: Option<(Arc<::mcap::Channel<'static>>, Vec<String>)> = None;
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut other_topics: Vec<String> = Vec::new();
    for m in stream {
        let m = m.map_err(|e| {
            bad(
                "mcap",
                format!(
                    "the file is truncated or damaged after {} row messages: {e}",
                    rows.len()
                ),
            )
        })?;
        if m.channel.topic != TOPIC {
            if !other_topics.contains(&m.channel.topic) {
                other_topics.push(m.channel.topic.clone());
            }
            continue;
        }
        let n = rows.len() + 1;
        let names = match &fields {
            Some((c, names)) if Arc::ptr_eq(c, &m.channel) || **c == *m.channel => names,
            Some(_) => {
                return Err(bad(
                    TOPIC,
                    format!("message {n}: a second channel on the topic (one is expected)"),
                ))
            }
            None => {
                let names = row_fields(&m.channel).map_err(|r| bad(TOPIC, r))?;
                &fields.insert((m.channel.clone(), names)).1
            }
        };
        let want = CDR_LE_HEADER.len() + 8 * names.len();
        if m.data.len() != want || m.data[..CDR_LE_HEADER.len()] != CDR_LE_HEADER {
            return Err(bad(
                TOPIC,
                format!(
                    "message {n}: not a CDR little-endian row of {} doubles ({} bytes, {want} \
                     expected{})",
                    names.len(),
                    m.data.len(),
                    if m.data.len() >= 4 && m.data[..4] != CDR_LE_HEADER {
                        ", and another encapsulation header"
                    } else {
                        ""
                    }
                ),
            ));
        }
        let values = m.data[CDR_LE_HEADER.len()..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect();
        rows.push((n, values));
    }
    let Some((_, names)) = fields else {
        return Err(bad(
            TOPIC,
            if other_topics.is_empty() {
                "the file has no messages (an xrudder run log has one per row on this topic)".into()
            } else {
                format!(
                    "no message on this topic (the file has {}): not an xrudder run log",
                    other_topics.join(", ")
                )
            },
        ));
    };
    let header: Vec<&str> = names.iter().map(String::as_str).collect();
    let rows = rows.iter().map(|(n, values)| {
        Ok((
            *n,
            values.iter().map(|v| Cell::Value(*v)).collect::<Vec<_>>(),
        ))
    });
    FlightLog::from_table(path, &header, map, "message", rows)
}

/// The field names of a row channel's schema, or what is wrong with it.
fn row_fields(channel: &::mcap::Channel<'_>) -> std::result::Result<Vec<String>, String> {
    let Some(schema) = channel.schema.as_ref() else {
        return Err(format!(
            "the channel has no schema (expected `{SCHEMA_NAME}`)"
        ));
    };
    if schema.name != SCHEMA_NAME || schema.encoding != "ros2msg" {
        return Err(format!(
            "schema `{}` ({}): expected `{SCHEMA_NAME}` (ros2msg), the rows of \
             `simulate --log-format mcap`",
            schema.name, schema.encoding
        ));
    }
    if channel.message_encoding != "cdr" {
        return Err(format!(
            "message encoding `{}`: expected `cdr`",
            channel.message_encoding
        ));
    }
    let text = std::str::from_utf8(&schema.data)
        .map_err(|_| "the schema's definition is not UTF-8 text".to_string())?;
    let mut names = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        match line.strip_prefix("float64 ").map(str::trim) {
            Some(name) if !name.is_empty() && !name.contains(char::is_whitespace) => {
                names.push(name.to_string());
            }
            _ => {
                return Err(format!(
                    "schema line {}: `{line}`: every field of a row is `float64 NAME`",
                    i + 1
                ))
            }
        }
    }
    if names.is_empty() {
        return Err("the schema has no fields".into());
    }
    Ok(names)
}
