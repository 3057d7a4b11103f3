//! Run logs: the runner hands one [`Record`] (plus the controller's extra columns) per
//! control step to a [`LogSink`]: the in-memory [`Log`] or the streaming [`CsvSink`].
//!
//! Numbers are written in Rust's shortest round-trip form, so a CSV reproduces the run's
//! values to the bit and the same run gives the same bytes, whichever sink wrote it. Every
//! output file goes through [`AtomicFile`] (or [`write_file`]): a temporary file next to
//! the target, renamed on success, so a failed write leaves any previous file intact. A
//! command's log goes into its [`crate::output::Staging`] directory
//! (`CsvSink::create(&staging.path("lqr.csv")?)`) and is put in place with the command's
//! other files when it commits.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Result;
pub use crate::output::{write_file, AtomicFile};
use crate::sim::record::{Record, Series, COLUMNS, N_COLUMNS};

/// Where the runner's rows go.
pub trait LogSink {
    /// Called once before the first row: the names of the controller's extra columns (they
    /// follow the [`Record`]'s) and the expected number of rows.
    fn start(&mut self, extra_names: &[&'static str], rows: usize) -> Result<()>;
    /// One row: the record and the extra columns' values (as many as the names).
    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()>;
    /// Called once after the last row of a run that completed.
    fn finish(&mut self) -> Result<()>;
}

/// Append one CSV line of `values` (shortest round-trip form, comma-separated).
fn csv_line(s: &mut String, values: impl Iterator<Item = f64>) {
    for (j, v) in values.enumerate() {
        if j > 0 {
            s.push(',');
        }
        let _ = write!(s, "{v}");
    }
    s.push('\n');
}

/// Append the CSV header line.
fn csv_header(s: &mut String, extra_names: &[&str]) {
    let names: Vec<&str> = COLUMNS
        .iter()
        .map(|c| c.name)
        .chain(extra_names.iter().copied())
        .collect();
    s.push_str(&names.join(","));
    s.push('\n');
}

/// The in-memory log: typed base series and the controller's extra columns.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Log {
    series: Series,
    extra_names: Vec<&'static str>,
    extra: Vec<Vec<f64>>,
}

impl Log {
    /// An empty log without extra columns.
    pub fn new() -> Self {
        Log::default()
    }

    /// The base columns, one typed series per [`Record`] field.
    pub fn series(&self) -> &Series {
        &self.series
    }

    /// Row `i` as a record.
    pub fn record(&self, i: usize) -> Record {
        self.series.record(i)
    }

    /// The rows as records.
    pub fn records(&self) -> impl Iterator<Item = Record> + '_ {
        (0..self.len()).map(|i| self.series.record(i))
    }

    /// Number of columns (base and extra).
    pub fn width(&self) -> usize {
        N_COLUMNS + self.extra_names.len()
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.series.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.series.is_empty()
    }

    /// Column names: the base columns, then the extra ones.
    pub fn names(&self) -> Vec<&'static str> {
        COLUMNS
            .iter()
            .map(|c| c.name)
            .chain(self.extra_names.iter().copied())
            .collect()
    }

    /// The names of the controller's extra columns.
    pub fn extra_names(&self) -> &[&'static str] {
        &self.extra_names
    }

    /// The values of the controller's extra column `name`, if the controller has it.
    pub fn extra(&self, name: &str) -> Option<&[f64]> {
        let j = self.extra_names.iter().position(|n| *n == name)?;
        Some(&self.extra[j])
    }

    /// The values of column `name` (base or extra), if it exists. Code that knows which
    /// base column it wants should use [`Log::series`] instead.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        self.series
            .by_name(name)
            .or_else(|| self.extra(name))
            .map(<[f64]>::to_vec)
    }

    /// The log as CSV text.
    pub fn to_csv(&self) -> String {
        let mut s = String::with_capacity(self.len() * self.width() * 12 + 64 * self.width());
        csv_header(&mut s, &self.extra_names);
        let columns: Vec<&[f64]> = COLUMNS
            .iter()
            .map(|c| (c.series)(&self.series))
            .chain(self.extra.iter().map(Vec::as_slice))
            .collect();
        for i in 0..self.len() {
            csv_line(&mut s, columns.iter().map(|c| c[i]));
        }
        s
    }

    /// Write the CSV to `path` (through a temporary file, so a failed write leaves any
    /// previous file intact).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        write_file(path, self.to_csv().as_bytes()).map(|_| ())
    }
}

