//! Columns, JSON entries and the panel figure of the engineering quantities
//! ([`crate::analysis::engineering`]): spring forces, coil stresses, accelerations, Wz and the Wb rms.
//! Every function takes the rows of a result (any job that yields [`FrcRow`]s) and the
//! vehicle, with the abscissa of the plots given by the caller (Ω/ω_c3, or a speed).

use super::frc::{stretches, Column};
use super::plot::{Figure, Markers, Series};
use crate::analysis::engineering::{
    coil_row, headers, quantity, static_force, CoilRow, Layout, RowQuantities,
};
use crate::analysis::peaks::{refine_peak, Peak};
use crate::continuation::PointKind;
use crate::jobs::frc::{FrcResult, FrcRow};
use crate::model::vehicle::{PrimaryModel, Vehicle};
use serde_json::json;
use std::f64::consts::PI;

/// Every row's quantities, in [`FrcResult::rows`] order; `None` when the result does not come
/// from this vehicle.
pub fn row_quantities(result: &FrcResult, v: &Vehicle) -> Option<Vec<RowQuantities>> {
    let layout = Layout::new(v, &result.output_names)?;
    Some(
        result
            .rows()
            .map(|(_, r)| layout.quantities(&r.outputs))
            .collect(),
    )
}

/// The CSV columns (SI units): per spring s = 1–4 `spring{s}_force_end_a1`,
/// `spring{s}_force_a1`, `spring{s}_force_max` (N, the whole wheelset's spring; `a1` is the
/// first-harmonic amplitude, at the wheelset end or the largest over the chain, `max` the
/// largest |F(t)| over the chain and the period); with the coil geometry, per kind of coil i
/// `spring{s}_coil{i}_force_max` (N, one physical coil) and `spring{s}_coil{i}_stress` (Pa),
/// then `coil_stress` (Pa, the largest), `coil_stress_ratio` (to `allowable_stress`) and
/// `coil_over_limit` (0/1, static + dynamic above `stress_limit`) when those are given; per
/// point p of [`crate::analysis::engineering::ACCELERATION_POINTS`] `{p}_acc_a{k}` (m/s², harmonic k) and `{p}_acc_max`
/// (m/s², over the period); per car-body point `{p}_wz` (Sperling) and `{p}_awb_rms` (m/s²).
pub fn columns(result: &FrcResult, v: &Vehicle) -> Vec<Column> {
    let Some(q) = row_quantities(result, v) else {
        return Vec::new();
    };
    let sf = static_force(v);
    let cr: Option<Vec<CoilRow>> = v
        .derived
        .coil
        .as_ref()
        .map(|c| q.iter().map(|r| coil_row(r, c, sf)).collect());
    headers(v, result.info.harmonics)
        .into_iter()
        .map(|header| {
            let values = q
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    quantity(&header, r, cr.as_ref().map(|c| &c[i])).expect("a header of `headers`")
                })
                .collect();
            Column::numbers(header, values)
        })
        .collect()
}

/// The scale and unit in which a quantity is shown on a plot: MPa for stresses, kN for forces,
/// m/s² for accelerations, none for Wz and ratios.
pub fn display_unit(header: &str) -> (f64, &'static str) {
    if header.ends_with("_stress") || header == "coil_stress" {
        (1e-6, "MPa")
    } else if header.contains("force") {
        (1e-3, "kN")
    } else if header.contains("_acc_") || header.ends_with("_awb_rms") {
        (1.0, "m/s²")
    } else {
        (1.0, "")
    }
}

/// The refined peak of a quantity over every branch of a result (the largest of the
/// branches' refined peaks), with the branch and whether that sample is stable.
pub fn peak_of(
    result: &FrcResult,
    values: &[f64],
    power: f64,
) -> Option<(usize, Peak, Option<bool>)> {
    let mut offset = 0;
    let mut best: Option<(usize, Peak, Option<bool>)> = None;
    for (b, br) in result.branches.iter().enumerate() {
        let n = br.rows.len();
        let pts: Vec<(f64, f64)> = br
            .rows
            .iter()
            .zip(&values[offset..offset + n])
            .map(|(r, &y)| (r.omega, y))
            .collect();
        if let Some(p) = refine_peak(&pts, power) {
            if best.as_ref().is_none_or(|(_, q, _)| p.y > q.y) {
                let stable = br.rows[p.sample].floquet.as_ref().and_then(|f| f.stable());
                best = Some((b, p, stable));
            }
        }
        offset += n;
    }
    best
}

