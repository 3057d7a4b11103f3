//! Figures: line plots as PNG and SVG with an embedded font (no system fonts needed).
//!
//! A [`Figure`] is a column of [`Panel`]s (subplots), each holding [`Series`]
//! (lines). Figures render to SVG (a string, for HTML reports) and to PNG
//! (encoded bytes), or are saved as `<stem>.png` + `<stem>.svg`.
//!
//! Text is laid out with the DejaVu Sans font embedded in the binary and
//! registered with plotters under the family name `"sans-serif"`, so rendering
//! does not depend on the fonts installed on the machine. (The SVG output
//! names the family `sans-serif`; the viewer substitutes its own sans font.)
//!
//! Conventions:
//! - non-finite points (NaN, ±∞) break a line instead of failing, and so do
//!   non-positive x values on a log-x panel;
//! - a panel without any drawable point shows an empty frame with "(no data)";
//! - with no explicit y range the y axis spans the data plus 5 % padding; an
//!   explicit range clips the lines at the frame;
//! - log-x axes are widened to whole decades (Bode plots).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use plotters::chart::SeriesAnno;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// DejaVu Sans, embedded so that figures render identically everywhere.
static FONT_BYTES: &[u8] = include_bytes!("../../../../assets/fonts/DejaVuSans.ttf");

/// The font family name every piece of text uses (registered by [`ensure_font`]).
const FONT_FAMILY: &str = "sans-serif";

/// Default figure width in pixels.
const DEFAULT_WIDTH_PX: u32 = 1000;
/// Default height of one panel in pixels.
const DEFAULT_PANEL_HEIGHT_PX: u32 = 320;
/// Smallest accepted figure width (below it the layout cannot fit).
const MIN_WIDTH_PX: u32 = 300;
/// Smallest accepted panel height.
const MIN_PANEL_HEIGHT_PX: u32 = 150;
/// Largest accepted image area in pixels (guards against absurd allocations).
const MAX_PIXELS: u64 = 64_000_000;

/// Colour-blind-safe palette (Okabe–Ito), one colour per controller.
///
/// By convention index 0 is LQR, 1 is L1AC and 2 is MRAC. The yellow of the
/// original palette is last because it is hard to see on white.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),   // blue
    (213, 94, 0),    // vermillion
    (0, 158, 115),   // bluish green
    (204, 121, 167), // reddish purple
    (230, 159, 0),   // orange
    (86, 180, 233),  // sky blue
    (0, 0, 0),       // black
    (240, 228, 66),  // yellow
];

/// One line of a figure.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text; an empty label gives no legend entry.
    pub label: String,
    /// Abscissae. Points are paired with `y` up to the shorter of the two.
    pub x: Vec<f64>,
    /// Ordinates; non-finite values break the line.
    pub y: Vec<f64>,
    /// Index into [`PALETTE`] (taken modulo its length).
    pub color: usize,
    /// Draw the line dashed instead of solid.
    pub dashed: bool,
}

impl Series {
    /// A solid series with the given legend label, data and palette index.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>, color: usize) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            color,
            dashed: false,
        }
    }

    /// Draw this series dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// One panel (subplot): a title, axis labels with units, the series, an
/// optional y range and a log-x option.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel title, drawn above the plotting area (may be empty).
    pub title: String,
    /// X axis label including the unit, e.g. `"time [s]"`.
    pub x_label: String,
    /// Y axis label including the unit, e.g. `"pitch [deg]"`.
    pub y_label: String,
    /// The lines of this panel, drawn in order.
    pub series: Vec<Series>,
    /// Fixed y range `(lo, hi)`; `None` (or an invalid range) means automatic.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic x axis (x values ≤ 0 are skipped).
    pub log_x: bool,
}

impl Panel {
    /// An empty panel with a title and axis labels (include units in the labels).
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            y_range: None,
            log_x: false,
        }
    }

    /// Add a series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Fix the y range to `lo..hi` (lines are clipped at the frame).
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Use a logarithmic x axis (e.g. frequency in rad/s for Bode plots).
    pub fn log_x(mut self) -> Self {
        self.log_x = true;
        self
    }
}

