//! Maps of scalar values at scattered points of a plane, on a log₁₀ colour scale.

use super::{
    centred_lines, esc, frame_svg, grid_svg, open_svg, power_of_ten, widest_label, wrap, Axis,
    Rect, FONT, LINE, TITLE_FONT,
};
use std::fmt::Write;

/// A map of scalar values at scattered points of a plane: one coloured square per point
/// on a log₁₀ colour scale (dark blue = smallest, yellow = largest), with a colour bar.
#[derive(Clone, Debug)]
pub struct ValueMap {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    /// `(x, y, value)`; values ≤ 0 or not finite are drawn as open grey squares.
    pub points: Vec<(f64, f64, f64)>,
    /// What the colour shows.
    pub value_label: String,
    /// Decades of the colour scale below the largest value.
    pub decades: f64,
    /// Lines of text under the title.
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

impl ValueMap {
    /// Renders the map as a standalone SVG document (640 px wide; the title and notes
    /// take lines above the plot, which keeps its size).
    pub fn to_svg(&self) -> String {
        let width = 640.0;
        let header: Vec<String> = wrap(&self.title, width - 40.0, TITLE_FONT);
        let notes: Vec<String> = self
            .notes
            .iter()
            .flat_map(|n| wrap(n, width - 40.0, FONT))
            .collect();
        let top = 24.0
            + (header.len() as f64 - 1.0) * (TITLE_FONT + 4.0)
            + 16.0
            + LINE * notes.len() as f64;
        let left = (34.0 + widest_label(&self.y)).max(56.0);
        let plot = Rect {
            x: left,
            y: top,
            w: width - left - 130.0,
            h: 385.0,
        };
        let height = plot.bottom() + 55.0;
        let (lmax, lmin) = self.colour_range();
        let colour = |v: f64| ramp((v.log10() - lmin) / (lmax - lmin));
        let mut s = String::new();
        open_svg(&mut s, width, height);
        centred_lines(&mut s, &header, width / 2.0, 24.0, TITLE_FONT, "black");
        let notes_top = 24.0 + header.len() as f64 * (TITLE_FONT + 4.0);
        centred_lines(&mut s, &notes, width / 2.0, notes_top, FONT, "#444");
        grid_svg(&mut s, plot, &self.x, &self.y);
        for &(x, y, v) in &self.points {
            let (Some(ux), Some(uy)) = (self.x.unit(x), self.y.unit(y)) else {
                continue;
            };
            let (px, py) = (
                plot.x + ux * plot.w - 5.0,
                plot.bottom() - uy * plot.h - 5.0,
            );
            if v.is_finite() && v > 0.0 {
                let _ = writeln!(
                    s,
                    r#"<rect x="{px:.2}" y="{py:.2}" width="10" height="10" fill="{}"><title>({x}, {y}): {v:.3e}</title></rect>"#,
                    colour(v)
                );
            } else {
                let _ = writeln!(
                    s,
                    r##"<rect x="{px:.2}" y="{py:.2}" width="10" height="10" fill="none" stroke="#999"><title>({x}, {y}): no value</title></rect>"##
                );
            }
        }
        frame_svg(&mut s, plot, &self.x.label, &self.y.label, 16.0);
        colour_bar_svg(&mut s, plot, (lmin, lmax), &self.value_label, width);
        s.push_str("</svg>\n");
        s
    }

    /// `(log₁₀ largest, log₁₀ smallest)` of the colour scale.
    fn colour_range(&self) -> (f64, f64) {
        let vmax = self
            .points
            .iter()
            .map(|p| p.2)
            .filter(|v| v.is_finite() && *v > 0.0)
            .fold(f64::NEG_INFINITY, f64::max);
        if vmax.is_finite() {
            (vmax.log10(), vmax.log10() - self.decades.max(0.1))
        } else {
            (0.0, -1.0)
        }
    }
}

/// The colour bar right of `plot`, ticked at the decades of `(lmin, lmax)` (log₁₀ units).
fn colour_bar_svg(s: &mut String, plot: Rect, (lmin, lmax): (f64, f64), label: &str, width: f64) {
    let bx = plot.right() + 25.0;
    let cells = 40;
    for k in 0..cells {
        let f = (k as f64 + 0.5) / cells as f64;
        let _ = writeln!(
            s,
            r#"<rect x="{bx:.1}" y="{:.2}" width="16" height="{:.2}" fill="{}"/>"#,
            plot.y + plot.h * (1.0 - (k + 1) as f64 / cells as f64),
            plot.h / cells as f64 + 0.5,
            ramp(f)
        );
    }
    for decade in (lmin.ceil() as i32)..=(lmax.floor() as i32) {
        let y = plot.bottom() - (decade as f64 - lmin) / (lmax - lmin) * plot.h;
        let _ = writeln!(
            s,
            r#"<line x1="{bx:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="black"/><text x="{:.1}" y="{:.1}">{}</text>"#,
            bx + 20.0,
            bx + 22.0,
            y + 4.0,
            power_of_ten(decade)
        );
    }
    let _ = writeln!(
        s,
        r#"<text transform="translate({:.1} {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        width - 12.0,
        plot.y + plot.h / 2.0,
        esc(label)
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_colour_values_on_decades_and_mark_missing_ones() {
        let m = ValueMap {
            title: "m".into(),
            x: Axis::linear("x", (0.0, 2.0)),
            y: Axis::linear("y", (0.0, 2.0)),
            points: vec![(0.5, 0.5, 1e-2), (1.0, 1.0, 1.0), (1.5, 1.5, f64::NAN)],
            value_label: "v".into(),
            decades: 4.0,
            notes: vec!["total: f = 1".into()],
        };
        let map = m.to_svg();
        assert!(map.contains("total: f = 1"));
        // three point squares (one open), 40 colour-bar cells, the frame, the background
        assert_eq!(map.matches("<rect").count(), 3 + 40 + 2);
        assert!(map.contains("#fde725") && map.contains("no value"), "{map}");
        assert_eq!(ramp(0.0), "#440154");
        // the colour bar is ticked at 10⁻⁴ … 10⁰
        for k in -4..=0 {
            assert!(map.contains(&format!(">{}<", power_of_ten(k))), "{k}");
        }
    }
}
