//! The elements, loads and outputs of a general system: `[[force]]`, `[[nonlinear]]` and
//! `[[output]]`, checked against the structure's DOFs.

use super::{
    continuation_section, hb_section, modal_section, ConfigError, ConfigProblem, FrcJob, JobKind,
    SystemFile,
};
use crate::harmonic::hb::HbSettings;
use crate::model::load::HarmonicLoad;
use crate::model::nonlinear::{NonlinearElement, NonlinearKind, StopSide};
use crate::model::{Model, Output};
use crate::structure::system::{LinearSystem, SparseVector};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

fn one() -> i64 {
    1
}

/// `[[force]]`: `amplitude·cos(harmonic·Ω·t + phase)` on one DOF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSection {
    /// Index of the loaded DOF (0-based, below the number of DOFs).
    pub dof: i64,
    /// Force amplitude (N, or the model's force unit); finite.
    pub amplitude: f64,
    /// Harmonic n of the excitation frequency Ω at which the force acts (default 1; ≥ 0, 0 is a
    /// constant force; at most `harmonic_balance.harmonics`).
    #[serde(default = "one")]
    pub harmonic: i64,
    /// Phase φ of `amplitude·cos(harmonic·Ω·t + φ)` (rad, default 0).
    #[serde(default)]
    pub phase: f64,
    /// Label of the load in the results (default `force[i]`).
    pub name: Option<String>,
}

/// `[[nonlinear]]`: one element. Which coefficient keys apply depends on `kind`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NonlinearSection {
    /// Element law: `cubic`, `polynomial`, `viscous`, `cubic_damper`, `stop`,
    /// `tanh_dry_friction`, `unilateral_spring`, `hydraulic_damper` or `elastic_dry_friction`
    /// (docs/elements.md).
    pub kind: String,
    /// DOFs (0-based) whose weighted sum is the element coordinate q = Σ w_i x_i; at least one.
    pub dofs: Vec<i64>,
    /// Weights w_i of `dofs` (dimensionless; default `[1]` for one DOF, `[1, −1]` for two, required
    /// for more).
    pub weights: Option<Vec<f64>>,
    /// Label of the element in the results (default `nonlinear[i]`).
    pub name: Option<String>,
    /// Coefficient of `cubic` (N/m³), `viscous` (N·s/m) or `cubic_damper` (N·s³/m³); finite.
    pub coefficient: Option<f64>,
    /// Coefficients c_1, c_2, … of `polynomial`, f = Σ c_p q^p (N/m^p); 1 to 12 entries.
    pub coefficients: Option<Vec<f64>>,
    /// Contact stiffness of a `stop` or `unilateral_spring`, tangential stiffness k_t of an
    /// `elastic_dry_friction` (N/m).
    pub stiffness: Option<f64>,
    /// Clearance of a `stop` before contact (m, ≥ 0).
    pub gap: Option<f64>,
    /// Which side of a `stop` (default `both`) or a `unilateral_spring` (`positive` or
    /// `negative`, default `positive`) makes contact.
    pub side: Option<StopSide>,
    /// Friction limit force μN of `tanh_dry_friction` or `elastic_dry_friction` (N, > 0).
    pub limit_force: Option<f64>,
    /// Regularising velocity ε of `tanh_dry_friction` (m/s, > 0).
    pub epsilon: Option<f64>,
    /// Damping c₁ of a `hydraulic_damper` below its knee velocity (N·s/m, > 0).
    pub damping_low: Option<f64>,
    /// Damping c₂ of a `hydraulic_damper` above its knee velocity (N·s/m, ≥ 0).
    pub damping_high: Option<f64>,
    /// Knee (blow-off) velocity v_k of a `hydraulic_damper` (m/s, > 0).
    pub knee_velocity: Option<f64>,
    /// Rubber-bushing stiffness k_s in series with a `hydraulic_damper` (N/m, > 0; optional:
    /// without it the damper is rigidly mounted).
    pub series_stiffness: Option<f64>,
}

