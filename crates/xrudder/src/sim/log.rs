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
//!
//!
//! Long runs: a sink reserves at most [`RESERVE_ROWS_MAX`] rows up front, whatever the
//! runner's hint (a 10⁶ s run must not reserve gigabytes before its first row);
//! [`Decimate`] keeps one row in N (and the last), [`Progress`] reports row k of n, [`Tee`]
//! hands every row to two sinks, and [`csv_size_estimate`] tells how large a CSV will be.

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

/// Most rows a sink reserves from the runner's hint: the rest grow as the rows come.
pub const RESERVE_ROWS_MAX: usize = 1 << 16;

/// The rows to reserve for a hint of `rows`: at most [`RESERVE_ROWS_MAX`].
pub fn reserve_rows(rows: usize) -> usize {
    rows.min(RESERVE_ROWS_MAX)
}

impl<S: LogSink + ?Sized> LogSink for &mut S {
    fn start(&mut self, extra_names: &[&'static str], rows: usize) -> Result<()> {
        (**self).start(extra_names, rows)
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        (**self).push(record, extra)
    }

    fn finish(&mut self) -> Result<()> {
        (**self).finish()
    }
}

/// Append `v` to `out` exactly as `format!("{v}")` writes it: the shortest digits that
/// round-trip (from `zmij`, a Schubfach/yy implementation, as `std`'s Grisu/Dragon gives the
/// shortest, closest digits), in plain decimal form without exponent: `0`, `-0`, `1`, `0.1`,
/// `0.0000001`, `1000000000000000000000`, `NaN`, `inf`, `-inf`. About four times faster than
/// `write!` (the `bench` CSV figures); `tests::the_fast_float_text_is_std_display` compares the
/// two on edge cases and random bit patterns.
pub fn push_f64(out: &mut Vec<u8>, v: f64) {
    let mut buf = zmij::Buffer::new();
    emit_f64(out, prepare_f64(v, &mut buf));
}

/// A float made ready for [`emit_f64`]: its fixed text, or its shortest digits as zmij wrote
/// them into a buffer.
enum Piece<'a> {
    /// NaN, ±inf, ±0.
    Fixed(&'static [u8]),
    /// A finite non-zero `v` and zmij's text of |v|.
    Digits(f64, &'a [u8]),
}

/// The first half of [`push_f64`]: zmij's shortest digits of `v` in `buf`. A CSV row
/// formats all its values before [`emit_f64`] copies any ([`RowScratch::line`]), so that a
/// copy does not read bytes zmij has only just stored.
#[inline]
fn prepare_f64(v: f64, buf: &mut zmij::Buffer) -> Piece<'_> {
    if !v.is_finite() {
        Piece::Fixed(if v.is_nan() {
            b"NaN"
        } else if v > 0.0 {
            b"inf"
        } else {
            b"-inf"
        })
    } else if v == 0.0 {
        Piece::Fixed(if v.is_sign_negative() { b"-0" } else { b"0" })
    } else {
        Piece::Digits(v, buf.format_finite(v.abs()).as_bytes())
    }
}

/// The second half of [`push_f64`]: `piece` in std's `{}` form.
#[inline]
fn emit_f64(out: &mut Vec<u8>, piece: Piece<'_>) {
    let (v, text) = match piece {
        Piece::Fixed(t) => {
            out.extend_from_slice(t);
            return;
        }
        Piece::Digits(v, text) => (v, text),
    };
    if v.is_sign_negative() {
        out.push(b'-');
    }
    // zmij writes fixed notation (`ddd.ddd`, an integer as `ddd.0`) for decimal exponents −5
    // to 15, else `d.ddde±x`. Well inside [1e-5, 1e16) no rounding of the shortest digits can
    // reach a power of ten at the ends, so the form is known without a look; outside, an
    // exponent is at most "e-324", in the last five bytes or nowhere.
    let a = v.abs();
    let exponent = if (1.000_001e-5..9.999_99e15).contains(&a) {
        None
    } else {
        text.iter()
            .rev()
            .take(5)
            .position(|&c| c == b'e')
            .map(|back| text.len() - 1 - back)
    };
    match exponent {
        None => {
            // std's form but for the ".0" of an integer. A tie (`decimal_tie`) needs the
            // count of significant digits, and is possible only for a few values.
            // Which of the three is told by the binary exponent alone, without reading the
            // text zmij has just written (a read of fresh narrow stores stalls).
            match binary_place(v) {
                // An integer: zmij's `ddd.0`, and a non-integer never ends in ".0".
                Place::Integer => out.extend_from_slice(&text[..text.len() - 2]),
                Place::Short => {
                    let lead = text.iter().take_while(|&&c| c == b'0' || c == b'.').count();
                    let n = text.len() - lead - usize::from(text[lead..].contains(&b'.'));
                    if decimal_tie(v, n) {
                        std_display(out, v);
                        return;
                    }
                    out.extend_from_slice(text);
                }
                Place::Long => out.extend_from_slice(text),
            }
        }
        Some(epos) => {
            // |v| = d.ddd × 10^x = 0.D × 10^(x + 1), with D the significant digits.
            let (neg, start) = match text.get(epos + 1) {
                Some(b'-') => (true, epos + 2),
                Some(b'+') => (false, epos + 2),
                _ => (false, epos + 1),
            };
            let x = text[start..]
                .iter()
                .fold(0i32, |acc, d| acc * 10 + i32::from(d - b'0'));
            let x = if neg { -x } else { x };
            let e = x + 1;
            // The usual exponent case, a small value: `d.ddd` (or `d`) without trailing zeros
            // (shortest digits have none) and no possible tie is written straight out as
            // 0.000ddd, with no copy of the digits.
            let m = &text[..epos];
            let plain = m.len() == 1 || (m.len() > 2 && m[1] == b'.');
            if e <= 0 && plain && m[m.len() - 1] != b'0' && !tie_possible(v) {
                out.extend_from_slice(b"0.");
                out.resize(out.len() + (-e) as usize, b'0');
                out.push(m[0]);
                if m.len() > 2 {
                    out.extend_from_slice(&m[2..]);
                }
                return;
            }
            let mut digits = [0u8; 32];
            let mut n = 0usize;
            for &c in &text[..epos] {
                if c != b'.' && n < digits.len() {
                    digits[n] = c;
                    n += 1;
                }
            }
            while n > 1 && digits[n - 1] == b'0' {
                n -= 1;
            }
            if decimal_tie(v, n) {
                std_display(out, v);
                return;
            }
            let d = &digits[..n];
            if e <= 0 {
                out.extend_from_slice(b"0.");
                out.resize(out.len() + (-e) as usize, b'0');
                out.extend_from_slice(d);
            } else if (e as usize) < n {
                out.extend_from_slice(&d[..e as usize]);
                out.push(b'.');
                out.extend_from_slice(&d[e as usize..]);
            } else {
                out.extend_from_slice(d);
                out.resize(out.len() + (e as usize - n), b'0');
            }
        }
    }
}

/// `|v|` in std's `{}` form: the rare ties (short binary fractions such as 2^-25), where std
/// rounds up and zmij to even.
#[cold]
fn std_display(out: &mut Vec<u8>, v: f64) {
    use std::io::Write as _;
    let _ = write!(out, "{}", v.abs());
}

/// Where the binary point of a finite non-zero `v` = m·2^q (m odd) falls.
#[derive(Clone, Copy, PartialEq)]
enum Place {
    /// q ≥ 0: an integer.
    Integer,
    /// −25 ≤ q < 0: a short binary fraction, whose shortest digits may end at a tie.
    Short,
    /// q < −25: never a tie (see [`decimal_tie`]).
    Long,
}

/// `|v|` = m·2^q with m odd (m = 0 for zero).
#[inline]
fn odd_mantissa(v: f64) -> (u64, i32) {
    let bits = v.abs().to_bits();
    let (frac, be) = (bits & ((1u64 << 52) - 1), (bits >> 52) as i32);
    let (m, q) = if be == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), be - 1075)
    };
    let tz = m.trailing_zeros() as i32;
    (m >> tz, q + tz)
}