/// A figure: panels stacked vertically (one column) under a figure title.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Figure title, drawn at the top (may be empty).
    pub title: String,
    /// Panels from top to bottom.
    pub panels: Vec<Panel>,
    /// Image width in pixels (default 1000); text and lines scale with it.
    pub width_px: u32,
    /// Height of each panel in pixels (default 320).
    pub panel_height_px: u32,
}

/// Errors from drawing or writing a figure.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Rendering or writing failed; `file` is the output concerned (or a
    /// placeholder such as `<svg string>` for in-memory output).
    #[error("{file}: cannot draw: {message}")]
    Draw {
        /// Output file (or in-memory placeholder) being produced.
        file: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl Figure {
    /// An empty figure with a title, 1000 px wide, 320 px per panel.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            panels: Vec::new(),
            width_px: DEFAULT_WIDTH_PX,
            panel_height_px: DEFAULT_PANEL_HEIGHT_PX,
        }
    }

    /// Append a panel below the existing ones.
    pub fn panel(mut self, p: Panel) -> Self {
        self.panels.push(p);
        self
    }

    /// Write PNG and SVG next to each other: `<stem>.png` and `<stem>.svg` in
    /// `dir` (created if missing). Returns both paths `(png, svg)`.
    ///
    /// Each file is written to `<name>.tmp` first and then renamed, so a
    /// failure never leaves a half-written figure behind.
    pub fn save(&self, dir: &Path, stem: &str) -> Result<(PathBuf, PathBuf), PlotError> {
        let png_path = dir.join(format!("{stem}.png"));
        let svg_path = dir.join(format!("{stem}.svg"));
        if stem.is_empty() || stem.contains(['/', '\\']) {
            return Err(draw_err(&png_path, format!("invalid file stem {stem:?}")));
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| draw_err(dir, format!("cannot create directory: {e}")))?;

        let svg = self.to_svg_string().map_err(|e| retarget(e, &svg_path))?;
        let png = self.to_png_bytes().map_err(|e| retarget(e, &png_path))?;
        write_atomically(&svg_path, svg.as_bytes())?;
        write_atomically(&png_path, &png)?;
        Ok((png_path, svg_path))
    }

    /// SVG as a string (for embedding in an HTML report).
    pub fn to_svg_string(&self) -> Result<String, PlotError> {
        let place = Path::new("<svg string>");
        let size = self.pixel_size().map_err(|m| draw_err(place, m))?;
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
            self.draw_on(&root).map_err(|m| draw_err(place, m))?;
            root.present().map_err(|e| draw_err(place, e.to_string()))?;
        }
        Ok(out)
    }

    /// PNG bytes (encoded), for embedding as base64 in an HTML report.
    ///
    /// The bitmap backend encodes PNG only when writing a file, so the image is
    /// rendered to a uniquely named file under [`std::env::temp_dir`], read
    /// back and removed.
    pub fn to_png_bytes(&self) -> Result<Vec<u8>, PlotError> {
        let size = self
            .pixel_size()
            .map_err(|m| draw_err(Path::new("<png bytes>"), m))?;
        let tmp = unique_temp_png();
        let result = self.render_png_file(&tmp, size);
        let bytes = result.and_then(|()| {
            std::fs::read(&tmp).map_err(|e| draw_err(&tmp, format!("cannot read back: {e}")))
        });
        // Best effort: the file may not exist if rendering failed early.
        let _ = std::fs::remove_file(&tmp);
        bytes
    }

    /// Render the PNG into `path` (which must end in `.png`).
    fn render_png_file(&self, path: &Path, size: (u32, u32)) -> Result<(), PlotError> {
        let root = BitMapBackend::new(path, size).into_drawing_area();
        self.draw_on(&root).map_err(|m| draw_err(path, m))?;
        root.present().map_err(|e| draw_err(path, e.to_string()))
    }

    /// Total image size, validated.
    fn pixel_size(&self) -> Result<(u32, u32), String> {
        if self.width_px < MIN_WIDTH_PX {
            return Err(format!(
                "width {} px is below the minimum {MIN_WIDTH_PX} px",
                self.width_px
            ));
        }
        if self.panel_height_px < MIN_PANEL_HEIGHT_PX {
            return Err(format!(
                "panel height {} px is below the minimum {MIN_PANEL_HEIGHT_PX} px",
                self.panel_height_px
            ));
        }
        let st = TextSizes::for_width(self.width_px);
        let n = self.panels.len().max(1) as u64;
        let h = st.title_band_px(&self.title) as u64 + n * u64::from(self.panel_height_px);
        if u64::from(self.width_px) * h > MAX_PIXELS || h > u64::from(u32::MAX) {
            return Err(format!("image {} x {h} px is too large", self.width_px));
        }
        Ok((self.width_px, h as u32))
    }

    /// Draw the whole figure on a backend's root area.
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        ensure_font()?;
        let st = TextSizes::for_width(self.width_px);
        root.fill(&WHITE).map_err(stringify)?;

        let band = st.title_band_px(&self.title);
        let body = if band > 0 {
            let (top, rest) = root.split_vertically(band);
            let (w, h) = top.dim_in_pixel();
            let style = font(st.title)
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Center));
            top.draw(&Text::new(
                self.title.clone(),
                ((w / 2) as i32, (h / 2) as i32 + st.px(4.0) as i32),
                style,
            ))
            .map_err(stringify)?;
            rest
        } else {
            root.clone()
        };

        if self.panels.is_empty() {
            let empty = Panel::new("", "", "");
            return draw_panel(&body, &empty, &st);
        }
        let areas = body.split_evenly((self.panels.len(), 1));
        for (area, panel) in areas.iter().zip(&self.panels) {
            draw_panel(area, panel, &st)?;
        }
        Ok(())
    }
}

