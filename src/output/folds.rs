//! Files of a `folds` job: `folds.csv` (one row per point of every fold curve: the parameter,
//! Ω, the curve, the point's kind and each output's amplitudes), `folds.json` (the key, the
//! family, the seeds, each curve with its stops, the cusps and turning points) and
//! `folds.svg`/`.png` (the fold curves in the (p, Ω) plane, the bistable region shaded, the
//! cusps marked).

use super::frc::{add_plots, listed, num};
use super::plot::{Figure, LineStyle, MarkerShape, Markers, Series};
use super::FileSet;
use crate::continuation::{PointKind, StopReason};
use crate::jobs::folds::{CurveKind, CurveStop, FoldsResult, TurnKind};
use serde_json::json;

fn kind_name(k: PointKind) -> &'static str {
    match k {
        PointKind::Start => "start",
        PointKind::Regular => "regular",
        PointKind::Fold => "turning",
        PointKind::End => "end",
    }
}

fn curve_kind_name(k: CurveKind) -> &'static str {
    match k {
        CurveKind::Fold => "fold",
        CurveKind::BranchPoint => "branch_point",
    }
}

/// `folds.csv`: `<key>, omega` (rad/s), `omega_norm` (Ω/ω_c3, for a vehicle), `curve`,
/// `curve_kind` (`fold`, or `branch_point` for the symmetry-breaking branch points of a
/// symmetric structure), `kind` (`start`, `regular`, `turning` — a turning point in the
/// parameter, `end`), `iterations`,
/// `residual`, then per output `<name>_a1` (first-harmonic amplitude) and `<name>_max` (peak
/// of |x(t)|) at the fold.
pub fn folds_csv(result: &FoldsResult, omega_norm: Option<f64>) -> Vec<u8> {
    let mut header: Vec<String> = vec![result.key.clone(), "omega".into()];
    if omega_norm.is_some() {
        header.push("omega_norm".into());
    }
    header.extend(["curve", "curve_kind", "kind", "iterations", "residual"].map(String::from));
    for name in listed(&result.output_names) {
        header.push(format!("{name}_a1"));
        header.push(format!("{name}_max"));
    }
    let mut out = header.join(",");
    out.push('\n');
    for (ci, c) in result.curves.iter().enumerate() {
        for q in &c.points {
            let mut rec = vec![num(q.value), num(q.omega)];
            if let Some(s) = omega_norm {
                rec.push(num(q.omega / s));
            }
            rec.extend([
                ci.to_string(),
                curve_kind_name(c.kind).to_string(),
                kind_name(q.kind).to_string(),
                q.iterations.to_string(),
                num(q.residual),
            ]);
            for (o, _) in q
                .outputs
                .iter()
                .zip(&result.output_names)
                .filter(|(_, n)| !crate::model::Output::is_internal(n))
            {
                rec.push(num(o.amplitude(1)));
                rec.push(num(o.max_abs()));
            }
            out.push_str(&rec.join(","));
            out.push('\n');
        }
    }
    out.into_bytes()
}

fn stop_json(s: &CurveStop, key: &str) -> serde_json::Value {
    match s {
        CurveStop::Finished(r) => {
            let mut v = serde_json::to_value(r).expect("plain data");
            v["status"] = json!(if *r == StopReason::MaxPoints {
                "stopped"
            } else {
                "finished"
            });
            v
        }
        CurveStop::LeftBand { omega } => {
            json!({"status": "finished", "reason": "left_band", "omega": omega})
        }
        CurveStop::Failed(e) => {
            json!({"status": "failed", "message": crate::jobs::folds::curve_failure(e, key)})
        }
    }
}

