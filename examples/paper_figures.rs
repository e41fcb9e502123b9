//! The paper's simulated figures (Gires et al. 2014) from the runs of
//! `examples/paper_figures.sh`: collects their `vesipair run --json` summaries into
//! `docs/results/paper_figures.csv`, fits the empirical law's ξ per Ca, and draws one
//! chart per figure (`docs/results/paper_{curves,offsets,vorticity,polydispersity}.svg`)
//! with the derived numbers in `docs/results/paper_figures.json` (docs/reproduction.md).
//!
//! `cargo run --release --example paper_figures -- DIR` (seconds: it runs nothing);
//! `-- --replot` redraws from the CSV.
//!
//! Error bars: ±3 % of Δy, the largest level-3 against level-4 difference of the level
//! studies (1.5 % at y0 = 0.5 a, 2.4 % at 0.25 a, 2.8 % at 1.5 a; docs/near-contact.md,
//! docs/solver-core.md); Δz bars ±3 % of Δy as well, its error being of that size in a.
use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::Path;
use vesipair::plot::{Axis, Chart, Series};

const CSV: &str = "docs/results/paper_figures.csv";
const JSON: &str = "docs/results/paper_figures.json";
const OUT: &str = "docs/results/paper_";
/// Relative discretisation error of a level-3 Δy (see the module comment).
const LEVEL3_ERROR: f64 = 0.03;
const COLOURS: [&str; 5] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"];

/// One run: its case name (`<figure>-<variant>-v<y0/R0>` or `vorticity-z<z0>`) and
/// summary numbers (lengths in a).
#[derive(Debug, Clone)]
struct Row {
    case: String,
    figure: String,
    variant: String,
    y0: f64,
    z0: f64,
    r0: f64,
    capillary: f64,
    delta_y: f64,
    delta_z: f64,
    min_gap: f64,
    contact_steps: u64,
    steps: u64,
    wall_seconds: f64,
}

const HEADER: &str = "case,figure,variant,y0,z0,r0,capillary,delta_y,delta_z,min_gap,contact_steps,steps,wall_seconds";

impl Row {
    fn from_summary(case: &str, v: &Value) -> Option<Row> {
        let num = |k: &str| v.get(k).and_then(Value::as_f64);
        let (figure, rest) = case.split_once('-')?;
        let variant = match figure {
            "vorticity" => String::new(),
            _ => rest.rsplit_once("-v")?.0.to_string(),
        };
        Some(Row {
            case: case.to_string(),
            figure: figure.to_string(),
            variant,
            y0: num("y0")?,
            z0: num("z0")?,
            r0: num("r0")?,
            capillary: num("capillary")?,
            delta_y: num("delta_y")?,
            delta_z: num("delta_z")?,
            min_gap: num("min_gap")?,
            contact_steps: v.get("contact_steps")?.as_u64()?,
            steps: v.get("steps")?.as_u64()?,
            wall_seconds: num("wall_seconds")?,
        })
    }

    fn csv(&self) -> String {
        format!(
            "{},{},{},{:.6},{:.6},{:.6},{},{:.6},{:.3e},{:.5},{},{},{:.1}",
            self.case,
            self.figure,
            self.variant,
            self.y0,
            self.z0,
            self.r0,
            self.capillary,
            self.delta_y,
            self.delta_z,
            self.min_gap,
            self.contact_steps,
            self.steps,
            self.wall_seconds
        )
    }

    fn parse(line: &str) -> Result<Row> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 13 {
            bail!("{CSV}: expected 13 fields, got {}: {line}", f.len());
        }
        let n = |i: usize| -> Result<f64> {
            f[i].parse()
                .with_context(|| format!("{CSV}: field {i} of {line}"))
        };
        Ok(Row {
            case: f[0].into(),
            figure: f[1].into(),
            variant: f[2].into(),
            y0: n(3)?,
            z0: n(4)?,
            r0: n(5)?,
            capillary: n(6)?,
            delta_y: n(7)?,
            delta_z: n(8)?,
            min_gap: n(9)?,
            contact_steps: n(10)? as u64,
            steps: n(11)? as u64,
            wall_seconds: n(12)?,
        })
    }
}

