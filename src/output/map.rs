//! Files of a speed map: `map.csv` (one line per cell), `map.json` (the rows' continuation
//! records) and the heat map `map.svg` / `map.png` (log colour scale, bistable cells ringed).

use super::frc::num;
use super::heatmap::{self, HeatMap};
use super::plot::PlotError;
use super::FileSet;
use crate::jobs::map::{MapQuantity, MapResult, Measure};
use serde_json::json;

/// What a map shows, the scale from SI to the unit shown, and that unit.
pub fn shown(result: &MapResult) -> (String, f64, &'static str) {
    match &result.quantity {
        MapQuantity::Output { measure, .. } => (
            format!(
                "{} of {}",
                match measure {
                    Measure::A1 => "|harmonic 1|",
                    Measure::Max => "max |x(t)|",
                },
                result.output_name
            ),
            1e3,
            "mm",
        ),
        MapQuantity::Engineering(name) => {
            let (scale, unit) = super::engineering::display_unit(name);
            (name.clone(), scale, unit)
        }
    }
}

/// The heat map of a result: rows up the y axis, speed along x, the value in the unit of
/// [`shown`] (mm for an output's amplitude, MPa for a stress, …).
pub fn heat_map(result: &MapResult, title: &str) -> HeatMap {
    let (what, scale, unit) = shown(result);
    HeatMap {
        title: format!("{title}: {what} (white rings: bistable)"),
        x_label: "running speed (km/h)".into(),
        y_label: match result.row_header {
            "order" => "wheel out-of-roundness order n".into(),
            _ => "wavelength λ (m)".into(),
        },
        value_label: if unit.is_empty() {
            what.clone()
        } else {
            format!("{what} ({unit})")
        },
        x: result.speeds_kmh.clone(),
        y: result.rows.iter().map(|r| r.value).collect(),
        values: result
            .rows
            .iter()
            .map(|r| r.cells.iter().map(|c| c.value * scale).collect())
            .collect(),
        marked: result
            .rows
            .iter()
            .map(|r| r.cells.iter().map(|c| c.bistable).collect())
            .collect(),
    }
}

/// The SI unit of an engineering quantity's column.
fn si_unit(header: &str) -> &'static str {
    match super::engineering::display_unit(header).1 {
        "MPa" => "Pa",
        "kN" => "N",
        "m/s²" => "m/s²",
        _ => "1",
    }
}

/// `map.csv`: one line per cell, the row's value (wavelength or order), the speed, the
/// largest and smallest amplitude among the solutions there, their count, the stable ones,
/// the ones whose stability could not be computed, and whether the cell is bistable.
pub fn map_csv(result: &MapResult) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        result.row_header,
        "speed_kmh",
        "value",
        "min_value",
        "solutions",
        "stable_solutions",
        "bistable",
        "not_computed_solutions",
    ])
    .expect("writing to memory");
    for r in &result.rows {
        for (v, c) in result.speeds_kmh.iter().zip(&r.cells) {
            w.write_record([
                num(r.value),
                num(*v),
                num(c.value),
                num(c.min_value),
                c.solutions.to_string(),
                c.stable.to_string(),
                u8::from(c.bistable).to_string(),
                c.not_computed.to_string(),
            ])
            .expect("writing to memory");
        }
    }
    w.into_inner().expect("flushing to memory")
}

/// Every file of a map.
pub fn files(
    result: &MapResult,
    echo: &toml::Table,
    source: &str,
    title: &str,
) -> Result<FileSet, PlotError> {
    let mut files = FileSet::new();
    files.add("map.csv", map_csv(result));
    let doc = json!({
        "railvib_version": env!("CARGO_PKG_VERSION"),
        "config_file": source,
        "config": echo,
        "output": result.output_name,
        "measure": match &result.quantity {
            MapQuantity::Output { measure, .. } => json!(measure),
            MapQuantity::Engineering(_) => json!("engineering"),
        },
        "units": {"speed_kmh": "km/h", "value": match &result.quantity {
            MapQuantity::Output { .. } => "m",
            MapQuantity::Engineering(name) => si_unit(name),
        }, "wavelength_m": "m"},
        "value": "the largest amplitude among the solutions at the cell's speed; min_value the smallest",
        "stability": format!("cells with two or more solutions: each labelled by the Floquet multipliers of the nearer continuation point; bistable = more than one stable; not_computed_solutions = solutions whose multipliers could not be computed (neither stable nor unstable). Along each branch, between its folds, labels are evaluated at both ends of a run and wherever neighbouring labels differ or lie more than {} points apart, and inferred between evaluated neighbours with the same label (floquet_points evaluated, labels_inferred inferred per row); an evaluated label is settled as soon as the largest |μ| lies farther from the unit circle than three times its change between two resolutions, on a table in the asymptotic range of its error series (label_only), its |μ| is not reported", result.label_stride),
        "rows": result.rows.iter().map(|r| json!({
            result.row_header: r.value,
            "branches": r.branches,
            "points": r.points,
            "folds": r.folds,
            "floquet_points": r.floquet_points,
            "labels_inferred": r.labels_inferred,
            "bistable_cells": r.cells.iter().filter(|c| c.bistable).count(),
            "not_computed_solutions": r.cells.iter().map(|c| c.not_computed).sum::<usize>(),
            "failure": r.failure.as_ref().map(|e| e.to_string()),
        })).collect::<Vec<_>>(),
        "wall_time_s": result.wall_time,
    });
    let mut s = serde_json::to_vec_pretty(&doc).expect("JSON of plain data");
    s.push(b'\n');
    files.add("map.json", s);
    let hm = heat_map(result, title);
    files.add("map.svg", heatmap::svg(&hm)?);
    files.add("map.png", heatmap::png(&hm)?);
    Ok(files)
}
