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

/// The polygon of the bistable region that fold curve `ci` bounds, in plot units (`p`, Ω/`s`).
///
/// A closed curve is its own polygon. A curve that turns back at a cusp or turning point (its
/// apex) and ends on the edges of the window (the range of `p`, the band of Ω) is closed along
/// those edges, the way round that does not pass behind the apex (the edge point at the apex's
/// Ω on the side of `p` the region does not open to): the wedge between its two folds, cut by
/// the window where a fold leaves it. The apex is the curve's cusp, else its turning point. A curve
/// that ends inside the window (it stopped early) is closed by the chord between its ends.
fn region_polygon(result: &FoldsResult, ci: usize, s: f64) -> Vec<(f64, f64)> {
    let c = &result.curves[ci];
    let mut poly: Vec<(f64, f64)> = c.points.iter().map(|q| (q.value, q.omega / s)).collect();
    // The apex: the curve's cusp, where its two folds are born, else a turning point.
    let on_curve = || result.cusps.iter().filter(|k| k.curve == ci);
    let apex = on_curve()
        .find(|k| k.kind == TurnKind::Cusp)
        .or_else(|| on_curve().next());
    let (Some(&a), Some(&b), Some(apex)) = (poly.first(), poly.last(), apex) else {
        return poly;
    };
    let (plo, phi) = crate::continuation::bordered::ordered(result.range.0, result.range.1);
    let (wlo, whi) = (result.band.0 / s, result.band.1 / s);
    let (dp, dw) = (phi - plo, whi - wlo);
    if !(dp > 0.0 && dw > 0.0) {
        return poly;
    }
    // Position along the window's edge, counter-clockwise from (plo, wlo): bottom [0, 1),
    // right [1, 2), top [2, 3), left [3, 4); None inside. An end that left the band did so
    // by one step, which may take it a little beyond the edge.
    let tol = 1e-3;
    let edge = |(x, y): (f64, f64)| -> Option<f64> {
        let (u, v) = ((x - plo) / dp, (y - wlo) / dw);
        if v >= 1.0 - tol {
            Some(3.0 - u.clamp(0.0, 1.0))
        } else if v <= tol {
            Some(u.clamp(0.0, 1.0))
        } else if u >= 1.0 - tol {
            Some(1.0 + v.clamp(0.0, 1.0))
        } else if u <= tol {
            Some(4.0 - v.clamp(0.0, 1.0))
        } else {
            None
        }
    };
    let (Some(ta), Some(tb)) = (edge(a), edge(b)) else {
        return poly;
    };
    // The edge point behind the apex: on the side of p away from the curve's ends.
    let opens_up = 0.5 * (a.0 + b.0) >= apex.value;
    let v = ((apex.omega / s - wlo) / dw).clamp(0.0, 1.0);
    let behind = if opens_up { 4.0 - v } else { 1.0 + v };
    // Counter-clockwise from b to a passes the positions in (tb, tb + span).
    let span = (ta - tb).rem_euclid(4.0);
    let passes = |t: f64| (t - tb).rem_euclid(4.0) < span;
    let ccw = !passes(behind);
    let corners = [(phi, wlo), (phi, whi), (plo, whi), (plo, wlo)];
    let corner_t = [1.0, 2.0, 3.0, 4.0];
    // The corners on the chosen way round, in the order of the walk from b to a.
    let walked = |i: usize| {
        let d = (corner_t[i] - tb).rem_euclid(4.0);
        if ccw {
            d
        } else {
            4.0 - d
        }
    };
    let mut path: Vec<usize> = (0..4).filter(|&i| passes(corner_t[i]) == ccw).collect();
    path.sort_by(|&i, &j| walked(i).total_cmp(&walked(j)));
    poly.extend(path.into_iter().map(|i| corners[i]));
    poly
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
/// (in the configuration's SI units; the harmonics of a rail profile or wheel defect in mm).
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
    let harmonic_amplitude = k
        .strip_prefix("excitation.harmonics.")
        .and_then(|r| r.strip_suffix(".amplitude"))
        .is_some_and(|n| n.parse::<usize>().is_ok());
    match known {
        Some(m) => format!("{m}  ({key}, dimensionless)"),
        None if harmonic_amplitude => {
            format!("{key}  (mm, the rail profile's or wheel defect's harmonic)")
        }
        None => format!("{key}  (SI units of the configuration)"),
    }
}