/// `folds.json`.
pub fn folds_json(result: &FoldsResult, title: &str, omega_norm: Option<f64>) -> Vec<u8> {
    let norm = |w: f64| omega_norm.map(|s| w / s);
    let curves: Vec<_> = result
        .curves
        .iter()
        .map(|c| {
            let (mut plo, mut phi, mut wlo, mut whi) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for q in &c.points {
                plo = plo.min(q.value);
                phi = phi.max(q.value);
                wlo = wlo.min(q.omega);
                whi = whi.max(q.omega);
            }
            json!({
                "kind": c.kind,
                "block": c.block,
                "seed": {"value": c.seed.0, "omega": c.seed.1},
                "points": c.points.len(),
                "value_range": [plo, phi],
                "omega_range": [wlo, whi],
                "stops": c.stops.iter().map(|s| stop_json(s, &result.key)).collect::<Vec<_>>(),
                "stats": c.stats,
            })
        })
        .collect();
    let cusps: Vec<_> = result
        .cusps
        .iter()
        .map(|k| {
            let q = &result.curves[k.curve].points[k.point];
            let mut v = json!({
                "kind": k.kind,
                "curve": k.curve,
                "value": k.value,
                "omega": k.omega,
                "omega_norm": norm(k.omega),
                "omega_rate": k.omega_rate,
            });
            for (name, o) in result.output_names.iter().zip(&q.outputs) {
                if !crate::model::Output::is_internal(name) {
                    v[format!("{name}_a1")] = json!(o.amplitude(1));
                }
            }
            v
        })
        .collect();
    let seeds: Vec<_> = result
        .seeds
        .iter()
        .map(|s| {
            json!({
                "value": s.value,
                "folds": s.folds,
                "branch_points": s.branch_points,
                "started": s.started,
                "covered": s.covered,
                "failed": s.failed.iter().map(|f| json!({"omega": f.omega(), "message": f.to_string()})).collect::<Vec<_>>(),
                "error": s.error.as_ref().map(|e| e.to_string()),
            })
        })
        .collect();
    let v = json!({
        "title": title,
        "key": result.key,
        "range": [result.range.0, result.range.1],
        "family": result.family,
        "band": [result.band.0, result.band.1],
        "omega_c3": omega_norm,
        "complete": result.is_complete(),
        "stop": result.first_problem(),
        "no_folds": result.no_folds(),
        "seeds": seeds,
        "curves": curves,
        "cusps": cusps,
        "trace_time_s": result.trace_time,
        "wall_time_s": result.wall_time,
    });
    serde_json::to_vec_pretty(&v).expect("plain data")
}

/// The Ω window of the plot (in units of `s`): the curves' range with a margin of a quarter of
/// it below and a half above (for the legend), within the band; the band without curves.
fn omega_window(result: &FoldsResult, s: f64) -> (f64, f64) {
    let (lo, hi) = result.band;
    let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
    for q in result.curves.iter().flat_map(|c| c.points.iter()) {
        a = a.min(q.omega);
        b = b.max(q.omega);
    }
    if !(a.is_finite() && b.is_finite()) {
        return (lo / s, hi / s);
    }
    let d = (b - a).max(1e-3 * (hi - lo));
    ((a - 0.25 * d).max(lo) / s, (b + 0.5 * d).min(hi) / s)
}

/// True when the curve bounds a region by itself: it turns back in `p` (a cusp or a turning
/// point) or closes. Its polygon, closed by the chord between its ends, is then the band
/// between its two folds at each `p`: the bistable region.
fn bounds_region(result: &FoldsResult, ci: usize) -> bool {
    result.curves[ci].kind == CurveKind::Fold
        && (result.cusps.iter().any(|k| k.curve == ci)
            || result.curves[ci]
                .stops
                .contains(&CurveStop::Finished(StopReason::ClosedLoop)))
}

/// `v` with 4 significant digits, without an exponent.
fn sig4(v: f64) -> String {
    let digits = if v == 0.0 || !v.is_finite() {
        3
    } else {
        (3 - v.abs().log10().floor() as i32).max(0) as usize
    };
    format!("{v:.digits$}")
}

/// The axis label of a key: its symbol and meaning for the dimensionless keys of a vehicle
/// (with or without the leading `vehicle.`) and of a general system, the key alone otherwise
/// (in the configuration's SI units).
pub fn key_label(key: &str) -> String {
    let k = key.strip_prefix("vehicle.").unwrap_or(key);
    let known = match k {
        "primary.beta" => Some("β = K_p3·x0²/(8·K_pz)"),
        "damping.xi0" => Some("ξ0, modal damping ratio"),
        "primary.omega_s" => Some("ω_s = ω̄/ω_c3"),
        "excitation.alpha" => Some("α = P/W"),
        "system.modal_damping" => Some("modal damping ratio"),
        _ => None,
    };
    match known {
        Some(m) => format!("{m}  ({key}, dimensionless)"),
        None => format!("{key}  (SI units of the configuration)"),
    }
}

