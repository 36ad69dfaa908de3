//! The solver settings: `[modal]`, `[harmonic_balance]` and `[continuation]`.

use super::{ConfigError, ConfigProblem};
use crate::condense::receptance::ReceptanceMethod;
use crate::continuation::ContinuationSettings;
use crate::modes::modal::ModeSelection;
use crate::structure::system::EigenSolver;
use serde::{Deserialize, Serialize};

/// `[modal]`: mode selection and receptance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModalSection {
    /// Number of retained modes (default: every mode).
    pub modes: Option<i64>,
    /// Alternatively, keep modes up to this frequency (rad/s).
    pub cutoff: Option<f64>,
    /// Static residual flexibility of the truncated modes. Default true.
    pub residual_correction: bool,
    /// "auto" (default), "modal" or "direct".
    pub receptance: ReceptanceMethod,
    /// "auto" (default: sparse for a Matrix Market structure of more than
    /// [`crate::structure::system::SPARSE_AUTO_DOFS`] DOFs, dense otherwise), "dense" or "sparse".
    pub eigensolver: EigenSolver,
}

impl Default for ModalSection {
    fn default() -> Self {
        Self {
            modes: None,
            cutoff: None,
            residual_correction: true,
            receptance: ReceptanceMethod::Auto,
            eigensolver: EigenSolver::Auto,
        }
    }
}

fn default_harmonics() -> i64 {
    5
}

/// `[harmonic_balance]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HbSection {
    /// Harmonics H (default 5).
    #[serde(default = "default_harmonics")]
    pub harmonics: i64,
    /// AFT samples per period (default: exact for the elements' polynomial degree).
    pub time_samples: Option<i64>,
}

impl Default for HbSection {
    fn default() -> Self {
        Self {
            harmonics: default_harmonics(),
            time_samples: None,
        }
    }
}

/// Validates `[harmonic_balance]` into the harmonics and optional sample count.
pub fn hb_section(s: &HbSection, file: &str) -> Result<(usize, Option<usize>), ConfigError> {
    let err = |k: &str, problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: format!("harmonic_balance.{k}"),
        problem: Box::new(problem),
    };
    if !(1..=200).contains(&s.harmonics) {
        return Err(err(
            "harmonics",
            ConfigProblem::OutOfRange {
                value: s.harmonics,
                min: 1,
                max: 200,
                why: String::new(),
            },
        ));
    }
    let h = s.harmonics as usize;
    let samples = match s.time_samples {
        None => None,
        Some(n) if n < (2 * h + 1) as i64 || n > 1 << 16 => {
            return Err(err(
                "time_samples",
                ConfigProblem::OutOfRange {
                    value: n,
                    min: (2 * h + 1) as i64,
                    max: 1 << 16,
                    why: "at least 2·harmonics + 1".into(),
                },
            ))
        }
        Some(n) => Some(n as usize),
    };
    Ok((h, samples))
}

/// Validates `[modal]` into a mode selection.
pub fn modal_section(s: &ModalSection, file: &str) -> Result<ModeSelection, ConfigError> {
    let err = |k: &str, problem: ConfigProblem| ConfigError {
        file: file.into(),
        key: format!("modal.{k}"),
        problem: Box::new(problem),
    };
    match (s.modes, s.cutoff) {
        (Some(_), Some(_)) => Err(err(
            "cutoff",
            ConfigProblem::Exclusive {
                one: "modes",
                other: "cutoff",
            },
        )),
        (Some(m), None) if m < 1 => Err(err(
            "modes",
            ConfigProblem::TooSmall {
                value: m,
                min: 1,
                why: "",
            },
        )),
        (Some(m), None) => Ok(ModeSelection::Count(m as usize)),
        (None, Some(c)) if !(c.is_finite() && c > 0.0) => Err(err(
            "cutoff",
            ConfigProblem::NotPositive {
                value: c,
                quantity: "frequency",
                unit: "rad/s",
            },
        )),
        (None, Some(c)) => Ok(ModeSelection::Cutoff(c)),
        (None, None) => Ok(ModeSelection::All),
    }
}

/// Validates continuation settings, naming the key.
pub fn continuation_section(c: &ContinuationSettings, file: &str) -> Result<(), ConfigError> {
    c.validate().map_err(|e| ConfigError {
        file: file.into(),
        key: format!("continuation.{}", e.key),
        problem: Box::new(ConfigProblem::Continuation(e.problem)),
    })
}