#[inline]
fn binary_place(v: f64) -> Place {
    let (_, q) = odd_mantissa(v);
    if q >= 0 {
        Place::Integer
    } else if q >= -25 {
        Place::Short
    } else {
        Place::Long
    }
}

/// Whether the `shortest` significant digits of `v` end at an exact tie: the exact binary
/// value has one significant decimal digit (a 5) more, so two shortest forms are equally
/// close. With v = m·2^q (m odd), q ≥ 0 is an integer (never a tie); otherwise the exact
/// value is m·5^k·10^(−k) with k = −q, whose significant digits are those of m·5^k: at most
/// 18 of them (shortest ≤ 17) needs 5^k < 10^18, k ≤ 25, so every other value is decided
/// by one comparison.
fn decimal_tie(v: f64, shortest: usize) -> bool {
    exact_decimal(v).is_some_and(|exact| exact.ilog10() as usize + 1 == shortest + 1)
}

/// Whether [`decimal_tie`] can be true for `v` at all (its exact decimal value has at most
/// 18 significant digits and is not an integer): false for almost every value, which then
/// needs no digit count.
fn tie_possible(v: f64) -> bool {
    binary_place(v) == Place::Short
}

/// The significant digits m·5^k of `v` = m·2^(−k) (m odd, 1 ≤ k ≤ 25) as an integer, or
/// `None` when `v` is not of that form (an integer, or more than 25 binary places).
#[inline]
fn exact_decimal(v: f64) -> Option<u128> {
    let (m, q) = odd_mantissa(v);
    (-25..0)
        .contains(&q)
        .then(|| u128::from(m) * 5u128.pow((-q) as u32))
}