/// The paper's empirical law Δy/R0 = ((y0/R0)⁴ + ξ)^{1/4} − y0/R0.
fn law(y: f64, xi: f64) -> f64 {
    (y.powi(4) + xi).powf(0.25) - y
}

/// Least-squares ξ of the law to (y0/R0, Δy/R0) points: golden-section search on ln ξ.
fn fit_xi(points: &[(f64, f64)]) -> f64 {
    let cost = |ln_xi: f64| -> f64 {
        points
            .iter()
            .map(|(y, d)| (law(*y, ln_xi.exp()) - d).powi(2))
            .sum()
    };
    let (mut a, mut b) = ((1e-3f64).ln(), (100.0f64).ln());
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..100 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if cost(c) < cost(d) {
            b = d;
        } else {
            a = c;
        }
    }
    ((a + b) / 2.0).exp()
}

fn collect(dir: &Path) -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    let entries = std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?;
    for e in entries {
        let path = e?.path();
        if path.extension().and_then(|x| x.to_str()) != Some("json") {
            continue;
        }
        let case = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        let text = std::fs::read_to_string(&path)?;
        let v: Value =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        if v.get("status").and_then(Value::as_str) != Some("complete") {
            eprintln!("{case}: not complete, left out");
            continue;
        }
        match Row::from_summary(&case, &v) {
            Some(r) => rows.push(r),
            None => eprintln!("{case}: not a case of paper_figures.sh, left out"),
        }
    }
    rows.sort_by(|a, b| {
        (&a.figure, &a.variant)
            .cmp(&(&b.figure, &b.variant))
            .then(a.y0.total_cmp(&b.y0))
            .then(a.z0.total_cmp(&b.z0))
    });
    Ok(rows)
}

fn main() -> Result<()> {
    let arg = std::env::args().nth(1);
    let rows = match arg.as_deref() {
        Some("--replot") => {
            let text = std::fs::read_to_string(CSV).with_context(|| format!("reading {CSV}"))?;
            text.lines()
                .skip(1)
                .map(Row::parse)
                .collect::<Result<_>>()?
        }
        Some(dir) => {
            let rows = collect(Path::new(dir))?;
            let mut csv = String::from(HEADER) + "\n";
            for r in &rows {
                csv += &(r.csv() + "\n");
            }
            std::fs::write(CSV, csv).with_context(|| format!("writing {CSV}"))?;
            rows
        }
        None => bail!("usage: paper_figures DIR | --replot"),
    };
    if rows.is_empty() {
        bail!("no complete runs");
    }
    let curves = curves_chart(&rows)?;
    let offsets = offsets_chart(&rows)?;
    let vorticity = vorticity_chart(&rows)?;
    let poly = polydispersity_chart(&rows)?;
    let wall: f64 = rows.iter().map(|r| r.wall_seconds).sum();
    let record = json!({
        "runs": rows.len(),
        "wall_seconds_summed": wall,
        "level3_error": LEVEL3_ERROR,
        "curves": curves, "offsets": offsets, "vorticity": vorticity, "polydispersity": poly,
    });
    std::fs::write(JSON, serde_json::to_string_pretty(&record)? + "\n")?;
    println!("{}", serde_json::to_string_pretty(&record)?);
    println!("wrote {CSV}, {JSON}, {OUT}{{curves,offsets,vorticity,polydispersity}}.svg");
    Ok(())
}

/// (y0/R0, Δy/R0) of a figure's variant, sorted by y0.
fn curve(rows: &[Row], figure: &str, variant: &str) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.figure == figure && r.variant == variant)
        .map(|r| (r.y0 / r.r0, r.delta_y / r.r0))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

fn with_bars(s: Series) -> Series {
    let e: Vec<f64> = s.points.iter().map(|p| p.1 * LEVEL3_ERROR).collect();
    s.with_y_errors(&e)
}

fn save(name: &str, chart: &Chart) -> Result<()> {
    let path = format!("{OUT}{name}.svg");
    std::fs::write(&path, chart.to_svg()).with_context(|| format!("writing {path}"))
}

fn law_series(label: String, xi: f64, colour: &str, xmax: f64) -> Series {
    Series::new(
        label,
        colour,
        (0..=100)
            .map(|k| k as f64 * xmax / 100.0)
            .map(|y| (y, law(y, xi)))
            .collect(),
    )
    .dashed()
}

