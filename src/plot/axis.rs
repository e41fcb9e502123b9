//! Chart axes: the map from data to the unit interval on a linear or a log₁₀ scale, the
//! ranges that frame data, and the ticks with their labels.

/// How an axis places values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scale {
    /// Position proportional to the value.
    #[default]
    Linear,
    /// Position proportional to log₁₀ of the value; values ≤ 0 have no place.
    Log,
}

/// One axis of a chart: its label (with units), the range it shows and its scale.
#[derive(Clone, Debug)]
pub struct Axis {
    pub label: String,
    /// `(low, high)` in data units; on a log axis both are > 0.
    pub range: (f64, f64),
    pub scale: Scale,
}

/// A grid line of an axis; `label` is `None` for a minor line.
#[derive(Clone, Debug, PartialEq)]
pub struct Tick {
    pub value: f64,
    pub label: Option<String>,
}

impl Axis {
    /// A linear axis over `range`.
    pub fn linear(label: impl Into<String>, range: (f64, f64)) -> Self {
        Self {
            label: label.into(),
            range,
            scale: Scale::Linear,
        }
    }

    /// A log₁₀ axis over `range` (both ends > 0).
    pub fn log(label: impl Into<String>, range: (f64, f64)) -> Self {
        Self {
            label: label.into(),
            range,
            scale: Scale::Log,
        }
    }

    /// An axis of `scale` whose range frames the finite `values` (the positive ones on a log
    /// axis) with a margin: 5 % of the span on a linear axis, a tenth of the span in decades
    /// (at least 0.1 decade) on a log axis.
    pub fn framing(
        label: impl Into<String>,
        scale: Scale,
        values: impl IntoIterator<Item = f64>,
    ) -> Self {
        Self {
            label: label.into(),
            range: framing_range(scale, values),
            scale,
        }
    }

    /// The range as drawn, in scale units (log₁₀ on a log axis), widened where it is empty
    /// or unusable so that every axis maps to a finite interval.
    fn span(&self) -> (f64, f64) {
        let (lo, hi) = match self.scale {
            Scale::Linear => self.range,
            Scale::Log => (log10_or_nan(self.range.0), log10_or_nan(self.range.1)),
        };
        match (lo.is_finite(), hi.is_finite()) {
            (true, true) if hi > lo => (lo, hi),
            (true, true) => (lo.min(hi) - 0.5, lo.max(hi) + 0.5),
            (true, false) => (lo, lo + 1.0),
            (false, true) => (hi - 1.0, hi),
            // the same frame as `framing` gives no data: [0, 1], or [0.1, 10] on a log axis
            (false, false) => match self.scale {
                Scale::Linear => (0.0, 1.0),
                Scale::Log => (-1.0, 1.0),
            },
        }
    }

    /// Position of `value` along the axis: 0 at the low end, 1 at the high end; `None` where
    /// the scale has no place for it (not finite, or ≤ 0 on a log axis).
    pub fn unit(&self, value: f64) -> Option<f64> {
        let v = match self.scale {
            Scale::Linear => value,
            Scale::Log => log10_or_nan(value),
        };
        let (lo, hi) = self.span();
        v.is_finite().then(|| (v - lo) / (hi - lo))
    }

    /// The grid lines: round steps on a linear axis; on a log axis the decades (10ᵏ, with
    /// minor lines at 2–9 × 10ᵏ) when the range spans three or more, else 1, 2, 5 × 10ᵏ
    /// (every m × 10ᵏ where those would be fewer than three), all labels in one style.
    pub fn ticks(&self) -> Vec<Tick> {
        match self.scale {
            Scale::Linear => {
                let (lo, hi) = self.span();
                linear_ticks(lo, hi)
            }
            Scale::Log => {
                let (lo, hi) = self.span();
                log_ticks(lo, hi)
            }
        }
    }
}

fn log10_or_nan(v: f64) -> f64 {
    if v > 0.0 {
        v.log10()
    } else {
        f64::NAN
    }
}

