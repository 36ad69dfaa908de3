//! Files of a frequency-response job: `frc.csv`, `frc_harmonics.csv`, `frc.json`, `frc.svg`
//! and `frc.png`.

use super::plot::{self, Figure, LineStyle, Markers, Series};
use super::FileSet;
use crate::continuation::{Outcome, PointKind};
use crate::jobs::frc::FrcResult;
use crate::model::Output;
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

/// An extra column: a header and one value per row of the result (in [`FrcResult::rows`]
/// order).
#[derive(Debug, Clone)]
pub struct Column {
    /// Column header, with its unit where it has one.
    pub header: String,
    /// One value per row of the result, in `FrcResult::rows` order.
    pub values: Vec<f64>,
    /// For a text column (`valid`, `flags`), the cells as written, one per row; `values` then
    /// holds a numeric reading of them (documented where the column is made). `None` for a
    /// numeric column, whose cells are `values`.
    pub text: Option<Vec<String>>,
}

impl Column {
    /// A numeric column.
    pub fn numbers(header: impl Into<String>, values: Vec<f64>) -> Self {
        Self {
            header: header.into(),
            values,
            text: None,
        }
    }

    /// The cell of row `i` as written in a CSV file.
    pub fn cell(&self, i: usize) -> String {
        match &self.text {
            Some(t) => t[i].clone(),
            None => num(self.values[i]),
        }
    }
}

/// The output names written as columns (the internal ones left out, see
/// [`Output::is_internal`]).
pub fn listed(names: &[String]) -> impl Iterator<Item = &String> {
    names.iter().filter(|n| !Output::is_internal(n))
}

/// True when the rows carry Floquet multipliers.
pub fn has_stability(result: &FrcResult) -> bool {
    result.rows().any(|(_, r)| r.floquet.is_some())
}

/// Splits a polyline into stretches of one stability each (solid where stable, dashed where
/// not); neighbouring stretches share their end point so the curve stays joined.
pub fn stretches(
    points: &[(f64, f64)],
    stable: &[Option<bool>],
) -> Vec<(LineStyle, Vec<(f64, f64)>)> {
    let style = |s: Option<bool>| {
        if s == Some(false) {
            LineStyle::Dashed
        } else {
            LineStyle::Solid
        }
    };
    let mut out: Vec<(LineStyle, Vec<(f64, f64)>)> = Vec::new();
    for (i, &p) in points.iter().enumerate() {
        let st = style(stable.get(i).copied().flatten());
        match out.last_mut() {
            Some((s, pts)) if *s == st => pts.push(p),
            Some((_, pts)) => {
                let last = *pts.last().expect("stretches are non-empty");
                out.push((st, vec![last, p]));
            }
            None => out.push((st, vec![p])),
        }
    }
    out
}

/// The series of one output along one branch, split into stable (solid) and unstable (dashed)
/// stretches, and the branch's folds; `map` turns a row into a plotted point.
pub fn branch_series(
    rows: &[crate::jobs::frc::FrcRow],
    map: impl Fn(&crate::jobs::frc::FrcRow) -> (f64, f64),
    label: &str,
    color: usize,
) -> (Vec<Series>, Vec<(f64, f64)>) {
    let pts: Vec<(f64, f64)> = rows.iter().map(&map).collect();
    let stable: Vec<Option<bool>> = rows
        .iter()
        .map(|r| r.floquet.as_ref().and_then(|f| f.stable()))
        .collect();
    let folds = rows
        .iter()
        .zip(&pts)
        .filter(|(r, _)| r.kind == PointKind::Fold)
        .map(|(_, &p)| p)
        .collect();
    let series = stretches(&pts, &stable)
        .into_iter()
        .map(|(style, points)| Series {
            label: label.to_string(),
            points,
            color,
            style,
        })
        .collect();
    (series, folds)
}