/// The buffers of one CSV row's digits, kept from row to row.
struct RowScratch {
    bufs: Vec<zmij::Buffer>,
}

impl std::fmt::Debug for RowScratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RowScratch({} buffers)", self.bufs.len())
    }
}

impl RowScratch {
    fn new() -> Self {
        RowScratch { bufs: Vec::new() }
    }

    /// Append one CSV line of `values` (shortest round-trip form, comma-separated): all the
    /// row's digits first, then their copies (see [`prepare_f64`]).
    fn line(&mut self, out: &mut Vec<u8>, values: &[f64]) {
        if self.bufs.len() < values.len() {
            self.bufs.resize_with(values.len(), zmij::Buffer::new);
        }
        let pieces: Vec<Piece<'_>> = self
            .bufs
            .iter_mut()
            .zip(values)
            .map(|(b, &v)| prepare_f64(v, b))
            .collect();
        for (j, p) in pieces.into_iter().enumerate() {
            if j > 0 {
                out.push(b',');
            }
            emit_f64(out, p);
        }
        out.push(b'\n');
    }
}

/// Append the CSV header line.
fn csv_header(out: &mut Vec<u8>, extra_names: &[&str]) {
    let names = COLUMNS
        .iter()
        .map(|c| c.name)
        .chain(extra_names.iter().copied());
    for (j, name) in names.enumerate() {
        if j > 0 {
            out.push(b',');
        }
        out.extend_from_slice(name.as_bytes());
    }
    out.push(b'\n');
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
        // 24 bytes a value: the shipped runs average 16–18 (the small values' 0.000… forms are
        // the long ones), so the text is not reallocated and copied as it grows.
        let mut s = Vec::with_capacity(self.len() * self.width() * 24 + 64 * self.width());
        csv_header(&mut s, &self.extra_names);
        let columns: Vec<&[f64]> = COLUMNS
            .iter()
            .map(|c| (c.series)(&self.series))
            .chain(self.extra.iter().map(Vec::as_slice))
            .collect();
        let mut scratch = RowScratch::new();
        let mut row = Vec::with_capacity(columns.len());
        for i in 0..self.len() {
            row.clear();
            row.extend(columns.iter().map(|c| c[i]));
            scratch.line(&mut s, &row);
        }
        String::from_utf8(s).expect("CSV text is ASCII")
    }

    /// Write the CSV to `path` (through a temporary file, so a failed write leaves any
    /// previous file intact).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        write_file(path, self.to_csv().as_bytes()).map(|_| ())
    }
}

