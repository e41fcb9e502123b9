//! Line and point charts with error bars, and the placement of their legend.

use super::{
    centred_lines, esc, frame_svg, grid_svg, open_svg, text_width, widest_label, wrap, Axis, Rect,
    FONT, LINE, TITLE_FONT,
};
use std::fmt::Write;

/// Width of every chart (px): a column of docs/ at full size.
const WIDTH: f64 = 640.0;
/// Height of the plot frame (px).
const PLOT_HEIGHT: f64 = 300.0;
/// Margin kept free around the legend's box when testing it against the data (px): a
/// marker's radius and a little air.
const CLEARANCE: f64 = 5.0;
/// Radius of a marker (px).
const MARKER: f64 = 3.5;

/// One data series: a line through its points, optionally with markers and error bars.
#[derive(Clone, Debug, Default)]
pub struct Series {
    pub label: String,
    /// `(x, y)` in data units; a point the axes cannot place breaks the line.
    pub points: Vec<(f64, f64)>,
    /// The `(low, high)` bounds of each point's y, drawn as error bars (empty: none).
    pub y_bounds: Vec<(f64, f64)>,
    /// CSS colour.
    pub color: String,
    /// Draw markers at the points (else a plain line).
    pub markers: bool,
    /// Dashed line.
    pub dashed: bool,
}

impl Series {
    /// A plain solid line.
    pub fn new(label: impl Into<String>, color: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            color: color.into(),
            ..Self::default()
        }
    }

    /// With a marker at each point.
    pub fn with_markers(mut self) -> Self {
        self.markers = true;
        self
    }

    /// With a dashed line.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }

    /// With error bars from `bounds[i].0` to `bounds[i].1` at point `i`.
    pub fn with_y_bounds(mut self, bounds: Vec<(f64, f64)>) -> Self {
        self.y_bounds = bounds;
        self
    }

    /// With symmetric error bars of ± `errors[i]` at point `i`.
    pub fn with_y_errors(self, errors: &[f64]) -> Self {
        let bounds = self
            .points
            .iter()
            .zip(errors)
            .map(|(p, e)| (p.1 - e, p.1 + e))
            .collect();
        self.with_y_bounds(bounds)
    }
}

/// A chart: a title, two axes, the series and free-text notes (printed under the chart).
#[derive(Clone, Debug)]
pub struct Chart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    pub notes: Vec<String>,
}

/// One legend entry: its series and its label broken into lines.
struct Entry<'a> {
    series: &'a Series,
    lines: Vec<String>,
}

impl Entry<'_> {
    fn width(&self) -> f64 {
        30.0 + self
            .lines
            .iter()
            .map(|l| text_width(l, FONT))
            .fold(0.0, f64::max)
    }

    fn height(&self) -> f64 {
        LINE * self.lines.len() as f64
    }
}

/// Where everything of a chart goes (px).
struct Layout<'a> {
    height: f64,
    title: Vec<String>,
    plot: Rect,
    /// The legend's entries with their top-left corners.
    legend: Vec<(Entry<'a>, (f64, f64))>,
    /// The legend's box when it sits inside the frame.
    legend_box: Option<Rect>,
    notes: Vec<String>,
    notes_top: f64,
}

impl Chart {
    /// Renders the chart as a standalone SVG document, 640 px wide and as tall as its title,
    /// legend and notes need.
    pub fn to_svg(&self) -> String {
        let layout = self.layout();
        let plot = layout.plot;
        let mut s = String::new();
        open_svg(&mut s, WIDTH, layout.height);
        centred_lines(
            &mut s,
            &layout.title,
            WIDTH / 2.0,
            24.0,
            TITLE_FONT,
            "black",
        );
        grid_svg(&mut s, plot, &self.x, &self.y);
        let _ = writeln!(
            s,
            r#"<clipPath id="frame"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/></clipPath><g clip-path="url(#frame)">"#,
            plot.x, plot.y, plot.w, plot.h
        );
        for series in &self.series {
            self.series_svg(&mut s, series, plot);
        }
        s.push_str("</g>\n");
        frame_svg(&mut s, plot, &self.x.label, &self.y.label, 16.0);
        if let Some(b) = layout.legend_box {
            let _ = writeln!(
                s,
                r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="white" stroke="#bbb"/>"##,
                b.x, b.y, b.w, b.h
            );
        }
        for (entry, corner) in &layout.legend {
            legend_entry_svg(&mut s, entry, *corner);
        }
        for (k, line) in layout.notes.iter().enumerate() {
            let _ = writeln!(
                s,
                r##"<text x="16" y="{:.1}" fill="#444">{}</text>"##,
                layout.notes_top + 12.0 + LINE * k as f64,
                esc(line)
            );
        }
        s.push_str("</svg>\n");
        s
    }