fn framing_range(scale: Scale, values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .into_iter()
        .filter(|v| v.is_finite() && (scale == Scale::Linear || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    match scale {
        _ if !lo.is_finite() => match scale {
            Scale::Linear => (0.0, 1.0),
            Scale::Log => (0.1, 10.0),
        },
        Scale::Linear => {
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                0.5f64.max(0.05 * lo.abs())
            };
            (lo - pad, hi + pad)
        }
        Scale::Log => {
            let (a, b) = (lo.log10(), hi.log10());
            let pad = (0.1 * (b - a)).max(0.1);
            (10f64.powf(a - pad), 10f64.powf(b + pad))
        }
    }
}

/// Ticks at 1, 2, 2.5 or 5 × 10ᵏ steps, about five over `[lo, hi]`.
fn linear_ticks(lo: f64, hi: f64) -> Vec<Tick> {
    let span = hi - lo;
    let mag = 10f64.powf((span / 5.0).log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(mag * 10.0);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let scientific = step < 1e-3 || lo.abs().max(hi.abs()) >= 1e5;
    (first..=last)
        .map(|k| {
            let value = k as f64 * step;
            let label = if k == 0 {
                "0".to_string()
            } else if scientific {
                significant(value)
            } else {
                fixed(value, step)
            };
            Tick {
                value,
                label: Some(label),
            }
        })
        .collect()
}

/// Log ticks over `[lo, hi]` in decades (log₁₀ units).
fn log_ticks(lo: f64, hi: f64) -> Vec<Tick> {
    let eps = 1e-9 * (hi - lo);
    let (first, last) = ((lo - eps).ceil() as i32, (hi + eps).floor() as i32);
    let inside = |v: f64| v.log10() >= lo - eps && v.log10() <= hi + eps;
    let mut ticks = Vec::new();
    if hi - lo >= 3.0 - eps {
        // at most about seven labelled decades
        let stride = (((last - first + 1) as f64) / 7.0).ceil() as i32;
        for k in (lo.floor() as i32)..=(hi.ceil() as i32) {
            let decade = 10f64.powi(k);
            if inside(decade) {
                let labelled = (k - first) % stride == 0;
                ticks.push(Tick {
                    value: decade,
                    label: labelled.then(|| power_of_ten(k)),
                });
            }
            if stride == 1 {
                for m in 2..=9 {
                    let v = m as f64 * decade;
                    if inside(v) {
                        ticks.push(Tick {
                            value: v,
                            label: None,
                        });
                    }
                }
            }
        }
        return ticks;
    }
    let values = |ms: &[u32]| -> Vec<f64> {
        ((lo.floor() as i32)..=(hi.ceil() as i32))
            .flat_map(|k| ms.iter().map(move |&m| m as f64 * 10f64.powi(k)))
            .filter(|&v| inside(v))
            .collect()
    };
    // 1, 2, 5 × 10ᵏ, or every m × 10ᵏ where those give fewer than three labels
    let mut labelled: &[u32] = &[1, 2, 5];
    if values(labelled).len() < 3 {
        labelled = &[1, 2, 3, 4, 5, 6, 7, 8, 9];
    }
    // one style for all labels: plain where every one is, else m×10ᵏ throughout
    let plain = values(labelled)
        .iter()
        .all(|v| (1e-3..1e5).contains(&v.abs()));
    let label = |v: f64| {
        if plain {
            significant(v)
        } else {
            scientific(v)
        }
    };
    ticks.extend(values(&[1, 2, 3, 4, 5, 6, 7, 8, 9]).into_iter().map(|v| {
        let m = (v / 10f64.powf(v.log10().floor())).round() as u32;
        Tick {
            value: v,
            label: labelled.contains(&m).then(|| label(v)),
        }
    }));
    ticks
}

/// `10ᵏ` with a superscript exponent.
pub fn power_of_ten(k: i32) -> String {
    format!("10{}", superscript(k))
}

fn superscript(k: i32) -> String {
    k.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
        })
        .collect()
}