/// How a quantity scales with the resonance amplitude, for the peak refinement: Wz ∝ b^0.3,
/// everything else ∝ b.
fn power_of(header: &str) -> f64 {
    if header.ends_with("_wz") {
        0.3
    } else {
        1.0
    }
}

/// Share of the largest column of its kind (forces, stresses, accelerations, Wz, ratios)
/// below which a column carries no response and gets no peak: a quantity that is zero in
/// exact arithmetic (the harmonic-1 force under a harmonic-4 excitation, which a polynomial
/// spring never maps back onto harmonic 1) holds round-off, 10⁻¹³ or less of the largest; a
/// true response a millionth of the largest is far below anything an engineer reads off a
/// peak. The comparison is made on `(y / y_max)^(1/p)`, p the power of the peak refinement, so
/// that Wz (∝ b^0.3, whose round-off is 10⁻⁴ of the largest) is judged by the acceleration it
/// comes from.
pub const PEAK_THRESHOLD: f64 = 1e-6;

/// The kind of quantity a column holds, whose columns are compared with each other by
/// [`PEAK_THRESHOLD`]: forces (N), stresses (Pa), accelerations (m/s², weighted or not),
/// Wz, and ratios.
fn kind_of(header: &str) -> &'static str {
    if header.ends_with("_wz") {
        "wz"
    } else if header == "coil_stress_ratio" {
        "ratio"
    } else {
        display_unit(header).1
    }
}

/// The harmonic k whose frequency k·Ω the quantity `header` responds at in a row: 1 for the
/// first-harmonic columns; for the other spring and coil columns the harmonic of the largest
/// force amplitude over the links (of that spring, or of every spring for the coil-wide
/// columns); for the accelerations the harmonic of the largest amplitude at that point, and
/// for Wz and the Wb rms the harmonic whose weighted term is largest
/// ([`crate::analysis::comfort`]). `None` when nothing responds (every amplitude zero).
pub fn response_harmonic(header: &str, q: &RowQuantities) -> Option<usize> {
    use crate::analysis::comfort::{sperling_single, wb};
    use crate::analysis::engineering::{ACCELERATION_POINTS, COMFORT_POINTS};
    let argmax = |amp: &dyn Fn(usize) -> f64, h: usize| -> Option<usize> {
        (1..=h)
            .map(|k| (k, amp(k)))
            .filter(|(_, a)| a.is_finite() && *a > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(k, _)| k)
    };
    if header.ends_with("_a1") {
        return Some(1);
    }
    let springs: Vec<usize> = match header
        .strip_prefix("spring")
        .and_then(|t| t.split_once('_'))
        .and_then(|(n, _)| n.parse::<usize>().ok())
    {
        Some(s) if (1..=q.springs.len()).contains(&s) => vec![s - 1],
        _ if header.starts_with("coil_") => (0..q.springs.len()).collect(),
        _ => Vec::new(),
    };
    if !springs.is_empty() {
        let links: Vec<_> = springs
            .iter()
            .flat_map(|&s| q.springs[s].links.iter())
            .collect();
        let h = links.iter().map(|l| l.harmonics()).max().unwrap_or(0);
        let amp = |k: usize| links.iter().map(|l| l.amplitude(k)).fold(0.0, f64::max);
        return argmax(&amp, h);
    }
    let (p, name, tail) = ACCELERATION_POINTS
        .iter()
        .enumerate()
        .find_map(|(p, name)| {
            let tail = header.strip_prefix(name)?;
            ["_acc_max", "_wz", "_awb_rms"]
                .contains(&tail)
                .then_some((p, *name, tail))
        })?;
    let a = &q.accelerations[p];
    let f = |k: usize| k as f64 * a.omega / (2.0 * PI);
    let comfort = COMFORT_POINTS.contains(&name);
    match tail {
        "_wz" if comfort => argmax(&|k| sperling_single(a.amplitude(k), f(k)), a.harmonics()),
        "_awb_rms" if comfort => argmax(&|k| wb(f(k)).norm() * a.amplitude(k), a.harmonics()),
        _ => argmax(&|k| a.amplitude(k), a.harmonics()),
    }
}

