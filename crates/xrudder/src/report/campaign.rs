//! A campaign for people: its figures (PNG and SVG) and a self-contained `report.html`,
//! from the manifest, the summary ([`crate::evaluate::campaign::results::summarise`]) and
//! `runs.csv`.
//!
//! Figures:
//! - `success-rate`: the success rate of each controller (× allocator), one bar group per
//!   scenario (the summary's groups);
//! - `cdf`: the empirical distribution function of each key metric ([`KEY_METRICS`]) per
//!   controller (× allocator), over the runs that flew and defined it (a metric no run
//!   defined is left out);
//! - `envelope` (a search campaign only): per scenario × controller × allocator a bar from
//!   the farthest success below the nominal to the farthest above, the nominal and the
//!   nearest failures marked, and the range searched with its ends;
//! - `sensitivity`: factor against metric for the (numeric factor, key metric) pairs with the
//!   largest |Spearman rank correlation| ([`spearman`]), coloured by controller.
//!
//! `runs.csv` is read once, line by line, and only the factor columns and key metrics of the
//! runs that flew are kept. The output is a pure function of its inputs: every list is in
//! the manifest's or the summary's order, numbers are printed with fixed precision and
//! nothing depends on the time, so two calls give the same bytes.

use std::fmt::Write as _;
use std::io::BufRead as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::evaluate::campaign::plan::metric_names;
use crate::evaluate::campaign::results::{parse_row, Group, Manifest, Summary};
use crate::report::plot::{Figure, Panel, Series};

/// The metrics the report plots (distribution functions and sensitivity).
pub const KEY_METRICS: [&str; 5] = [
    "heading_max_settled_deg",
    "depth_max_settled_m",
    "heading_iae_deg_s",
    "depth_iae_m_s",
    "pitch_max_deg",
];

/// How many (factor, metric) pairs the sensitivity figure shows.
const TOP_PAIRS: usize = 4;

/// Palette indices of the controller × allocator series. Vermillion (1) is kept for the
/// envelope's failures and black (6) for references (nominal, range searched).
const SERIES_COLOURS: [usize; 6] = [0, 2, 3, 4, 5, 7];
/// Palette index of the envelope's nearest failures.
const FAILURE_COLOUR: usize = 1;
/// Palette index of references.
const REFERENCE_COLOUR: usize = 6;

/// Spearman's rank correlation of the pairs `(x[i], y[i])` where both are finite: the
/// Pearson correlation of their ranks, tied values taking the mean of the ranks they span
/// (Kendall & Gibbons, *Rank Correlation Methods*, 5th ed., ch. 2 and 3). NaN with fewer
/// than three pairs or when either side is constant.
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let (xs, ys): (Vec<f64>, Vec<f64>) = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip();
    if xs.len() < 3 {
        return f64::NAN;
    }
    let (rx, ry) = (ranks(&xs), ranks(&ys));
    let n = rx.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        let (dx, dy) = (a - mx, b - my);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    if sxx == 0.0 || syy == 0.0 {
        return f64::NAN;
    }
    sxy / (sxx * syy).sqrt()
}

/// Ranks 1..n of finite values, ties given their mean rank.
fn ranks(v: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
    let mut r = vec![0.0; v.len()];
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
            j += 1;
        }
        // Positions i..=j (0-based) hold ranks i+1..=j+1; their mean is (i + j)/2 + 1.
        let mean = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            r[k] = mean;
        }
        i = j + 1;
    }
    r
}

/// The columns of the flown runs the figures need, one vector per column.
struct Flown {
    /// Controller × allocator series of each run (`controller * allocators + allocator`).
    series: Vec<usize>,
    /// Per factor column (the manifest's order).
    factors: Vec<Vec<f64>>,
    /// Per key metric ([`KEY_METRICS`]' order).
    metrics: Vec<Vec<f64>>,
}

