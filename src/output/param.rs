//! Files of a `continue` job: `continue.csv` (one row per point: the parameter, the point's
//! kind, each output's peak and harmonic amplitudes, the stability), `continue.json` (the
//! key, Ω, the lens, the outcome, the folds and the work) and `continue.svg`/`.png` (the first
//! output's peak against the parameter, dashed where unstable, folds marked).

use super::frc::{add_plots, num, outcome_json, stretches};
use super::plot::{Figure, Markers, Series};
use super::FileSet;
use crate::continuation::PointKind;
use crate::jobs::parameter::ContinueResult;
use serde_json::json;

fn kind_name(k: PointKind) -> &'static str {
    match k {
        PointKind::Start => "start",
        PointKind::Regular => "regular",
        PointKind::Fold => "fold",
        PointKind::End => "end",
    }
}

/// `continue.csv`: `<key>, kind, iterations, residual`, with stability `stable` (1, 0, or
/// `not computed` with an empty `max_multiplier` where the multipliers could not be computed),
/// `max_multiplier`, then per output `<name>_max` (peak of |x(t)|) and `<name>_a1…a<H>`.
pub fn continue_csv(result: &ContinueResult) -> Vec<u8> {
    let stability = result.rows.iter().any(|r| r.floquet.is_some());
    let h = result
        .rows
        .first()
        .and_then(|r| r.outputs.first())
        .map_or(0, |o| o.harmonics());
    let mut header: Vec<String> = vec![
        result.key.clone(),
        "kind".into(),
        "iterations".into(),
        "residual".into(),
    ];
    if stability {
        header.extend(["stable", "max_multiplier"].map(String::from));
    }
    for name in super::frc::listed(&result.output_names) {
        header.push(format!("{name}_max"));
        header.extend((1..=h).map(|k| format!("{name}_a{k}")));
    }
    let mut out = header.join(",");
    out.push('\n');
    for r in &result.rows {
        let mut rec = vec![
            num(r.value),
            kind_name(r.kind).to_string(),
            r.iterations.to_string(),
            num(r.residual),
        ];
        if stability {
            match r.floquet.as_ref().map(|f| (f.computed(), f)) {
                Some((Some(f), _)) => {
                    rec.push(u8::from(f.is_stable()).to_string());
                    rec.push(num(f.max_abs));
                }
                Some((None, f)) => rec.extend([f.label().as_str().to_string(), String::new()]),
                None => rec.extend([String::new(), String::new()]),
            }
        }
        for (o, _) in r
            .outputs
            .iter()
            .zip(&result.output_names)
            .filter(|(_, n)| !crate::model::Output::is_internal(n))
        {
            rec.push(num(o.max_abs()));
            rec.extend((1..=h).map(|k| num(o.amplitude(k))));
        }
        out.push_str(&rec.join(","));
        out.push('\n');
    }
    out.into_bytes()
}

/// `continue.json`.
pub fn continue_json(result: &ContinueResult, title: &str) -> Vec<u8> {
    let folds: Vec<_> = result
        .rows
        .iter()
        .filter(|r| r.kind == PointKind::Fold)
        .map(|r| {
            let mut v = json!({ "value": r.value });
            for (name, o) in result.output_names.iter().zip(&r.outputs) {
                if crate::model::Output::is_internal(name) {
                    continue;
                }
                v[format!("{name}_max")] = json!(o.max_abs());
            }
            v
        })
        .collect();
    let v = json!({
        "title": title,
        "key": result.key,
        "omega": result.omega,
        "lens": result.lens,
        "outcome": outcome_json(&result.branch.outcome),
        "points": result.rows.len(),
        "folds": folds,
        "stats": result.branch.stats,
        "trace_time_s": result.trace_time,
        "wall_time_s": result.wall_time,
    });
    serde_json::to_vec_pretty(&v).expect("plain data")
}

/// The first output's peak against the parameter.
pub fn continue_figure(result: &ContinueResult, title: &str) -> Figure {
    let name = result.output_names.first().cloned().unwrap_or_default();
    let pts: Vec<(f64, f64)> = result
        .rows
        .iter()
        .map(|r| (r.value, r.outputs.first().map_or(0.0, |o| o.max_abs())))
        .collect();
    let stable: Vec<Option<bool>> = result
        .rows
        .iter()
        .map(|r| r.floquet.as_ref().and_then(|f| f.stable()))
        .collect();
    let folds = result
        .rows
        .iter()
        .zip(&pts)
        .filter(|(r, _)| r.kind == PointKind::Fold)
        .map(|(_, p)| *p)
        .collect();
    Figure {
        title: format!("{title}: Ω = {:.6} rad/s", result.omega),
        x_label: result.key.clone(),
        y_label: format!("{name} peak |x| (m)"),
        series: stretches(&pts, &stable)
            .into_iter()
            .map(|(style, points)| Series {
                label: name.clone(),
                points,
                color: 1,
                style,
            })
            .collect(),
        markers: vec![Markers::folds(folds)],
        x_range: None,
        y_range: None,
        log_y: false,
    }
}

/// Every file of a `continue` job.
pub fn continue_files(
    result: &ContinueResult,
    title: &str,
) -> Result<FileSet, super::plot::PlotError> {
    let mut files = FileSet::new();
    files.add("continue.csv", continue_csv(result));
    files.add("continue.json", continue_json(result, title));
    add_plots(&mut files, "continue", &[continue_figure(result, title)])?;
    Ok(files)
}