impl NonlinearSection {
    /// The keys of the friction and damper laws, with whether each is given.
    fn friction_keys(&self) -> [(&'static str, bool); 6] {
        [
            ("limit_force", self.limit_force.is_some()),
            ("epsilon", self.epsilon.is_some()),
            ("damping_low", self.damping_low.is_some()),
            ("damping_high", self.damping_high.is_some()),
            ("knee_velocity", self.knee_velocity.is_some()),
            ("series_stiffness", self.series_stiffness.is_some()),
        ]
    }
}

/// `[[output]]`: a named output coordinate, one DOF or a weighted combination.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Name of the output in the results (non-empty; letters, digits, `_` and `-`; unique).
    pub name: String,
    /// Single DOF (0-based) observed; exclusive with `dofs`.
    pub dof: Option<i64>,
    /// DOFs (0-based) of a weighted output y = Σ w_i x_i; exclusive with `dof`.
    pub dofs: Option<Vec<i64>>,
    /// Weights w_i of `dofs` (dimensionless, default all 1); only with `dofs`.
    pub weights: Option<Vec<f64>>,
}

fn dof_index(v: i64, n: usize, file: &str, key: &str) -> Result<usize, ConfigError> {
    if v < 0 || v as usize >= n {
        return Err(ConfigError {
            file: file.into(),
            key: key.into(),
            problem: Box::new(ConfigProblem::DofOutOfRange { dof: v, dofs: n }),
        });
    }
    Ok(v as usize)
}

/// Rejects a weight vector `Σ w_i x[d_i]` that lists a DOF twice or is identically zero: an
/// element or output on it would do nothing, silently.
fn acts_on_something(
    dofs: &[usize],
    weights: &[f64],
    file: &str,
    key: &str,
    what: &'static str,
) -> Result<(), ConfigError> {
    let err = |problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: key.into(),
        problem: Box::new(problem),
    };
    for (i, d) in dofs.iter().enumerate() {
        if dofs[..i].contains(d) {
            return Err(err(ConfigProblem::DuplicateDof { dof: *d }));
        }
    }
    if weights.iter().all(|&w| w == 0.0) {
        return Err(err(ConfigProblem::ZeroWeights { what }));
    }
    Ok(())
}

pub(super) fn finite(v: f64, file: &str, key: &str, what: &str) -> Result<f64, ConfigError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ConfigError {
            file: file.into(),
            key: key.into(),
            problem: Box::new(ConfigProblem::NotFinite {
                what: what.into(),
                value: v,
            }),
        })
    }
}