/// Fig. 6: Δy/R0 against y0/R0 at z0 = 0 for Ca = 10, 50, 100, with ξ fitted per Ca.
fn curves_chart(rows: &[Row]) -> Result<Value> {
    let mut series = Vec::new();
    let mut out = Vec::new();
    for (k, ca) in ["ca10", "ca50", "ca100"].into_iter().enumerate() {
        let pts = curve(rows, "curve", ca);
        if pts.is_empty() {
            continue;
        }
        let xi = fit_xi(&pts);
        let beyond = pts
            .iter()
            .filter(|p| p.0 > 2.5 - 1e-9)
            .map(|p| p.1)
            .fold(0.0, f64::max);
        out.push(json!({"case": ca, "xi": xi, "max_beyond_2.5": beyond,
            "delta_y_over_r0_at_smallest": pts.first().map(|p| p.1), "points": pts}));
        let label = format!("Ca = {} (level 3), fit ξ = {xi:.2}", &ca[2..]);
        series.push(with_bars(
            Series::new(label, COLOURS[k], pts).with_markers(),
        ));
    }
    series.push(law_series(
        "law, ξ = 0.92 (experiments' fit)".into(),
        0.92,
        "#999",
        3.2,
    ));
    series.push(law_series(
        "law, ξ = 2.07 (Olla's U, ν_a = 0.9)".into(),
        2.07,
        "#555",
        3.2,
    ));
    let mut notes = vec!["paper: Δy/R0 falls from about 1 to 0, below 0.1 for y0/R0 > 2.5".into()];
    notes.push(format!(
        "bars: ±{:.0} % (level 3 against level 4)",
        LEVEL3_ERROR * 100.0
    ));
    let chart = Chart {
        title: "Interaction curves, ν = 0.95, z0 = 0, |x| = 10 a (paper fig. 6)".into(),
        x: Axis::linear("y0 / R0", (0.0, 3.2)),
        y: Axis::linear("Δy / R0", (0.0, 1.4)),
        series,
        notes,
    };
    save("curves", &chart)?;
    Ok(json!(out))
}

/// Fig. 7: the Ca = 50 curve at z0 = 0, 0.46, 0.92, 1.84 R0.
fn offsets_chart(rows: &[Row]) -> Result<Value> {
    let mut series = Vec::new();
    let mut out = Vec::new();
    let variants = [
        ("curve", "ca50", "0"),
        ("offset", "z0.5", "0.46"),
        ("offset", "z1", "0.92"),
        ("offset", "z2", "1.84"),
    ];
    for (k, (figure, variant, label)) in variants.into_iter().enumerate() {
        let pts = curve(rows, figure, variant);
        if pts.is_empty() {
            continue;
        }
        out.push(json!({"z0_over_r0": label, "points": pts}));
        series.push(with_bars(
            Series::new(format!("z0 = {label} R0"), COLOURS[k], pts).with_markers(),
        ));
    }
    let chart = Chart {
        title: "Interaction curves at Ca = 50 offset in z (paper fig. 7)".into(),
        x: Axis::linear("y0 / R0", (0.0, 3.2)),
        y: Axis::linear("Δy / R0", (0.0, 1.4)),
        series,
        notes: vec![
            "paper: Δy decreases with z0".into(),
            format!(
                "bars: ±{:.0} % (level 3 against level 4)",
                LEVEL3_ERROR * 100.0
            ),
        ],
    };
    save("offsets", &chart)?;
    Ok(json!(out))
}

