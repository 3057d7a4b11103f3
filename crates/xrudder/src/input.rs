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

/// Read a TOML file into a schema struct, mapping errors to [`InputError`].
pub(crate) fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|error| InputError::Io {
        file: path.to_path_buf(),
        error,
    })?;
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