/// Builds the nonlinear element of one `[[nonlinear]]` entry on a structure with `n` DOFs.
pub fn nonlinear_element(
    s: &NonlinearSection,
    index: usize,
    n: usize,
    file: &str,
) -> Result<NonlinearElement, ConfigError> {
    let key = |k: &str| format!("nonlinear[{index}].{k}");
    let err = |k: &str, problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: key(k),
        problem: Box::new(problem),
    };
    if s.dofs.is_empty() {
        return Err(err("dofs", ConfigProblem::NoDofs));
    }
    let dofs: Vec<usize> = s
        .dofs
        .iter()
        .map(|&d| dof_index(d, n, file, &key("dofs")))
        .collect::<Result<_, _>>()?;
    let weights = match (&s.weights, dofs.len()) {
        (Some(w), _) if w.len() != dofs.len() => {
            return Err(err(
                "weights",
                ConfigProblem::LengthMismatch {
                    expected: dofs.len(),
                    got: w.len(),
                },
            ))
        }
        (Some(w), _) => w.clone(),
        (None, 1) => vec![1.0],
        (None, 2) => vec![1.0, -1.0],
        (None, d) => return Err(err("weights", ConfigProblem::WeightsRequired { dofs: d })),
    };
    for &w in &weights {
        finite(w, file, &key("weights"), "each weight")?;
    }
    acts_on_something(&dofs, &weights, file, &key("dofs"), "element")?;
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
    let unused = |names: &[(&str, bool)]| -> Result<(), ConfigError> {
        for (k, present) in names {
            if *present {
                return Err(err(
                    k,
                    ConfigProblem::UnusedForKind {
                        kind: s.kind.clone(),
                    },
                ));
            }
        }
        Ok(())
    };
    if matches!(
        s.kind.as_str(),
        "cubic" | "viscous" | "cubic_damper" | "polynomial" | "stop"
    ) {
        unused(&s.friction_keys())?;
    }
    let kind = match s.kind.as_str() {
        "tanh_dry_friction" | "unilateral_spring" | "hydraulic_damper" | "elastic_dry_friction" => {
            super::friction::friction_kind(s, index, file)?
        }
        "cubic" | "viscous" | "cubic_damper" => {
            unused(&[
                ("coefficients", s.coefficients.is_some()),
                ("stiffness", s.stiffness.is_some()),
                ("gap", s.gap.is_some()),
                ("side", s.side.is_some()),
            ])?;
            let c = need("coefficient", s.coefficient)?;
            match s.kind.as_str() {
                "cubic" => NonlinearKind::Cubic { coefficient: c },
                "viscous" => NonlinearKind::ViscousDamper { coefficient: c },
                _ => NonlinearKind::CubicDamper { coefficient: c },
            }
        }
        "polynomial" => {
            unused(&[
                ("coefficient", s.coefficient.is_some()),
                ("stiffness", s.stiffness.is_some()),
                ("gap", s.gap.is_some()),
                ("side", s.side.is_some()),
            ])?;
            let c = s.coefficients.clone().ok_or_else(|| {
                err(
                    "coefficients",
                    ConfigProblem::MissingForKind {
                        kind: s.kind.clone(),
                        hint: " (f = Σ c_p q^p, p = 1, 2, …)",
                    },
                )
            })?;
            if c.is_empty() || c.len() > 12 {
                return Err(err(
                    "coefficients",
                    ConfigProblem::EntryCount {
                        got: c.len(),
                        min: 1,
                        max: 12,
                    },
                ));
            }
            for &v in &c {
                finite(v, file, &key("coefficients"), "each coefficient")?;
            }
            NonlinearKind::Polynomial { coefficients: c }
        }
        "stop" => {
            unused(&[
                ("coefficient", s.coefficient.is_some()),
                ("coefficients", s.coefficients.is_some()),
            ])?;
            let k = need("stiffness", s.stiffness)?;
            let g = need("gap", s.gap)?;
            if g < 0.0 {
                return Err(err(
                    "gap",
                    ConfigProblem::Negative {
                        value: g,
                        unit: "m",
                    },
                ));
            }
            NonlinearKind::Stop {
                stiffness: k,
                gap: g,
                side: s.side.unwrap_or(StopSide::Both),
            }
        }
        other => {
            return Err(err(
                "kind",
                ConfigProblem::UnknownName {
                    what: "kind",
                    given: other.to_string(),
                    allowed: [
                        "cubic",
                        "polynomial",
                        "viscous",
                        "cubic_damper",
                        "stop",
                        "tanh_dry_friction",
                        "unilateral_spring",
                        "hydraulic_damper",
                        "elastic_dry_friction",
                    ]
                    .map(String::from)
                    .to_vec(),
                },
            ))
        }
    };
    Ok(NonlinearElement {
        name: s
            .name
            .clone()
            .unwrap_or_else(|| format!("nonlinear[{index}]")),
        kind,
        weights: SparseVector::new(n, dofs.into_iter().zip(weights)),
    })
}

