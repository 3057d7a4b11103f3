//! Flying a campaign's units of work (cells, or search units) on scoped threads, the rows
//! streamed in unit order into a partial directory that survives a kill as resumable state.
//!
//! `DIR/.campaign-partial/` holds `manifest.json` (the slice being flown), `runs.csv` (the
//! header, then the rows of the units done, in unit order) and `done.txt` (one line per unit
//! done: units done so far and the length of `runs.csv` after it). Units finish in any order;
//! a small reorder buffer holds those that finished before an earlier one, so memory does not
//! grow with the number of runs. `--resume` truncates `runs.csv` to the last `done.txt` entry
//! and continues from there; the rows of a run do not depend on when or where it flew.

use std::collections::BTreeMap;
use std::io::{BufRead as _, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use super::plan::{Bound, Campaign, Target, EXTRA_METRICS};
use super::results::{Manifest, Row};
use crate::error::{Error, Result};
use crate::evaluate::faultgrid::FigureSink;
use crate::evaluate::metrics::MetricsSink;
use crate::sim::controllers::{run_design_into, ControllerDesigns};
use crate::sim::log::Tee;
use crate::sim::scenario::Scenario;

/// Most shards a campaign may be cut into (`--shard K/N`, N ≤ this).
pub const MAX_SHARDS: u64 = 1_000_000;

/// The partial directory's name inside the output directory.
pub const PARTIAL_DIR: &str = ".campaign-partial";

/// How to fly a campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// Worker threads (at least 1).
    pub threads: usize,
    /// `--shard K/N` as (K, N), 1 ≤ K ≤ N.
    pub shard: Option<(u64, u64)>,
    /// `--limit N`: only the runs with an index below N.
    pub limit: Option<u64>,
    /// Continue an interrupted run from its partial directory.
    pub resume: bool,
    /// Start over even if the directory holds a finished or an unfinished run.
    pub force: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            threads: 1,
            shard: None,
            limit: None,
            resume: false,
            force: false,
        }
    }
}

/// How a call of [`run`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Every unit of the slice is done: the rows are in `rows` (header first), to be
    /// committed with [`commit`].
    Flown {
        /// The slice's manifest.
        manifest: Box<Manifest>,
        /// `runs.csv` in the partial directory.
        rows: PathBuf,
        /// Runs flown by this call (not those resumed).
        flown: u64,
        /// Runs resumed from an interrupted call.
        resumed: u64,
        /// Wall-clock time of this call's runs, s.
        wall_s: f64,
    },
    /// The directory already holds this slice, finished (rerun with `force`).
    AlreadyFinished,
}

/// The units of the slice: unit u belongs to shard ((u mod N) + 1), and with a limit only
/// units whose first run is below it.
pub fn slice_units(
    units: u64,
    runs_per_unit: u64,
    shard: Option<(u64, u64)>,
    limit: Option<u64>,
) -> Vec<u64> {
    let (k, n) = shard.unwrap_or((1, 1));
    (0..units)
        .filter(|u| u % n == k - 1)
        .filter(|u| limit.is_none_or(|l| u.saturating_mul(runs_per_unit) < l))
        .collect()
}

