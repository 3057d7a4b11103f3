//! Output: a [`Figure`] as an SVG string, as PNG bytes, or saved as `<stem>.png` +
//! `<stem>.svg`, through the crate's one writer ([`crate::output`]): into a command's
//! staging directory ([`Figure::save_staged`]) or each file to `<name>.tmp` renamed over the
//! target ([`Figure::save`]), so a failure never leaves a half-written figure behind. The
//! bitmap backend encodes PNG only into a file, so PNG bytes go through a uniquely named
//! temporary file, registered with the writer (removed on Ctrl-C too).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::font::{ensure_font, font, TextSizes};
use super::panel::draw_panel;
use super::{stringify, Figure, Panel, PlotError};
use crate::output::{Staging, TempPath};

/// Smallest accepted figure width (below it the layout cannot fit).
const MIN_WIDTH_PX: u32 = 300;
/// Smallest accepted panel height.
const MIN_PANEL_HEIGHT_PX: u32 = 150;
/// Largest accepted image area in pixels (guards against absurd allocations).
const MAX_PIXELS: u64 = 64_000_000;

/// A figure written by [`Figure::save`]: its two files and the PNG it rendered (so a report
/// can embed it without rendering it again).
#[derive(Debug, Clone)]
pub struct Saved {
    /// `<stem>.png`.
    pub png_path: PathBuf,
    /// `<stem>.svg`.
    pub svg_path: PathBuf,
    /// The PNG's bytes.
    pub png: Vec<u8>,
}

impl Figure {
    /// Write PNG and SVG next to each other: `<stem>.png` and `<stem>.svg` in
    /// `dir` (created if missing). Returns both paths and the PNG bytes.
    ///
    /// Each file is written to `<name>.tmp` first and then renamed, so a
    /// failure never leaves a half-written figure behind.
    pub fn save(&self, dir: &Path, stem: &str) -> Result<Saved, PlotError> {
        let png_path = dir.join(format!("{stem}.png"));
        let svg_path = dir.join(format!("{stem}.svg"));
        if stem.is_empty() || stem.contains(['/', '\\']) {
            return Err(draw_err(&png_path, format!("invalid file stem {stem:?}")));
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| draw_err(dir, format!("cannot create directory: {e}")))?;

        let svg = self.to_svg_string().map_err(|e| retarget(e, &svg_path))?;
        let png = self.to_png_bytes().map_err(|e| retarget(e, &png_path))?;
        for (path, bytes) in [(&svg_path, svg.as_bytes()), (&png_path, &png[..])] {
            crate::output::write_file(path, bytes).map_err(|e| draw_err(path, e.to_string()))?;
        }
        Ok(Saved {
            png_path,
            svg_path,
            png,
        })
    }

    /// Stage `<dir>/<stem>.png` and `<dir>/<stem>.svg` (`dir` relative to the output
    /// directory, `""` for its top) in a command's [`Staging`]. Returns both final paths and
    /// the PNG bytes. A drawing error is [`crate::Error::Numerical`], a write error names the
    /// file.
    pub fn save_staged(&self, st: &mut Staging, dir: &str, stem: &str) -> crate::Result<Saved> {
        let rel = |ext: &str| {
            if dir.is_empty() {
                format!("{stem}.{ext}")
            } else {
                format!("{dir}/{stem}.{ext}")
            }
        };
        let (png_rel, svg_rel) = (rel("png"), rel("svg"));
        let plot = |e: PlotError| crate::Error::Numerical(e.to_string());
        if stem.is_empty() || stem.contains(['/', '\\']) {
            return Err(plot(draw_err(
                &st.final_path(&png_rel),
                format!("invalid file stem {stem:?}"),
            )));
        }
        let svg = self
            .to_svg_string()
            .map_err(|e| plot(retarget(e, &st.final_path(&svg_rel))))?;
        let png = self
            .to_png_bytes()
            .map_err(|e| plot(retarget(e, &st.final_path(&png_rel))))?;
        let svg_path = st.write(&svg_rel, svg.as_bytes())?;
        let png_path = st.write(&png_rel, &png)?;
        Ok(Saved {
            png_path,
            svg_path,
            png,
        })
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
        // Registered with the writer, created (empty) under its lock, removed when dropped.
        // The rendering itself runs without the lock, so a Ctrl-C does not wait for it.
        let tmp = TempPath::new(unique_temp_png());
        tmp.create_with(|p| std::fs::File::create(p))
            .map_err(|e| draw_err(tmp.path(), format!("cannot create: {e}")))?;
        let result = self.render_png_file(tmp.path(), size);
        result.and_then(|()| {
            std::fs::read(tmp.path())
                .map_err(|e| draw_err(tmp.path(), format!("cannot read back: {e}")))
        })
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

#[cfg(test)]
mod tests {
    use super::super::{Figure, Panel, Series};
    use std::path::PathBuf;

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
        let saved = sample_figure().save(&dir, "step").unwrap();
        let (png, svg) = (saved.png_path, saved.svg_path);
        let bytes = std::fs::read(&png).unwrap();
        // The returned PNG (what a report embeds) is the file's, rendered once.
        assert_eq!(bytes, saved.png);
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
        let saved = fig.save(&dir, "nan").unwrap();
        let (png, svg) = (saved.png_path, saved.svg_path);
        assert!(png.exists() && svg.exists());
        assert!(std::fs::read_to_string(&svg).unwrap().contains("(no data)"));
        let empty = Figure::new("").panel(Panel::new("", "", ""));
        assert!(empty.to_png_bytes().is_ok());
        assert!(Figure::new("no panels").to_svg_string().is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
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
        let saved = fig.save(&dir, "bode").unwrap();
        let (png, svg) = (saved.png_path, saved.svg_path);
        assert!(std::fs::metadata(&png).unwrap().len() > 5_000);
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("0.001") && text.contains("100"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn category_axis_labels_whole_positions_only() {
        let names = ["alpha-scenario", "beta-scenario", "gamma-scenario"];
        let fig = Figure::new("bars").panel(
            Panel::new("rate", "scenario", "rate (%)")
                .x_categories(names.iter().map(|n| n.to_string()).collect())
                .series(Series::new(
                    "a",
                    vec![0.8, 0.8, 1.2, 1.2, f64::NAN, 2.8, 2.8, 3.2, 3.2],
                    vec![0.0, 50.0, 50.0, 0.0, f64::NAN, 0.0, 90.0, 90.0, 0.0],
                    0,
                )),
        );
        let svg = fig.to_svg_string().unwrap();
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| t.split_once('>').and_then(|(_, r)| r.split_once("</text>")))
            .map(|(body, _)| body.trim())
            .collect();
        for n in names {
            assert_eq!(
                texts.iter().filter(|t| **t == n).count(),
                1,
                "{n}: {texts:?}"
            );
        }
        // No numeric x tick (the y ticks are multiples of 20).
        for t in ["0.5", "1", "1.5", "2", "2.5", "3", "3.5"] {
            assert!(!texts.contains(&t), "{t}: {texts:?}");
        }
        assert!(texts.contains(&"40"), "{texts:?}");
    }
}
