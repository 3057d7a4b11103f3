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
            Err(
                InputError::invalid(self.file, key, format!("must be a finite number, got {v}"))
                    .into(),
            )
        }
    }
    pub(crate) fn positive(&self, key: &str, v: f64) -> Result<f64> {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(InputError::invalid(self.file, key, format!("must be positive, got {v}")).into())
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
                format!("must be zero or negative (added-mass and damping derivatives are negative in the SNAME convention), got {v}"),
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
                format!("must be within [{lo}, {hi}], got {v}"),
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
    String::from_utf8(bytes).map_err(|e| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not valid UTF-8: {}", e.utf8_error()),
        ))
    })
}

/// Read a TOML file into a schema struct, mapping errors to [`InputError`]. The file must be
/// a regular file of at most [`MAX_INPUT_BYTES`] (see [`read_text`]).
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = read_text(path)?;
    toml::from_str(&text).map_err(|e| {
        let key = e
            .span()
            .and_then(|sp| dotted_key(&text, sp.start, e.message()));
        let message = match key {
            Some(k) => format!("key `{k}`: {}", e.to_string().trim_end()),
            None => e.to_string().trim_end().to_string(),
        };
        InputError::Parse {
            file: path.to_path_buf(),
            message,
        }
        .into()
    })
}

/// The dotted key a TOML error is about: the table header above the error's position
/// joined with the field named in the message (`missing field \`x\``) or the key on the
/// error's line.
fn dotted_key(text: &str, pos: usize, message: &str) -> Option<String> {
    let before = &text[..pos.min(text.len())];
    let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
    let line = text[line_start..].lines().next().unwrap_or("");
    let header = |l: &str| {
        l.trim()
            .trim_matches(|c| c == '[' || c == ']')
            .trim()
            .to_string()
    };
    let table = if line.trim_start().starts_with('[') {
        Some(header(line))
    } else {
        before[..line_start]
            .lines()
            .rev()
            .find(|l| l.trim_start().starts_with('['))
            .map(header)
    };
    // Only a missing field is named in the message (its span is the table); other messages
    // quote the value (`unknown variant `x``), and the key is the one on the error's line.
    let field = if let Some(i) = message
        .starts_with("missing field")
        .then(|| message.find('`'))
        .flatten()
    {
        let rest = &message[i + 1..];
        rest.find('`').map(|j| rest[..j].to_string())
    } else {
        None
    };
    let field = field.or_else(|| {
        let l = line.trim();
        if l.starts_with('[') || !l.contains('=') {
            None
        } else {
            l.split('=').next().map(|k| k.trim().to_string())
        }
    })?;
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{field}"),
        _ => field,
    })
}
