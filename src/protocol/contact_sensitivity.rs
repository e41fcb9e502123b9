//! How much an unresolved close passage's Δy depends on the contact repulsion's range,
//! as measured by the near-contact study (`cargo run --release --example near_contact`,
//! docs/near-contact.md), whose table is compiled in: the warning of a run quotes the
//! figure measured nearest to its own mesh level and offset.

/// The study's table: `level,y0,contact_range_edges,status,delta_y,…` per run.
const STUDY: &str = include_str!("../../docs/results/near_contact.csv");

/// One measured sensitivity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensitivity {
    /// Mesh level and initial offset y0 (a) of the measured pair.
    pub level: u32,
    pub y0: f64,
    /// `|Δy(2 edges) − Δy(1 edge)| / |Δy(1 edge)|`: the relative change of Δy when
    /// `solver.contact_range` goes from 1 to 2 mean edge lengths.
    pub relative_change: f64,
}

/// Every (level, y0) of the study at which both ranges completed.
pub fn measured() -> Vec<Sensitivity> {
    let mut by_range: Vec<(u32, f64, f64, f64)> = Vec::new();
    for line in STUDY.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 5 || f[3] != "complete" {
            continue;
        }
        let (Ok(level), Ok(y0), Ok(range), Ok(dy)) = (
            f[0].parse::<u32>(),
            f[1].parse::<f64>(),
            f[2].parse::<f64>(),
            f[4].parse::<f64>(),
        ) else {
            continue;
        };
        by_range.push((level, y0, range, dy));
    }
    let at = |level: u32, y0: f64, range: f64| {
        by_range
            .iter()
            .find(|r| r.0 == level && r.1 == y0 && r.2 == range)
            .map(|r| r.3)
    };
    let mut out: Vec<Sensitivity> = Vec::new();
    for &(level, y0, range, dy1) in &by_range {
        if range != 1.0 || dy1 == 0.0 {
            continue;
        }
        if let Some(dy2) = at(level, y0, 2.0) {
            out.push(Sensitivity {
                level,
                y0,
                relative_change: ((dy2 - dy1) / dy1).abs(),
            });
        }
    }
    out
}

/// The measurement nearest to a run at mesh `level` and offset `y0` (a): the same level
/// if measured, else the nearest level; at that level the nearest y0.
pub fn nearest(level: u32, y0: f64) -> Option<Sensitivity> {
    let all = measured();
    let best_level = all
        .iter()
        .map(|s| s.level)
        .min_by_key(|l| l.abs_diff(level))?;
    all.into_iter()
        .filter(|s| s.level == best_level)
        .min_by(|a, b| (a.y0 - y0).abs().total_cmp(&(b.y0 - y0).abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_study_table_is_read() {
        let all = measured();
        assert!(all.len() >= 8, "{all:?}");
        let s = nearest(3, 0.5).expect("level 3 measured");
        assert_eq!((s.level, s.y0), (3, 0.5));
        assert!(s.relative_change > 0.01 && s.relative_change < 1.0, "{s:?}");
        assert_eq!(nearest(9, 0.45).map(|s| (s.level, s.y0)), Some((3, 0.5)));
    }
}
