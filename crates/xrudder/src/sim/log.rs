//! Run logs: named columns, one row per control step, written as CSV.
//!
//! Numbers are written in Rust's shortest round-trip form, so a CSV reproduces the run's
//! values to the bit and the same run gives the same bytes.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};

/// A table of f64 with named columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    names: Vec<String>,
    data: Vec<f64>,
}

impl Log {
    /// An empty log with room for `rows` rows.
    pub fn with_capacity(names: Vec<String>, rows: usize) -> Self {
        let w = names.len();
        Log {
            names,
            data: Vec::with_capacity(w * rows),
        }
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.names.len()
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.data.len() / self.width().max(1)
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Column names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Append a row; it is cut or padded with NaN to the width.
    pub fn push(&mut self, row: &[f64]) {
        let w = self.width();
        for i in 0..w {
            self.data.push(row.get(i).copied().unwrap_or(f64::NAN));
        }
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let w = self.width();
        &self.data[i * w..(i + 1) * w]
    }

    /// The values of column `name`, if it exists.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.names.iter().position(|n| n == name)?;
        Some(
            (0..self.len())
                .map(|i| self.data[i * self.width() + j])
                .collect(),
        )
    }

    /// The log as CSV text.
    pub fn to_csv(&self) -> String {
        let mut s = String::with_capacity(self.data.len() * 12 + 64 * self.width());
        s.push_str(&self.names.join(","));
        s.push('\n');
        for i in 0..self.len() {
            for (j, v) in self.row(i).iter().enumerate() {
                if j > 0 {
                    s.push(',');
                }
                let _ = write!(s, "{v}");
            }
            s.push('\n');
        }
        s
    }

    /// Write the CSV to `path` (through a temporary file, so a failed write leaves any
    /// previous file intact).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        write_file(path, self.to_csv().as_bytes()).map(|_| ())
    }
}

/// Write `bytes` to `path` through a temporary file next to it, so a failed write leaves
/// any previous file intact. Returns the path.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<std::path::PathBuf> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    let err = |error| Error::Output {
        file: path.to_path_buf(),
        error,
    };
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)?;
    Ok(path.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_bits() {
        let mut l = Log::with_capacity(vec!["a".into(), "b".into()], 2);
        l.push(&[0.1 + 0.2, -1e-300]);
        l.push(&[std::f64::consts::PI, 7.0]);
        let csv = l.to_csv();
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some("a,b"));
        let vals: Vec<f64> = lines
            .flat_map(|r| {
                r.split(',')
                    .map(|v| v.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect();
        assert_eq!(vals[0].to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(vals[1].to_bits(), (-1e-300f64).to_bits());
        assert_eq!(vals[2].to_bits(), std::f64::consts::PI.to_bits());
        assert_eq!(l.column("b"), Some(vec![-1e-300, 7.0]));
        assert_eq!(l.len(), 2);
    }
}