/// Base64 (standard alphabet, with padding) of bytes.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b0 = chunk[0];
        let b1 = chunk.get(1).copied().unwrap_or(0);
        let b2 = chunk.get(2).copied().unwrap_or(0);
        let n = (u32::from(b0) << 16) | (u32::from(b1) << 8) | u32::from(b2);
        let sextet = |shift: u32| char::from(ALPHABET[((n >> shift) & 0x3f) as usize]);
        out.push(sextet(18));
        out.push(sextet(12));
        out.push(if chunk.len() > 1 { sextet(6) } else { '=' });
        out.push(if chunk.len() > 2 { sextet(0) } else { '=' });
    }
    out
}

// ---------------------------------------------------------------------------
// Internals
// ---------------------------------------------------------------------------

/// Register the embedded font once; later calls report the first outcome.
fn ensure_font() -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err("the embedded DejaVu Sans font could not be loaded".to_string())
    }
}

fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT_FAMILY), size, FontStyle::Normal)
}

fn stringify<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn draw_err(file: &Path, message: impl Into<String>) -> PlotError {
    PlotError::Draw {
        file: file.to_path_buf(),
        message: message.into(),
    }
}

/// Re-attribute an in-memory rendering error to the file being saved.
fn retarget(e: PlotError, file: &Path) -> PlotError {
    match e {
        PlotError::Draw { message, .. } => draw_err(file, message),
    }
}

/// Write `bytes` to `<path>.tmp`, then rename it over `path`.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    let mut tmp_name = path.as_os_str().to_os_string();
    tmp_name.push(".tmp");
    let tmp = PathBuf::from(tmp_name);
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        f.write_all(bytes)?;
        f.sync_all()
    });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(draw_err(
            path,
            format!("cannot write {}: {e}", tmp.display()),
        ));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        draw_err(path, format!("cannot rename {}: {e}", tmp.display()))
    })
}

/// A fresh temp-file path ending in `.png` (the encoder picks the format by extension).
fn unique_temp_png() -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    std::env::temp_dir().join(format!(
        "xrudder-plot-{}-{n}-{nanos}.png",
        std::process::id()
    ))
}

/// Font sizes and spacing, scaled with the figure width (1000 px = 1.0).
///
/// Sizes are plotters sizes: the SVG backend writes `size / 1.24` as CSS
/// `font-size`, so axis labels (20) come out at ≈16 px and ticks (18) at ≈14.5 px.
struct TextSizes {
    scale: f64,
    title: f64,
    caption: f64,
    axis: f64,
    tick: f64,
    legend: f64,
    line_width: u32,
}

