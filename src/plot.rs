//! Minimal dependency-free SVG line charts for the figures in docs/.

use std::fmt::Write;

/// One data series.
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// CSS colour.
    pub color: String,
    /// Draw markers at the points (else a plain line).
    pub markers: bool,
    /// Dashed line.
    pub dashed: bool,
}

/// A chart: axis labels, ranges and series.
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub series: Vec<Series>,
    /// Free-text notes drawn under the legend.
    pub notes: Vec<String>,
}

fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(mag * 10.0);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span {
        out.push(if t.abs() < 1e-12 * span { 0.0 } else { t });
        t += step;
    }
    out
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Chart {
    /// Renders the chart as a standalone SVG document (640 × 420 px).
    pub fn to_svg(&self) -> String {
        let (w, h) = (640.0, 420.0);
        let (l, r, t, b) = (70.0, 20.0, 40.0, 55.0);
        let (x0, x1) = self.x_range;
        let (y0, y1) = self.y_range;
        let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
        let sy = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - t - b);
        let mut s = String::new();
        frame_svg(
            &mut s,
            (w, h),
            (l, r, t, b),
            self.x_range,
            self.y_range,
            &self.title,
        );
        axes_svg(&mut s, (w, h), (l, r, t, b), &self.x_label, &self.y_label);
        for (k, ser) in self.series.iter().enumerate() {
            let pts: Vec<String> = ser
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|&(x, y)| format!("{:.2},{:.2}", sx(x), sy(y)))
                .collect();
            let dash = if ser.dashed {
                r#" stroke-dasharray="6 4""#
            } else {
                ""
            };
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="1.6"{dash}/>"#,
                pts.join(" "),
                ser.color
            );
            if ser.markers {
                for p in ser
                    .points
                    .iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                {
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{:.2}" cy="{:.2}" r="3.5" fill="{}"/>"#,
                        sx(p.0),
                        sy(p.1),
                        ser.color
                    );
                }
            }
            let ly = t + 16.0 + 16.0 * k as f64;
            let lx = w - r - 230.0;
            let _ = writeln!(
                s,
                r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{}" stroke-width="2"{dash}/><text x="{}" y="{}">{}</text>"#,
                lx + 24.0,
                ser.color,
                lx + 30.0,
                ly + 4.0,
                esc(&ser.label)
            );
        }
        for (k, note) in self.notes.iter().enumerate() {
            let _ = writeln!(
                s,
                r##"<text x="{}" y="{}" fill="#444">{}</text>"##,
                w - r - 230.0,
                t + 20.0 + 16.0 * (self.series.len() + k) as f64,
                esc(note)
            );
        }
        s.push_str("</svg>\n");
        s
    }
}

/// A map of scalar values at scattered points of a plane: one coloured square per point
/// on a log₁₀ colour scale (dark blue = smallest, yellow = largest), with a colour bar.
pub struct ValueMap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    /// `(x, y, value)`; values ≤ 0 or not finite are drawn as open grey squares.
    pub points: Vec<(f64, f64, f64)>,
    /// What the colour shows.
    pub value_label: String,
    /// Decades of the colour scale below the largest value.
    pub decades: f64,
    /// Lines of text under the title (the top margin grows by a line each).
    pub notes: Vec<String>,
}

/// Colour of `t` in [0, 1] on a blue–green–yellow ramp (viridis-like).
fn ramp(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

/// Opens an SVG document of `size` px with plot margins `(left, right, top, bottom)`: white
/// background, `title`, and the x and y grid lines with their tick labels.
fn frame_svg(
    s: &mut String,
    (w, h): (f64, f64),
    (l, r, t, b): (f64, f64, f64, f64),
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    title: &str,
) {
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let sy = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - t - b);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="14">{}</text>"#,
        w / 2.0,
        esc(title)
    );
    for tx in ticks(x0, x1) {
        let _ = writeln!(
            s,
            r##"<line x1="{0:.1}" y1="{1:.1}" x2="{0:.1}" y2="{2:.1}" stroke="#ddd"/><text x="{0:.1}" y="{3:.1}" text-anchor="middle">{4}</text>"##,
            sx(tx),
            t,
            h - b,
            h - b + 16.0,
            fmt_tick(tx)
        );
    }
    for ty in ticks(y0, y1) {
        let _ = writeln!(
            s,
            r##"<line x1="{1:.1}" y1="{0:.1}" x2="{2:.1}" y2="{0:.1}" stroke="#ddd"/><text x="{3:.1}" y="{4:.1}" text-anchor="end">{5}</text>"##,
            sy(ty),
            l,
            w - r,
            l - 6.0,
            sy(ty) + 4.0,
            fmt_tick(ty)
        );
    }
}

/// The plot area's frame and the axis labels (see [`frame_svg`] for the arguments).
fn axes_svg(
    s: &mut String,
    (w, h): (f64, f64),
    (l, r, t, b): (f64, f64, f64, f64),
    x_label: &str,
    y_label: &str,
) {
    let _ = writeln!(
        s,
        r#"<rect x="{l}" y="{t}" width="{}" height="{}" fill="none" stroke="black"/>"#,
        w - l - r,
        h - t - b
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        (l + w - r) / 2.0,
        h - 12.0,
        esc(x_label)
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate(18 {}) rotate(-90)" text-anchor="middle">{}</text>"#,
        (t + h - b) / 2.0,
        esc(y_label)
    );
}