/// Fig. 9: Δy and Δz against z0/R0 at y0 = a, Ca = 50, |x| = 20 a.
fn vorticity_chart(rows: &[Row]) -> Result<Value> {
    let mut runs: Vec<&Row> = rows.iter().filter(|r| r.figure == "vorticity").collect();
    runs.sort_by(|a, b| a.z0.total_cmp(&b.z0));
    let dy: Vec<(f64, f64)> = runs
        .iter()
        .map(|r| (r.z0 / r.r0, r.delta_y / r.r0))
        .collect();
    let dz: Vec<(f64, f64)> = runs
        .iter()
        .map(|r| (r.z0 / r.r0, r.delta_z / r.r0))
        .collect();
    let bars: Vec<f64> = dy.iter().map(|p| p.1 * LEVEL3_ERROR).collect();
    let attraction: Vec<f64> = runs
        .iter()
        .filter(|r| r.delta_z < 0.0 && r.z0 > 1e-6)
        .map(|r| r.z0 / r.r0)
        .collect();
    let chart = Chart {
        title: "Deflection in the vorticity direction, y0 = a, Ca = 50, |x| = 20 a (paper fig. 9)"
            .into(),
        x: Axis::linear("z0 / R0", (0.0, 3.0)),
        y: Axis::linear("Δ / R0", (-0.1, 0.5)),
        series: vec![
            Series::new("Δy / R0", COLOURS[0], dy.clone())
                .with_markers()
                .with_y_errors(&bars),
            Series::new("Δz / R0", COLOURS[1], dz.clone())
                .with_markers()
                .with_y_errors(&bars),
            Series::new("0", "#999", vec![(0.0, 0.0), (3.0, 0.0)]).dashed(),
        ],
        notes: vec![
            "paper: a range of z0 with Δz < 0 (attraction, mostly in z)".into(),
            format!("bars: ±{:.0} % of Δy", LEVEL3_ERROR * 100.0),
        ],
    };
    save("vorticity", &chart)?;
    Ok(json!({"delta_y": dy, "delta_z": dz, "attraction_z0_over_r0": attraction}))
}

/// (y0/R0, Δy in a) of a figure's variant, sorted by y0.
fn curve_in_a(rows: &[Row], figure: &str, variant: &str) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.figure == figure && r.variant == variant)
        .map(|r| (r.y0 / r.r0, r.delta_y))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

/// Polydispersity at Ca = 10: R2/R1 = 0.9, 1.1 and ν1 = ν2 = 0.8, 0.99 against the
/// monodisperse ν = 0.95 curve, Δy in a (the unit a is the same for every ν; R0 is not)
/// at the same y0/R0 (R0 of vesicle 1); the largest change of Δy at y0/R0 = 0.5.
fn polydispersity_chart(rows: &[Row]) -> Result<Value> {
    let reference = curve_in_a(rows, "curve", "ca10");
    let at_half = |pts: &[(f64, f64)]| pts.iter().find(|p| (p.0 - 0.5).abs() < 1e-3).map(|p| p.1);
    let base = at_half(&reference);
    let mut series = vec![with_bars(
        Series::new("R2/R1 = 1, ν = 0.95", COLOURS[0], reference.clone()).with_markers(),
    )];
    let mut out = Vec::new();
    let variants = [
        ("r0.9", "R2/R1 = 0.9"),
        ("r1.1", "R2/R1 = 1.1"),
        ("nu0.8", "ν1 = ν2 = 0.8"),
        ("nu0.99", "ν1 = ν2 = 0.99"),
    ];
    let mut largest: f64 = 0.0;
    for (k, (variant, label)) in variants.into_iter().enumerate() {
        let pts = curve_in_a(rows, "poly", variant);
        if pts.is_empty() {
            continue;
        }
        let change = match (at_half(&pts), base) {
            (Some(v), Some(b)) => Some(v / b - 1.0),
            _ => None,
        };
        if let Some(c) = change {
            largest = largest.max(c.abs());
        }
        out.push(json!({"variant": label, "change_at_half": change, "points": pts}));
        let legend = match change {
            Some(c) => format!("{label} ({:+.1} %)", c * 100.0),
            None => label.to_string(),
        };
        series.push(Series::new(legend, COLOURS[k + 1], pts).with_markers());
    }
    let mut note = String::new();
    let _ = write!(
        note,
        "(in brackets: the change of Δy at y0/R0 = 0.5; the largest {:.1} %, the paper's 9 %); bars: ±{:.0} %",
        largest * 100.0,
        LEVEL3_ERROR * 100.0
    );
    let chart = Chart {
        title: "Polydispersity, Ca = 10, z0 = 0, |x| = 10 a (paper: Influence of polydispersity)"
            .into(),
        x: Axis::linear("y0 / R0 (R0 of vesicle 1)", (0.0, 2.2)),
        y: Axis::linear("Δy (a)", (0.0, 1.3)),
        series,
        notes: vec![note],
    };
    save("polydispersity", &chart)?;
    Ok(json!({"largest_change_at_half": largest, "variants": out}))
}