/// Read `runs` (header first) of manifest `m` once and keep [`Flown`]'s columns.
fn read_flown(m: &Manifest, runs: &Path) -> Result<Flown> {
    let io = |e: std::io::Error| Error::Output {
        file: runs.to_path_buf(),
        error: e,
    };
    let names: Vec<&str> = metric_names().collect();
    let mut at = Vec::with_capacity(KEY_METRICS.len());
    for k in KEY_METRICS {
        let i = names.iter().position(|n| *n == k).ok_or_else(|| {
            Error::Numerical(format!("campaign report: `{k}` is not a campaign metric"))
        })?;
        at.push(i);
    }
    let file = std::fs::File::open(runs).map_err(io)?;
    let mut out = Flown {
        series: Vec::new(),
        factors: vec![Vec::new(); m.factor_columns.len()],
        metrics: vec![Vec::new(); KEY_METRICS.len()],
    };
    let header = m.header();
    let bad = |line: usize, what: String| {
        Error::Numerical(format!("{} line {line}: {what}", runs.display()))
    };
    for (k, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(io)?;
        if k == 0 {
            if line.trim_end_matches('\r') != header.trim_end() {
                return Err(bad(1, "not the header of this manifest's runs.csv".into()));
            }
            continue;
        }
        let r = parse_row(m, &line).map_err(|e| bad(k + 1, e))?;
        let (Some(c), Some(a)) = (
            m.controllers.iter().position(|x| *x == r.names[1]),
            m.allocators.iter().position(|x| *x == r.names[2]),
        ) else {
            return Err(bad(
                k + 1,
                "controller or allocator not in the manifest".into(),
            ));
        };
        if !r.flew() {
            continue;
        }
        out.series.push(c * m.allocators.len() + a);
        for (col, v) in out.factors.iter_mut().zip(&r.values) {
            col.push(*v);
        }
        for (col, &i) in out.metrics.iter_mut().zip(&at) {
            col.push(r.metrics[i]);
        }
    }
    Ok(out)
}

/// The label of series `j` (the allocator is named when there are several).
fn series_label(m: &Manifest, j: usize) -> String {
    let na = m.allocators.len().max(1);
    let c = &m.controllers[j / na];
    if m.allocators.len() > 1 {
        format!("{c} {}", m.allocators[j % na])
    } else {
        c.clone()
    }
}

fn series_colour(j: usize) -> usize {
    SERIES_COLOURS[j % SERIES_COLOURS.len()]
}

/// The series index of a group.
fn group_series(m: &Manifest, g: &Group) -> Option<usize> {
    let c = m.controllers.iter().position(|x| *x == g.controller)?;
    let a = m.allocators.iter().position(|x| *x == g.allocator)?;
    Some(c * m.allocators.len() + a)
}

fn n_series(m: &Manifest) -> usize {
    m.controllers.len() * m.allocators.len()
}

/// Bars of the success rate (outlined rectangles), one group per scenario.
fn success_figure(m: &Manifest, s: &Summary) -> Figure {
    let ns = n_series(m).max(1);
    let width = 0.8 / ns as f64;
    let mut bars: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); ns];
    for g in &s.groups {
        let (Some(sc), Some(j)) = (
            m.scenarios.iter().position(|x| *x == g.scenario),
            group_series(m, g),
        ) else {
            continue;
        };
        let rate = if g.success_rate.is_finite() {
            100.0 * g.success_rate
        } else {
            0.0
        };
        let left = (sc + 1) as f64 - 0.4 + j as f64 * width + 0.1 * width;
        let right = left + 0.8 * width;
        let (x, y) = &mut bars[j];
        x.extend([left, left, right, right, left, f64::NAN]);
        y.extend([0.0, rate, rate, 0.0, 0.0, f64::NAN]);
    }
    let mut p = Panel::new("Success rate per scenario", "scenario", "success rate (%)")
        .x_categories(m.scenarios.clone())
        .y_range(0.0, 130.0);
    for (j, (x, y)) in bars.into_iter().enumerate() {
        if !x.is_empty() {
            p = p.series(Series::new(series_label(m, j), x, y, series_colour(j)));
        }
    }
    Figure::new(format!("{}: success rate", m.campaign)).panel(p)
}

/// Empirical distribution functions of the key metrics per series (`None` when no metric
/// has a defined value).
fn cdf_figure(m: &Manifest, f: &Flown) -> Option<Figure> {
    let mut fig = Figure::new(format!("{}: distribution of the key metrics", m.campaign));
    for (k, name) in KEY_METRICS.iter().enumerate() {
        let col = &f.metrics[k];
        if !col.iter().any(|v| v.is_finite()) {
            continue;
        }
        // The steps start at 0 and end at 1 a little outside the data, so the first and
        // last steps show.
        let (lo, hi) = col
            .iter()
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            (0.05 * lo.abs()).max(1e-9)
        };
        let (lo, hi) = (lo - pad, hi + pad);
        let mut p = Panel::new(*name, *name, "fraction of runs")
            .x_range(lo, hi)
            .y_range(0.0, 1.05);
        for j in 0..n_series(m) {
            let mut v: Vec<f64> = col
                .iter()
                .zip(&f.series)
                .filter(|(x, s)| **s == j && x.is_finite())
                .map(|(x, _)| *x)
                .collect();
            if v.is_empty() {
                continue;
            }
            v.sort_by(f64::total_cmp);
            let n = v.len() as f64;
            let (mut x, mut y) = (vec![lo], vec![0.0]);
            for (i, val) in v.iter().enumerate() {
                x.extend([*val, *val]);
                y.extend([i as f64 / n, (i + 1) as f64 / n]);
            }
            x.push(hi);
            y.push(1.0);
            p = p.series(Series::new(series_label(m, j), x, y, series_colour(j)));
        }
        fig = fig.panel(p);
    }
    (!fig.panels.is_empty()).then_some(fig)
}