    /// Pixel position of a data point, if the axes can place it.
    fn pixel(&self, plot: Rect, (x, y): (f64, f64)) -> Option<(f64, f64)> {
        Some((
            plot.x + self.x.unit(x)? * plot.w,
            plot.bottom() - self.y.unit(y)? * plot.h,
        ))
    }

    /// Every segment the series draws in `plot`: its line (broken where a point cannot be
    /// placed), its error bars, and each point (a segment of length zero).
    fn segments(&self, series: &Series, plot: Rect) -> Vec<((f64, f64), (f64, f64))> {
        let pixels: Vec<Option<(f64, f64)>> =
            series.points.iter().map(|&p| self.pixel(plot, p)).collect();
        let mut out: Vec<_> = pixels
            .windows(2)
            .filter_map(|w| Some((w[0]?, w[1]?)))
            .collect();
        out.extend(pixels.iter().flatten().map(|&p| (p, p)));
        out.extend(self.error_bars(series, plot));
        out
    }

    fn error_bars(&self, series: &Series, plot: Rect) -> Vec<((f64, f64), (f64, f64))> {
        series
            .points
            .iter()
            .zip(&series.y_bounds)
            .filter_map(|(&(x, _), &(lo, hi))| {
                // a bound the axis cannot place (≤ 0 on a log axis) runs off the frame
                let bottom = self
                    .pixel(plot, (x, lo))
                    .map_or(plot.bottom() + 1.0, |p| p.1);
                let top = self.pixel(plot, (x, hi))?;
                Some(((top.0, bottom), top))
            })
            .collect()
    }