/// `value` with as many decimals as `step` needs.
fn fixed(value: f64, step: f64) -> String {
    let decimals = (0..=6)
        .find(|&d| ((step * 10f64.powi(d)).round() - step * 10f64.powi(d)).abs() < 1e-6)
        .unwrap_or(6) as usize;
    let s = format!("{value:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

/// `value` to three significant figures: plain between 10⁻³ and 10⁵, else `m×10ᵏ`.
pub fn significant(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    let k = value.abs().log10().floor() as i32;
    if (-3..5).contains(&k) {
        let decimals = (2 - k).max(0) as usize;
        let s = format!("{value:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        return s;
    }
    scientific(value)
}

/// `value` as `m×10ᵏ` with up to three significant figures (`10ᵏ` when `m` is 1).
fn scientific(value: f64) -> String {
    let k = value.abs().log10().floor() as i32;
    let mantissa = value / 10f64.powi(k);
    let m = format!("{mantissa:.2}");
    let m = m.trim_end_matches('0').trim_end_matches('.');
    if m == "1" {
        power_of_ten(k)
    } else {
        format!("{m}×{}", power_of_ten(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(axis: &Axis) -> Vec<String> {
        axis.ticks().into_iter().filter_map(|t| t.label).collect()
    }

    #[test]
    fn linear_ticks_are_round_and_labelled_with_the_decimals_they_need() {
        assert_eq!(
            labels(&Axis::linear("x", (0.0, 1.0))),
            ["0", "0.2", "0.4", "0.6", "0.8", "1.0"]
        );
        assert_eq!(
            labels(&Axis::linear("x", (-10.0, 10.0))),
            ["-10", "-5", "0", "5", "10"]
        );
        assert_eq!(
            labels(&Axis::linear("x", (0.0, 5e-5))),
            ["0", "10⁻⁵", "2×10⁻⁵", "3×10⁻⁵", "4×10⁻⁵", "5×10⁻⁵"]
        );
    }

    #[test]
    fn log_axes_label_decades_and_place_values_by_their_logarithm() {
        let axis = Axis::log("e", (1e-6, 0.5));
        assert_eq!(
            labels(&axis),
            ["10⁻⁶", "10⁻⁵", "10⁻⁴", "10⁻³", "10⁻²", "10⁻¹"]
        );
        // minor lines at 2–9 × 10ᵏ: 8 per full decade, and 2, 3, 4, 5 × 10⁻¹
        let minor = axis.ticks().iter().filter(|t| t.label.is_none()).count();
        assert_eq!(minor, 5 * 8 + 4);
        let mid = axis.unit(10f64.powf(0.5 * (0.5f64.log10() - 6.0))).unwrap();
        assert!((mid - 0.5).abs() < 1e-12, "{mid}");
        assert_eq!(axis.unit(0.0), None);
        assert_eq!(axis.unit(-1.0), None);
        // twelve decades: every second one labelled
        let wide = labels(&Axis::log("e", (1e-16, 1e-4)));
        assert_eq!(
            wide,
            ["10⁻¹⁶", "10⁻¹⁴", "10⁻¹²", "10⁻¹⁰", "10⁻⁸", "10⁻⁶", "10⁻⁴"]
        );
        // under three decades: 1, 2, 5 × 10ᵏ
        assert_eq!(
            labels(&Axis::log("t", (2.0, 150.0))),
            ["2", "5", "10", "20", "50", "100"]
        );
        assert_eq!(
            labels(&Axis::log("t", (3e-3, 0.4))),
            ["0.005", "0.01", "0.02", "0.05", "0.1", "0.2"]
        );
        // one style throughout, and every m × 10ᵏ over a short range
        assert_eq!(
            labels(&Axis::log("dt", (4e-5, 3e-2))),
            [
                "5×10⁻⁵",
                "10⁻⁴",
                "2×10⁻⁴",
                "5×10⁻⁴",
                "10⁻³",
                "2×10⁻³",
                "5×10⁻³",
                "10⁻²",
                "2×10⁻²"
            ]
        );
        assert_eq!(
            labels(&Axis::log("h", (0.06, 0.4))),
            ["0.06", "0.07", "0.08", "0.09", "0.1", "0.2", "0.3", "0.4"]
        );
    }

    #[test]
    fn framing_ranges_pad_the_data_and_never_collapse() {
        let x = Axis::framing("x", Scale::Linear, [1.0, 3.0, f64::NAN]);
        assert_eq!(x.range, (0.9, 3.1));
        let y = Axis::framing("y", Scale::Log, [1e-3, 0.0, 1e-1]);
        assert!((y.range.0.log10() + 3.2).abs() < 1e-12 && (y.range.1.log10() + 0.8).abs() < 1e-12);
        let flat = Axis::framing("z", Scale::Linear, [2.0, 2.0]);
        assert!(flat.range.0 < 2.0 && flat.range.1 > 2.0);
        let empty = Axis::log("e", (0.0, 0.0));
        assert_eq!(empty.unit(1.0), Some(0.5));
    }
}