/// The envelope bars of a search (`None` without envelopes).
fn envelope_figure(m: &Manifest, s: &Summary) -> Option<Figure> {
    if s.envelope.is_empty() {
        return None;
    }
    let mut bars: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); n_series(m)];
    let (mut rx, mut ry) = (Vec::new(), Vec::new());
    let (mut ex, mut ey) = (Vec::new(), Vec::new());
    let (mut nx, mut ny) = (Vec::new(), Vec::new());
    let (mut fx, mut fy) = (Vec::new(), Vec::new());
    for (k, e) in s.envelope.iter().enumerate() {
        let y = (k + 1) as f64;
        rx.extend([e.range[0], e.range[1], f64::NAN]);
        ry.extend([y, y, f64::NAN]);
        for end in e.range {
            ex.extend([end, end, f64::NAN]);
            ey.extend([y - 0.25, y + 0.25, f64::NAN]);
        }
        nx.push(e.nominal);
        ny.push(y);
        for v in [e.low_failed_at, e.high_failed_at] {
            if v.is_finite() {
                fx.push(v);
                fy.push(y);
            }
        }
        let j = m
            .controllers
            .iter()
            .position(|x| *x == e.controller)
            .zip(m.allocators.iter().position(|x| *x == e.allocator))
            .map(|(c, a)| c * m.allocators.len() + a);
        if let (Some(j), true) = (j, e.low.is_finite() && e.high.is_finite()) {
            bars[j].0.extend([e.low, e.high, f64::NAN]);
            bars[j].1.extend([y, y, f64::NAN]);
        }
    }
    let factor = s
        .envelope
        .first()
        .map(|e| e.factor.clone())
        .unwrap_or_default();
    let rows = s.envelope.len() as f64;
    let mut p = Panel::new(
        "Envelope: farthest successes each side of the nominal",
        factor,
        "row of the envelope table",
    )
    .y_range(0.0, rows + 1.0 + 0.5 * (n_series(m) + 4) as f64);
    p = p.series(Series::new("range searched", rx, ry, REFERENCE_COLOUR).dashed());
    p = p.series(Series::new("", ex, ey, REFERENCE_COLOUR));
    for (j, (x, y)) in bars.into_iter().enumerate() {
        if !x.is_empty() {
            p = p.series(Series::new(series_label(m, j), x, y, series_colour(j)));
        }
    }
    p = p.series(Series::new("nominal", nx, ny, REFERENCE_COLOUR).markers());
    if !fx.is_empty() {
        p = p.series(Series::new("nearest failure", fx, fy, FAILURE_COLOUR).markers());
    }
    let mut fig = Figure::new(format!("{}: envelope", m.campaign)).panel(p);
    fig.panel_height_px = (160 + 40 * s.envelope.len() as u32).clamp(320, 2400);
    Some(fig)
}

/// One (factor column, key metric) correlation.
struct Pair {
    factor: usize,
    metric: usize,
    rho: f64,
    n: usize,
}

/// Spearman's correlation of every factor column with every key metric, in the manifest's
/// and [`KEY_METRICS`]' order.
fn correlations(f: &Flown) -> Vec<Pair> {
    let mut out = Vec::new();
    for (fi, x) in f.factors.iter().enumerate() {
        for (mi, y) in f.metrics.iter().enumerate() {
            let n = x
                .iter()
                .zip(y)
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .count();
            out.push(Pair {
                factor: fi,
                metric: mi,
                rho: spearman(x, y),
                n,
            });
        }
    }
    out
}

/// The pairs with the largest |ρ| (defined ones only; ties keep the table's order).
fn top_pairs(pairs: &[Pair]) -> Vec<&Pair> {
    let mut top: Vec<&Pair> = pairs.iter().filter(|p| p.rho.is_finite()).collect();
    top.sort_by(|a, b| b.rho.abs().total_cmp(&a.rho.abs()));
    top.truncate(TOP_PAIRS);
    top
}

