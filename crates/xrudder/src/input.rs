//! The input layer shared by every file format: reading a TOML file into a schema struct with
//! errors that name the file and the dotted key, and range checks that do the same.
//!
//! It only parses and checks; it builds no model and imports no stage of the data flow.

use std::path::Path;

use crate::error::{InputError, Result};

/// Range checks that name the file and key.
pub(crate) struct Checker<'a> {
    pub(crate) file: &'a Path,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(file: &'a Path) -> Self {
        Checker { file }
    }
    pub(crate) fn finite(&self, key: &str, v: f64) -> Result<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(InputError::invalid(
                self.file,
                key,
                format!("must be a finite number, got {}", short(v)),
            )
            .into())
        }
    }
    pub(crate) fn positive(&self, key: &str, v: f64) -> Result<f64> {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(InputError::invalid(
                self.file,
                key,
                format!("must be positive, got {}", short(v)),
            )
            .into())
        }
    }
    pub(crate) fn nonpositive(&self, key: &str, v: f64) -> Result<f64> {
        self.finite(key, v)?;
        if v <= 0.0 {
            Ok(v)
        } else {
            Err(InputError::invalid(
                self.file,
                key,
                format!("must be zero or negative (added-mass and damping derivatives are negative in the SNAME convention), got {}", short(v)),
            )
            .into())
        }
    }
    pub(crate) fn range(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<f64> {
        self.finite(key, v)?;
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(InputError::invalid(
                self.file,
                key,
                format!(
                    "must be within [{}, {}], got {}",
                    short(lo),
                    short(hi),
                    short(v)
                ),
            )
            .into())
        }
    }
    pub(crate) fn required(&self, key: &str, v: Option<f64>, why: &str) -> Result<f64> {
        match v {
            Some(v) => self.finite(key, v),
            None => {
                Err(InputError::invalid(self.file, key, format!("missing: required {why}")).into())
            }
        }
    }
    pub(crate) fn absent(&self, key: &str, v: Option<f64>, why: &str) -> Result<()> {
        match v {
            None => Ok(()),
            Some(_) => {
                Err(InputError::invalid(self.file, key, format!("must not be given {why}")).into())
            }
        }
    }
}

/// The largest input file read, bytes (4 MiB; the shipped files are a few kB).
pub const MAX_INPUT_BYTES: u64 = 4 * 1024 * 1024;

/// An [`InputError::Io`] for `path` with a message of our own.
fn refused(path: &Path, message: String) -> InputError {
    InputError::Io {
        file: path.to_path_buf(),
        error: std::io::Error::new(std::io::ErrorKind::InvalidInput, message),
    }
}

/// Refuse what is not a regular file of at most [`MAX_INPUT_BYTES`].
fn check_regular(path: &Path, meta: &std::fs::Metadata) -> std::result::Result<(), InputError> {
    if meta.is_dir() {
        return Err(refused(path, "is a directory, not a file".into()));
    }
    if !meta.is_file() {
        return Err(refused(
            path,
            "is not a regular file (a device, FIFO or socket is not read)".into(),
        ));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(refused(
            path,
            format!(
                "is {} bytes, more than the {MAX_INPUT_BYTES} bytes (4 MiB) an input file may have",
                meta.len()
            ),
        ));
    }
    Ok(())
}

/// The text of an input file: a regular file of at most [`MAX_INPUT_BYTES`], read through a
/// bound so a file that grows while it is read is still refused rather than read forever.
pub(crate) fn read_text(path: &Path) -> std::result::Result<String, InputError> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| InputError::Io {
        file: path.to_path_buf(),
        error: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not valid UTF-8: {}", e.utf8_error()),
        ),
    })
}

/// The bytes of an input file, with the checks and bound of [`read_text`].
pub(crate) fn read_bytes(path: &Path) -> std::result::Result<Vec<u8>, InputError> {
    use std::io::Read as _;
    let io = |error| InputError::Io {
        file: path.to_path_buf(),
        error,
    };
    // Checked before opening: opening a FIFO would block until a writer comes.
    check_regular(path, &std::fs::metadata(path).map_err(io)?)?;
    let file = std::fs::File::open(path).map_err(io)?;
    // And again on what was opened, in case the path was replaced in between.
    check_regular(path, &file.metadata().map_err(io)?)?;
    let mut bytes = Vec::new();
    file.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(refused(
            path,
            format!("grew past the {MAX_INPUT_BYTES} bytes (4 MiB) an input file may have"),
        ));
    }
    Ok(bytes)
}

