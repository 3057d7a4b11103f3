//! Progress of long work on stderr: an indicatif bar with the rate and an ETA when stderr is a
//! terminal, plain lines otherwise (`simulate: 1200/6001 rows, 20 %, ETA 12 s, 98.3 rows/s`),
//! nothing with `--quiet`.
//!
//! Progress is shown for work of at least [`MIN_WORK`] plant steps (about a second of an
//! optimised build), and only once it has run for [`DELAY_S`] seconds: short runs (the
//! shipped scenarios) print nothing extra, however slow the machine or the build (the tests
//! run unoptimised builds and compare stderr). Plain lines come at most every
//! [`INTERVAL_S`] seconds and only when the percentage moved. The environment variable
//! `XRUDDER_PROGRESS_S` sets the delay and the interval (seconds) and lifts the size rule
//! (`0` in the tests, which must see progress on small runs and must not depend on wall
//! time).

use std::io::{IsTerminal as _, Write as _};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Seconds of work before the first progress output.
pub const DELAY_S: f64 = 3.0;
/// Least seconds between two plain progress lines.
pub const INTERVAL_S: f64 = 5.0;
/// Least work, in plant (RK4) steps, for progress to be shown (lifted by
/// `XRUDDER_PROGRESS_S`).
pub const MIN_WORK: u64 = 2_000_000;

/// How the progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Quiet,
    Plain,
    Bar,
}

#[derive(Default)]
struct State {
    /// When the last plain line was printed (None before the first).
    last_line: Option<Instant>,
    /// The percentage of the last plain line.
    last_pct: Option<u64>,
    /// The bar, created when the delay has passed.
    bar: Option<ProgressBar>,
}

/// A progress reporter for one command's work: `update(done, total)` from any thread.
pub struct Reporter {
    label: &'static str,
    unit: &'static str,
    mode: Mode,
    start: Instant,
    delay: Duration,
    interval: Duration,
    state: Mutex<State>,
}

/// The delay, the interval and the least work: [`DELAY_S`], [`INTERVAL_S`] and
/// [`MIN_WORK`], or the first two from `XRUDDER_PROGRESS_S` and no least work.
fn timing() -> (Duration, Duration, u64) {
    let from_env = std::env::var("XRUDDER_PROGRESS_S")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v >= 0.0 && *v <= 1e6);
    match from_env {
        Some(s) => (Duration::from_secs_f64(s), Duration::from_secs_f64(s), 0),
        None => (
            Duration::from_secs_f64(DELAY_S),
            Duration::from_secs_f64(INTERVAL_S),
            MIN_WORK,
        ),
    }
}

/// How progress is shown: not at all when `quiet` or for less than `min_work` plant steps; a
/// bar on a terminal; plain lines otherwise.
fn mode(quiet: bool, plant_steps: u64, min_work: u64, terminal: bool) -> Mode {
    if quiet || plant_steps < min_work {
        Mode::Quiet
    } else if terminal {
        Mode::Bar
    } else {
        Mode::Plain
    }
}

