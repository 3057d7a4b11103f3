//! Long runs: the `--log-every` and `--quiet` options, and the checks made before the work
//! starts (expected output size against the free disk space, rows kept in memory against the
//! physical memory), so that a run which cannot finish is refused at once.

use std::path::Path;

use anyhow::Result;
use xrudder::evaluate::compare::RunSpec;
use xrudder::sim::controllers::{extra_columns, ControllerKind};
use xrudder::sim::log::{csv_size_estimate, decimated_rows};
use xrudder::sim::record::N_COLUMNS;
use xrudder::sim::scenario::Scenario;

use crate::{disk, memory, usage};

/// Most rows `--log-every` may skip between two kept rows.
pub const LOG_EVERY_MAX: usize = 1_000_000;

/// The long-run options of `simulate` and `compare`.
#[derive(Debug, Clone, Copy)]
pub struct Long {
    /// `--log-every`, within 1 to [`LOG_EVERY_MAX`].
    pub log_every: usize,
    /// `--quiet`.
    pub quiet: bool,
}

impl Long {
    /// The options from the flags: `--log-every N` out of range is a usage error (exit 2).
    pub fn new(log_every: usize, quiet: bool) -> Result<Long> {
        usage((1..=LOG_EVERY_MAX).contains(&log_every), || {
            format!("--log-every must be within [1, {LOG_EVERY_MAX}], got {log_every}")
        })?;
        Ok(Long { log_every, quiet })
    }
}

/// Rows of one run of `scn`.
fn rows(scn: &Scenario) -> usize {
    scn.timing.periods().saturating_add(1)
}

/// The plant (RK4) steps of `runs` runs of `scn`: the size of the work, for progress.
pub fn plant_steps(scn: &Scenario, runs: usize) -> u64 {
    let per_run =
        (scn.timing.periods() as u64).saturating_mul(scn.timing.plant_steps_per_period() as u64);
    per_run.saturating_mul(runs as u64)
}

/// The size check before writing `csvs` (the extra column names of each) of `rows` rows
/// each, one kept in `log_every`, into `out`: a notice on stderr when large (not with
/// `--quiet`), an error (exit 1, naming `out`) when larger than the free space.
fn check_output_size(
    command: &str,
    out: &Path,
    rows: usize,
    csvs: &[Vec<String>],
    long: Long,
) -> Result<()> {
    let kept = decimated_rows(rows, long.log_every);
    let expected = csvs.iter().fold(0u64, |sum, extra| {
        let names: Vec<&str> = extra.iter().map(String::as_str).collect();
        sum.saturating_add(csv_size_estimate(kept, &names))
    });
    match disk::check(command, out, expected, disk::free_bytes(out)) {
        Err(e) => Err(anyhow::anyhow!(e)),
        Ok(Some(notice)) if !long.quiet => {
            eprintln!("{notice}");
            Ok(())
        }
        Ok(_) => Ok(()),
    }
}

/// Before `simulate`: the CSV's size (it streams, so memory needs no check).
pub fn check_simulate(scn: &Scenario, kind: ControllerKind, out: &Path, long: Long) -> Result<()> {
    check_output_size("simulate", out, rows(scn), &[extra_columns(kind)], long)
}

/// Before `compare`: the logs it keeps for the figures and the metrics' series in memory,
/// then the CSVs' size.
pub fn check_compare(scn: &Scenario, specs: &[RunSpec], out: &Path, long: Long) -> Result<()> {
    let rows = rows(scn);
    let extras: Vec<Vec<String>> = specs.iter().map(|s| extra_columns(s.kind)).collect();
    let widths: Vec<usize> = extras.iter().map(|e| N_COLUMNS + e.len()).collect();
    let kept = decimated_rows(rows, long.log_every);
    memory::check(
        memory::compare_bytes(rows, kept, &widths),
        memory::physical_bytes(),
        &format!("compare: the {} runs of {rows} rows", specs.len()),
        "keep fewer rows with --log-every N or shorten duration_s (the metrics keep 40 bytes \
         of every row, whatever N)",
    )
    .map_err(|e| anyhow::anyhow!(e))?;
    check_output_size("compare", out, rows, &extras, long)
}

/// Before `montecarlo` on `threads` threads: the metrics' series in memory.
pub fn check_montecarlo(scn: &Scenario, threads: usize) -> Result<()> {
    let rows = rows(scn);
    memory::check(
        memory::montecarlo_bytes(rows, threads),
        memory::physical_bytes(),
        &format!("montecarlo: the metrics of {threads} runs of {rows} rows at a time"),
        "shorten duration_s or use fewer --threads",
    )
    .map_err(|e| anyhow::anyhow!(e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_every_bounds() {
        assert!(Long::new(0, false).is_err());
        assert!(Long::new(LOG_EVERY_MAX + 1, false).is_err());
        assert_eq!(
            Long::new(LOG_EVERY_MAX, true).unwrap().log_every,
            LOG_EVERY_MAX
        );
    }
}