impl TextSizes {
    fn for_width(width_px: u32) -> Self {
        let scale = (f64::from(width_px) / f64::from(DEFAULT_WIDTH_PX)).max(0.5);
        Self {
            scale,
            title: 28.0 * scale.max(1.0),
            caption: 23.0 * scale.max(1.0),
            axis: 20.0 * scale.max(1.0),
            tick: 18.0 * scale.max(1.0),
            legend: 18.0 * scale.max(1.0),
            line_width: ((2.0 * scale).round() as u32).max(2),
        }
    }

    /// Pixels scaled with the figure width.
    fn px(&self, base: f64) -> u32 {
        (base * self.scale).round().max(1.0) as u32
    }

    /// Height of the band holding the figure title (0 without a title).
    fn title_band_px(&self, title: &str) -> u32 {
        if title.trim().is_empty() {
            0
        } else {
            (self.title * 1.9).round() as u32
        }
    }
}

/// How the x axis of a panel is mapped.
#[derive(Clone, Copy)]
struct Axes {
    x: (f64, f64),
    y: (f64, f64),
    log_x: bool,
}

impl Axes {
    /// Position in the plotting area as fractions (0..1, y upwards).
    fn frac(&self, p: (f64, f64)) -> (f64, f64) {
        let u = if self.log_x {
            (p.0.log10() - self.x.0.log10()) / (self.x.1.log10() - self.x.0.log10())
        } else {
            (p.0 - self.x.0) / (self.x.1 - self.x.0)
        };
        let v = (p.1 - self.y.0) / (self.y.1 - self.y.0);
        (u, v)
    }
}