/// The fold curves in the (p, Ω) plane (Ω/ω_c3 for a vehicle), the bistable region shaded.
pub fn folds_figure(result: &FoldsResult, title: &str, omega_norm: Option<f64>) -> Figure {
    let s = omega_norm.unwrap_or(1.0);
    let mut series = Vec::new();
    for (ci, c) in result.curves.iter().enumerate() {
        if bounds_region(result, ci) {
            series.push(Series {
                label: "bistable: coexisting responses, jump on sweeping".into(),
                points: c.points.iter().map(|q| (q.value, q.omega / s)).collect(),
                color: 6,
                style: LineStyle::Filled,
            });
        }
    }
    for (ci, c) in result.curves.iter().enumerate() {
        let (label, style) = match c.kind {
            CurveKind::Fold => ("fold curve", LineStyle::Solid),
            CurveKind::BranchPoint => (
                "branch points: the symmetry-breaking branches are born",
                LineStyle::Dotted,
            ),
        };
        series.push(Series {
            label: label.into(),
            points: c.points.iter().map(|q| (q.value, q.omega / s)).collect(),
            color: 1 + ci % 5,
            style,
        });
    }
    let pick = |kind: TurnKind| -> Vec<(f64, f64)> {
        result
            .cusps
            .iter()
            .filter(|k| k.kind == kind)
            .map(|k| (k.value, k.omega / s))
            .collect()
    };
    let cusps = pick(TurnKind::Cusp);
    let turns = pick(TurnKind::Turning);
    let (plo, phi) = crate::continuation::bordered::ordered(result.range.0, result.range.1);
    Figure {
        title: format!("{title}: folds of the frequency response (bistable band)"),
        x_label: key_label(&result.key),
        y_label: match omega_norm {
            Some(w) => format!(
                "excitation frequency Ω/ω_c3  (ω_c3 = {w:.1} rad/s = {:.2} Hz)",
                w / std::f64::consts::TAU
            ),
            None => "excitation frequency Ω (rad/s)".into(),
        },
        series,
        markers: vec![
            Markers {
                label: match cusps.as_slice() {
                    [] => String::new(),
                    [(p, w)] => format!("cusp ({}, {w:.5}): the folds are born", sig4(*p)),
                    _ => "cusp: a pair of folds is born".into(),
                },
                points: cusps,
                shape: MarkerShape::Circle,
            },
            Markers {
                label: if turns.is_empty() {
                    String::new()
                } else {
                    "turning point".into()
                },
                points: turns,
                shape: MarkerShape::Triangle,
            },
        ],
        x_range: Some((plo, phi)),
        y_range: Some(omega_window(result, s)),
        log_y: false,
    }
}

/// Every file of a `folds` job (`omega_norm`: ω_c3 for a vehicle).
pub fn folds_files(
    result: &FoldsResult,
    title: &str,
    omega_norm: Option<f64>,
) -> Result<FileSet, super::plot::PlotError> {
    let mut files = FileSet::new();
    files.add("folds.csv", folds_csv(result, omega_norm));
    files.add("folds.json", folds_json(result, title, omega_norm));
    if result.curves.is_empty() {
        // Nothing to draw: the axes of the range alone.
        let mut fig = folds_figure(result, title, omega_norm);
        let (plo, phi) = crate::continuation::bordered::ordered(result.range.0, result.range.1);
        let s = omega_norm.unwrap_or(1.0);
        fig.series.push(Series {
            label: String::new(),
            points: vec![(plo, result.band.0 / s), (phi, result.band.0 / s)],
            color: 0,
            style: LineStyle::Solid,
        });
        fig.title = format!("{title}: no folds found");
        add_plots(&mut files, "folds", &[fig])?;
    } else {
        add_plots(
            &mut files,
            "folds",
            &[folds_figure(result, title, omega_norm)],
        )?;
    }
    Ok(files)
}
