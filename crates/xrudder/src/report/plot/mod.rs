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
//!
//! # Layout
//!
//! `figure.rs` holds the figure model ([`Figure`], [`Panel`], [`Series`], [`PALETTE`]),
//! `render.rs` the SVG and PNG output and the files, `panel.rs` the drawing of one panel
//! (frame, mesh, lines, legend), `axes.rs` the data side of a panel (ranges, clipping, tick
//! labels) and `font.rs` the embedded font and the text sizes; this file the error type and
//! [`base64`].

use std::path::PathBuf;

mod axes;
mod figure;
mod font;
mod panel;
mod render;

pub use figure::{Figure, Panel, Series, PALETTE};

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

fn stringify<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