/// Split a series into drawable runs: non-finite points (and x ≤ 0 on log-x) break it.
fn finite_runs(s: &Series, log_x: bool) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (&x, &y) in s.x.iter().zip(&s.y) {
        let ok = x.is_finite() && y.is_finite() && (!log_x || x > 0.0);
        if ok {
            cur.push((x, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Clip runs to `lo <= y <= hi`, cutting lines exactly at the bounds
/// (interpolating in log10(x) on log axes so the cut lies on the drawn line).
fn clip_runs(runs: Vec<Vec<(f64, f64)>>, lo: f64, hi: f64, log_x: bool) -> Vec<Vec<(f64, f64)>> {
    let inside = |y: f64| y >= lo && y <= hi;
    let fwd = |x: f64| if log_x { x.log10() } else { x };
    let inv = |u: f64| if log_x { 10f64.powf(u) } else { u };
    let mut out = Vec::new();
    for run in runs {
        if run.len() == 1 {
            if inside(run[0].1) {
                out.push(run);
            }
            continue;
        }
        let mut cur: Vec<(f64, f64)> = Vec::new();
        let mut flush = |cur: &mut Vec<(f64, f64)>| {
            if cur.len() >= 2 {
                out.push(std::mem::take(cur));
            } else {
                cur.clear();
            }
        };
        for w in run.windows(2) {
            let (p, q) = (w[0], w[1]);
            let dy = q.1 - p.1;
            let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
            if dy == 0.0 {
                if !inside(p.1) {
                    flush(&mut cur);
                    continue;
                }
            } else {
                let ta = (lo - p.1) / dy;
                let tb = (hi - p.1) / dy;
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
                if t0 > t1 {
                    flush(&mut cur);
                    continue;
                }
            }
            let at = |t: f64| -> (f64, f64) {
                if t <= 0.0 {
                    p
                } else if t >= 1.0 {
                    q
                } else {
                    let u = fwd(p.0) + t * (fwd(q.0) - fwd(p.0));
                    (inv(u), (p.1 + t * dy).clamp(lo, hi))
                }
            };
            if t0 > 0.0 || cur.is_empty() {
                flush(&mut cur);
                cur.push(at(t0));
            }
            cur.push(at(t1));
            if t1 < 1.0 {
                flush(&mut cur);
            }
        }
        flush(&mut cur);
    }
    out
}

/// Automatic range of values with 5 % padding; a degenerate span is widened.
fn padded_range(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    let (a, b) = if span > 0.0 && span.is_finite() {
        (lo - 0.05 * span, hi + 0.05 * span)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - pad, hi + pad)
    };
    if a.is_finite() && b.is_finite() && a < b {
        (a, b)
    } else {
        (lo.min(-1.0), hi.max(1.0))
    }
}

/// Linear x range: the data extent (no padding: time axes start at the data).
fn linear_x_range(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo && (hi - lo).is_finite() {
        (lo, hi)
    } else {
        padded_range(lo, hi)
    }
}

/// Log x range: the data extent widened to whole decades, plus a hair so the
/// end decades get their ticks despite rounding.
fn log_x_range(lo: f64, hi: f64) -> (f64, f64) {
    let mut a = 10f64.powf(lo.log10().floor());
    let mut b = 10f64.powf(hi.log10().ceil());
    if a >= b {
        a /= 10.0;
        b *= 10.0;
    }
    if !(a > 0.0 && b.is_finite()) {
        return (1e-3, 1e3);
    }
    (a * (1.0 - 1e-9), b * (1.0 + 1e-9))
}

/// Trim a fixed-point number's trailing zeros ("2.500" → "2.5", "3.000" → "3").
fn trim_fixed(mut s: String) -> String {
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".to_string();
    }
    s
}

/// Tick label for a linear axis spanning `span`: enough decimals to tell
/// ticks apart, no float noise.
fn linear_tick(v: f64, span: f64) -> String {
    let mag = if span > 0.0 && span.is_finite() {
        span.log10().floor()
    } else {
        0.0
    };
    let decimals = (3.0 - mag).clamp(0.0, 12.0) as usize;
    trim_fixed(format!("{v:.decimals$}"))
}

/// Tick label for a log axis (ticks are at decades).
fn log_tick(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        return format!("{v}");
    }
    let mag = v.log10().round();
    if !(-4.0..6.0).contains(&mag) {
        let mantissa = v / 10f64.powf(mag);
        return format!("{}e{}", trim_fixed(format!("{mantissa:.2}")), mag as i32);
    }
    let decimals = (3.0 - v.log10().floor()).clamp(0.0, 12.0) as usize;
    trim_fixed(format!("{v:.decimals$}"))
}

/// Pick the legend corner covering the fewest data (upper right on ties).
fn legend_position(
    runs: &[Vec<Vec<(f64, f64)>>],
    axes: &Axes,
    legend_frac: (f64, f64),
) -> SeriesLabelPosition {
    let (wf, hf) = legend_frac;
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let in_box = |(u, v): (f64, f64), right: bool, upper: bool| {
        let in_u = if right { u >= 1.0 - wf } else { u <= wf };
        let in_v = if upper { v >= 1.0 - hf } else { v <= hf };
        in_u && in_v
    };
    let mut counts = [0usize; 4];
    for run in runs.iter().flatten() {
        let mut prev: Option<(f64, f64)> = None;
        for &p in run {
            let f = axes.frac(p);
            // Sample along the segment so sparse lines crossing a corner count.
            let steps = match prev {
                Some(g) => ((f.0 - g.0).hypot(f.1 - g.1) * 50.0)
                    .ceil()
                    .clamp(1.0, 50.0) as usize,
                None => 1,
            };
            for k in 1..=steps {
                let s = match prev {
                    Some(g) => {
                        let t = k as f64 / steps as f64;
                        (g.0 + t * (f.0 - g.0), g.1 + t * (f.1 - g.1))
                    }
                    None => f,
                };
                for (i, &(_, right, upper)) in corners.iter().enumerate() {
                    if in_box(s, right, upper) {
                        counts[i] += 1;
                    }
                }
            }
            prev = Some(f);
        }
    }
    let mut best = 0;
    for i in 1..corners.len() {
        if counts[i] < counts[best] {
            best = i;
        }
    }
    corners[best].0.clone()
}

/// Draw one panel into its area.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    st: &TextSizes,
) -> Result<(), String> {
    let runs: Vec<Vec<Vec<(f64, f64)>>> = panel
        .series
        .iter()
        .map(|s| finite_runs(s, panel.log_x))
        .collect();
    let (mut xlo, mut xhi, mut ylo, mut yhi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in runs.iter().flatten().flatten() {
        xlo = xlo.min(x);
        xhi = xhi.max(x);
        ylo = ylo.min(y);
        yhi = yhi.max(y);
    }
    let has_data = xlo <= xhi;

    let fixed_y = panel
        .y_range
        .filter(|&(lo, hi)| lo.is_finite() && hi.is_finite() && lo < hi);
    let y = match (fixed_y, has_data) {
        (Some(r), _) => r,
        (None, true) => padded_range(ylo, yhi),
        (None, false) => (0.0, 1.0),
    };
    let x = match (has_data, panel.log_x) {
        (true, true) => log_x_range(xlo, xhi),
        (true, false) => linear_x_range(xlo, xhi),
        (false, true) => (1.0, 10.0),
        (false, false) => (0.0, 1.0),
    };
    let runs = match fixed_y {
        Some((lo, hi)) => runs
            .into_iter()
            .map(|r| clip_runs(r, lo, hi, panel.log_x))
            .collect(),
        None => runs,
    };
    let axes = Axes {
        x,
        y,
        log_x: panel.log_x,
    };
    let ctx = PanelContext {
        panel,
        runs: &runs,
        axes,
        has_data,
        st,
    };
    if panel.log_x {
        ctx.draw(area, (x.0..x.1).log_scale())
    } else {
        ctx.draw(area, x.0..x.1)
    }
}

/// Everything needed to draw one panel, independent of the x-axis type.
struct PanelContext<'p> {
    panel: &'p Panel,
    runs: &'p [Vec<Vec<(f64, f64)>>],
    axes: Axes,
    has_data: bool,
    st: &'p TextSizes,
}