/// `engineering` of the JSON record: units, the coils, the static stress, and the refined
/// peak of every column that carries response ([`PEAK_THRESHOLD`]) except the per-harmonic
/// accelerations and the 0/1 flag: its value, Ω (rad/s) and ω/ω_c3, the base frequency Ω/2π
/// (Hz), the harmonic k of the response there ([`response_harmonic`], at the largest sample)
/// and its frequency k·Ω/2π (Hz), with branch and stability.
pub fn json(result: &FrcResult, v: &Vehicle) -> serde_json::Value {
    let cols = columns(result, v);
    if cols.is_empty() {
        return serde_json::Value::Null;
    }
    let q = row_quantities(result, v).unwrap_or_default();
    let w = v.derived.omega_c3;
    let largest = |c: &Column| {
        c.values
            .iter()
            .copied()
            .filter(|y| y.is_finite())
            .fold(0.0, f64::max)
    };
    let mut kind_max: std::collections::HashMap<&str, f64> = Default::default();
    for c in &cols {
        let m = kind_max.entry(kind_of(&c.header)).or_insert(0.0);
        *m = m.max(largest(c));
    }
    let starts: Vec<usize> = result
        .branches
        .iter()
        .scan(0, |o, b| {
            let s = *o;
            *o += b.rows.len();
            Some(s)
        })
        .collect();
    let mut peaks = serde_json::Map::new();
    for c in cols
        .iter()
        .filter(|c| !c.header.contains("_acc_a") && c.header != "coil_over_limit")
    {
        let power = power_of(&c.header);
        let top = kind_max[kind_of(&c.header)];
        if !(top > 0.0 && (largest(c) / top).powf(1.0 / power) >= PEAK_THRESHOLD) {
            continue;
        }
        if let Some((b, p, stable)) = peak_of(result, &c.values, power) {
            let base = p.x / (2.0 * PI);
            let k = q
                .get(starts[b] + p.sample)
                .and_then(|r| response_harmonic(&c.header, r));
            peaks.insert(
                c.header.clone(),
                json!({"value": p.y, "omega": p.x, "omega_norm": p.x / w, "base_frequency_hz": base, "harmonic": k, "response_frequency_hz": k.map(|k| k as f64 * base), "branch": b, "refined": p.refined, "stable": stable}),
            );
        }
    }
    let coil = v.derived.coil.as_ref().map(|c| {
        let sf = static_force(v);
        json!({
            "coils": c,
            "static_force_n": sf,
            "static_stress_pa": (0..c.kinds.len()).map(|i| c.stress(i, sf)).collect::<Vec<_>>(),
            "over_limit_anywhere": c.stress_limit.map(|_| cols.iter().find(|x| x.header == "coil_over_limit").is_some_and(|x| x.values.iter().any(|&y| y > 0.5))),
        })
    });
    json!({
        "units": {
            "force": "N (spring{s}_force_*: the wheelset's spring; spring{s}_coil{i}_*: one coil)",
            "stress": "Pa (shear, τ = K_W·8FD/(πd³))",
            "acceleration": "m/s²",
            "wz": "Sperling's ride index (vertical, Garg & Dukkipati 1984 §12.3)",
            "awb_rms": "m/s², Wb-weighted rms (the Wb weighting of EN 12299)",
            "omega": "rad/s",
        },
        "static_force_n": static_force(v),
        "coil": coil,
        "peaks": peaks,
        "peak_method": "largest sample refined by the vertex of 1/y^(2/p) as a quadratic in Ω² through it and its neighbours (exact for one mode; p = 0.3 for Wz, 1 otherwise), or of a parabola in the chord length where the branch turns",
    })
}