/// Scatter plots of the most sensitive pairs (`None` when no pair has a correlation).
fn sensitivity_figure(m: &Manifest, f: &Flown, top: &[&Pair]) -> Option<Figure> {
    if top.is_empty() {
        return None;
    }
    let mut fig = Figure::new(format!("{}: the most sensitive factors", m.campaign));
    for p in top {
        let (fname, mname) = (&m.factor_columns[p.factor], KEY_METRICS[p.metric]);
        let mut panel = Panel::new(
            format!("{mname} against {fname} (Spearman {:+.3})", p.rho),
            fname.as_str(),
            mname,
        );
        for j in 0..n_series(m) {
            let (x, y): (Vec<f64>, Vec<f64>) = f.factors[p.factor]
                .iter()
                .zip(&f.metrics[p.metric])
                .zip(&f.series)
                .filter(|((a, b), s)| **s == j && a.is_finite() && b.is_finite())
                .map(|((a, b), _)| (*a, *b))
                .unzip();
            if !x.is_empty() {
                panel =
                    panel.series(Series::new(series_label(m, j), x, y, series_colour(j)).markers());
            }
        }
        fig = fig.panel(panel);
    }
    Some(fig)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number with fixed precision (`-` when undefined): four decimals, or four significant
/// digits in exponent form far from 1.
fn num(v: f64) -> String {
    if !v.is_finite() {
        "-".into()
    } else if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e6) {
        format!("{v:.3e}")
    } else {
        format!("{v:.4}")
    }
}

fn rate(r: f64) -> String {
    if r.is_finite() {
        format!("{:.1} %", 100.0 * r)
    } else {
        "-".into()
    }
}

/// The rows of a group table.
fn group_rows(h: &mut String, groups: &[Group]) {
    h.push_str("<table><tr><th>scenario</th><th>controller</th><th>allocator</th><th>runs</th><th>successes</th><th>rate</th><th>failures by criterion</th><th>lost control</th></tr>\n");
    for g in groups {
        let failures = g
            .failures
            .iter()
            .map(|(c, n)| format!("{}: {n}", esc(c)))
            .collect::<Vec<_>>()
            .join(", ");
        let scenario = if g.scenario == "*" {
            "all".to_string()
        } else {
            esc(&g.scenario)
        };
        let _ = writeln!(
            h,
            "<tr><td>{scenario}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td style=\"text-align:left\">{}</td><td>{}</td></tr>",
            esc(&g.controller),
            esc(&g.allocator),
            g.runs,
            g.successes,
            rate(g.success_rate),
            if failures.is_empty() { "-".into() } else { failures },
            g.lost_control
        );
    }
    h.push_str("</table>\n");
}