/// The loads, elements, outputs and settings of a general system, on a built structure.
pub(super) fn system_job_rest(
    f: &SystemFile,
    system: LinearSystem,
    echo: toml::Table,
    file: &str,
) -> Result<FrcJob, ConfigError> {
    let n = system.dofs();
    let mut loads = Vec::new();
    for (i, fs) in f.force.iter().enumerate() {
        let key = |k: &str| format!("force[{i}].{k}");
        let dof = dof_index(fs.dof, n, file, &key("dof"))?;
        let amp = finite(fs.amplitude, file, &key("amplitude"), "amplitude")?;
        let phase = finite(fs.phase, file, &key("phase"), "phase")?;
        if fs.harmonic < 0 {
            return Err(ConfigError {
                file: file.into(),
                key: key("harmonic"),
                problem: Box::new(ConfigProblem::TooSmall {
                    value: fs.harmonic,
                    min: 0,
                    why: "0 is a constant force",
                }),
            });
        }
        loads.push(HarmonicLoad {
            harmonic: fs.harmonic as usize,
            vector: vec![(dof, Complex64::from_polar(amp, phase))],
            name: fs.name.clone().unwrap_or_else(|| format!("force[{i}]")),
        });
    }
    let elements = f
        .nonlinear
        .iter()
        .enumerate()
        .map(|(i, s)| nonlinear_element(s, i, n, file))
        .collect::<Result<Vec<_>, _>>()?;
    let outputs = outputs(&f.output, n, file)?;
    let (harmonics, samples) = hb_section(&f.harmonic_balance, file)?;
    if let Some(l) = loads.iter().find(|l| l.harmonic > harmonics) {
        return Err(ConfigError {
            file: file.into(),
            key: "harmonic_balance.harmonics".into(),
            problem: Box::new(ConfigProblem::HarmonicsBelowLoad {
                harmonics,
                load: l.name.clone(),
                harmonic: l.harmonic,
            }),
        });
    }
    let modes = modal_section(&f.modal, file)?;
    continuation_section(&f.continuation, file)?;
    Ok(FrcJob {
        model: Model {
            track: None,
            system,
            elements,
            loads,
            outputs,
        },
        hb: HbSettings {
            harmonics,
            samples,
            modes,
            receptance: f.modal.receptance,
            residual_correction: f.modal.residual_correction,
        },
        continuation: f.continuation.clone(),
        symmetry: Vec::new(),
        kind: JobKind::System,
        echo,
        source: file.to_string(),
    })
}

fn outputs(list: &[OutputSection], n: usize, file: &str) -> Result<Vec<Output>, ConfigError> {
    if list.is_empty() {
        return Err(ConfigError {
            file: file.into(),
            key: "output".into(),
            problem: Box::new(ConfigProblem::NoOutputs),
        });
    }
    let mut out: Vec<Output> = Vec::new();
    for (i, o) in list.iter().enumerate() {
        let key = |k: &str| format!("output[{i}].{k}");
        let err = |k: &str, problem: ConfigProblem| ConfigError {
            file: file.into(),
            key: key(k),
            problem: Box::new(problem),
        };
        let valid_name = !o.name.is_empty()
            && o.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid_name {
            return Err(err(
                "name",
                ConfigProblem::InvalidName {
                    name: o.name.clone(),
                },
            ));
        }
        if out.iter().any(|p| p.name == o.name) {
            return Err(err(
                "name",
                ConfigProblem::DuplicateName {
                    name: o.name.clone(),
                },
            ));
        }
        let weights = match (o.dof, &o.dofs) {
            (Some(d), None) => {
                if o.weights.is_some() {
                    return Err(err("weights", ConfigProblem::WeightsWithSingleDof));
                }
                SparseVector::unit(n, dof_index(d, n, file, &key("dof"))?)
            }
            (None, Some(ds)) => {
                if ds.is_empty() {
                    return Err(err("dofs", ConfigProblem::NoDofs));
                }
                let w = o.weights.clone().unwrap_or_else(|| vec![1.0; ds.len()]);
                if w.len() != ds.len() {
                    return Err(err(
                        "weights",
                        ConfigProblem::LengthMismatch {
                            expected: ds.len(),
                            got: w.len(),
                        },
                    ));
                }
                let idx = ds
                    .iter()
                    .map(|&d| dof_index(d, n, file, &key("dofs")))
                    .collect::<Result<Vec<_>, _>>()?;
                for &x in &w {
                    finite(x, file, &key("weights"), "each weight")?;
                }
                acts_on_something(&idx, &w, file, &key("dofs"), "output")?;
                SparseVector::new(n, idx.into_iter().zip(w))
            }
            (Some(_), Some(_)) => {
                return Err(err(
                    "dof",
                    ConfigProblem::Exclusive {
                        one: "dof = i",
                        other: "dofs = [i, …]",
                    },
                ))
            }
            (None, None) => {
                return Err(err(
                    "dof",
                    ConfigProblem::NeitherGiven {
                        one: "dof = i",
                        other: "dofs = [i, …]",
                    },
                ))
            }
        };
        out.push(Output {
            name: o.name.clone(),
            weights,
        });
    }
    Ok(out)
}
