//! Files of a frequency-response job: `frc.csv`, `frc_harmonics.csv`, `frc.json`, `frc.svg`
//! and `frc.png`.

use super::plot::{self, Figure, LineStyle, Markers, Series};
use super::FileSet;
use crate::continuation::{Outcome, PointKind};
use crate::frc::FrcResult;
use serde_json::json;

/// A number for a CSV cell: the shortest representation that reads back to the same `f64`,
/// in exponent notation outside [1e-4, 1e6).
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e6).contains(&a) || !v.is_finite() {
        v.to_string()
    } else {
        format!("{v:e}")
    }
}

/// An extra column: a header and one value per row of the result.
#[derive(Debug, Clone)]
pub struct Column {
    pub header: String,
    pub values: Vec<f64>,
}

/// `frc.csv`: `omega`, the extra columns, `<name>_a1` and `<name>_max` per output, then `fold`,
/// `newton_iterations` and `residual`.
pub fn frc_csv(result: &FrcResult, extra: &[Column]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["omega".to_string()];
    header.extend(extra.iter().map(|c| c.header.clone()));
    for n in &result.output_names {
        header.push(format!("{n}_a1"));
        header.push(format!("{n}_max"));
    }
    header.extend(["fold", "newton_iterations", "residual"].map(String::from));
    w.write_record(&header).expect("writing to memory");
    for (i, row) in result.rows.iter().enumerate() {
        let mut rec = vec![num(row.omega)];
        rec.extend(extra.iter().map(|c| num(c.values[i])));
        for o in &row.outputs {
            rec.push(num(o.amplitude(1)));
            rec.push(num(o.max_abs()));
        }
        rec.push(u8::from(row.kind == PointKind::Fold).to_string());
        rec.push(row.iterations.to_string());
        rec.push(num(row.residual));
        w.write_record(&rec).expect("writing to memory");
    }
    w.into_inner().expect("flushing to memory")
}

/// `frc_harmonics.csv`: `omega`, then every Fourier coefficient of every output
/// (`<name>_0`, `<name>_c1`, `<name>_s1`, …) in the crate's convention.
pub fn harmonics_csv(result: &FrcResult) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let h = result.info.harmonics;
    let mut header = vec!["omega".to_string()];
    for n in &result.output_names {
        header.push(format!("{n}_0"));
        for k in 1..=h {
            header.push(format!("{n}_c{k}"));
            header.push(format!("{n}_s{k}"));
        }
    }
    w.write_record(&header).expect("writing to memory");
    for row in &result.rows {
        let mut rec = vec![num(row.omega)];
        for o in &row.outputs {
            rec.extend(o.coefficients.iter().map(|&c| num(c)));
        }
        w.write_record(&rec).expect("writing to memory");
    }
    w.into_inner().expect("flushing to memory")
}

/// The stop status as JSON: `{"status": "finished", "reason": …}` or
/// `{"status": "failed", "message": …}`.
pub fn outcome_json(outcome: &Outcome) -> serde_json::Value {
    match outcome {
        Outcome::Finished(r) => {
            let mut v = serde_json::to_value(r).expect("plain data");
            v["status"] = json!("finished");
            v
        }
        Outcome::Failed(e) => json!({"status": "failed", "message": e.to_string()}),
    }
}

/// `frc.json`: configuration echo, problem facts, stop reason, folds and statistics.
pub fn frc_json(
    result: &FrcResult,
    echo: &toml::Table,
    source: &str,
    extra: serde_json::Value,
) -> Vec<u8> {
    let folds: Vec<serde_json::Value> = result
        .rows
        .iter()
        .filter(|r| r.kind == PointKind::Fold)
        .map(|r| {
            let mut m = serde_json::Map::new();
            m.insert("omega".into(), json!(r.omega));
            for (n, o) in result.output_names.iter().zip(&r.outputs) {
                m.insert(format!("{n}_a1"), json!(o.amplitude(1)));
                m.insert(format!("{n}_max"), json!(o.max_abs()));
            }
            serde_json::Value::Object(m)
        })
        .collect();
    let doc = json!({
        "railvib_version": env!("CARGO_PKG_VERSION"),
        "config_file": source,
        "config": echo,
        "units": {
            "omega": "rad/s",
            "amplitudes": "units of the output coordinate (SI: m for displacements)",
            "residual": "2-norm of the condensed residual, in the units of the element coordinates (m)",
        },
        "problem": result.info,
        "stop": outcome_json(&result.branch.outcome),
        "folds": folds,
        "statistics": {
            "continuation": result.branch.stats,
            "wall_time_s": result.wall_time,
            "points_per_second": result.rows.len() as f64 / result.wall_time.max(1e-12),
        },
        "scaling": result.branch.scaling,
        "extra": extra,
    });
    let mut s = serde_json::to_vec_pretty(&doc).expect("JSON of plain data");
    s.push(b'\n');
    s
}

/// The amplitude–frequency figure: `a1` of every output against Ω, folds circled.
pub fn frc_figure(result: &FrcResult, title: &str) -> Figure {
    let series = result
        .output_names
        .iter()
        .enumerate()
        .map(|(i, n)| Series {
            label: format!("{n}, harmonic 1"),
            points: result
                .rows
                .iter()
                .map(|r| (r.omega, r.outputs[i].amplitude(1)))
                .collect(),
            color: i,
            style: LineStyle::Solid,
        })
        .collect();
    let fold_pts: Vec<(f64, f64)> = result
        .rows
        .iter()
        .filter(|r| r.kind == PointKind::Fold)
        .flat_map(|r| r.outputs.iter().map(move |o| (r.omega, o.amplitude(1))))
        .collect();
    Figure {
        title: title.to_string(),
        x_label: "excitation frequency Ω (rad/s)".into(),
        y_label: "amplitude of harmonic 1 (m)".into(),
        series,
        markers: vec![Markers {
            label: if fold_pts.is_empty() {
                String::new()
            } else {
                "fold".into()
            },
            points: fold_pts,
        }],
        x_range: None,
        y_range: None,
        log_y: false,
    }
}

/// Adds `frc.svg` and `frc.png` of a figure to a file set.
pub fn add_plots(files: &mut FileSet, stem: &str, fig: &Figure) -> Result<(), plot::PlotError> {
    files.add(format!("{stem}.svg"), plot::svg(fig)?);
    files.add(format!("{stem}.png"), plot::png(fig)?);
    Ok(())
}