/// The fold curves in the (p, Ω) plane (Ω/ω_c3 for a vehicle), the bistable region shaded.
pub fn folds_figure(result: &FoldsResult, title: &str, omega_norm: Option<f64>) -> Figure {
    let s = omega_norm.unwrap_or(1.0);
    let mut series = Vec::new();
    for ci in 0..result.curves.len() {
        if bounds_region(result, ci) {
            series.push(Series {
                label: "bistable: coexisting responses, jump on sweeping".into(),
                points: region_polygon(result, ci, s),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::continuation::ContinuationStats;
    use crate::jobs::folds::family::FamilyKind;
    use crate::jobs::folds::{Cusp, FoldCurve, FoldPoint};

    /// One fold curve through `points` (p, Ω in rad/s) with its apex, over p ∈ [0.5, 3] and the
    /// band Ω ∈ [5, 20] rad/s.
    fn result(points: &[(f64, f64)], apex: usize, kind: TurnKind) -> FoldsResult {
        let point = |&(value, omega): &(f64, f64)| FoldPoint {
            value,
            omega,
            unknowns: Vec::new(),
            state: Vec::new(),
            omega_rate: 0.0,
            kind: PointKind::Regular,
            iterations: 0,
            residual: 0.0,
            outputs: Vec::new(),
        };
        FoldsResult {
            key: "p".into(),
            range: (0.5, 3.0),
            family: FamilyKind::Loads,
            band: (5.0, 20.0),
            seeds: Vec::new(),
            curves: vec![FoldCurve {
                kind: CurveKind::Fold,
                seed: points[apex],
                block: None,
                subspaces: None,
                points: points.iter().map(point).collect(),
                stops: Vec::new(),
                stats: ContinuationStats::default(),
            }],
            cusps: vec![Cusp {
                kind,
                curve: 0,
                point: apex,
                value: points[apex].0,
                omega: points[apex].1,
                omega_rate: 0.0,
            }],
            output_names: Vec::new(),
            interrupted: false,
            trace_time: 0.0,
            wall_time: 0.0,
        }
    }

    /// The corners `region_polygon` appended after the curve's own points, as bits.
    fn corners(points: &[(f64, f64)], apex: usize, kind: TurnKind) -> Vec<(u64, u64)> {
        let r = result(points, apex, kind);
        let poly = region_polygon(&r, 0, 1.0);
        assert!(poly.len() >= points.len());
        for (q, p) in poly.iter().zip(points) {
            assert_eq!(
                (q.0.to_bits(), q.1.to_bits()),
                (p.0.to_bits(), p.1.to_bits())
            );
        }
        poly[points.len()..]
            .iter()
            .map(|q| (q.0.to_bits(), q.1.to_bits()))
            .collect()
    }

    fn bits(p: f64, omega: f64) -> (u64, u64) {
        (p.to_bits(), omega.to_bits())
    }

    /// A wedge born at a cusp (p = 1, Ω = 10) whose upper fold leaves the band's top (one step
    /// beyond it) and whose lower fold reaches the end of the range: closed through the
    /// top-right corner (3, 20), whichever end the curve starts from, never round behind the
    /// cusp. Both folds at the end of the range: closed along that edge, with no corner. A
    /// wedge opening towards smaller p: through the top-left corner. A curve that stopped
    /// inside the window: the chord. A turning point is the apex when there is no cusp.
    #[test]
    fn a_wedge_is_closed_along_the_window_edges_away_from_its_apex() {
        let leaves_top = [
            (2.0, 20.002),
            (1.5, 15.0),
            (1.0, 10.0),
            (2.0, 11.0),
            (3.0, 12.0),
        ];
        assert_eq!(
            corners(&leaves_top, 2, TurnKind::Cusp),
            vec![bits(3.0, 20.0)]
        );
        let reversed: Vec<_> = leaves_top.iter().rev().copied().collect();
        assert_eq!(corners(&reversed, 2, TurnKind::Cusp), vec![bits(3.0, 20.0)]);
        let both_at_end = [(3.0, 16.0), (1.0, 10.0), (3.0, 12.0)];
        assert!(corners(&both_at_end, 1, TurnKind::Cusp).is_empty());
        let opens_left = [
            (1.0, 20.0),
            (2.0, 14.0),
            (2.5, 10.0),
            (1.5, 11.0),
            (0.5, 12.0),
        ];
        assert_eq!(
            corners(&opens_left, 2, TurnKind::Cusp),
            vec![bits(0.5, 20.0)]
        );
        let stopped = [(2.0, 15.0), (1.0, 10.0), (3.0, 12.0)];
        assert!(corners(&stopped, 1, TurnKind::Cusp).is_empty());
        let turning = [(2.0, 5.0), (2.8, 10.0), (0.5, 12.0)];
        assert_eq!(
            corners(&turning, 1, TurnKind::Turning),
            vec![bits(0.5, 5.0)]
        );
    }
}