/// The report page: `figs` are (stem, title, PNG bytes).
fn report_html(
    m: &Manifest,
    s: &Summary,
    pairs: &[Pair],
    top: &[&Pair],
    figs: &[(String, String, Vec<u8>)],
) -> String {
    let mut h = String::new();
    let hash: String = s.hash.chars().take(12).collect();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>xrudder campaign: {}</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin-bottom:1em}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}th:first-child,td:first-child{{text-align:left}}img{{max-width:100%}}</style></head><body>\n",
        esc(&s.campaign)
    );
    let _ = writeln!(h, "<h1>xrudder campaign: {}</h1>", esc(&s.campaign));
    let overall = if s.runs == 0 {
        f64::NAN
    } else {
        s.successes as f64 / s.runs as f64
    };
    let _ = writeln!(
        h,
        "<p>Campaign hash {hash}, {} runs, {} successes ({}).</p>",
        s.runs,
        s.successes,
        rate(overall)
    );
    let slice = match (m.shard, m.limit) {
        (Some([k, n]), _) => format!("shard {k} of {n}"),
        (None, Some(l)) => format!("runs below index {l}"),
        (None, None) => "the whole campaign".into(),
    };
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.iter().map(|x| esc(x)).collect::<Vec<_>>().join(", ")
        }
    };
    let _ = writeln!(
        h,
        "<ul><li>method: {}, {} runs in the campaign ({slice}){}</li><li>scenarios: {}</li><li>controllers: {}</li><li>allocators: {}</li><li>numeric factors: {}</li><li>levels factors: {}</li><li>criteria: {}</li></ul>",
        esc(&m.method),
        m.runs,
        if m.redesign { ", each perturbed vehicle redesigned" } else { "" },
        list(&m.scenarios),
        list(&m.controllers),
        list(&m.allocators),
        list(&m.factor_columns),
        list(&m.level_factors),
        list(&m.criteria),
    );
    h.push_str("<h2>Per scenario, controller and allocator</h2>\n");
    group_rows(&mut h, &s.groups);
    h.push_str("<h2>Totals over the scenarios</h2>\n");
    group_rows(&mut h, &s.totals);
    if !s.envelope.is_empty() {
        h.push_str("<h2>Envelope</h2>\n<p>The farthest value each side of the nominal at which every seed succeeded, and the nearest value beyond it that failed (- when the nominal failed or the end of the range succeeded).</p>\n<table><tr><th>row</th><th>scenario</th><th>controller</th><th>allocator</th><th>factor</th><th>range searched</th><th>nearest failure below</th><th>low</th><th>nominal</th><th>high</th><th>nearest failure above</th></tr>\n");
        for (k, e) in s.envelope.iter().enumerate() {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{} to {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                k + 1,
                esc(&e.scenario),
                esc(&e.controller),
                esc(&e.allocator),
                esc(&e.factor),
                num(e.range[0]),
                num(e.range[1]),
                num(e.low_failed_at),
                num(e.low),
                num(e.nominal),
                num(e.high),
                num(e.high_failed_at)
            );
        }
        h.push_str("</table>\n");
    }
    h.push_str("<h2>Sensitivity</h2>\n");
    if pairs.is_empty() {
        h.push_str("<p>The campaign has no numeric factor.</p>\n");
    } else {
        h.push_str("<p>Spearman's rank correlation of each numeric factor with each key metric over the runs that flew and defined the metric (n runs; - when fewer than three runs or a constant column). The pairs with the largest magnitude are plotted.</p>\n<table><tr><th>factor</th>");
        for k in KEY_METRICS {
            let _ = write!(h, "<th>{k}</th>");
        }
        h.push_str("</tr>\n");
        for (fi, name) in m.factor_columns.iter().enumerate() {
            let _ = write!(h, "<tr><td>{}</td>", esc(name));
            for p in pairs.iter().filter(|p| p.factor == fi) {
                let star = if top.iter().any(|t| std::ptr::eq(*t, p)) {
                    " (plotted)"
                } else {
                    ""
                };
                if p.rho.is_finite() {
                    let _ = write!(h, "<td>{:+.3} (n = {}){star}</td>", p.rho, p.n);
                } else {
                    let _ = write!(h, "<td>- (n = {})</td>", p.n);
                }
            }
            h.push_str("</tr>\n");
        }
        h.push_str("</table>\n");
    }
    crate::report::compare::figures_html(
        &mut h,
        figs.iter()
            .map(|(s, t, p)| (s.as_ref(), t.as_ref(), p.as_ref())),
        &esc,
    );
    h
}

/// Every file of a campaign's report: each figure as `<stem>.png` and `<stem>.svg`, then
/// `report.html` (the figures embedded, nothing fetched). `s` is the summary of `runs`
/// (the campaign's `runs.csv`) under manifest `m`. Returns (relative path, bytes), in a
/// fixed order; two calls on the same inputs give the same bytes.
///
/// # Errors
///
/// `runs` cannot be read, its header is not `m`'s, a row does not parse or names a
/// controller or allocator not in `m` (the line is named), or a figure cannot be drawn.
pub fn files(m: &Manifest, s: &Summary, runs: &Path) -> Result<Vec<(String, Vec<u8>)>> {
    let flown = read_flown(m, runs)?;
    let pairs = correlations(&flown);
    let top = top_pairs(&pairs);
    let mut figs = vec![("success-rate".to_string(), success_figure(m, s))];
    if let Some(f) = cdf_figure(m, &flown) {
        figs.push(("cdf".into(), f));
    }
    if let Some(f) = envelope_figure(m, s) {
        figs.push(("envelope".into(), f));
    }
    if let Some(f) = sensitivity_figure(m, &flown, &top) {
        figs.push(("sensitivity".into(), f));
    }
    let plot = |stem: &str, e: crate::report::plot::PlotError| {
        Error::Numerical(format!("campaign report, figure `{stem}`: {e}"))
    };
    let mut out = Vec::with_capacity(2 * figs.len() + 1);
    let mut embedded = Vec::with_capacity(figs.len());
    for (stem, f) in &figs {
        let png = f.to_png_bytes().map_err(|e| plot(stem, e))?;
        let svg = f.to_svg_string().map_err(|e| plot(stem, e))?;
        out.push((format!("{stem}.png"), png.clone()));
        out.push((format!("{stem}.svg"), svg.into_bytes()));
        embedded.push((stem.clone(), f.title.clone(), png));
    }
    let html = report_html(m, s, &pairs, &top, &embedded);
    out.push(("report.html".into(), html.into_bytes()));
    Ok(out)
}
