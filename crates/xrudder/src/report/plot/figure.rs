//! The figure model: a [`Figure`] is a column of [`Panel`]s, each holding [`Series`]; plain
//! data with builder methods, drawn by `render.rs`.

/// Default figure width in pixels.
pub(super) const DEFAULT_WIDTH_PX: u32 = 1000;
/// Default height of one panel in pixels.
pub(super) const DEFAULT_PANEL_HEIGHT_PX: u32 = 320;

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
    /// Draw each point as a marker (a filled dot) and no line between them.
    pub markers: bool,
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
            markers: false,
        }
    }

    /// Draw each point of this series as a marker, with no line (e.g. marked points on a
    /// curve).
    pub fn markers(mut self) -> Self {
        self.markers = true;
        self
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
    /// Fixed x range `(lo, hi)` of a linear x axis (lines are clipped at the frame);
    /// `None` (or an invalid range, or a log-x panel) means automatic.
    pub x_range: Option<(f64, f64)>,
    /// Logarithmic x axis (x values ≤ 0 are skipped).
    pub log_x: bool,
    /// Category names of a linear x axis: the k-th (from 0) labels x = k + 1 and no other
    /// tick is labelled (bar groups); empty for a numeric axis.
    pub x_categories: Vec<String>,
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
            x_range: None,
            log_x: false,
            x_categories: Vec::new(),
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

    /// Fix the x range of a linear x axis to `lo..hi` (lines are clipped at the frame; with
    /// [`Panel::y_range`] this gives e.g. a Nyquist plane of chosen extent).
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Label the x axis with categories: x = 1, 2, … carry `names` and the x range is
    /// 0.5 to n + 0.5 unless [`Panel::x_range`] fixes another (ignored on a log-x panel).
    pub fn x_categories(mut self, names: Vec<String>) -> Self {
        self.x_categories = names;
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
}
