//! Figures: line plots as PNG and SVG with an embedded font (no system fonts needed).
