//! Columns, JSON summary, plot shading and the warning line of the validity quantities
//! ([`crate::analysis::validity`]) of a vehicle's curve, in `frc.csv`, `speed.csv` and their
//! JSON records.

use super::frc::Column;
use super::plot::{Figure, LineStyle, Series};
use crate::analysis::validity::{Flag, PointValidity, ValidityLayout};
use crate::jobs::frc::{FrcResult, FrcRow};
use crate::model::vehicle::Vehicle;
use serde_json::json;

/// The columns whose cells are text, not numbers: `valid` (`true`/`false`) and `flags`.
pub const TEXT_COLUMNS: [&str; 2] = ["valid", "flags"];

/// Every row's validity, in [`FrcResult::rows`] order; `None` when the result does not come
/// from this vehicle.
pub fn points(result: &FrcResult, v: &Vehicle) -> Option<Vec<PointValidity>> {
    let layout = ValidityLayout::new(v, &result.output_names, result.info.harmonics)?;
    Some(
        result
            .rows()
            .map(|(_, r)| layout.point(&r.outputs, r.truncation))
            .collect(),
    )
}

/// The CSV columns, after the engineering ones: with a contact `contact_force_min`,
/// `contact_force_max` (N, static load included) and `dq_over_q`; then
/// `rail_displacement_max` (m, 0 on the rigid rail), `harmonic_truncation` (the H+2 estimate,
/// a share of the element motion; empty where the point has none), `valid` (`true`/`false`)
/// and `flags` (the failing checks joined by `;`, empty when valid). For a numeric reader
/// `valid` reads 1/0 and `flags` the number of flags ([`Column::values`]).
pub fn columns(result: &FrcResult, v: &Vehicle) -> Vec<Column> {
    let Some(p) = points(result, v) else {
        return Vec::new();
    };
    columns_of(&p)
}

/// [`columns`] from the points' validity.
pub fn columns_of(p: &[PointValidity]) -> Vec<Column> {
    let mut out = Vec::new();
    if p.iter().all(|x| x.contact.is_some()) && !p.is_empty() {
        let c = |f: &dyn Fn(&PointValidity) -> f64| p.iter().map(f).collect::<Vec<_>>();
        out.push(Column::numbers(
            "contact_force_min",
            c(&|x| x.contact.map_or(f64::NAN, |c| c.min)),
        ));
        out.push(Column::numbers(
            "contact_force_max",
            c(&|x| x.contact.map_or(f64::NAN, |c| c.max)),
        ));
        out.push(Column::numbers(
            "dq_over_q",
            c(&|x| x.contact.map_or(f64::NAN, |c| c.dq_over_q)),
        ));
    }
    out.push(Column::numbers(
        "rail_displacement_max",
        p.iter().map(|x| x.rail_displacement_max).collect(),
    ));
    out.push(Column {
        header: "harmonic_truncation".into(),
        values: p.iter().map(|x| x.truncation.unwrap_or(f64::NAN)).collect(),
        text: Some(
            p.iter()
                .map(|x| x.truncation.map_or(String::new(), super::frc::num))
                .collect(),
        ),
    });
    out.push(Column {
        header: "valid".into(),
        values: p.iter().map(|x| f64::from(u8::from(x.valid()))).collect(),
        text: Some(p.iter().map(|x| x.valid().to_string()).collect()),
    });
    out.push(Column {
        header: "flags".into(),
        values: p.iter().map(|x| x.flags.len() as f64).collect(),
        text: Some(p.iter().map(|x| x.flag_list()).collect()),
    });
    out
}

/// The runs of consecutive invalid points along each branch, as intervals of the abscissa
/// `x(row)`: each run reaches halfway to the valid neighbours on either side; overlapping
/// intervals of different branches are merged. Ascending.
pub fn invalid_intervals(
    result: &FrcResult,
    p: &[PointValidity],
    x: &dyn Fn(&FrcRow) -> f64,
) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut offset = 0;
    for br in &result.branches {
        let xs: Vec<f64> = br.rows.iter().map(x).collect();
        let n = xs.len();
        let bad = |i: usize| !p[offset + i].valid();
        let mut i = 0;
        while i < n {
            if !bad(i) {
                i += 1;
                continue;
            }
            let start = i;
            while i + 1 < n && bad(i + 1) {
                i += 1;
            }
            let lo_edge = if start > 0 {
                0.5 * (xs[start - 1] + xs[start])
            } else {
                xs[start]
            };
            let hi_edge = if i + 1 < n {
                0.5 * (xs[i] + xs[i + 1])
            } else {
                xs[i]
            };
            let (mut a, mut b) = (lo_edge.min(hi_edge), lo_edge.max(hi_edge));
            for &xi in &xs[start..=i] {
                a = a.min(xi);
                b = b.max(xi);
            }
            out.push((a, b));
            i += 1;
        }
        offset += n;
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for (a, b) in out {
        match merged.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => merged.push((a, b)),
        }
    }
    merged
}

/// Shades the invalid intervals on a figure: a light filled band over each, from the lowest to
/// the highest y of the figure's curves, drawn under them, labelled once.
pub fn shade(fig: &mut Figure, intervals: &[(f64, f64)]) {
    if intervals.is_empty() {
        return;
    }
    let ys = fig
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|y| y.is_finite() && (!fig.log_y || *y > 0.0));
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return;
    }
    let (lo, hi) = match fig.y_range {
        Some(r) => r,
        None if fig.log_y => (lo, hi),
        None => (lo.min(0.0), hi),
    };
    let bands = intervals.iter().enumerate().map(|(i, &(a, b))| {
        // A single point's run has no width: give it a sliver so that it shows.
        let (a, b) = if b > a {
            (a, b)
        } else {
            let w = 1e-3 * a.abs().max(1e-300);
            (a - w, b + w)
        };
        Series {
            label: if i == 0 {
                "shaded: not physical (see flags)".into()
            } else {
                String::new()
            },
            points: vec![(a, lo), (b, lo), (b, hi), (a, hi)],
            color: 2,
            style: LineStyle::Filled,
        }
    });
    let mut series: Vec<Series> = bands.collect();
    series.append(&mut fig.series);
    fig.series = series;
}