/// Read a TOML file into a schema struct, mapping errors to [`InputError`]. The file must be
/// a regular file of at most [`MAX_INPUT_BYTES`] (see [`read_text`]).
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = read_text(path)?;
    parse_toml(&text, path)
}

/// Parse TOML `text` into a schema struct as if it had been read from `path` (errors name
/// `path` and the dotted key, as [`read_toml`]'s do).
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let key = e
            .span()
            .and_then(|sp| dotted_key(text, sp.start, e.message()));
        let text = shorten_numbers(e.to_string().trim_end());
        let message = match key {
            Some(k) => format!("key `{k}`: {text}"),
            None => text,
        };
        InputError::Parse {
            file: path.to_path_buf(),
            message,
        }
        .into()
    })
}

/// The dotted path of the key a TOML error is about, from the error's position in the
/// parsed document (never from the text of a value): the key or value that contains the
/// position, with the missing field's name appended for a `missing field` error. Tables are
/// joined by dots, entries of arrays (of scalars or of tables) by `[i]`, 0-based:
/// `commands[1].time_s`, `fins.roll_angles_deg[2]`. When the document does not parse (a
/// duplicate key, a syntax error) the position is placed by the table header above it.
fn dotted_key(text: &str, pos: usize, message: &str) -> Option<String> {
    let (root, _) = toml::de::DeTable::parse_recoverable(text);
    let missing = message
        .strip_prefix("missing field `")
        .and_then(|rest| rest.split('`').next())
        .filter(|f| !f.is_empty());
    if let Some(field) = missing {
        // The position is the table's (its header, or the document for a top-level key).
        return Some(match find_table(root.get_ref(), "", pos) {
            Some(p) => format!("{p}.{field}"),
            None => field.to_string(),
        });
    }
    let found = find_path(root.get_ref(), "", pos);
    // An enumerated key given a table (`saturation = { a = 1 }`) reads as a tagged variant
    // `a`: the error is on the inner key, the key at fault is the table's.
    let found = match found {
        Some((p, true)) if message.starts_with("unknown variant") => p
            .rsplit_once('.')
            .map(|(parent, _)| parent.to_string())
            .or(Some(p)),
        other => other.map(|(p, _)| p),
    };
    // A key given twice in an inline table is not in the recovered table: the path found is
    // the table's, and the key is the word at the error.
    let found = match found {
        Some(p) if message.starts_with("duplicate key") => {
            let word: String = text
                .get(pos..)
                .unwrap_or("")
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-'))
                .collect();
            if word.is_empty() || p == word || p.ends_with(&format!(".{word}")) {
                Some(p)
            } else {
                Some(format!("{p}.{word}"))
            }
        }
        other => other,
    };
    found
        .filter(|p| is_key_path(p))
        .or_else(|| key_from_lines(text, pos))
}

/// Whether `path` is made of bare key names (`a.b[2].c_d`), as every key of our formats is:
/// a garbled key (a control character, a quote) or a number read as a dotted key
/// (`depth_m ={6.0` opens an inline table with the keys `6` and `0`) is not echoed back as
/// a key: every key of our formats starts with a letter.
fn is_key_path(path: &str) -> bool {
    path.split('.').all(|seg| {
        let name = seg.split('[').next().unwrap_or("");
        name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            && seg[name.len()..]
                .chars()
                .all(|c| c.is_ascii_digit() || c == '[' || c == ']')
    })
}

/// The path of the deepest key or value of `table` (at `prefix`) whose span contains `pos`,
/// and whether `pos` is on the key itself. Tables given by a header have the header's span;
/// their keys are searched too.
fn find_path(table: &toml::de::DeTable, prefix: &str, pos: usize) -> Option<(String, bool)> {
    use toml::de::DeValue;
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    let within = |r: std::ops::Range<usize>| r.start <= pos && pos < r.end.max(r.start + 1);
    for (k, v) in table.iter() {
        let path = join(k.get_ref());
        if within(k.span()) {
            return Some((path, true));
        }
        match v.get_ref() {
            DeValue::Table(sub) => {
                if let Some(p) = find_path(sub, &path, pos) {
                    return Some(p);
                }
            }
            DeValue::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    let ep = format!("{path}[{i}]");
                    if let DeValue::Table(sub) = e.get_ref() {
                        if let Some(p) = find_path(sub, &ep, pos) {
                            return Some(p);
                        }
                    }
                    if within(e.span()) {
                        return Some((ep, false));
                    }
                }
            }
            _ => {}
        }
        if within(v.span()) {
            return Some((path, false));
        }
    }
    None
}