/// What one flight gave.
pub(crate) struct Flight {
    pub(crate) metrics: Vec<f64>,
    pub(crate) lost_control: bool,
    pub(crate) tracking_degraded: bool,
    pub(crate) first_violation: Option<(f64, &'static str)>,
    /// (category, reason) when it did not fly to its end.
    pub(crate) failure: Option<(&'static str, String)>,
}

impl Flight {
    /// Put the flight's figures and any failure into `row`.
    pub(crate) fn record(self, row: &mut Row) {
        row.metrics = self.metrics;
        row.lost_control = self.lost_control;
        row.tracking_degraded = self.tracking_degraded;
        row.first_violation = self.first_violation;
        if let Some((cat, why)) = self.failure {
            row.failed.push(cat.into());
            row.reason = why;
        }
    }
}

fn nan_metrics() -> Vec<f64> {
    vec![f64::NAN; super::plan::metric_names().count()]
}

/// Fly `scn` with controller `kind` of `designs` and measure it (`settle_s` for the settled
/// maxima).
pub(crate) fn fly(
    scn: &Scenario,
    designs: &ControllerDesigns,
    kind: crate::sim::controllers::ControllerKind,
    settle_s: f64,
) -> Flight {
    let design = match designs.get(kind) {
        Ok(d) => d,
        Err(why) => {
            return Flight {
                metrics: nan_metrics(),
                lost_control: false,
                tracking_degraded: false,
                first_violation: None,
                failure: Some(("design-refused", format!("design refused: {why}"))),
            }
        }
    };
    let fault = scn.faults.first().map(|f| f.time_s);
    let from = fault.unwrap_or(0.0);
    let settle_from =
        fault.unwrap_or_else(|| scn.commands.last().map_or(0.0, |c| c.time_s)) + settle_s;
    let mut sinks = Tee(
        MetricsSink::new(fault),
        FigureSink::window(from, settle_from),
    );
    let r = run_design_into(scn, design, &mut sinks);
    let Tee(ms, fs) = sinks;
    match r {
        Err(e) => Flight {
            metrics: nan_metrics(),
            lost_control: false,
            tracking_degraded: false,
            first_violation: None,
            failure: Some(("cannot-run", format!("cannot run: {e}"))),
        },
        Ok(summary) => {
            let mut metrics: Vec<f64> = ms.metrics().values().to_vec();
            metrics.extend(fs.values());
            debug_assert_eq!(metrics.len(), super::plan::metric_names().count());
            let _ = EXTRA_METRICS;
            let failed = summary.status.failed();
            Flight {
                metrics: if failed { nan_metrics() } else { metrics },
                lost_control: summary.lost_control,
                tracking_degraded: summary.tracking_degraded,
                first_violation: summary
                    .envelope_violations
                    .first()
                    .map(|e| (e.time_s, e.reason)),
                failure: failed.then(|| ("diverged", summary.status.to_string())),
            }
        }
    }
}

/// Judge a flown row by the campaign's success rules and criteria (paired criteria against
/// `twins`, the rows of the same cell by allocator index).
pub(crate) fn judge(camp: &Campaign, row: &mut Row, levels: &[usize], twins: &[Row]) {
    if !row.failed.is_empty() {
        return;
    }
    if row.lost_control && camp.fail_on_lost_control {
        row.failed.push("lost_control".into());
    }
    if row.tracking_degraded && camp.fail_on_tracking_degraded {
        row.failed.push("tracking_degraded".into());
    }
    let kind = camp.controllers[row.controller];
    let alloc = camp.allocators[row.allocator];
    for c in &camp.criteria {
        if !c.applies(row.base, kind, alloc, levels) {
            continue;
        }
        let v = row.metrics[c.metric];
        let ok = match c.bound {
            Bound::Max(m) => v <= m,
            Bound::Min(m) => v >= m,
            Bound::Paired {
                relative_to,
                margin,
                floor,
            } => {
                let twin = camp
                    .allocators
                    .iter()
                    .position(|a| *a == Some(relative_to))
                    .and_then(|i| twins.get(i))
                    .map_or(f64::NAN, |t| t.metrics[c.metric]);
                // Not applied when the twin's value is undefined.
                !twin.is_finite() || v <= twin * (1.0 + margin) + floor
            }
        };
        if !ok {
            row.failed.push(c.name.clone());
        }
    }
}

/// The rows of cell `cell` (one per allocator).
pub fn run_cell(camp: &Campaign, designs: &[ControllerDesigns], cell: u64) -> Vec<Row> {
    let ri = camp.cell_index(cell);
    let sample = camp.sample(ri.sample);
    let kind = camp.controllers[ri.controller];
    let base = &camp.bases[ri.base];
    let level_names: Vec<String> = camp
        .level_factors()
        .iter()
        .zip(&sample.levels)
        .map(|((_, lv), l)| lv[*l].name.clone())
        .collect();
    let na = camp.allocators.len() as u64;
    let mut rows: Vec<Row> = (0..camp.allocators.len())
        .map(|a| Row {
            index: cell * na + a as u64,
            base: ri.base,
            sample: ri.sample,
            seed: base.scenario.seed.wrapping_add(ri.seed),
            controller: ri.controller,
            allocator: a,
            values: sample.values.clone(),
            levels: level_names.clone(),
            metrics: nan_metrics(),
            lost_control: false,
            tracking_degraded: false,
            first_violation: None,
            failed: Vec::new(),
            reason: String::new(),
        })
        .collect();
    match camp.scenario(ri.base, &sample, ri.seed) {
        Err(why) => {
            for r in &mut rows {
                r.failed.push("invalid-sample".into());
                r.reason = format!("invalid sample: {why}");
            }
        }
        Ok(scn) => {
            let vehicle_perturbed = camp
                .columns()
                .iter()
                .any(|c| c.targets.iter().any(|t| matches!(t, Target::Vehicle(_))));
            let own;
            let d = if camp.redesign && vehicle_perturbed {
                own = ControllerDesigns::new(&scn, &[kind]);
                &own
            } else {
                &designs[ri.base]
            };
            for r in &mut rows {
                let mut s = scn.clone();
                if let Some(m) = camp.allocators[r.allocator] {
                    s.allocation.method = m;
                }
                fly(&s, d, kind, camp.settle_s).record(r);
            }
        }
    }
    let twins = rows.clone();
    for r in &mut rows {
        judge(camp, r, &sample.levels, &twins);
    }
    rows
}

/// The nominal designs of every base scenario.
pub fn nominal_designs(camp: &Campaign) -> Vec<ControllerDesigns> {
    camp.bases
        .iter()
        .map(|b| ControllerDesigns::new(&b.scenario, &camp.controllers))
        .collect()
}

fn io_err(file: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |error| Error::Output {
        file: file.to_path_buf(),
        error,
    }
}

/// The partial state of a slice: where its rows and its progress are.
struct Partial {
    dir: PathBuf,
    rows: PathBuf,
    done: PathBuf,
}

impl Partial {
    fn at(out: &Path) -> Self {
        let dir = out.join(PARTIAL_DIR);
        Partial {
            rows: dir.join("runs.csv"),
            done: dir.join("done.txt"),
            dir,
        }
    }

    /// Start afresh: the manifest, the header, `done.txt` at 0 units.
    fn create(&self, m: &Manifest) -> Result<()> {
        if self.dir.exists() {
            std::fs::remove_dir_all(&self.dir).map_err(io_err(&self.dir))?;
        }
        std::fs::create_dir_all(&self.dir).map_err(io_err(&self.dir))?;
        std::fs::write(self.dir.join("manifest.json"), m.json())
            .map_err(io_err(&self.dir.join("manifest.json")))?;
        let header = m.header();
        std::fs::write(&self.rows, &header).map_err(io_err(&self.rows))?;
        std::fs::write(&self.done, format!("0 {}\n", header.len())).map_err(io_err(&self.done))?;
        Ok(())
    }

    /// The units done and the rows' length after them (the last complete `done.txt` line).
    fn progress(&self) -> Result<(usize, u64)> {
        let f = std::fs::File::open(&self.done).map_err(|e| {
            Error::Numerical(format!(
                "{}: the partial run's progress file cannot be read ({e}): start over with --force",
                self.done.display()
            ))
        })?;
        let mut last = None;
        let mut text = String::new();
        let mut r = std::io::BufReader::new(f);
        loop {
            text.clear();
            let n = r.read_line(&mut text).map_err(io_err(&self.done))?;
            if n == 0 || !text.ends_with('\n') {
                break;
            }
            let mut it = text.split_whitespace();
            let (Some(a), Some(b)) = (it.next(), it.next()) else {
                break;
            };
            match (a.parse::<usize>(), b.parse::<u64>()) {
                (Ok(a), Ok(b)) => last = Some((a, b)),
                _ => break,
            }
        }
        last.ok_or_else(|| {
            Error::Numerical(format!(
                "{}: the partial run's progress file is empty or damaged: start over with --force",
                self.done.display()
            ))
        })
    }
}

/// Fly the slice `opts` asks of `camp` into `out`'s partial directory, calling
/// `progress(runs done, runs of the slice)` as units finish. `work(unit)` gives a unit's
/// rows ([`run_cell`] for a sampled campaign); `runs_per_unit` sizes the progress.
///
/// # Errors
///
/// The output directory holds another campaign's partial run, an unfinished run without
/// `resume` or `force`, a `resume` without a partial run, or a write fails.
pub fn run(
    camp: &Campaign,
    out: &Path,
    opts: &Options,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Outcome> {
    let designs = nominal_designs(camp);
    match &camp.search {
        None => {
            let units = camp.cells();
            let per = camp.allocators.len() as u64;
            run_units(
                camp,
                out,
                opts,
                units,
                per,
                &|u| run_cell(camp, &designs, u),
                progress,
            )
        }
        Some(_) => {
            let units = super::search::units(camp);
            let per = super::search::max_runs_per_unit(camp);
            run_units(
                camp,
                out,
                opts,
                units,
                per,
                &|u| super::search::run_unit(camp, &designs, u),
                progress,
            )
        }
    }
}

fn run_units(
    camp: &Campaign,
    out: &Path,
    opts: &Options,
    units: u64,
    runs_per_unit: u64,
    work: &(dyn Fn(u64) -> Vec<Row> + Sync),
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Outcome> {
    if let Some((k, n)) = opts.shard {
        if !(1..=n).contains(&k) || n > MAX_SHARDS {
            return Err(Error::Numerical(format!(
                "--shard {k}/{n}: K must be within 1 to N, N at most {MAX_SHARDS}"
            )));
        }
    }
    let shard = opts.shard.map(|(k, n)| [k, n]);
    let manifest = Manifest::new(camp, shard, opts.limit, units);
    let part = Partial::at(out);
    let finished = out.join("manifest.json");
    if !opts.force && !part.dir.exists() && finished.is_file() {
        if let Ok(m) = Manifest::read(&finished) {
            if m == manifest {
                return Ok(Outcome::AlreadyFinished);
            }
        }
    }
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let mine = slice_units(units, runs_per_unit, opts.shard, opts.limit);
    let (start, resumed) = if part.dir.exists() && !opts.force {
        if !opts.resume {
            return Err(Error::Numerical(format!(
                "{} holds an unfinished campaign run: continue it with --resume, or start over with --force",
                out.display()
            )));
        }
        let pm = Manifest::read(&part.dir.join("manifest.json"))?;
        if pm != manifest {
            return Err(Error::Numerical(format!(
                "{}: the unfinished run is of another campaign or slice (campaign `{}`, shard {:?}, limit {:?}; asked: `{}`, shard {:?}, limit {:?}, or a changed file): start over with --force",
                out.display(), pm.campaign, pm.shard, pm.limit, manifest.campaign, manifest.shard, manifest.limit
            )));
        }
        let (done, len) = part.progress()?;
        let have = std::fs::metadata(&part.rows)
            .map_err(io_err(&part.rows))?
            .len();
        if have < len {
            return Err(Error::Numerical(format!(
                "{}: the partial rows are shorter ({have} bytes) than its progress file says ({len} bytes), as after a crash of the machine: start over with --force",
                part.rows.display()
            )));
        }
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(&part.rows)
            .map_err(io_err(&part.rows))?;
        f.set_len(len).map_err(io_err(&part.rows))?;
        let resumed =
            std::io::BufReader::new(std::fs::File::open(&part.rows).map_err(io_err(&part.rows))?)
                .lines()
                .count()
                .saturating_sub(1) as u64;
        (done.min(mine.len()), resumed)
    } else {
        if opts.resume && !part.dir.exists() {
            return Err(Error::Numerical(format!(
                "--resume: {} holds no unfinished campaign run",
                out.display()
            )));
        }
        part.create(&manifest)?;
        (0, 0)
    };
    let total = mine.len() as u64 * runs_per_unit;
    let limit = opts.limit;
    let t0 = std::time::Instant::now();
    let append = |p: &Path| {
        std::fs::OpenOptions::new()
            .append(true)
            .open(p)
            .map_err(io_err(p))
    };
    let mut rows_out = std::io::BufWriter::new(append(&part.rows)?);
    let mut done_out = append(&part.done)?;
    let mut len = std::fs::metadata(&part.rows)
        .map_err(io_err(&part.rows))?
        .len();
    let mut flown = 0u64;
    let mut done_units = start;
    let m = &manifest;
    ordered(
        mine.len(),
        start,
        opts.threads,
        &|p| {
            let mut rows = work(mine[p]);
            if let Some(l) = limit {
                rows.retain(|r| r.index < l);
            }
            rows
        },
        &mut |_, rows: Vec<Row>| {
            let err = io_err(&part.rows);
            for r in &rows {
                let line = r.csv(m);
                len += line.len() as u64;
                rows_out.write_all(line.as_bytes()).map_err(&err)?;
            }
            rows_out.flush().map_err(&err)?;
            done_units += 1;
            done_out
                .write_all(format!("{done_units} {len}\n").as_bytes())
                .map_err(io_err(&part.done))?;
            flown += rows.len() as u64;
            progress((done_units as u64 * runs_per_unit).min(total), total);
            Ok(())
        },
    )?;
    rows_out
        .into_inner()
        .map_err(|e| Error::Output {
            file: part.rows.clone(),
            error: e.into_error(),
        })?
        .sync_all()
        .map_err(io_err(&part.rows))?;
    Ok(Outcome::Flown {
        manifest: Box::new(manifest),
        rows: part.rows.clone(),
        flown,
        resumed,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// Compute `work(p)` for positions `start..n` on `threads` scoped threads (at least 1, at
/// most 256 and one per position) and hand each result to `sink` in position order, from
/// whichever thread completes the next one; results that are ready early wait in a reorder
/// buffer (at most about one per thread). The first error of `sink` stops the workers at
/// their next position and is returned.
///
/// # Errors
///
/// `sink`'s first error, a worker thread that could not start or panicked.
pub fn ordered<T: Send>(
    n: usize,
    start: usize,
    threads: usize,
    work: &(dyn Fn(usize) -> T + Sync),
    sink: &mut (dyn FnMut(usize, T) -> Result<()> + Send),
) -> Result<()> {
    struct Order<'a, T> {
        next: usize,
        pending: BTreeMap<usize, T>,
        sink: &'a mut (dyn FnMut(usize, T) -> Result<()> + Send),
        error: Option<Error>,
    }
    let order = Mutex::new(Order {
        next: start,
        pending: BTreeMap::new(),
        sink,
        error: None,
    });
    let next = AtomicUsize::new(start);
    let stop = AtomicBool::new(false);
    let threads = threads.clamp(1, 256).min(n.saturating_sub(start).max(1));
    let spawned = std::thread::scope(|s| -> std::io::Result<()> {
        for _ in 0..threads {
            let r = std::thread::Builder::new().spawn_scoped(s, || loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let p = next.fetch_add(1, Ordering::Relaxed);
                if p >= n {
                    break;
                }
                let value = work(p);
                let Ok(mut o) = order.lock() else {
                    stop.store(true, Ordering::Relaxed);
                    break;
                };
                o.pending.insert(p, value);
                loop {
                    let k = o.next;
                    let Some(v) = o.pending.remove(&k) else {
                        break;
                    };
                    if let Err(e) = (o.sink)(k, v) {
                        o.error.get_or_insert(e);
                        stop.store(true, Ordering::Relaxed);
                        break;
                    }
                    o.next += 1;
                }
            });
            if let Err(e) = r {
                stop.store(true, Ordering::Relaxed);
                return Err(e);
            }
        }
        Ok(())
    });
    spawned.map_err(|e| Error::Numerical(format!("cannot start a worker thread: {e}")))?;
    let o = order
        .into_inner()
        .map_err(|_| Error::Numerical("a worker thread panicked".into()))?;
    if let Some(e) = o.error {
        return Err(e);
    }
    if o.next != n {
        return Err(Error::Numerical(format!(
            "{} of {n} units were done (a worker thread stopped)",
            o.next
        )));
    }
    Ok(())
}

/// Remove `out`'s partial directory (after its rows were committed).
///
/// # Errors
///
/// It cannot be removed.
pub fn remove_partial(out: &Path) -> Result<()> {
    let d = out.join(PARTIAL_DIR);
    if d.exists() {
        std::fs::remove_dir_all(&d).map_err(io_err(&d))?;
    }
    Ok(())
}

/// Put a flown slice in place in `out`: `runs.csv` (the partial rows), `summary.json`,
/// `manifest.json` and the `extra` files (the report's), all in one commit; then remove the
/// partial directory.
///
/// # Errors
///
/// A write or the commit fails (nothing of it is then in place; the partial run stays).
pub fn commit(
    out: &Path,
    producer: &crate::output::Producer,
    manifest: &Manifest,
    rows: &Path,
    summary: &super::results::Summary,
    extra: &[(String, Vec<u8>)],
) -> Result<crate::output::Committed> {
    let mut st = crate::output::Staging::begin(out)?;
    st.copy("runs.csv", rows)?;
    st.write("summary.json", summary.json().as_bytes())?;
    st.write("manifest.json", manifest.json().as_bytes())?;
    for (rel, bytes) in extra {
        st.write(rel, bytes)?;
    }
    let c = st.commit(producer)?;
    remove_partial(out)?;
    Ok(c)
}

/// Merge finished shard directories `dirs` into `out`'s partial directory: the manifests
/// must be of one campaign and slice it completely (shards 1 to N of one N, each once, or a
/// single unsharded directory); the rows are merged by index. Returns the merged manifest
/// (no shard) and its rows, to be committed with [`commit`].
///
/// # Errors
///
/// A directory is not a finished campaign slice, the manifests differ (another campaign, a
/// changed file, another version or limit), a shard is missing or given twice, or a row
/// does not parse.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(Manifest, PathBuf)> {
    if dirs.is_empty() {
        return Err(Error::Numerical(
            "campaign merge: no directories given".into(),
        ));
    }
    let mut ms = Vec::new();
    for d in dirs {
        if d.join(PARTIAL_DIR).exists() {
            return Err(Error::Numerical(format!(
                "campaign merge: {} holds an unfinished run (finish it with --resume)",
                d.display()
            )));
        }
        let m = Manifest::read(&d.join("manifest.json"))?;
        if let Some([k, n]) = m.shard {
            if !(1..=n).contains(&k) || n > MAX_SHARDS {
                return Err(Error::Numerical(format!(
                    "campaign merge: {}: shard {k}/{n} is not a slice (1 <= K <= N <= {MAX_SHARDS})",
                    d.display()
                )));
            }
        }
        ms.push(m);
    }
    let first = &ms[0];
    for (d, m) in dirs.iter().zip(&ms).skip(1) {
        if !first.same_campaign(m) {
            return Err(Error::Numerical(format!(
                "campaign merge: {} is not a shard of the same campaign as {} (campaign `{}` hash {} limit {:?} xrudder {}; against `{}` hash {} limit {:?} xrudder {})",
                d.display(), dirs[0].display(), m.campaign, m.hash, m.limit, m.xrudder, first.campaign, first.hash, first.limit, first.xrudder
            )));
        }
    }
    match first.shard {
        None if ms.len() == 1 => {}
        None => {
            return Err(Error::Numerical(format!(
                "campaign merge: {} is a whole campaign, not a shard: merge shards only",
                dirs[0].display()
            )))
        }
        Some([_, n]) => {
            let mut seen = vec![false; n as usize];
            for (d, m) in dirs.iter().zip(&ms) {
                let Some([k, nn]) = m.shard else {
                    return Err(Error::Numerical(format!(
                        "campaign merge: {} is a whole campaign, not a shard",
                        d.display()
                    )));
                };
                if nn != n {
                    return Err(Error::Numerical(format!(
                        "campaign merge: {} is shard {k}/{nn}, the others are of {n}",
                        d.display()
                    )));
                }
                if std::mem::replace(&mut seen[(k - 1) as usize], true) {
                    return Err(Error::Numerical(format!(
                        "campaign merge: shard {k}/{n} is given twice ({})",
                        d.display()
                    )));
                }
            }
            if let Some(k) = seen.iter().position(|s| !s) {
                return Err(Error::Numerical(format!(
                    "campaign merge: shard {}/{n} is missing",
                    k + 1
                )));
            }
        }
    }
    let mut merged = first.clone();
    merged.shard = None;
    let part = Partial::at(out);
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    part.create(&merged)?;
    let header = merged.header();
    // A k-way merge by index of the shards' rows (each in index order).
    let mut readers = Vec::new();
    for d in dirs {
        let p = d.join("runs.csv");
        let f = std::fs::File::open(&p).map_err(io_err(&p))?;
        let mut lines = std::io::BufReader::new(f).lines();
        match lines.next() {
            Some(Ok(h)) if format!("{h}\n") == header => {}
            _ => {
                return Err(Error::Numerical(format!(
                    "campaign merge: {}: the header is not the campaign's",
                    p.display()
                )))
            }
        }
        readers.push((p, lines));
    }
    let index_of = |p: &Path, line: &str| -> Result<u64> {
        line.split(',')
            .next()
            .and_then(|s| s.parse::<u64>().ok())
            .ok_or_else(|| {
                Error::Numerical(format!(
                    "campaign merge: {}: a row without an index",
                    p.display()
                ))
            })
    };
    let mut heads: Vec<Option<(u64, String)>> = Vec::new();
    for (p, it) in &mut readers {
        heads.push(match it.next() {
            Some(l) => {
                let l = l.map_err(io_err(p))?;
                Some((index_of(p, &l)?, l))
            }
            None => None,
        });
    }
    let out_rows = std::fs::OpenOptions::new()
        .append(true)
        .open(&part.rows)
        .map_err(io_err(&part.rows))?;
    let mut w = std::io::BufWriter::new(out_rows);
    let mut last: Option<u64> = None;
    while let Some(k) = heads
        .iter()
        .enumerate()
        .filter_map(|(k, h)| h.as_ref().map(|(i, _)| (*i, k)))
        .min()
        .map(|(_, k)| k)
    {
        let Some((i, line)) = heads[k].take() else {
            break;
        };
        if last.is_some_and(|l| l >= i) {
            return Err(Error::Numerical(format!(
                "campaign merge: run {i} appears twice or out of order ({})",
                readers[k].0.display()
            )));
        }
        last = Some(i);
        w.write_all(line.as_bytes())
            .and_then(|()| w.write_all(b"\n"))
            .map_err(io_err(&part.rows))?;
        let (p, it) = &mut readers[k];
        heads[k] = match it.next() {
            Some(l) => {
                let l = l.map_err(io_err(p))?;
                Some((index_of(p, &l)?, l))
            }
            None => None,
        };
    }
    w.flush().map_err(io_err(&part.rows))?;
    Ok((merged, part.rows.clone()))
}