    fn series_svg(&self, s: &mut String, series: &Series, plot: Rect) {
        let dash = if series.dashed {
            r#" stroke-dasharray="6 4""#
        } else {
            ""
        };
        let pixels: Vec<Option<(f64, f64)>> =
            series.points.iter().map(|&p| self.pixel(plot, p)).collect();
        for run in pixels.split(|p| p.is_none()).filter(|r| r.len() > 1) {
            let pts: Vec<String> = run
                .iter()
                .flatten()
                .map(|(x, y)| format!("{x:.2},{y:.2}"))
                .collect();
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.6"{dash}/>"#,
                pts.join(" "),
                series.color
            );
        }
        for (bottom, top) in self.error_bars(series, plot) {
            let _ = writeln!(
                s,
                r#"<path d="M{0:.2},{1:.2}V{2:.2}M{3:.2},{1:.2}h8M{3:.2},{2:.2}h8" stroke="{4}" stroke-width="1.2" fill="none"/>"#,
                top.0,
                bottom.1,
                top.1,
                top.0 - 4.0,
                series.color
            );
        }
        if series.markers {
            for (x, y) in pixels.iter().flatten() {
                let _ = writeln!(
                    s,
                    r#"<circle cx="{x:.2}" cy="{y:.2}" r="{MARKER}" fill="{}"/>"#,
                    series.color
                );
            }
        }
    }

    fn layout(&self) -> Layout<'_> {
        let title = wrap(&self.title, WIDTH - 40.0, TITLE_FONT);
        let top = 24.0 + (title.len() as f64 - 1.0) * (TITLE_FONT + 4.0) + 16.0;
        let left = (34.0 + widest_label(&self.y)).max(56.0);
        let right = (widest_label(&self.x) / 2.0 + 4.0).max(20.0);
        let plot = Rect {
            x: left,
            y: top,
            w: WIDTH - left - right,
            h: PLOT_HEIGHT,
        };
        let below = plot.bottom() + 2.2 * LINE + 14.0;
        let (legend, legend_box, legend_height) = match self.legend_inside(plot) {
            Some((entries, b)) => (entries, Some(b), 0.0),
            None => self.legend_below(plot, below),
        };
        let notes: Vec<String> = self
            .notes
            .iter()
            .flat_map(|n| wrap(n, WIDTH - 32.0, FONT))
            .collect();
        let notes_top = below + legend_height;
        Layout {
            height: (notes_top + LINE * notes.len() as f64 + 8.0).ceil(),
            title,
            plot,
            legend,
            legend_box,
            notes,
            notes_top,
        }
    }

    fn entries(&self, width: f64) -> Vec<Entry<'_>> {
        self.series
            .iter()
            .filter(|s| !s.label.is_empty())
            .map(|series| Entry {
                series,
                lines: wrap(&series.label, width, FONT),
            })
            .collect()
    }

    /// The legend inside the frame, at the first place no data pass under: a corner (top
    /// right, top left, bottom right, bottom left), else the middle of a side (right, left,
    /// top, bottom); `None` if none is free or the legend is too large to sit inside.
    #[allow(clippy::type_complexity)]
    fn legend_inside(&self, plot: Rect) -> Option<(Vec<(Entry<'_>, (f64, f64))>, Rect)> {
        let entries = self.entries(0.55 * plot.w - 40.0);
        if entries.is_empty() {
            return None;
        }
        let w = entries.iter().map(Entry::width).fold(0.0, f64::max) + 12.0;
        let h = entries.iter().map(Entry::height).sum::<f64>() + 8.0;
        if w > 0.6 * plot.w || h > 0.5 * plot.h {
            return None;
        }
        let segments: Vec<_> = self
            .series
            .iter()
            .flat_map(|s| self.segments(s, plot))
            .collect();
        let (l, r) = (plot.x + 8.0, plot.right() - 8.0 - w);
        let (t, b) = (plot.y + 8.0, plot.bottom() - 8.0 - h);
        let (centre, middle) = (plot.x + (plot.w - w) / 2.0, plot.y + (plot.h - h) / 2.0);
        let places = [
            (r, t),
            (l, t),
            (r, b),
            (l, b),
            (r, middle),
            (l, middle),
            (centre, t),
            (centre, b),
        ];
        let corner = places.into_iter().find(|&(x, y)| {
            let area = Rect { x, y, w, h }.grown(CLEARANCE);
            !segments.iter().any(|&(p, q)| area.meets_segment(p, q))
        })?;
        let mut y = corner.1 + 4.0;
        let placed = entries
            .into_iter()
            .map(|e| {
                let at = (corner.0 + 6.0, y);
                y += e.height();
                (e, at)
            })
            .collect();
        Some((
            placed,
            Rect {
                x: corner.0,
                y: corner.1,
                w,
                h,
            },
        ))
    }

    /// The legend below the frame from `top`, in as many columns as fit the page; returns
    /// the placed entries, no box, and the height taken.
    #[allow(clippy::type_complexity)]
    fn legend_below(
        &self,
        plot: Rect,
        top: f64,
    ) -> (Vec<(Entry<'_>, (f64, f64))>, Option<Rect>, f64) {
        let entries = self.entries(WIDTH - 32.0 - 30.0);
        if entries.is_empty() {
            return (Vec::new(), None, 0.0);
        }
        let column = entries.iter().map(Entry::width).fold(0.0, f64::max) + 20.0;
        let columns = (((WIDTH - 32.0) / column).floor() as usize).clamp(1, entries.len());
        let left = if plot.x + columns as f64 * column <= WIDTH - 16.0 {
            plot.x
        } else {
            16.0
        };
        let mut placed = Vec::new();
        let mut y = top;
        let mut rows = entries.into_iter().peekable();
        while rows.peek().is_some() {
            let row: Vec<Entry> = rows.by_ref().take(columns).collect();
            let height = row.iter().map(Entry::height).fold(0.0, f64::max);
            for (k, e) in row.into_iter().enumerate() {
                placed.push((e, (left + k as f64 * column, y)));
            }
            y += height;
        }
        (placed, None, y - top + 6.0)
    }
}

/// A legend entry with its top-left corner at `(x, y)`: the line (and marker) of the
/// series, then its label.
fn legend_entry_svg(s: &mut String, entry: &Entry, (x, y): (f64, f64)) {
    let series = entry.series;
    let dash = if series.dashed {
        r#" stroke-dasharray="6 4""#
    } else {
        ""
    };
    let mid = y + LINE / 2.0;
    let _ = writeln!(
        s,
        r#"<line x1="{x:.1}" y1="{mid:.1}" x2="{:.1}" y2="{mid:.1}" stroke="{}" stroke-width="2"{dash}/>"#,
        x + 24.0,
        series.color
    );
    if series.markers {
        let _ = writeln!(
            s,
            r#"<circle cx="{:.1}" cy="{mid:.1}" r="{MARKER}" fill="{}"/>"#,
            x + 12.0,
            series.color
        );
    }
    for (k, line) in entry.lines.iter().enumerate() {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
            x + 30.0,
            mid + 4.0 + LINE * k as f64,
            esc(line)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::Scale;

    fn chart(series: Vec<Series>) -> Chart {
        Chart {
            title: "t".into(),
            x: Axis::linear("x", (0.0, 1.0)),
            y: Axis::linear("y", (0.0, 1.0)),
            series,
            notes: vec![],
        }
    }

    /// No drawn segment of any series passes under the legend's box.
    fn legend_is_clear(c: &Chart) -> bool {
        let layout = c.layout();
        let Some(b) = layout.legend_box else {
            // below the frame: under every pixel of the plot
            return layout
                .legend
                .iter()
                .all(|(_, (_, y))| *y > layout.plot.bottom());
        };
        c.series
            .iter()
            .flat_map(|s| c.segments(s, layout.plot))
            .all(|(p, q)| !b.meets_segment(p, q))
    }

    #[test]
    fn the_legend_goes_to_a_free_corner_or_below_the_frame() {
        let rising = Series::new("rising", "red", vec![(0.0, 0.0), (1.0, 1.0)]);
        let c = chart(vec![rising.clone()]);
        let b = c.layout().legend_box.expect("a short legend fits a corner");
        // the diagonal runs through the top right: the legend takes the top left
        assert!(b.x < c.layout().plot.x + 20.0, "{b:?}");
        assert!(legend_is_clear(&c));
        // markers all over the frame: no corner is free, the legend goes under the frame
        // and the chart grows
        let grid = (0..=100).map(|k| ((k % 10) as f64 / 9.0, (k / 10) as f64 / 9.0));
        let corners = Series::new("grid", "blue", grid.collect()).with_markers();
        let boxed = chart(vec![rising, corners]);
        let layout = boxed.layout();
        assert!(layout.legend_box.is_none());
        assert!(layout.height > chart(vec![]).layout().height);
        assert!(legend_is_clear(&boxed));
    }

    #[test]
    fn error_bars_count_as_data_for_the_legend() {
        // a flat line low in the frame whose error bars reach the top: no free corner
        // above, and the bars are drawn with caps
        let points: Vec<(f64, f64)> = (0..=10).map(|k| (k as f64 / 10.0, 0.5)).collect();
        let bars = Series::new("bars", "black", points).with_y_errors(&[0.49; 11]);
        let c = chart(vec![bars]);
        assert!(legend_is_clear(&c));
        assert_eq!(c.to_svg().matches("<path").count(), 11);
    }

    #[test]
    fn log_axes_clip_and_break_lines_where_values_cannot_be_placed() {
        let c = Chart {
            title: "a long title ".repeat(8),
            x: Axis::log("time (s)", (1.0, 1000.0)),
            y: Axis::framing("error", Scale::Log, [1e-5, 1e-2]),
            series: vec![Series::new(
                "with a zero",
                "green",
                vec![
                    (1.0, 1e-5),
                    (3.0, 1e-3),
                    (10.0, 0.0),
                    (30.0, 1e-2),
                    (100.0, 1e-4),
                ],
            )],
            notes: vec!["note ".repeat(40)],
        };
        let svg = c.to_svg();
        // the zero splits the line in two
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains(r#"clip-path="url(#frame)""#));
        assert!(svg.contains(">10⁻⁴<") && svg.contains(">10²<"));
        let layout = c.layout();
        assert!(layout.title.len() > 1 && layout.notes.len() > 1);
        assert!(legend_is_clear(&c));
    }
}