/// The first abscissa (the smallest `x(row)` over every branch) at which each flag appears,
/// `None` for a flag that never does.
pub fn first_flags(
    result: &FrcResult,
    p: &[PointValidity],
    x: &dyn Fn(&FrcRow) -> f64,
) -> Vec<(Flag, Option<f64>)> {
    Flag::ALL
        .iter()
        .map(|&f| {
            let first = result
                .rows()
                .zip(p)
                .filter(|(_, v)| v.flags.contains(&f))
                .map(|((_, r), _)| x(r))
                .reduce(f64::min);
            (f, first)
        })
        .collect()
}

/// `validity` of the JSON record: the settings, how many points fail, for each flag the first
/// abscissa where it appears (`x_name`, and Ω in rad/s), and the valid and invalid intervals
/// (`valid_up_to`: every point below it is valid; `invalid_intervals` as
/// [`invalid_intervals`]).
pub fn json(
    result: &FrcResult,
    v: &Vehicle,
    x: &dyn Fn(&FrcRow) -> f64,
    x_name: &str,
) -> serde_json::Value {
    let Some(p) = points(result, v) else {
        return serde_json::Value::Null;
    };
    let invalid = p.iter().filter(|q| !q.valid()).count();
    let mut first = serde_json::Map::new();
    let firsts = first_flags(result, &p, x);
    let firsts_omega = first_flags(result, &p, &|r| r.omega);
    for ((f, at), (_, w)) in firsts.iter().zip(&firsts_omega) {
        first.insert(
            f.name().into(),
            match (at, w) {
                (Some(at), Some(w)) => json!({ x_name: at, "omega": w }),
                _ => serde_json::Value::Null,
            },
        );
    }
    let lo = result.rows().map(|(_, r)| x(r)).reduce(f64::min);
    let hi = result.rows().map(|(_, r)| x(r)).reduce(f64::max);
    // A contact loss that the law models (hertz_nonlinear) leaves the point valid.
    let modelled = v.contact_law().is_some_and(|l| l.models_lift_off());
    let first_any = firsts
        .iter()
        .filter(|(f, _)| !(modelled && *f == crate::analysis::validity::Flag::ContactLoss))
        .filter_map(|(_, a)| *a)
        .reduce(f64::min);
    let intervals = invalid_intervals(result, &p, x);
    let extreme = |f: &dyn Fn(&PointValidity) -> Option<f64>, max: bool| {
        p.iter()
            .filter_map(f)
            .reduce(if max { f64::max } else { f64::min })
    };
    let mut record = json!({
        "abscissa": x_name,
        "truncation_tolerance": v.params.validity.truncation_tolerance,
        "points": p.len(),
        "invalid_points": invalid,
        "first": first,
        "range": [lo, hi],
        "valid_up_to": first_any.or(hi),
        "valid_everywhere": invalid == 0,
        "invalid_intervals": intervals.iter().map(|&(a, b)| [a, b]).collect::<Vec<_>>(),
        "contact_force_min": extreme(&|q| q.contact.map(|c| c.min), false),
        "contact_force_max": extreme(&|q| q.contact.map(|c| c.max), true),
        "dq_over_q_max": extreme(&|q| q.contact.map(|c| c.dq_over_q), true),
        "static_wheel_load_n": v.contact_law().map(|c| c.static_load()),
        "definitions": {
            "contact_loss": "the smallest wheel–rail force over the period and the wheelsets (static load included) is ≤ 0; with the linear hertz contact the response is then an extrapolation",
            "spring_unloaded": "a primary spring's dynamic extension reaches its static compression x0",
            "coil_solid": "x0 plus a primary spring's dynamic compression reaches the travel from the coils' free length to their solid length (n_a + 2)·d",
            "truncation": "the H+2 estimate of the harmonics H+1, H+2 (one receptance step from the converged harmonics) exceeds truncation_tolerance of the largest element motion",
        },
    });
    if modelled {
        record["contact_loss_modelled"] = json!(true);
        record["definitions"]["contact_loss"] = json!("the smallest wheel–rail force over the period and the wheelsets (static load included) reaches 0: the wheel lifts off; with hertz_nonlinear the law models it (the force stays ≥ 0), so the point stays a valid answer and the flag reports the event");
    }
    record
}

/// The one warning line for a curve with invalid points (`None` when every point is valid):
/// how many, and the first abscissa of each flag in `unit` (to 0.1 km/h, or to four decimals
/// for a dimensionless abscissa such as ω/ω_c3).
pub fn warning(
    result: &FrcResult,
    v: &Vehicle,
    x: &dyn Fn(&FrcRow) -> f64,
    unit: &str,
    file: &str,
) -> Option<String> {
    let p = points(result, v)?;
    let invalid = p.iter().filter(|q| !q.valid()).count();
    if invalid == 0 {
        return None;
    }
    let parts: Vec<String> = first_flags(result, &p, x)
        .into_iter()
        .filter_map(|(f, at)| {
            at.map(|a| match unit {
                "km/h" => format!("{} from {a:.1} {unit}", f.name()),
                _ => format!("{} from {unit} = {a:.4}", f.name()),
            })
        })
        .collect();
    Some(format!(
        "railvib: warning: {invalid} of {} points are outside the model's validity ({}); see the valid and flags columns of {file}",
        p.len(),
        parts.join(", ")
    ))
}
