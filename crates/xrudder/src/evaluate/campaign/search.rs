//! Envelope search (a campaign with `[search]`): per base scenario × controller × allocator
//! and side of the nominal, the largest perturbation of the one factor that still succeeds,
//! by bisection. A unit of work (the shard unit) is one side of one scenario × controller ×
//! allocator: the nominal value, then the end of the range, then `steps` bisections between
//! the farthest success and the nearest failure; a point succeeds when every one of its
//! `seeds` runs does. The envelope is read back from the rows ([`envelope`]), so a merge of
//! shards gives the same figures.

use serde::Serialize;

use super::plan::{Campaign, Factor, Sample};
use super::results::{Manifest, ParsedRow, Row};
use crate::sim::controllers::ControllerDesigns;

/// Units of a search campaign: scenarios × controllers × allocators × 2 sides.
pub fn units(camp: &Campaign) -> u64 {
    (camp.bases.len() * camp.controllers.len() * camp.allocators.len() * 2) as u64
}

/// Most runs a unit makes: (nominal + end + steps) × seeds.
pub fn max_runs_per_unit(camp: &Campaign) -> u64 {
    camp.search
        .map_or(0, |s| (u64::from(s.steps) + 2) * s.seeds)
}

/// The rows of search unit `u`.
pub fn run_unit(camp: &Campaign, designs: &[ControllerDesigns], u: u64) -> Vec<Row> {
    let Some(s) = camp.search else {
        return Vec::new();
    };
    let side = (u % 2) as usize;
    let rest = u / 2;
    let na = camp.allocators.len() as u64;
    let allocator = (rest % na) as usize;
    let rest = rest / na;
    let nc = camp.controllers.len() as u64;
    let controller = (rest % nc) as usize;
    let base = (rest / nc) as usize;
    let kind = camp.controllers[controller];
    // The searched factor is shared: one column.
    let ncols = match &camp.factors[s.factor] {
        Factor::Numeric { columns, .. } => columns.len(),
        Factor::Levels { .. } => 0,
    };
    let end = if side == 0 { s.low } else { s.high };
    let per_point = s.seeds;
    let mut rows = Vec::new();
    let mut point = 0u64;
    let mut eval = |v: f64, rows: &mut Vec<Row>| -> bool {
        let sample = Sample {
            values: vec![v; ncols],
            levels: Vec::new(),
        };
        let mut all = true;
        for k in 0..s.seeds {
            let index = u * max_runs_per_unit(camp) + point * per_point + k;
            let mut row = Row {
                index,
                base,
                sample: point,
                seed: camp.bases[base].scenario.seed.wrapping_add(k),
                controller,
                allocator,
                values: sample.values.clone(),
                levels: Vec::new(),
                metrics: vec![f64::NAN; super::plan::metric_names().count()],
                lost_control: false,
                tracking_degraded: false,
                first_violation: None,
                failed: Vec::new(),
                reason: String::new(),
            };
            match camp.scenario(base, &sample, k) {
                Err(why) => {
                    row.failed.push("invalid-sample".into());
                    row.reason = format!("invalid sample: {why}");
                }
                Ok(mut scn) => {
                    if let Some(m) = camp.allocators[allocator] {
                        scn.allocation.method = m;
                    }
                    let own;
                    let d = if camp.redesign {
                        own = ControllerDesigns::new(&scn, &[kind]);
                        &own
                    } else {
                        &designs[base]
                    };
                    super::execute::fly(&scn, d, kind, camp.settle_s).record(&mut row);
                    super::execute::judge(camp, &mut row, &[], &[]);
                }
            }
            all &= row.success();
            rows.push(row);
        }
        point += 1;
        all
    };
    // A side whose end is the nominal (a one-sided search) flies the nominal only.
    if !eval(s.nominal, &mut rows) || end == s.nominal {
        return rows;
    }
    if eval(end, &mut rows) {
        return rows;
    }
    let (mut good, mut bad) = (s.nominal, end);
    for _ in 0..s.steps {
        let mid = 0.5 * (good + bad);
        if eval(mid, &mut rows) {
            good = mid;
        } else {
            bad = mid;
        }
    }
    rows
}

/// One envelope of a search: how far the factor can go each way and still succeed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Envelope {
    /// Scenario.
    pub scenario: String,
    /// Controller.
    pub controller: String,
    /// Allocator.
    pub allocator: String,
    /// The factor.
    pub factor: String,
    /// The nominal value.
    pub nominal: f64,
    /// The farthest success below the nominal (null when the nominal fails).
    pub low: f64,
    /// The nearest failure below it (null when the range's end succeeded).
    pub low_failed_at: f64,
    /// The farthest success above the nominal.
    pub high: f64,
    /// The nearest failure above it.
    pub high_failed_at: f64,
    /// The range searched.
    pub range: [f64; 2],
}

/// The envelopes of a search's rows (`rows` of manifest `m`, any order).
pub fn envelope(m: &Manifest, rows: &[ParsedRow]) -> Vec<Envelope> {
    let Some([lo, nominal, hi]) = m.search else {
        return Vec::new();
    };
    let factor = m.factor_columns.first().cloned().unwrap_or_default();
    let mut out = Vec::new();
    for s in &m.scenarios {
        for c in &m.controllers {
            for a in &m.allocators {
                let mine: Vec<&ParsedRow> = rows
                    .iter()
                    .filter(|r| &r.names[0] == s && &r.names[1] == c && &r.names[2] == a)
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                // A point succeeds when all its rows (seeds) do.
                let mut points: Vec<(f64, bool)> = Vec::new();
                for r in &mine {
                    let v = r.values.first().copied().unwrap_or(f64::NAN);
                    match points.iter_mut().find(|p| p.0.to_bits() == v.to_bits()) {
                        Some(p) => p.1 &= r.success,
                        None => points.push((v, r.success)),
                    }
                }
                let nominal_ok = points
                    .iter()
                    .find(|p| p.0.to_bits() == nominal.to_bits())
                    .is_some_and(|p| p.1);
                let side = |below: bool| -> (f64, f64) {
                    if !nominal_ok {
                        return (f64::NAN, nominal);
                    }
                    let on = |v: f64| if below { v < nominal } else { v > nominal };
                    let dist = |v: f64| (v - nominal).abs();
                    let good = points
                        .iter()
                        .filter(|p| on(p.0) && p.1)
                        .map(|p| p.0)
                        .fold(nominal, |g, v| if dist(v) > dist(g) { v } else { g });
                    let bad = points
                        .iter()
                        .filter(|p| on(p.0) && !p.1 && dist(p.0) > dist(good))
                        .map(|p| p.0)
                        .fold(f64::NAN, |b, v| {
                            if b.is_nan() || dist(v) < dist(b) {
                                v
                            } else {
                                b
                            }
                        });
                    (good, bad)
                };
                let (low, low_failed_at) = side(true);
                let (high, high_failed_at) = side(false);
                out.push(Envelope {
                    scenario: s.clone(),
                    controller: c.clone(),
                    allocator: a.clone(),
                    factor: factor.clone(),
                    nominal,
                    low,
                    low_failed_at,
                    high,
                    high_failed_at,
                    range: [lo, hi],
                });
            }
        }
    }
    out
}