/// A duration for people: `12 s`, `7 min`, `3.2 h`.
pub fn short_duration(s: f64) -> String {
    if !s.is_finite() {
        "?".to_string()
    } else if s < 120.0 {
        format!("{:.0} s", s.max(0.0))
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

impl Reporter {
    /// A reporter for `label` (the command) counting `unit`s (`rows`, `runs`) of work that
    /// takes `plant_steps` RK4 steps in all; quiet with `quiet` or for less than
    /// [`MIN_WORK`], a bar when stderr is a terminal, plain lines otherwise.
    pub fn new(label: &'static str, unit: &'static str, quiet: bool, plant_steps: u64) -> Self {
        let (delay, interval, min_work) = timing();
        let mode = mode(
            quiet,
            plant_steps,
            min_work,
            std::io::stderr().is_terminal(),
        );
        Reporter {
            label,
            unit,
            mode,
            start: Instant::now(),
            delay,
            interval,
            state: Mutex::new(State::default()),
        }
    }

    /// `done` of `total` units are done. Cheap when nothing is to be shown; callers from
    /// several threads never wait for each other (an update finding another in progress is
    /// skipped).
    pub fn update(&self, done: usize, total: usize) {
        if self.mode == Mode::Quiet || total == 0 {
            return;
        }
        let elapsed = self.start.elapsed();
        if elapsed < self.delay {
            return;
        }
        let done = done.min(total);
        // The last update waits for its turn; the others skip when another one is drawing.
        let st = if done == total {
            self.state.lock().ok()
        } else {
            self.state.try_lock().ok()
        };
        let Some(mut st) = st else {
            return;
        };
        match self.mode {
            Mode::Quiet => {}
            Mode::Bar => {
                let bar = st.bar.get_or_insert_with(|| {
                    // Started when the work started, at the work done so far: the ETA is
                    // the work's, not the bar's.
                    let bar = ProgressBar::with_draw_target(
                        Some(total as u64),
                        ProgressDrawTarget::stderr(),
                    )
                    .with_elapsed(elapsed)
                    .with_position(done as u64);
                    let template = format!(
                        "{{prefix}}: [{{bar:30}}] {{pos}}/{{len}} {} ({{percent}} %, {{per_sec}}, ETA {{eta}})",
                        self.unit
                    );
                    if let Ok(style) = ProgressStyle::with_template(&template) {
                        bar.set_style(style.progress_chars("=> "));
                    }
                    bar.set_prefix(self.label);
                    bar
                });
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            }
            Mode::Plain => {
                let pct = (done as u128 * 100 / total as u128) as u64;
                let due =
                    done == total || st.last_line.is_none_or(|t| t.elapsed() >= self.interval);
                let moved = st.last_pct.is_none_or(|p| p != pct);
                if !(due && moved) {
                    return;
                }
                let secs = elapsed.as_secs_f64();
                let tail = if done == total {
                    format!("done in {}", short_duration(secs))
                } else if done == 0 {
                    "ETA ?".to_string()
                } else {
                    let eta = secs * (total - done) as f64 / done as f64;
                    format!("ETA {}", short_duration(eta))
                };
                let rate = if secs > 0.0 {
                    format!(", {:.1} {}/s", done as f64 / secs, self.unit)
                } else {
                    String::new()
                };
                let line = format!(
                    "{}: {done}/{total} {}, {pct} %, {tail}{rate}\n",
                    self.label, self.unit
                );
                // Progress is best effort: a closed stderr must not end the command.
                let _ = std::io::stderr().write_all(line.as_bytes());
                st.last_line = Some(Instant::now());
                st.last_pct = Some(pct);
            }
        }
    }

    /// The work is over (done or failed): clear the bar, if one was shown.
    pub fn finish(&self) {
        if let Ok(mut st) = self.state.lock() {
            if let Some(bar) = st.bar.take() {
                bar.finish_and_clear();
            }
        }
    }
}

impl Drop for Reporter {
    fn drop(&mut self) {
        self.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::{mode, short_duration, Mode, MIN_WORK};

    #[test]
    fn small_work_and_quiet_show_nothing_a_terminal_gets_a_bar() {
        // The shipped scenarios: 6,000 (60 s) to 9,000 (90 s) plant steps per run; a
        // compare of three and a 20-seed Monte Carlo of the lake scenario stay below too.
        const { assert!(3 * 9_000 < MIN_WORK && 60 * 9_000 < MIN_WORK) };
        assert_eq!(mode(false, MIN_WORK - 1, MIN_WORK, false), Mode::Quiet);
        assert_eq!(mode(false, MIN_WORK, MIN_WORK, false), Mode::Plain);
        assert_eq!(mode(false, MIN_WORK, MIN_WORK, true), Mode::Bar);
        assert_eq!(mode(true, u64::MAX, MIN_WORK, true), Mode::Quiet);
        assert_eq!(mode(false, 0, 0, false), Mode::Plain);
    }

    #[test]
    fn durations_for_people() {
        assert_eq!(short_duration(0.4), "0 s");
        assert_eq!(short_duration(12.3), "12 s");
        assert_eq!(short_duration(119.0), "119 s");
        assert_eq!(short_duration(600.0), "10 min");
        assert_eq!(short_duration(9000.0), "2.5 h");
        assert_eq!(short_duration(f64::NAN), "?");
        assert_eq!(short_duration(-3.0), "0 s");
    }
}
