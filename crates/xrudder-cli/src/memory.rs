//! The memory check before work that keeps rows in memory: `compare` keeps each run's log
//! (one row in `--log-every`) for its figures, and the metrics keep five full-rate series
//! (time, heading and depth with their commands) per run being computed. Refused (exit 1)
//! when the estimate exceeds half the machine's physical memory, before anything is designed
//! or written; `simulate` streams and needs no check.

use crate::disk::human;

/// Bytes per row the metrics keep for each run being computed.
pub const METRICS_BYTES_PER_ROW: u64 = xrudder::evaluate::metrics::METRICS_SINK_BYTES_PER_ROW;

/// The machine's physical memory, bytes; `None` when it cannot be told.
#[cfg(unix)]
pub fn physical_bytes() -> Option<u64> {
    // SAFETY: sysconf only reads configuration values.
    let (pages, size) = unsafe {
        (
            libc::sysconf(libc::_SC_PHYS_PAGES),
            libc::sysconf(libc::_SC_PAGESIZE),
        )
    };
    let pages = u64::try_from(pages).ok()?;
    let size = u64::try_from(size).ok()?;
    Some(pages.saturating_mul(size))
}

/// The machine's physical memory, bytes; `None` when it cannot be told.
#[cfg(not(unix))]
pub fn physical_bytes() -> Option<u64> {
    None
}

/// `Err(message)` when `needed` bytes exceed half of `physical` (`None`: never refused).
/// `what` says what would be kept; `fix` what to do about it.
pub fn check(needed: u64, physical: Option<u64>, what: &str, fix: &str) -> Result<(), String> {
    match physical {
        Some(p) if needed > p / 2 => Err(format!(
            "{what} would keep about {} in memory, more than half of the {} of this machine; {fix}",
            human(needed),
            human(p)
        )),
        _ => Ok(()),
    }
}

/// The memory `compare` keeps: every run's log of `kept` rows of `widths[i]` columns, and
/// the metrics' series of `rows` rows of one run at a time.
pub fn compare_bytes(rows: usize, kept: usize, widths: &[usize]) -> u64 {
    let logs = widths.iter().fold(0u64, |sum, w| {
        sum.saturating_add((kept as u64).saturating_mul(*w as u64).saturating_mul(8))
    });
    logs.saturating_add((rows as u64).saturating_mul(METRICS_BYTES_PER_ROW))
}

/// The memory `montecarlo` keeps: the metrics' series of `rows` rows on each of `threads`.
pub fn montecarlo_bytes(rows: usize, threads: usize) -> u64 {
    (rows as u64)
        .saturating_mul(METRICS_BYTES_PER_ROW)
        .saturating_mul(threads as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_and_the_half_of_physical_memory_rule() {
        assert_eq!(compare_bytes(10, 5, &[46, 57]), 5 * (46 + 57) * 8 + 10 * 40);
        assert_eq!(compare_bytes(usize::MAX, usize::MAX, &[46]), u64::MAX);
        assert_eq!(montecarlo_bytes(1000, 4), 4 * 1000 * 40);
        assert_eq!(check(100, Some(200), "w", "f"), Ok(()));
        assert_eq!(check(u64::MAX, None, "w", "f"), Ok(()));
        assert_eq!(
            check(101, Some(200), "compare: the runs", "use --log-every N"),
            Err(
                "compare: the runs would keep about 101 B in memory, more than half of the \
                 200 B of this machine; use --log-every N"
                    .to_string()
            )
        );
        #[cfg(target_os = "linux")]
        assert!(physical_bytes().is_some_and(|p| p > 1 << 20));
    }
}