/// The path of the deepest table (a header table, an inline table, an entry of an array of
/// tables) of `table` whose span contains `pos`.
fn find_table(table: &toml::de::DeTable, prefix: &str, pos: usize) -> Option<String> {
    use toml::de::DeValue;
    let within = |r: std::ops::Range<usize>| r.start <= pos && pos < r.end.max(r.start + 1);
    for (k, v) in table.iter() {
        let path = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        match v.get_ref() {
            DeValue::Table(sub) => {
                if let Some(p) = find_table(sub, &path, pos) {
                    return Some(p);
                }
                if within(v.span()) {
                    return Some(path);
                }
            }
            DeValue::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    if let DeValue::Table(sub) = e.get_ref() {
                        let ep = format!("{path}[{i}]");
                        if let Some(p) = find_table(sub, &ep, pos) {
                            return Some(p);
                        }
                        if within(e.span()) {
                            return Some(ep);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// For a document that does not parse: the header above `pos` (`[a.b]`, or `[[c]]` with its
/// index) joined with the bare key on `pos`'s line, or the header itself when `pos` is on one.
fn key_from_lines(text: &str, pos: usize) -> Option<String> {
    let pos = pos.min(text.len());
    let line_start = text[..pos].rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line = text[line_start..].lines().next().unwrap_or("").trim();
    let bare = |k: &str| {
        let k = k.trim();
        (!k.is_empty()
            && k.split('.').all(|s| {
                !s.trim().is_empty()
                    && s.trim()
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            }))
        .then(|| k.split('.').map(str::trim).collect::<Vec<_>>().join("."))
    };
    let header = |l: &str| -> Option<(String, bool)> {
        let l = l.split('#').next().unwrap_or("").trim();
        if let Some(inner) = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            Some((bare(inner)?, true))
        } else {
            let inner = l.strip_prefix('[')?.strip_suffix(']')?;
            Some((bare(inner)?, false))
        }
    };
    if line.starts_with('[') {
        return header(line).map(|(h, _)| h);
    }
    let before = &text[..line_start];
    let table = before.lines().rev().find_map(header);
    let table = table.map(|(name, array)| {
        if array {
            let n = before
                .lines()
                .filter(|l| header(l).is_some_and(|(h, a)| a && h == name))
                .count();
            format!("{name}[{}]", n.saturating_sub(1))
        } else {
            name
        }
    });
    let key = line.split_once('=').and_then(|(k, _)| bare(k));
    match (table, key) {
        (Some(t), Some(k)) => Some(format!("{t}.{k}")),
        (None, Some(k)) => Some(k),
        (Some(t), None) => Some(t),
        (None, None) => None,
    }
}

/// `message` with every number written with more than 20 characters (serde quotes values
/// in full: `1e-300` as 301 digits) replaced by its [`short`] form.
pub(crate) fn shorten_numbers(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(i) = rest.find(|c: char| c.is_ascii_digit()) {
        let (head, tail) = rest.split_at(i);
        let sign = head.ends_with('-') as usize;
        let end = tail
            .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '+' | '-')))
            .unwrap_or(tail.len());
        let num = &tail[..end];
        out.push_str(&head[..head.len() - sign]);
        let written = format!("{}{num}", if sign == 1 { "-" } else { "" });
        match written.parse::<f64>() {
            Ok(v) if written.len() > 20 => out.push_str(&short(v)),
            _ => out.push_str(&written),
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

/// A number for a message, short: the shortest text that reads back as the same `f64`,
/// in scientific notation outside [1e-4, 1e15) (`1e300`, `1.5e-7`, `0.05`, `68`).
pub fn short(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Deserialize an array of exactly `N` numbers: serde's fixed-size arrays read the first `N`
/// entries and ignore the rest, so a fifth fin angle would pass unnoticed.
pub(crate) fn exact<'de, D, const N: usize>(d: D) -> std::result::Result<[f64; N], D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::de::Error as _;
    let v: Vec<f64> = serde::Deserialize::deserialize(d)?;
    let n = v.len();
    v.try_into().map_err(|_| {
        D::Error::invalid_length(n, &format!("an array of exactly {N} numbers").as_str())
    })
}

/// [`exact`] for an optional key (use with `#[serde(default)]`).
pub(crate) fn exact_opt<'de, D, const N: usize>(
    d: D,
) -> std::result::Result<Option<[f64; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    exact(d).map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key_at(text: &str, needle: &str, message: &str) -> Option<String> {
        dotted_key(text, text.find(needle).unwrap(), message)
    }

    const DOC: &str = "name = \"x\"\n[physical]\nmass_kg = true\n[fins]\nangles = [1.0,\n  true,\n  3.0]\n[[commands]]\ntime_s = 0\n[[commands]]\ntime_s = \"a\"\n[t]\nc = { d = 1.5 }\n";

    #[test]
    fn keys_come_from_the_document_not_the_values() {
        assert_eq!(
            key_at(DOC, "true\n[fins]", "").as_deref(),
            Some("physical.mass_kg")
        );
        // An entry on its own line of a multi-line array: the entry, not `fins.true`.
        assert_eq!(key_at(DOC, "true,", "").as_deref(), Some("fins.angles[1]"));
        assert_eq!(key_at(DOC, "[1.0", "").as_deref(), Some("fins.angles"));
        assert_eq!(
            key_at(DOC, "\"a\"", "").as_deref(),
            Some("commands[1].time_s")
        );
        assert_eq!(key_at(DOC, "1.5", "").as_deref(), Some("t.c.d"));
        // An enumerated key given a table: the table's key, not the inner one.
        let text = "[allocation]\nsaturation = { a = 1 }\n";
        assert_eq!(
            key_at(text, "a = 1", "unknown variant `a`, expected `scale`").as_deref(),
            Some("allocation.saturation")
        );
        assert_eq!(
            key_at(DOC, "mass_kg", "").as_deref(),
            Some("physical.mass_kg")
        );
    }

    #[test]
    fn a_missing_field_is_named_in_its_table() {
        let m = "missing field `depth_m`";
        assert_eq!(
            key_at(DOC, "[[commands]]\ntime_s = \"a\"", m).as_deref(),
            Some("commands[1].depth_m")
        );
        assert_eq!(
            key_at(DOC, "[physical]", m).as_deref(),
            Some("physical.depth_m")
        );
        assert_eq!(
            dotted_key(DOC, 0, "missing field `vehicle`").as_deref(),
            Some("vehicle")
        );
    }

    #[test]
    fn a_number_read_as_a_dotted_key_is_not_named() {
        // Fuzz seed 3 case 34547: a flipped byte made `depth_m = 6.0` an unclosed inline
        // table whose keys are `6` and `0`.
        let text = "[[commands]]\ntime_s = 0.0\n\n[[commands]]\ntime_s = 1.0\ndepth_m ={6.0\n";
        let e = toml::from_str::<toml::Table>(text).unwrap_err();
        let key = dotted_key(text, e.span().unwrap().start, e.message());
        assert_eq!(key.as_deref(), Some("commands[1].depth_m"));
    }

    #[test]
    fn a_document_that_does_not_parse_is_placed_by_its_headers() {
        let dup = "[physical]\nmass_kg = 1\nmass_kg = 2\n[[commands]]\nt = 0\n[[commands]]\nt = 1\nt = 2\n";
        assert_eq!(
            dotted_key(dup, dup.rfind("mass_kg").unwrap(), "duplicate key").as_deref(),
            Some("physical.mass_kg")
        );
        assert_eq!(
            dotted_key(dup, dup.rfind("t = 2").unwrap(), "duplicate key").as_deref(),
            Some("commands[1].t")
        );
        let dup_table = "[a]\nx = 1\n[a]\n";
        assert_eq!(
            dotted_key(dup_table, dup_table.rfind('a').unwrap(), "").as_deref(),
            Some("a")
        );
    }

    #[test]
    fn long_numbers_in_messages_are_shortened() {
        let long = format!("invalid type: floating point `{}`, expected usize", 1e-300);
        assert_eq!(
            shorten_numbers(&long),
            "invalid type: floating point `1e-300`, expected usize"
        );
        let huge = format!("got -{}", 1e40);
        assert_eq!(shorten_numbers(&huge), "got -1e40");
        assert_eq!(
            shorten_numbers("line 17, column 11: 0.5"),
            "line 17, column 11: 0.5"
        );
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(short(1e300), "1e300");
        assert_eq!(short(-1e40), "-1e40");
        assert_eq!(short(1.2345678901234568e-201), "1.2345678901234568e-201");
        assert_eq!(short(0.05), "0.05");
        assert_eq!(short(68.0), "68");
        assert_eq!(short(0.0), "0");
        assert_eq!(short(f64::NAN), "NaN");
    }
}