impl ValueMap {
    /// Renders the map as a standalone SVG document (640 × 480 px, 16 px taller per note).
    pub fn to_svg(&self) -> String {
        // each note takes a line of the top margin, the plot keeps its size
        let lines = self.notes.len() as f64;
        let (w, h) = (640.0, 480.0 + 16.0 * lines);
        let (l, r, t, b) = (70.0, 130.0, 40.0 + 16.0 * lines, 55.0);
        let (x0, x1) = self.x_range;
        let (y0, y1) = self.y_range;
        let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
        let sy = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - t - b);
        let vmax = self
            .points
            .iter()
            .map(|p| p.2)
            .filter(|v| v.is_finite() && *v > 0.0)
            .fold(f64::NEG_INFINITY, f64::max);
        let (lmax, lmin) = if vmax.is_finite() {
            (vmax.log10(), vmax.log10() - self.decades.max(0.1))
        } else {
            (0.0, -1.0)
        };
        let color = |v: f64| ramp((v.log10() - lmin) / (lmax - lmin));
        let mut s = String::new();
        frame_svg(
            &mut s,
            (w, h),
            (l, r, t, b),
            self.x_range,
            self.y_range,
            &self.title,
        );
        for (k, note) in self.notes.iter().enumerate() {
            let _ = writeln!(
                s,
                r##"<text x="{}" y="{}" text-anchor="middle" fill="#444">{}</text>"##,
                w / 2.0,
                40.0 + 16.0 * k as f64,
                esc(note)
            );
        }
        for &(x, y, v) in self
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
        {
            if v.is_finite() && v > 0.0 {
                let _ = writeln!(
                    s,
                    r#"<rect x="{:.2}" y="{:.2}" width="10" height="10" fill="{}"><title>({x}, {y}): {v:.3e}</title></rect>"#,
                    sx(x) - 5.0,
                    sy(y) - 5.0,
                    color(v)
                );
            } else {
                let _ = writeln!(
                    s,
                    r##"<rect x="{:.2}" y="{:.2}" width="10" height="10" fill="none" stroke="#999"><title>({x}, {y}): no value</title></rect>"##,
                    sx(x) - 5.0,
                    sy(y) - 5.0
                );
            }
        }
        axes_svg(&mut s, (w, h), (l, r, t, b), &self.x_label, &self.y_label);
        // colour bar: log10 of the value
        let (bx, bh) = (w - r + 25.0, h - t - b);
        let n = 40;
        for k in 0..n {
            let f = (k as f64 + 0.5) / n as f64;
            let _ = writeln!(
                s,
                r#"<rect x="{bx}" y="{:.2}" width="16" height="{:.2}" fill="{}"/>"#,
                t + bh * (1.0 - (k + 1) as f64 / n as f64),
                bh / n as f64 + 0.5,
                ramp(f)
            );
        }
        for k in 0..=4 {
            let f = k as f64 / 4.0;
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{:.1}">1e{:.1}</text>"#,
                bx + 20.0,
                t + bh * (1.0 - f) + 4.0,
                lmin + f * (lmax - lmin)
            );
        }
        let _ = writeln!(
            s,
            r#"<text transform="translate({} {}) rotate(-90)" text-anchor="middle">{}</text>"#,
            w - 8.0,
            t + bh / 2.0,
            esc(&self.value_label)
        );
        s.push_str("</svg>\n");
        s
    }
}

fn fmt_tick(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_cover_range_with_round_steps() {
        assert_eq!(
            ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        let t = ticks(-10.0, 10.0);
        assert_eq!(t.first(), Some(&-10.0));
        assert_eq!(t.last(), Some(&10.0));
    }

    #[test]
    fn svg_has_one_polyline_per_series() {
        let c = Chart {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            x_range: (0.0, 1.0),
            y_range: (0.0, 1.0),
            series: vec![Series {
                label: "a<b".into(),
                points: vec![(0.0, 0.0), (1.0, 1.0)],
                color: "red".into(),
                markers: true,
                dashed: false,
            }],
            notes: vec![],
        };
        let svg = c.to_svg();
        assert_eq!(svg.matches("<polyline").count(), 1);
        let m = ValueMap {
            title: "m".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            x_range: (0.0, 2.0),
            y_range: (0.0, 2.0),
            points: vec![(0.5, 0.5, 1e-2), (1.0, 1.0, 1.0), (1.5, 1.5, f64::NAN)],
            value_label: "v".into(),
            decades: 4.0,
            notes: vec!["total: f = 1".into()],
        };
        let map = m.to_svg();
        assert!(map.contains("total: f = 1") && map.contains(r#"height="496""#));
        // three point squares (one open), 40 colour-bar cells, the frame, the background
        assert_eq!(map.matches("<rect").count(), 3 + 40 + 2);
        assert!(map.contains("#fde725") && map.contains("no value"), "{map}");
        assert_eq!(ramp(0.0), "#440154");
        assert!(svg.contains("a&lt;b"));
    }
}
