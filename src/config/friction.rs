//! The friction and damper laws of `[[nonlinear]]`: `tanh_dry_friction`, `unilateral_spring`,
//! `hydraulic_damper` and `elastic_dry_friction`, each with its keys checked for presence and
//! range.

use super::elements::{finite, NonlinearSection};
use super::{ConfigError, ConfigProblem};
use crate::model::nonlinear::{NonlinearKind, StopSide};

/// The law of one `[[nonlinear]]` entry whose `kind` is a friction or damper law.
///
/// # Panics
/// If `s.kind` is not one of `tanh_dry_friction`, `unilateral_spring`, `hydraulic_damper`,
/// `elastic_dry_friction` (the caller dispatches on it).
pub(super) fn friction_kind(
    s: &NonlinearSection,
    index: usize,
    file: &str,
) -> Result<NonlinearKind, ConfigError> {
    let key = |k: &str| format!("nonlinear[{index}].{k}");
    let err = |k: &str, problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: key(k),
        problem: Box::new(problem),
    };
    let given: [(&str, bool); 11] = [
        ("coefficient", s.coefficient.is_some()),
        ("coefficients", s.coefficients.is_some()),
        ("stiffness", s.stiffness.is_some()),
        ("gap", s.gap.is_some()),
        ("side", s.side.is_some()),
        ("limit_force", s.limit_force.is_some()),
        ("epsilon", s.epsilon.is_some()),
        ("damping_low", s.damping_low.is_some()),
        ("damping_high", s.damping_high.is_some()),
        ("knee_velocity", s.knee_velocity.is_some()),
        ("series_stiffness", s.series_stiffness.is_some()),
    ];
    let own: &[&str] = match s.kind.as_str() {
        "tanh_dry_friction" => &["limit_force", "epsilon"],
        "unilateral_spring" => &["stiffness", "gap", "side"],
        "hydraulic_damper" => &[
            "damping_low",
            "damping_high",
            "knee_velocity",
            "series_stiffness",
        ],
        "elastic_dry_friction" => &["stiffness", "limit_force"],
        other => panic!("friction_kind called for kind `{other}`"),
    };
    if let Some((k, _)) = given.iter().find(|(k, g)| *g && !own.contains(k)) {
        return Err(err(
            k,
            ConfigProblem::UnusedForKind {
                kind: s.kind.clone(),
            },
        ));
    }
    let need = |k: &str, v: Option<f64>| -> Result<f64, ConfigError> {
        let v = v.ok_or_else(|| {
            err(
                k,
                ConfigProblem::MissingForKind {
                    kind: s.kind.clone(),
                    hint: "",
                },
            )
        })?;
        finite(v, file, &key(k), k)
    };
    let positive = |k: &str, v: Option<f64>, quantity: &'static str, unit: &'static str| {
        let v = need(k, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(err(
                k,
                ConfigProblem::NotPositive {
                    value: v,
                    quantity,
                    unit,
                },
            ))
        }
    };
    Ok(match s.kind.as_str() {
        "tanh_dry_friction" => NonlinearKind::TanhFriction {
            limit_force: positive("limit_force", s.limit_force, "friction limit force", "N")?,
            epsilon: positive("epsilon", s.epsilon, "regularising velocity", "m/s")?,
        },
        "elastic_dry_friction" => NonlinearKind::ElasticFriction {
            stiffness: positive("stiffness", s.stiffness, "tangential stiffness", "N/m")?,
            limit_force: positive("limit_force", s.limit_force, "slip limit force", "N")?,
        },
        "unilateral_spring" => {
            let side = s.side.unwrap_or(StopSide::Positive);
            if side == StopSide::Both {
                return Err(err(
                    "side",
                    ConfigProblem::UnknownName {
                        what: "side of a unilateral_spring (a two-sided one is kind = \"stop\")",
                        given: "both".into(),
                        allowed: vec!["positive".into(), "negative".into()],
                    },
                ));
            }
            NonlinearKind::UnilateralSpring {
                stiffness: positive("stiffness", s.stiffness, "contact stiffness", "N/m")?,
                gap: need("gap", s.gap)?,
                side,
            }
        }
        _ => {
            let low = positive(
                "damping_low",
                s.damping_low,
                "damping below the knee",
                "N·s/m",
            )?;
            let high = need("damping_high", s.damping_high)?;
            if high < 0.0 {
                return Err(err(
                    "damping_high",
                    ConfigProblem::Negative {
                        value: high,
                        unit: "N·s/m",
                    },
                ));
            }
            let knee = positive("knee_velocity", s.knee_velocity, "knee velocity", "m/s")?;
            match s.series_stiffness {
                None => NonlinearKind::HydraulicDamper {
                    damping_low: low,
                    damping_high: high,
                    knee_velocity: knee,
                },
                Some(_) => {
                    if high <= 0.0 {
                        // The stroke rate must follow from the force: g must be invertible.
                        return Err(err(
                            "damping_high",
                            ConfigProblem::NotPositive {
                                value: high,
                                quantity: "damping above the knee with a series_stiffness",
                                unit: "N·s/m",
                            },
                        ));
                    }
                    NonlinearKind::SeriesHydraulicDamper {
                        damping_low: low,
                        damping_high: high,
                        knee_velocity: knee,
                        series_stiffness: positive(
                            "series_stiffness",
                            s.series_stiffness,
                            "series stiffness",
                            "N/m",
                        )?,
                    }
                }
            }
        }
    })
}