impl LogSink for Log {
    fn start(&mut self, extra_names: &[&'static str], rows: usize) -> Result<()> {
        let rows = reserve_rows(rows);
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
    /// Rows formatted but not yet handed to the file (at most about [`CSV_BLOCK_BYTES`]).
    block: Vec<u8>,
    width: usize,
    /// The row being formatted and its digit buffers.
    row: Vec<f64>,
    scratch: RowScratch,
}

/// The size of the blocks a [`CsvSink`] formats its rows into before one write, bytes.
pub const CSV_BLOCK_BYTES: usize = 64 * 1024;

impl CsvSink {
    /// A sink writing to `path` (the temporary file is created now).
    pub fn create(path: &Path) -> Result<Self> {
        Ok(CsvSink {
            file: AtomicFile::create(path)?,
            block: Vec::with_capacity(CSV_BLOCK_BYTES + 4096),
            width: N_COLUMNS,
            row: Vec::new(),
            scratch: RowScratch::new(),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        self.file.path()
    }
}

impl LogSink for CsvSink {
    fn start(&mut self, extra_names: &[&'static str], _rows: usize) -> Result<()> {
        self.block.clear();
        csv_header(&mut self.block, extra_names);
        self.width = N_COLUMNS + extra_names.len();
        Ok(())
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        let n_extra = self.width - N_COLUMNS;
        let extra = (0..n_extra).map(|j| extra.get(j).copied().unwrap_or(f64::NAN));
        self.row.clear();
        self.row.extend(record.to_logged().into_iter().chain(extra));
        self.scratch.line(&mut self.block, &self.row);
        if self.block.len() >= CSV_BLOCK_BYTES {
            self.file.write_all(&self.block)?;
            self.block.clear();
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.file.write_all(&self.block)?;
        self.block.clear();
        self.file.commit().map(|_| ())
    }
}

/// A boxed sink (as `crate::sim::log_format::LogFormat::create_sink` gives) is a sink.
impl LogSink for Box<dyn LogSink> {
    fn start(&mut self, extra_names: &[&'static str], rows: usize) -> Result<()> {
        (**self).start(extra_names, rows)
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        (**self).push(record, extra)
    }

    fn finish(&mut self) -> Result<()> {
        (**self).finish()
    }
}

/// The rows [`Decimate`] keeps of `rows`, one in `every`: rows 0, N, 2N, … and the last.
pub fn decimated_rows(rows: usize, every: usize) -> usize {
    let every = every.max(1);
    match rows {
        0 => 0,
        n => (n - 1) / every + 1 + usize::from((n - 1) % every != 0),
    }
}

/// A sink that hands one row in `every` to its inner sink: rows 0, N, 2N, … and always the
/// last row of a run that finished (so the log ends at the run's final state), kept when
/// [`LogSink::finish`] is called. `every = 1` passes every row.
#[derive(Debug)]
pub struct Decimate<S> {
    inner: S,
    every: usize,
    k: usize,
    held: Option<Record>,
    held_extra: Vec<f64>,
}

impl<S: LogSink> Decimate<S> {
    /// Keep one row in `every` (at least 1) of the rows for `inner`.
    pub fn new(inner: S, every: usize) -> Self {
        Decimate {
            inner,
            every: every.max(1),
            k: 0,
            held: None,
            held_extra: Vec::new(),
        }
    }

    /// The inner sink.
    pub fn inner(&self) -> &S {
        &self.inner
    }

    /// The inner sink, taken out.
    pub fn into_inner(self) -> S {
        self.inner
    }
}

impl<S: LogSink> LogSink for Decimate<S> {
    fn start(&mut self, extra_names: &[&'static str], rows: usize) -> Result<()> {
        self.k = 0;
        self.held = None;
        self.inner
            .start(extra_names, decimated_rows(rows, self.every))
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        let keep = self.k.is_multiple_of(self.every);
        self.k += 1;
        if keep {
            self.held = None;
            self.inner.push(record, extra)
        } else {
            self.held = Some(*record);
            self.held_extra.clear();
            self.held_extra.extend_from_slice(extra);
            Ok(())
        }
    }

    fn finish(&mut self) -> Result<()> {
        if let Some(r) = self.held.take() {
            self.inner.push(&r, &self.held_extra)?;
        }
        self.inner.finish()
    }
}

/// Rows between two calls of a [`Progress`] sink's callback.
pub const PROGRESS_STRIDE: usize = 1024;

/// A sink that passes every row to its inner sink and calls `report(k, n)` after row k
/// (1-based) of the n the runner announced, every [`PROGRESS_STRIDE`] rows and after the
/// last: the progress of a single run without touching the runner.
pub struct Progress<S, F> {
    inner: S,
    report: F,
    k: usize,
    n: usize,
}

impl<S: LogSink, F: FnMut(usize, usize)> Progress<S, F> {
    /// Report the progress of the rows going to `inner` through `report(done, total)`.
    pub fn new(inner: S, report: F) -> Self {
        Progress {
            inner,
            report,
            k: 0,
            n: 0,
        }
    }

    /// The inner sink, taken out.
    pub fn into_inner(self) -> S {
        self.inner
    }
}

impl<S: std::fmt::Debug, F> std::fmt::Debug for Progress<S, F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Progress")
            .field("inner", &self.inner)
            .field("k", &self.k)
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

impl<S: LogSink, F: FnMut(usize, usize)> LogSink for Progress<S, F> {
    fn start(&mut self, extra_names: &[&'static str], rows: usize) -> Result<()> {
        (self.k, self.n) = (0, rows);
        self.inner.start(extra_names, rows)
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        self.inner.push(record, extra)?;
        self.k += 1;
        if self.k.is_multiple_of(PROGRESS_STRIDE) || self.k == self.n {
            (self.report)(self.k, self.n);
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        self.inner.finish()
    }
}

/// A sink that hands every row to two sinks (e.g. a decimated log and the full-rate
/// metrics).
#[derive(Debug)]
pub struct Tee<A, B>(pub A, pub B);

impl<A: LogSink, B: LogSink> LogSink for Tee<A, B> {
    fn start(&mut self, extra_names: &[&'static str], rows: usize) -> Result<()> {
        self.0.start(extra_names, rows)?;
        self.1.start(extra_names, rows)
    }

    fn push(&mut self, record: &Record, extra: &[f64]) -> Result<()> {
        self.0.push(record, extra)?;
        self.1.push(record, extra)
    }

    fn finish(&mut self) -> Result<()> {
        self.0.finish()?;
        self.1.finish()
    }
}

/// Bytes per value in [`csv_size_estimate`]: 21 characters and the comma. A full-precision
/// value is 16–20 characters, a zero 1, and a value decaying towards zero many more (the
/// positional form writes 1e-15 with 15 zeros): the shipped scenarios' CSVs are 0.67 to 1.06
/// of the estimate, that of a 600 s heading run which settles 1.0.
pub const CSV_BYTES_PER_VALUE: u64 = 22;

/// Bytes per value of the 0/1 and count columns (`saturated`, `input_rejected`,
/// `fins_failed_known`).
const CSV_BYTES_PER_FLAG: u64 = 2;

/// The expected size in bytes of a CSV of `rows` rows with the base columns and
/// `extra_names`: the exact header plus [`CSV_BYTES_PER_VALUE`] per value (2 for the flag
/// and count columns). An estimate of typical rows, not a bound (saturating, never
/// overflowing).
pub fn csv_size_estimate(rows: usize, extra_names: &[&str]) -> u64 {
    let mut header = Vec::new();
    csv_header(&mut header, extra_names);
    const FLAGS: [&str; 3] = ["saturated", "input_rejected", "fins_failed_known"];
    let flags = COLUMNS.iter().filter(|c| FLAGS.contains(&c.name)).count() as u64;
    let values = (N_COLUMNS + extra_names.len()) as u64 - flags;
    let per_row = values * CSV_BYTES_PER_VALUE + flags * CSV_BYTES_PER_FLAG;
    (rows as u64)
        .saturating_mul(per_row)
        .saturating_add(header.len() as u64)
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

    fn fast(v: f64) -> String {
        let mut out = Vec::new();
        push_f64(&mut out, v);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn the_fast_float_text_is_std_display() {
        let mut edge = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            10.0,
            100.0,
            123456.0,
            0.1,
            0.1 + 0.2,
            1e-7,
            -1e-7,
            1.5e-7,
            1e-5,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            1.7976931348623157e308,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            f64::from_bits(0x000F_FFFF_FFFF_FFFF), // largest subnormal
            9007199254740993.0,
            4.35,
            0.3,
            2.0f64.powi(60),
            2.0f64.powi(-60),
            std::f64::consts::PI,
            -1e-300,
            1.543,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Powers of ten and of two and their neighbours: where the shortest digits change
        // length and where the rounding interval is asymmetric.
        for k in -323..=308 {
            let p: f64 = format!("1e{k}").parse().unwrap();
            edge.extend([
                p,
                f64::from_bits(p.to_bits() + 1),
                f64::from_bits(p.to_bits() - 1),
            ]);
        }
        for k in -1074..=1023 {
            let p = if k >= -1022 {
                f64::from_bits(((k + 1023) as u64) << 52)
            } else {
                f64::from_bits(1u64 << (k + 1074))
            };
            edge.extend([
                p,
                f64::from_bits(p.to_bits() + 1),
                f64::from_bits(p.to_bits() - 1),
            ]);
        }
        // Short exact binary fractions: where the shortest digits can end at a tie.
        for m in 1..200u32 {
            for q in -90..60 {
                let p = if q >= -1022 {
                    f64::from_bits(((q + 1023) as u64) << 52)
                } else {
                    f64::from_bits(1u64 << (q + 1074))
                };
                edge.push(f64::from(m) * p);
            }
        }
        for v in edge {
            assert_eq!(fast(v), format!("{v}"), "bits {:#x}", v.to_bits());
            assert_eq!(fast(-v), format!("{}", -v), "bits {:#x}", (-v).to_bits());
        }
        // Random bit patterns (every exponent alike) and random values of the log's scale.
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..200_000 {
            let v = f64::from_bits(next());
            assert_eq!(fast(v), format!("{v}"), "bits {:#x}", v.to_bits());
            let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
            let w = (u - 0.5) * 10f64.powi((next() % 12) as i32 - 6);
            assert_eq!(fast(w), format!("{w}"), "bits {:#x}", w.to_bits());
        }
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

    /// `n` rows numbered by their time (0, 1, …) with one extra column holding −time.
    fn numbered(sink: &mut dyn LogSink, n: usize) {
        sink.start(&["neg"], n).unwrap();
        for i in 0..n {
            let r = Record {
                time_s: i as f64,
                ..Record::default()
            };
            sink.push(&r, &[-(i as f64)]).unwrap();
        }
        sink.finish().unwrap();
    }

    #[test]
    fn decimation_keeps_rows_0_n_2n_and_the_last() {
        for (n, every, want) in [
            (10usize, 3usize, vec![0, 3, 6, 9]),
            (10, 4, vec![0, 4, 8, 9]),
            (10, 1, (0..10).collect()),
            (10, 20, vec![0, 9]),
            (10, 0, (0..10).collect()),
            (1, 5, vec![0]),
            (2, 5, vec![0, 1]),
            (0, 5, vec![]),
        ] {
            let mut d = Decimate::new(Log::new(), every);
            numbered(&mut d, n);
            let log = d.into_inner();
            let t: Vec<usize> = log.series().time_s().iter().map(|t| *t as usize).collect();
            assert_eq!(t, want, "{n} rows, every {every}");
            let neg: Vec<f64> = want.iter().map(|i| -(*i as f64)).collect();
            assert_eq!(log.extra("neg"), Some(neg.as_slice()));
            assert_eq!(
                decimated_rows(n, every),
                want.len(),
                "{n} rows, every {every}"
            );
        }
    }

    #[test]
    fn a_run_that_does_not_finish_keeps_no_held_row() {
        let mut d = Decimate::new(Log::new(), 4);
        d.start(&[], 6).unwrap();
        for i in 0..6 {
            let r = Record {
                time_s: i as f64,
                ..Record::default()
            };
            d.push(&r, &[]).unwrap();
        }
        assert_eq!(d.inner().series().time_s(), &[0.0, 4.0]);
    }

    #[test]
    fn progress_is_reported_every_stride_and_after_the_last_row() {
        let calls = std::cell::RefCell::new(Vec::new());
        let n = 2 * PROGRESS_STRIDE + 5;
        let mut p = Progress::new(Log::new(), |k, n| calls.borrow_mut().push((k, n)));
        numbered(&mut p, n);
        assert_eq!(p.into_inner().len(), n);
        assert_eq!(
            calls.into_inner(),
            vec![(PROGRESS_STRIDE, n), (2 * PROGRESS_STRIDE, n), (n, n)]
        );
    }

    #[test]
    fn tee_hands_every_row_to_both() {
        let (mut a, mut b) = (Log::new(), Log::new());
        numbered(&mut Tee(&mut a, Decimate::new(&mut b, 2)), 5);
        assert_eq!(a.len(), 5);
        assert_eq!(b.series().time_s(), &[0.0, 2.0, 4.0]);
    }

    #[test]
    fn a_huge_row_hint_reserves_a_bounded_amount() {
        // Reserving the hint itself would abort ("capacity overflow") or take gigabytes.
        assert_eq!(reserve_rows(usize::MAX), RESERVE_ROWS_MAX);
        assert_eq!(reserve_rows(601), 601);
        let mut l = Log::new();
        l.start(&["a", "b"], usize::MAX).unwrap();
        l.push(&Record::default(), &[1.0, 2.0]).unwrap();
        assert_eq!(l.len(), 1);
        let mut d = Decimate::new(Log::new(), 3);
        d.start(&[], usize::MAX).unwrap();
        d.push(&Record::default(), &[]).unwrap();
        d.finish().unwrap();
        assert_eq!(d.into_inner().len(), 1);
    }

    #[test]
    fn the_size_estimate_is_the_header_plus_a_figure_per_value() {
        let mut header = Vec::new();
        csv_header(&mut header, &["a", "b"]);
        assert_eq!(csv_size_estimate(0, &["a", "b"]), header.len() as u64);
        let per_row = (N_COLUMNS as u64 - 3 + 2) * CSV_BYTES_PER_VALUE + 3 * CSV_BYTES_PER_FLAG;
        assert_eq!(
            csv_size_estimate(1000, &["a", "b"]),
            1000 * per_row + header.len() as u64
        );
        assert_eq!(csv_size_estimate(usize::MAX, &[]), u64::MAX);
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