/// The panel figure: coil stress (MPa; the largest spring force per wheelset in kN without
/// the geometry), the car-body centre's peak acceleration (m/s²) and Wz against an abscissa
/// `x(row)` labelled `x_label`; unstable stretches dashed, folds circled.
pub fn figures(
    result: &FrcResult,
    v: &Vehicle,
    title: &str,
    x: &dyn Fn(&FrcRow) -> f64,
    x_label: &str,
) -> Vec<Figure> {
    let Some(q) = row_quantities(result, v) else {
        return Vec::new();
    };
    let sf = static_force(v);
    let stress: Vec<f64> = match &v.derived.coil {
        Some(c) => q
            .iter()
            .map(|r| coil_row(r, c, sf).max_stress * 1e-6)
            .collect(),
        None => q
            .iter()
            .map(|r| r.springs.iter().map(|s| s.max()).fold(0.0, f64::max) * 1e-3)
            .collect(),
    };
    let stress_label = if v.derived.coil.is_some() {
        "coil shear-stress amplitude (MPa)"
    } else {
        "largest primary-spring force (kN per wheelset)"
    };
    let acc: Vec<f64> = q.iter().map(|r| r.accelerations[0].max_abs()).collect();
    let wz: Vec<f64> = q.iter().map(|r| r.wz[0]).collect();
    let model = match v.params.primary.model {
        PrimaryModel::Dispersed => "dispersed spring",
        PrimaryModel::Static => "static spring",
    };
    let mut figs = Vec::new();
    for (values, ylabel, what) in [
        (&stress, stress_label, "primary spring"),
        (
            &acc,
            "car-body centre: peak vertical acceleration (m/s²)",
            "car-body acceleration",
        ),
        (&wz, "Sperling Wz, car-body centre", "ride index"),
    ] {
        let mut series = Vec::new();
        let mut folds = Vec::new();
        let mut offset = 0;
        for br in &result.branches {
            let n = br.rows.len();
            let pts: Vec<(f64, f64)> = br
                .rows
                .iter()
                .zip(&values[offset..offset + n])
                .map(|(r, &y)| (x(r), y))
                .collect();
            let stable: Vec<Option<bool>> = br
                .rows
                .iter()
                .map(|r| r.floquet.as_ref().and_then(|f| f.stable()))
                .collect();
            folds.extend(
                br.rows
                    .iter()
                    .zip(&pts)
                    .filter(|(r, _)| r.kind == PointKind::Fold)
                    .map(|(_, &p)| p),
            );
            series.extend(
                stretches(&pts, &stable)
                    .into_iter()
                    .map(|(style, points)| Series {
                        label: model.to_string(),
                        points,
                        color: 1,
                        style,
                    }),
            );
            offset += n;
        }
        figs.push(Figure {
            title: format!("{title}: {what}"),
            x_label: x_label.into(),
            y_label: ylabel.into(),
            series,
            markers: vec![Markers::folds(folds)],
            x_range: None,
            y_range: None,
            log_y: false,
        });
    }
    figs
}

/// Lines for `railvib modes` and the console: the coils and how K_pz, m_s and ω_s follow.
pub fn coil_lines(v: &Vehicle) -> Vec<String> {
    let Some(c) = &v.derived.coil else {
        return Vec::new();
    };
    let mut out = c.describe();
    let d = &v.derived;
    if v.params.primary.model == PrimaryModel::Dispersed {
        out.push(format!(
            "chain of N = {} blocks: ω̄ = 2√(K_pzn/m_sn)·sin(π/(2(N+1))) = {:.3} Hz, so ω_s = ω̄/ω_c3 = {:.5} (replaces omega_s); K_pz = {:.4e} N/m (replaces stiffness)",
            v.params.primary.blocks,
            d.omega_bar / (2.0 * PI),
            d.omega_bar / d.omega_c3,
            v.params.primary.stiffness
        ));
    } else {
        out.push(format!(
            "static spring: K_pz = {:.4e} N/m from the coils (their mass is left out)",
            v.params.primary.stiffness
        ));
    }
    let sf = static_force(v);
    for i in 0..c.kinds.len() {
        out.push(format!(
            "coil {}: static force {:.1} N, static shear stress {:.2} MPa",
            i + 1,
            c.share(i) * sf,
            c.stress(i, sf) * 1e-6
        ));
    }
    out
}
