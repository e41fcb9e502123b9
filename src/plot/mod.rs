//! Dependency-free SVG charts for the figures in docs/: lines and points with error bars on
//! linear or log₁₀ axes ([`Chart`]), and maps of scattered values on a log₁₀ colour scale
//! ([`ValueMap`]).
//!
//! Layout rules every chart keeps: data are clipped to the plot frame; a legend sits in a
//! corner of the frame only where no data, error bar or marker passes under it, and below
//! the frame otherwise; notes and long titles wrap to the page width and sit outside the
//! frame.

mod axis;
mod chart;
mod map;

pub use axis::{power_of_ten, significant, Axis, Scale, Tick};
pub use chart::{Chart, Series};
pub use map::ValueMap;

use std::fmt::Write;

/// Font size of tick labels, legends and notes (px).
const FONT: f64 = 12.0;
/// Font size of the title (px).
const TITLE_FONT: f64 = 14.0;
/// Line height of 12 px text (px).
const LINE: f64 = 16.0;

/// An axis-aligned rectangle in SVG pixels (y grows downwards).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl Rect {
    fn right(&self) -> f64 {
        self.x + self.w
    }

    fn bottom(&self) -> f64 {
        self.y + self.h
    }

    fn grown(&self, by: f64) -> Rect {
        Rect {
            x: self.x - by,
            y: self.y - by,
            w: self.w + 2.0 * by,
            h: self.h + 2.0 * by,
        }
    }

    /// Whether the segment from `p` to `q` passes through the rectangle (Liang–Barsky).
    fn meets_segment(&self, p: (f64, f64), q: (f64, f64)) -> bool {
        let (dx, dy) = (q.0 - p.0, q.1 - p.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (den, num) in [
            (-dx, p.0 - self.x),
            (dx, self.right() - p.0),
            (-dy, p.1 - self.y),
            (dy, self.bottom() - p.1),
        ] {
            if den == 0.0 {
                if num < 0.0 {
                    return false;
                }
            } else {
                let t = num / den;
                if den < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
                if t0 > t1 {
                    return false;
                }
            }
        }
        true
    }
}

/// Width of `text` at `size` px: an upper estimate for sans-serif fonts (0.62 em a
/// character), so that boxes sized with it hold the text.
fn text_width(text: &str, size: f64) -> f64 {
    0.62 * size * text.chars().count() as f64
}

/// `text` broken at spaces into lines no wider than `width` px at `size` px (a word longer
/// than a line gets a line of its own).
fn wrap(text: &str, width: f64, size: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let candidate = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if !line.is_empty() && text_width(&candidate, size) > width {
            lines.push(std::mem::take(&mut line));
            line = word.to_string();
        } else {
            line = candidate;
        }
    }
    lines.push(line);
    lines
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The SVG header of a `width` × `height` px document with a white background.
fn open_svg(s: &mut String, width: f64, height: f64) {
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="{FONT}">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
}

/// Centred lines of text starting at baseline `y`.
fn centred_lines(s: &mut String, lines: &[String], x: f64, y: f64, size: f64, fill: &str) {
    for (k, line) in lines.iter().enumerate() {
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle" font-size="{size}" fill="{fill}">{}</text>"#,
            y + k as f64 * (size + 4.0),
            esc(line)
        );
    }
}

/// Grid lines of both axes over `plot`, with the major ticks' labels outside it.
fn grid_svg(s: &mut String, plot: Rect, x: &Axis, y: &Axis) {
    for tick in x.ticks() {
        let Some(u) = x.unit(tick.value) else {
            continue;
        };
        let px = plot.x + u * plot.w;
        let colour = if tick.label.is_some() {
            "#ddd"
        } else {
            "#f0f0f0"
        };
        let _ = writeln!(
            s,
            r#"<line x1="{px:.1}" y1="{:.1}" x2="{px:.1}" y2="{:.1}" stroke="{colour}"/>"#,
            plot.y,
            plot.bottom()
        );
        if let Some(label) = tick.label {
            let _ = writeln!(
                s,
                r#"<text x="{px:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
                plot.bottom() + LINE,
                esc(&label)
            );
        }
    }
    for tick in y.ticks() {
        let Some(u) = y.unit(tick.value) else {
            continue;
        };
        let py = plot.bottom() - u * plot.h;
        let colour = if tick.label.is_some() {
            "#ddd"
        } else {
            "#f0f0f0"
        };
        let _ = writeln!(
            s,
            r#"<line x1="{:.1}" y1="{py:.1}" x2="{:.1}" y2="{py:.1}" stroke="{colour}"/>"#,
            plot.x,
            plot.right()
        );
        if let Some(label) = tick.label {
            let _ = writeln!(
                s,
                r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
                plot.x - 6.0,
                py + 4.0,
                esc(&label)
            );
        }
    }
}

/// Widest tick label of `axis` (px).
fn widest_label(axis: &Axis) -> f64 {
    axis.ticks()
        .iter()
        .filter_map(|t| t.label.as_deref())
        .map(|l| text_width(l, FONT))
        .fold(0.0, f64::max)
}

/// The frame of `plot` and the axis labels: x under the tick labels, y rotated at the left.
fn frame_svg(s: &mut String, plot: Rect, x_label: &str, y_label: &str, y_label_x: f64) {
    let _ = writeln!(
        s,
        r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="black"/>"#,
        plot.x, plot.y, plot.w, plot.h
    );
    let _ = writeln!(
        s,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
        plot.x + plot.w / 2.0,
        plot.bottom() + 2.2 * LINE,
        esc(x_label)
    );
    let _ = writeln!(
        s,
        r#"<text transform="translate({y_label_x:.1} {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
        plot.y + plot.h / 2.0,
        esc(y_label)
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_meet_a_rectangle_only_when_they_cross_it() {
        let r = Rect {
            x: 0.0,
            y: 0.0,
            w: 10.0,
            h: 10.0,
        };
        assert!(r.meets_segment((-5.0, 5.0), (15.0, 5.0)));
        assert!(r.meets_segment((5.0, 5.0), (5.0, 5.0)));
        assert!(!r.meets_segment((-5.0, -1.0), (15.0, -1.0)));
        assert!(!r.meets_segment((11.0, 0.0), (20.0, 10.0)));
        assert!(r.meets_segment((-1.0, 5.0), (5.0, -1.0)));
    }

    #[test]
    fn wrapped_lines_fit_their_width() {
        let text = "Δy_ref = 0.794536 a (level 3, AB2, dt = 5e-5); errors below 1e-6 drawn at 1e-6";
        let lines = wrap(text, 200.0, FONT);
        assert!(lines.len() > 1);
        assert!(
            lines.iter().all(|l| text_width(l, FONT) <= 200.0),
            "{lines:?}"
        );
        assert_eq!(lines.join(" "), text);
    }
}