impl PanelContext<'_> {
    fn draw<DB, XR>(&self, area: &DrawingArea<DB, Shift>, x_spec: XR) -> Result<(), String>
    where
        DB: DrawingBackend,
        XR: AsRangedCoord<Value = f64>,
        XR::CoordDescType: ValueFormatter<f64>,
    {
        let st = self.st;
        let panel = self.panel;
        let Axes { x, y, log_x } = self.axes;

        let x_span = x.1 - x.0;
        let y_span = y.1 - y.0;
        let fmt_x = move |v: &f64| {
            if log_x {
                log_tick(*v)
            } else {
                linear_tick(*v, x_span)
            }
        };
        let fmt_y = move |v: &f64| linear_tick(*v, y_span);

        // Room for the y tick labels: estimate from the widest label.
        let widest = [
            y.0,
            y.1,
            0.5 * (y.0 + y.1),
            y.0 + 0.1 * y_span,
            y.1 - 0.1 * y_span,
        ]
        .iter()
        .map(|v| fmt_y(v).chars().count())
        .max()
        .unwrap_or(1)
        .max(1);
        let tick_w = if self.has_data || panel.y_range.is_some() {
            widest as f64 * 0.62 * st.tick
        } else {
            0.0
        };
        let y_area = (tick_w + 1.3 * st.axis + 12.0 * st.scale).round() as u32;
        let x_area = (st.tick + 1.25 * st.axis + 10.0 * st.scale).round() as u32;

        let mut builder = ChartBuilder::on(area);
        builder
            .margin_top(st.px(8.0))
            .margin_bottom(st.px(6.0))
            .margin_left(st.px(10.0))
            .margin_right(st.px(28.0))
            .x_label_area_size(x_area)
            .y_label_area_size(y_area);
        if !panel.title.trim().is_empty() {
            builder.caption(&panel.title, font(st.caption).color(&BLACK));
        }
        let mut chart = builder
            .build_cartesian_2d(x_spec, y.0..y.1)
            .map_err(stringify)?;

        let decades = if log_x {
            ((x.1 / x.0).log10().round() as usize).max(1)
        } else {
            0
        };
        {
            let mut mesh = chart.configure_mesh();
            mesh.bold_line_style(RGBColor(215, 215, 215))
                .light_line_style(RGBColor(238, 238, 238))
                .axis_style(RGBColor(60, 60, 60))
                .label_style(font(st.tick).color(&BLACK))
                .axis_desc_style(font(st.axis).color(&BLACK))
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .x_label_formatter(&fmt_x)
                .y_label_formatter(&fmt_y)
                .y_max_light_lines(1)
                .y_labels(8);
            if log_x {
                // One label per decade; light lines fill in 2..9.
                mesh.x_labels(decades);
            } else {
                mesh.x_labels(11).x_max_light_lines(1);
            }
            if !self.has_data {
                mesh.disable_mesh().x_labels(0);
                if panel.y_range.is_none() {
                    mesh.y_labels(0);
                }
            }
            mesh.draw().map_err(stringify)?;
        }

        let plot = chart.plotting_area().strip_coord_spec();
        let (pw, ph) = plot.dim_in_pixel();

        if !self.has_data {
            let style = font(st.axis * 1.1)
                .color(&RGBColor(110, 110, 110))
                .pos(Pos::new(HPos::Center, VPos::Center));
            plot.draw(&Text::new(
                "(no data)",
                ((pw / 2) as i32, (ph / 2) as i32),
                style,
            ))
            .map_err(stringify)?;
        } else {
            self.draw_series(&mut chart)?;
        }

        // Frame around the plotting area.
        plot.draw(&Rectangle::new(
            [(0, 0), (pw as i32 - 1, ph as i32 - 1)],
            RGBColor(60, 60, 60).stroke_width(1),
        ))
        .map_err(stringify)?;

        let labelled: Vec<&Series> = panel
            .series
            .iter()
            .filter(|s| !s.label.is_empty())
            .collect();
        if self.has_data && !labelled.is_empty() {
            let longest = labelled
                .iter()
                .map(|s| s.label.chars().count())
                .max()
                .unwrap_or(1);
            let legend_w = longest as f64 * 0.6 * st.legend + 70.0 * st.scale;
            let legend_h = labelled.len() as f64 * (st.legend + 8.0) + 30.0 * st.scale;
            let frac = (
                legend_w / f64::from(pw.max(1)),
                legend_h / f64::from(ph.max(1)),
            );
            let pos = legend_position(self.runs, &self.axes, frac);
            chart
                .configure_series_labels()
                .position(pos)
                .margin(st.px(12.0))
                .legend_area_size(st.px(40.0))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(170, 170, 170))
                .label_font(font(st.legend).color(&BLACK))
                .draw()
                .map_err(stringify)?;
        }
        Ok(())
    }

    fn draw_series<DB, XC>(
        &self,
        chart: &mut ChartContext<'_, DB, Cartesian2d<XC, RangedCoordf64>>,
    ) -> Result<(), String>
    where
        DB: DrawingBackend,
        XC: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    {
        let st = self.st;
        let dash = st.px(12.0) as i32;
        let gap = st.px(7.0) as i32;
        let legend_len = st.px(34.0) as i32;
        for (s, runs) in self.panel.series.iter().zip(self.runs) {
            let (r, g, b) = PALETTE[s.color % PALETTE.len()];
            let style = RGBColor(r, g, b).stroke_width(st.line_width);
            let mut first = true;
            let add_legend = |anno: &mut SeriesAnno<'_, DB>| {
                if s.label.is_empty() {
                    return;
                }
                anno.label(s.label.as_str());
                if s.dashed {
                    anno.legend(move |(x, y)| {
                        DashedPathElement::new(vec![(x, y), (x + legend_len, y)], 8, 5, style)
                    });
                } else {
                    anno.legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + legend_len, y)], style)
                    });
                }
            };
            for run in runs {
                let anno = if run.len() == 1 {
                    let dot = style.filled();
                    chart
                        .draw_series(std::iter::once(Circle::new(run[0], st.line_width + 1, dot)))
                        .map_err(stringify)?
                } else if s.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(run.iter().copied(), dash, gap, style))
                        .map_err(stringify)?
                } else {
                    chart
                        .draw_series(LineSeries::new(run.iter().copied(), style))
                        .map_err(stringify)?
                };
                if first {
                    add_legend(anno);
                    first = false;
                }
            }
            if first {
                // Nothing drawable in this series (e.g. all clipped): keep its legend entry.
                let anno = chart
                    .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                    .map_err(stringify)?;
                add_legend(anno);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("xrudder-plot-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn sample_figure() -> Figure {
        let t: Vec<f64> = (0..=400).map(|i| f64::from(i) * 0.05).collect();
        let lqr: Vec<f64> = t.iter().map(|&t| 10.0 * (1.0 - (-0.8 * t).exp())).collect();
        let l1: Vec<f64> = t
            .iter()
            .map(|&t| 10.0 * (1.0 - (-0.6 * t).exp() * (2.0 * t).cos()))
            .collect();
        let rudder: Vec<f64> = t
            .iter()
            .map(|&t| 25.0 * (-0.5 * t).exp() * (1.5 * t).cos())
            .collect();
        Figure::new("Depth step, 10 m")
            .panel(
                Panel::new("Depth response", "time [s]", "depth [m]")
                    .series(Series::new("LQR", t.clone(), lqr, 0))
                    .series(Series::new("L1AC", t.clone(), l1, 1).dashed()),
            )
            .panel(
                Panel::new("Stern-plane deflection", "time [s]", "deflection [deg]")
                    .series(Series::new("MRAC", t, rudder, 2))
                    .y_range(-20.0, 20.0),
            )
    }

    #[test]
    fn saves_png_and_svg() {
        let dir = test_dir("save");
        let (png, svg) = sample_figure().save(&dir, "step").unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(bytes.len() > 5_000, "png only {} bytes", bytes.len());
        let text = std::fs::read_to_string(&svg).unwrap();
        let head = text.trim_start();
        assert!(head.starts_with("<svg") || head.starts_with("<?xml"));
        for needle in [
            "LQR",
            "L1AC",
            "MRAC",
            "time [s]",
            "depth [m]",
            "deflection [deg]",
        ] {
            assert!(text.contains(needle), "svg lacks {needle:?}");
        }
        assert!(!dir.join("step.png.tmp").exists());
        assert!(!dir.join("step.svg.tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn nan_only_panel_saves() {
        let dir = test_dir("nan");
        let fig = Figure::new("NaN").panel(Panel::new("nothing", "time [s]", "value [-]").series(
            Series::new("bad", vec![0.0, 1.0, 2.0], vec![f64::NAN; 3], 0),
        ));
        let (png, svg) = fig.save(&dir, "nan").unwrap();
        assert!(png.exists() && svg.exists());
        assert!(std::fs::read_to_string(&svg).unwrap().contains("(no data)"));
        let empty = Figure::new("").panel(Panel::new("", "", ""));
        assert!(empty.to_png_bytes().is_ok());
        assert!(Figure::new("no panels").to_svg_string().is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn base64_rfc4648_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (input, expected) in cases {
            assert_eq!(base64(input.as_bytes()), expected);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn log_x_panel_saves() {
        let dir = test_dir("log");
        let w: Vec<f64> = (0..=250)
            .map(|i| 10f64.powf(-3.0 + f64::from(i) * 0.02))
            .collect();
        let mag: Vec<f64> = w
            .iter()
            .map(|&w| -20.0 * (1.0 + (w / 0.5).powi(2)).sqrt().log10())
            .collect();
        let fig = Figure::new("Bode").panel(
            Panel::new("Magnitude", "frequency [rad/s]", "|G| [dB]")
                .series(Series::new("plant", w, mag, 0))
                .log_x(),
        );
        let (png, svg) = fig.save(&dir, "bode").unwrap();
        assert!(std::fs::metadata(&png).unwrap().len() > 5_000);
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("0.001") && text.contains("100"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn clipping_cuts_at_bounds() {
        let runs = vec![vec![(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)]];
        let out = clip_runs(runs, -1.0, 1.0, false);
        assert_eq!(
            out,
            vec![vec![(0.0, 0.0), (0.5, 1.0)], vec![(1.5, 1.0), (2.0, 0.0)]]
        );
    }

    #[test]
    fn tick_labels_are_clean() {
        assert_eq!(linear_tick(0.30000000000000004, 1.0), "0.3");
        assert_eq!(linear_tick(-0.0, 1.0), "0");
        assert_eq!(linear_tick(15.0, 20.0), "15");
        assert_eq!(log_tick(0.0010000000000000002), "0.001");
        assert_eq!(log_tick(100.00000000000001), "100");
        assert_eq!(log_tick(1e7), "1e7");
    }
}
