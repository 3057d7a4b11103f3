//! Drawing one panel with plotters: the chart with its caption, mesh and axis labels (room
//! for the tick labels estimated from the widest one), the lines (solid, dashed, or a dot
//! for a single point), "(no data)" for an empty panel, the frame, and the legend in the
//! corner that covers the fewest data points.

use plotters::chart::SeriesAnno;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::axes::{
    clip_runs, finite_runs, linear_tick, linear_x_range, log_tick, log_x_range, padded_range, Axes,
};
use super::font::{font, TextSizes};
use super::{stringify, Panel, Series, PALETTE};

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
pub(super) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    st: &TextSizes,
) -> Result<(), String> {
    let runs: Vec<Vec<Vec<(f64, f64)>>> = panel
        .series
        .iter()
        .map(|s| {
            let runs = finite_runs(s, panel.log_x);
            if s.markers {
                // A marker series: every point on its own (drawn as a dot, clipped alone).
                runs.into_iter().flatten().map(|p| vec![p]).collect()
            } else {
                runs
            }
        })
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
    let categories = (!panel.log_x && !panel.x_categories.is_empty())
        .then_some((0.5, panel.x_categories.len() as f64 + 0.5));
    let fixed_x = panel
        .x_range
        .filter(|&(lo, hi)| !panel.log_x && lo.is_finite() && hi.is_finite() && lo < hi)
        .or(categories);
    let x = match (fixed_x, has_data, panel.log_x) {
        (Some(r), _, _) => r,
        (None, true, true) => log_x_range(xlo, xhi),
        (None, true, false) => linear_x_range(xlo, xhi),
        (None, false, true) => (1.0, 10.0),
        (None, false, false) => (0.0, 1.0),
    };
    let runs = match fixed_y {
        Some((lo, hi)) => runs
            .into_iter()
            .map(|r| clip_runs(r, lo, hi, panel.log_x))
            .collect(),
        None => runs,
    };
    let swap = |r: Vec<Vec<(f64, f64)>>| -> Vec<Vec<(f64, f64)>> {
        r.into_iter()
            .map(|run| run.into_iter().map(|(x, y)| (y, x)).collect())
            .collect()
    };
    let runs = match fixed_x {
        // Clip in x as in y, on the swapped coordinates (a linear axis).
        Some((lo, hi)) => runs
            .into_iter()
            .map(|r| swap(clip_runs(swap(r), lo, hi, false)))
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
        let categories = if log_x {
            &[][..]
        } else {
            &panel.x_categories[..]
        };
        let fmt_x = move |v: &f64| {
            if log_x {
                log_tick(*v)
            } else if !categories.is_empty() {
                // Only whole positions 1..=n carry a label (their category's name).
                let k = v.round();
                if (v - k).abs() < 1e-9 * x_span.max(1.0) && k >= 1.0 {
                    categories.get(k as usize - 1).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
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
            } else if !categories.is_empty() {
                // A tick step of at most 1 puts a tick on every whole position.
                mesh.x_labels(categories.len() + 2).x_max_light_lines(1);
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
        let marker = st.line_width + 4;
        for (s, runs) in self.panel.series.iter().zip(self.runs) {
            let (r, g, b) = PALETTE[s.color % PALETTE.len()];
            let style = RGBColor(r, g, b).stroke_width(st.line_width);
            let mut first = true;
            let add_legend = |anno: &mut SeriesAnno<'_, DB>| {
                if s.label.is_empty() {
                    return;
                }
                anno.label(s.label.as_str());
                if s.markers {
                    let dot = style.filled();
                    anno.legend(move |(x, y)| Circle::new((x + legend_len / 2, y), marker, dot));
                } else if s.dashed {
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
                    let size = if s.markers { marker } else { st.line_width + 1 };
                    chart
                        .draw_series(std::iter::once(Circle::new(run[0], size, dot)))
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