impl LogSink for Log {
    fn start(&mut self, extra_names: &[&'static str], rows: usize) -> Result<()> {
        self.series = Series::default();
        self.series.reserve(rows);
        self.extra_names = extra_names.to_vec();
        self.extra = extra_names
            .iter()
            .map(|_| Vec::with_capacity(rows))
            .collect();
        Ok(())
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        self.series.push(record);
        for (j, c) in self.extra.iter_mut().enumerate() {
            c.push(extra.get(j).copied().unwrap_or(f64::NAN));
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}

/// A sink that writes the CSV to disk row by row as the run goes (same bytes as
/// [`Log::to_csv`]), through an [`AtomicFile`]: the file appears at its path only when the
/// run finished; a failed run leaves any previous file intact.
#[derive(Debug)]
pub struct CsvSink {
    file: AtomicFile,
    line: String,
    width: usize,
}

impl CsvSink {
    /// A sink writing to `path` (the temporary file is created now).
    pub fn create(path: &Path) -> Result<Self> {
        Ok(CsvSink {
            file: AtomicFile::create(path)?,
            line: String::with_capacity(1024),
            width: N_COLUMNS,
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        self.file.path()
    }
}

impl LogSink for CsvSink {
    fn start(&mut self, extra_names: &[&'static str], _rows: usize) -> Result<()> {
        self.line.clear();
        csv_header(&mut self.line, extra_names);
        self.width = N_COLUMNS + extra_names.len();
        self.file.write_all(self.line.as_bytes())
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        self.line.clear();
        let n_extra = self.width - N_COLUMNS;
        let extra = (0..n_extra).map(|j| extra.get(j).copied().unwrap_or(f64::NAN));
        csv_line(&mut self.line, record.to_logged().into_iter().chain(extra));
        self.file.write_all(self.line.as_bytes())
    }

    fn finish(&mut self) -> Result<()> {
        self.file.commit().map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_rows(sink: &mut dyn LogSink) {
        sink.start(&["a", "b"], 2).unwrap();
        let mut r = Record {
            time_s: 0.1 + 0.2,
            depth_m: -1e-300,
            saturated: true,
            fins_failed_known: 2,
            ..Record::default()
        };
        sink.push(&r, &[std::f64::consts::PI, 7.0]).unwrap();
        r.time_s = 0.5;
        r.heading_deg = -0.0;
        sink.push(&r, &[f64::NAN, f64::INFINITY]).unwrap();
        sink.finish().unwrap();
    }

    #[test]
    fn csv_round_trips_bits() {
        let mut l = Log::new();
        two_rows(&mut l);
        let csv = l.to_csv();
        let mut lines = csv.lines();
        let header = lines.next().unwrap();
        assert!(header.starts_with("time_s,x_m,y_m,depth_m,"));
        assert!(header.ends_with(",yaw_rate_est_dps,a,b"));
        let vals: Vec<f64> = lines
            .next()
            .unwrap()
            .split(',')
            .map(|v| v.parse::<f64>().unwrap())
            .collect();
        assert_eq!(vals.len(), l.width());
        assert_eq!(vals[0].to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(vals[3].to_bits(), (-1e-300f64).to_bits());
        assert_eq!(vals[N_COLUMNS].to_bits(), std::f64::consts::PI.to_bits());
        assert_eq!(l.column("b"), Some(vec![7.0, f64::INFINITY]));
        assert_eq!(l.column("depth_m"), Some(vec![-1e-300, -1e-300]));
        assert_eq!(l.column("saturated"), Some(vec![1.0, 1.0]));
        assert_eq!(l.series().fins_failed_known(), &[2.0, 2.0]);
        assert_eq!(l.column("nope"), None);
        assert_eq!(l.len(), 2);
        assert_eq!(l.names().len(), l.width());
        assert_eq!(l.record(1).heading_deg.to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn the_stream_sink_writes_the_memory_logs_bytes_and_only_on_finish() {
        let dir = std::env::temp_dir().join(format!("xrudder-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.csv");
        let mut mem = Log::new();
        two_rows(&mut mem);
        let mut csv = CsvSink::create(&path).unwrap();
        two_rows(&mut csv);
        assert_eq!(std::fs::read(&path).unwrap(), mem.to_csv().into_bytes());
        assert!(!dir.join("run.csv.tmp").exists());

        // A run that fails before finish leaves the previous file and no temporary file.
        {
            let mut s = CsvSink::create(&path).unwrap();
            s.start(&[], 1).unwrap();
            s.push(&Record::default(), &[]).unwrap();
            assert!(dir.join("run.csv.tmp").exists());
        }
        assert!(!dir.join("run.csv.tmp").exists());
        assert_eq!(std::fs::read(&path).unwrap(), mem.to_csv().into_bytes());

        // write_file: same path semantics.
        let p = write_file(&dir.join("x.txt"), b"hello").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"hello");
        assert!(!dir.join("x.txt.tmp").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_stream_sink_writes_into_a_commands_staging_directory() {
        use crate::output::{Producer, Staging};
        let out = std::env::temp_dir().join(format!("xrudder-log-st-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let mut mem = Log::new();
        two_rows(&mut mem);
        // Finished and committed: in place, nothing else but the list of outputs.
        let mut st = Staging::begin(&out).unwrap();
        let mut csv = CsvSink::create(&st.path("lqr.csv").unwrap()).unwrap();
        two_rows(&mut csv);
        assert!(!out.join("lqr.csv").exists(), "in place before the commit");
        let done = st.commit(&Producer::new("simulate lqr", vec![])).unwrap();
        assert_eq!(done.files, [out.join("lqr.csv")]);
        assert_eq!(
            std::fs::read(out.join("lqr.csv")).unwrap(),
            mem.to_csv().into_bytes()
        );
        let mut names: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert_eq!(names, ["lqr.csv", "outputs.json"]);
        // A run that never finished cannot be committed, and the earlier file stays.
        let mut st = Staging::begin(&out).unwrap();
        let mut csv = CsvSink::create(&st.path("lqr.csv").unwrap()).unwrap();
        csv.start(&[], 1).unwrap();
        drop(csv);
        let e = st
            .commit(&Producer::new("simulate lqr", vec![]))
            .unwrap_err();
        assert!(e.to_string().contains("lqr.csv"), "{e}");
        assert_eq!(
            std::fs::read(out.join("lqr.csv")).unwrap(),
            mem.to_csv().into_bytes()
        );
        assert_eq!(std::fs::read_dir(&out).unwrap().count(), 2);
        let _ = std::fs::remove_dir_all(&out);
    }

    #[test]
    fn writing_into_a_missing_directory_fails_without_leaving_anything() {
        let dir = std::env::temp_dir().join(format!("xrudder-none-{}", std::process::id()));
        let e = CsvSink::create(&dir.join("a.csv")).unwrap_err();
        assert!(e.to_string().contains("a.csv"), "{e}");
        assert!(write_file(&dir.join("b.csv"), b"x").is_err());
        assert!(!dir.exists());
    }
}