/// Markers (purple triangles) at the bifurcations other than folds — branch points, period
/// doublings, Neimark–Sacker points — of every branch; `map` turns a row into a plotted point
/// and is interpolated to the crossing.
#[expect(
    clippy::float_cmp,
    reason = "guards the division by the Ω difference against exactly zero"
)]
pub fn bifurcation_markers(
    result: &FrcResult,
    map: impl Fn(&crate::jobs::frc::FrcRow) -> (f64, f64),
) -> Vec<Markers> {
    let mut by_label: Vec<(&'static str, Vec<(f64, f64)>)> = Vec::new();
    for b in &result.branches {
        for x in b.bifurcations.iter().filter(|x| x.label != "fold") {
            let (ra, rb) = (&b.rows[x.after], &b.rows[x.after + 1]);
            let f = if rb.omega != ra.omega {
                ((x.omega - ra.omega) / (rb.omega - ra.omega)).clamp(0.0, 1.0)
            } else {
                0.5
            };
            let (pa, pb) = (map(ra), map(rb));
            let p = (pa.0 + f * (pb.0 - pa.0), pa.1 + f * (pb.1 - pa.1));
            match by_label.iter_mut().find(|(l, _)| *l == x.label) {
                Some((_, v)) => v.push(p),
                None => by_label.push((x.label, vec![p])),
            }
        }
    }
    by_label
        .into_iter()
        .map(|(label, points)| Markers {
            label: label.replace('_', " "),
            points,
            shape: plot::MarkerShape::Triangle,
        })
        .collect()
}

/// `frc.csv`: `omega`, the extra columns, `<name>_a1` and `<name>_max` per output, then `fold`,
/// `newton_iterations`, `residual` and `branch` (0-based; see `frc.json` for how each branch
/// was found); with stability also `stable` (0/1, or `not computed` where the multipliers could
/// not be computed: `frc.json` gives the reason), `max_multiplier` (largest |μ|),
/// `multiplier_error` (its estimated time-discretisation error), `truncation_error` (the
/// estimated error from the modes treated quasi-statically) and `confident` (0 when the label
/// is within three error estimates of the unit circle, the steps were capped, or the
/// multipliers were not computed).
pub fn frc_csv(result: &FrcResult, extra: &[Column]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let stab = has_stability(result);
    let mut header = vec!["omega".to_string()];
    header.extend(extra.iter().map(|c| c.header.clone()));
    for n in listed(&result.output_names) {
        header.push(format!("{n}_a1"));
        header.push(format!("{n}_max"));
    }
    header.extend(["fold", "newton_iterations", "residual", "branch"].map(String::from));
    if stab {
        header.extend(
            [
                "stable",
                "max_multiplier",
                "multiplier_error",
                "truncation_error",
                "confident",
            ]
            .map(String::from),
        );
    }
    w.write_record(&header).expect("writing to memory");
    for (i, (b, row)) in result.rows().enumerate() {
        let mut rec = vec![num(row.omega)];
        rec.extend(extra.iter().map(|c| c.cell(i)));
        for (o, _) in row
            .outputs
            .iter()
            .zip(&result.output_names)
            .filter(|(_, n)| !Output::is_internal(n))
        {
            rec.push(num(o.amplitude(1)));
            rec.push(num(o.max_abs()));
        }
        rec.push(u8::from(row.kind == PointKind::Fold).to_string());
        rec.push(row.iterations.to_string());
        rec.push(num(row.residual));
        rec.push(b.to_string());
        if stab {
            match row.floquet.as_ref().map(|f| (f.computed(), f)) {
                Some((Some(f), _)) => {
                    rec.push(u8::from(f.is_stable()).to_string());
                    rec.push(num(f.max_abs));
                    rec.push(num(f.error));
                    rec.push(num(f.truncation));
                    rec.push(u8::from(f.is_confident()).to_string());
                }
                // The multipliers could not be computed: the label says so, and nothing is
                // confident about it.
                Some((None, f)) => {
                    rec.push(f.label().as_str().to_string());
                    rec.extend(["", "", ""].map(String::from));
                    rec.push("0".to_string());
                }
                None => rec.extend(["", "", "", "", ""].map(String::from)),
            }
        }
        w.write_record(&rec).expect("writing to memory");
    }
    w.into_inner().expect("flushing to memory")
}

/// `frc_harmonics.csv`: `omega`, `branch`, then every Fourier coefficient of every output
/// (`<name>_0`, `<name>_c1`, `<name>_s1`, …) in the crate's convention.
pub fn harmonics_csv(result: &FrcResult) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let h = result.info.harmonics;
    let mut header = vec!["omega".to_string(), "branch".to_string()];
    for n in listed(&result.output_names) {
        header.push(format!("{n}_0"));
        for k in 1..=h {
            header.push(format!("{n}_c{k}"));
            header.push(format!("{n}_s{k}"));
        }
    }
    w.write_record(&header).expect("writing to memory");
    for (b, row) in result.rows() {
        let mut rec = vec![num(row.omega), b.to_string()];
        for (o, _) in row
            .outputs
            .iter()
            .zip(&result.output_names)
            .filter(|(_, n)| !Output::is_internal(n))
        {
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

/// The folds of every branch: `omega`, `branch` and each output's `a1` and `max`.
pub fn folds_json(result: &FrcResult) -> Vec<serde_json::Value> {
    result
        .rows()
        .filter(|(_, r)| r.kind == PointKind::Fold)
        .map(|(b, r)| {
            let mut m = serde_json::Map::new();
            m.insert("omega".into(), json!(r.omega));
            m.insert("branch".into(), json!(b));
            for (n, o) in result
                .output_names
                .iter()
                .zip(&r.outputs)
                .filter(|(n, _)| !Output::is_internal(n))
            {
                m.insert(format!("{n}_a1"), json!(o.amplitude(1)));
                m.insert(format!("{n}_max"), json!(o.max_abs()));
            }
            serde_json::Value::Object(m)
        })
        .collect()
}

/// `frc.json`: configuration echo, problem facts, stop reason of each branch, folds and
/// statistics.
pub fn frc_json(
    result: &FrcResult,
    echo: &toml::Table,
    source: &str,
    extra: serde_json::Value,
) -> Vec<u8> {
    let branches: Vec<serde_json::Value> = result
        .branches
        .iter()
        .enumerate()
        .map(|(i, b)| {
            json!({
                "branch": i,
                "origin": b.origin,
                "found_by": b.origin.describe(),
                "stop": outcome_json(&b.branch.outcome),
                "points": b.rows.len(),
                "omega_range": [
                    b.rows.iter().map(|r| r.omega).fold(f64::INFINITY, f64::min),
                    b.rows.iter().map(|r| r.omega).fold(f64::NEG_INFINITY, f64::max),
                ],
                "statistics": b.branch.stats,
                "bifurcations": b.bifurcations,
            })
        })
        .collect();
    let stop = match result.failure() {
        Some(e) => json!({"status": "failed", "message": e.to_string()}),
        None => outcome_json(&result.branches[0].branch.outcome),
    };
    let points: usize = result.branches.iter().map(|b| b.rows.len()).sum();
    let analysed: Vec<(
        usize,
        &crate::jobs::frc::FrcRow,
        &crate::analysis::stability::Stability,
    )> = result
        .rows()
        .filter_map(|(b, r)| Some((b, r, r.floquet.as_ref()?)))
        .collect();
    let floquets: Vec<&crate::analysis::stability::Floquet> = analysed
        .iter()
        .filter_map(|(_, _, s)| s.computed())
        .collect();
    let not_computed: Vec<serde_json::Value> = analysed
        .iter()
        .filter_map(|&(b, r, s)| {
            let e = s.failure()?;
            Some(json!({"branch": b, "omega": r.omega, "label": s.label(), "reason": e.kind(), "message": e.to_string()}))
        })
        .collect();
    let stability = if analysed.is_empty() {
        serde_json::Value::Null
    } else {
        json!({
            "method": "monodromy of the dynamic elastic modes with the full modal damping (exact propagation of the linear modal part with the element forces by the Strang splitting or the exponential trapezoidal rule, modes far above H·Ω in the residual flexibility), Romberg-extrapolated over N/4, N/2, N, … steps (order 4 to 8), error from the same extrapolation one level coarser for the largest |μ| and rank by rank for every |μ| (the largest to the tolerance, every other to its side of the unit circle); on symmetric orbits of a symmetric model, split into the invariant subsystems of the symmetry",
            "unstable_points": floquets.iter().filter(|f| !f.is_stable()).count(),
            "not_computed_points": not_computed.len(),
            "not_computed": not_computed,
            "unconfident_points": floquets.iter().filter(|f| !f.is_confident()).count(),
            "largest_error": floquets.iter().map(|f| f.error).fold(0.0, f64::max),
            "largest_error_of_any_multiplier": floquets.iter().map(|f| f.moduli_error).fold(0.0, f64::max),
            "undecided_count_points": floquets.iter().filter(|f| !f.counts_decided).count(),
            "largest_truncation_error": floquets.iter().map(|f| f.truncation).fold(0.0, f64::max),
            "capped_points": floquets.iter().filter(|f| f.capped).count(),
            "steps_per_period": floquets.iter().map(|f| f.steps).max(),
            "points_split_by_symmetry": floquets.iter().filter(|f| f.by_symmetry).count(),
            "bifurcations": result.branches.iter().enumerate().flat_map(|(i, b)| b.bifurcations.iter().map(move |x| json!({"branch": i, "label": x.label, "kind": x.kind, "omega": x.omega, "multipliers": x.multipliers}))).collect::<Vec<_>>(),
        })
    };
    // With the Hill exponents (points with no integration step, or audited), how they were
    // audited by the exact monodromy.
    let mut stability = stability;
    let hill_points = floquets.iter().filter(|f| f.steps == 0).count();
    let audits: Vec<f64> = floquets.iter().filter_map(|f| f.audit).collect();
    let hill_asked = result.multipliers == Some(crate::analysis::stability::Multipliers::Hill);
    if let (Some(obj), true) = (
        stability.as_object_mut(),
        hill_asked || hill_points > 0 || !audits.is_empty(),
    ) {
        obj.insert(
            "multipliers".into(),
            json!({
                "asked": if hill_asked { "hill" } else { "exact" },
                "note": if hill_asked && hill_points == 0 {
                    "the Hill search found its roots at no point: every point was labelled by the exact monodromy"
                } else {
                    ""
                },
                "method": "Hill exponents of the condensed harmonic balance (roots of det(I + R(λ)K(λ)) tracked from point to point, H + 2 harmonics for the reported multipliers and their error), audited by the exact monodromy at the first point of every run of audit_every points and at every event (a label change, |μ| within audit_band of 1, undecided counts, roots not found); an audited point reports the exact multipliers",
                "hill_points": hill_points,
                "audited_points": audits.len(),
                "monodromy_points_without_hill": floquets.iter().filter(|f| f.steps > 0 && f.audit.is_none()).count(),
                "largest_audit_disagreement": audits.iter().copied().fold(0.0, f64::max),
            }),
        );
    }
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
        "stop": stop,
        "branches": branches,
        "folds": folds_json(result),
        "stability": stability,
        "statistics": {
            "points": points,
            "wall_time_s": result.wall_time,
            "points_per_second": points as f64 / result.wall_time.max(1e-12),
        },
        "scaling": result.branches[0].branch.scaling,
        "extra": extra,
    });
    let mut s = serde_json::to_vec_pretty(&doc).expect("JSON of plain data");
    s.push(b'\n');
    s
}

/// The amplitude–frequency figure: `a1` of every output against Ω, one colour per output and
/// branch, folds circled.
pub fn frc_figure(result: &FrcResult, title: &str) -> Figure {
    let no = result.output_names.len();
    let nb = result.branches.len();
    let mut series = Vec::new();
    for (b, br) in result.branches.iter().enumerate() {
        for (i, n) in result.output_names.iter().enumerate() {
            let label = if nb > 1 {
                format!("{n}, branch {b}")
            } else {
                format!("{n}, harmonic 1")
            };
            let (s, _) = branch_series(
                &br.rows,
                |r| (r.omega, r.outputs[i].amplitude(1)),
                &label,
                b * no + i,
            );
            series.extend(s);
        }
    }
    let fold_pts: Vec<(f64, f64)> = result
        .rows()
        .filter(|(_, r)| r.kind == PointKind::Fold)
        .flat_map(|(_, r)| r.outputs.iter().map(move |o| (r.omega, o.amplitude(1))))
        .collect();
    Figure {
        title: title.to_string(),
        x_label: "excitation frequency Ω (rad/s)".into(),
        y_label: "amplitude of harmonic 1 (m)".into(),
        series,
        markers: {
            let mut m = vec![Markers::folds(fold_pts)];
            for i in 0..no {
                m.extend(bifurcation_markers(result, |r| {
                    (r.omega, r.outputs[i].amplitude(1))
                }));
            }
            m
        },
        x_range: None,
        y_range: None,
        log_y: false,
    }
}

/// Adds `<stem>.svg` and `<stem>.png` of figures (side by side) to a file set.
pub fn add_plots(files: &mut FileSet, stem: &str, figs: &[Figure]) -> Result<(), plot::PlotError> {
    files.add(format!("{stem}.svg"), plot::svg_panels(figs)?);
    files.add(format!("{stem}.png"), plot::png_panels(figs)?);
    Ok(())
}
