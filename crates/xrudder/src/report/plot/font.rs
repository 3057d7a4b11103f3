//! Text: the DejaVu Sans font embedded in the binary and registered with plotters under the
//! family name `"sans-serif"` (so rendering does not depend on the machine's fonts), and the
//! font sizes and spacings, scaled with the figure width.

use std::sync::OnceLock;

use plotters::prelude::{FontDesc, FontFamily, FontStyle};

use super::figure::DEFAULT_WIDTH_PX;

/// DejaVu Sans, embedded so that figures render identically everywhere.
static FONT_BYTES: &[u8] = include_bytes!("../../../../../assets/fonts/DejaVuSans.ttf");

/// The font family name every piece of text uses (registered by [`ensure_font`]).
const FONT_FAMILY: &str = "sans-serif";

/// Register the embedded font once; later calls report the first outcome.
pub(super) fn ensure_font() -> Result<(), String> {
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

pub(super) fn font(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::Name(FONT_FAMILY), size, FontStyle::Normal)
}

/// Font sizes and spacing, scaled with the figure width (1000 px = 1.0).
///
/// Sizes are plotters sizes: the SVG backend writes `size / 1.24` as CSS
/// `font-size`, so axis labels (20) come out at ≈16 px and ticks (18) at ≈14.5 px.
pub(super) struct TextSizes {
    pub(super) scale: f64,
    pub(super) title: f64,
    pub(super) caption: f64,
    pub(super) axis: f64,
    pub(super) tick: f64,
    pub(super) legend: f64,
    pub(super) line_width: u32,
}

impl TextSizes {
    pub(super) fn for_width(width_px: u32) -> Self {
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
    pub(super) fn px(&self, base: f64) -> u32 {
        (base * self.scale).round().max(1.0) as u32
    }

    /// Height of the band holding the figure title (0 without a title).
    pub(super) fn title_band_px(&self, title: &str) -> u32 {
        if title.trim().is_empty() {
            0
        } else {
            (self.title * 1.9).round() as u32
        }
    }
}
