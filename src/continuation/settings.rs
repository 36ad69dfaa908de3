//! Settings of a continuation run: the parameter's range, the step lengths (in the scaled
//! units of [`super`]), the predictor, the step control and the Newton corrector.

use crate::harmonic::newton::NewtonSettings;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Predictor of each continuation step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Predictor {
    /// Along the unit tangent at the last point.
    Tangent,
    /// Along the chord through the last two points.
    Secant,
}

fn default_step() -> f64 {
    0.01
}
fn default_min_step() -> f64 {
    1e-7
}
fn default_max_step() -> f64 {
    0.02
}
fn default_max_points() -> usize {
    20_000
}
fn default_predictor() -> Predictor {
    Predictor::Tangent
}
fn default_target_iterations() -> usize {
    4
}
fn default_max_angle() -> f64 {
    0.15
}
fn default_resonance_resolution() -> f64 {
    0.25
}

/// Settings of the continuation. Lengths are in the scaled units of the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContinuationSettings {
    /// First excitation frequency Ω (rad/s), where the branch starts.
    pub omega_start: f64,
    /// Last excitation frequency Ω (rad/s); it may be below `omega_start`.
    pub omega_end: f64,
    /// Initial arclength step. Default 0.01 (a hundredth of the plot).
    #[serde(default = "default_step")]
    pub step: f64,
    /// Smallest step before the run stops. Default 1e-7.
    #[serde(default = "default_min_step")]
    pub min_step: f64,
    /// Largest step. Default 0.02: at least 50 points across the plot, which draws smooth
    /// curves.
    #[serde(default = "default_max_step")]
    pub max_step: f64,
    /// Most points on the branch. Default 20 000.
    #[serde(default = "default_max_points")]
    pub max_points: usize,
    /// Predictor. Default tangent.
    #[serde(default = "default_predictor")]
    pub predictor: Predictor,
    /// Newton iterations per step that the step control aims at. Default 4.
    #[serde(default = "default_target_iterations")]
    pub target_iterations: usize,
    /// Largest turn of the tangent per step (rad); a larger turn rejects the step. Default
    /// 0.15 rad (8.6°), which draws peaks as smooth curves.
    #[serde(default = "default_max_angle")]
    pub max_angle: f64,
    /// Near a resonance ω_r of the linear structure (half-power half-bandwidth b), the Ω
    /// increment of a step is at most this fraction of max(b, |Ω − ω_r|). Default 0.25: steps
    /// shrink geometrically towards a resonance and take about eight points across its
    /// bandwidth, so that the peaks of outputs that the nonlinear elements hardly see (a car
    /// body's bending) are resolved too.
    #[serde(default = "default_resonance_resolution")]
    pub resonance_resolution: f64,
    /// Newton corrector settings.
    #[serde(default)]
    pub newton: NewtonSettings,
}

impl ContinuationSettings {
    /// Settings with every default, over `[omega_start, omega_end]`.
    pub fn new(omega_start: f64, omega_end: f64) -> Self {
        Self {
            omega_start,
            omega_end,
            step: default_step(),
            min_step: default_min_step(),
            max_step: default_max_step(),
            max_points: default_max_points(),
            predictor: default_predictor(),
            target_iterations: default_target_iterations(),
            max_angle: default_max_angle(),
            resonance_resolution: default_resonance_resolution(),
            newton: NewtonSettings::default(),
        }
    }

    /// Checks every value; the error names the key and the allowed range.
    #[expect(
        clippy::float_cmp,
        reason = "an empty range is one whose two ends are the same number"
    )]
    pub fn validate(&self) -> Result<(), SettingsError> {
        use SettingsProblem as P;
        let err = |key: &'static str, problem: SettingsProblem| Err(SettingsError { key, problem });
        for (key, value) in [
            ("omega_start", self.omega_start),
            ("omega_end", self.omega_end),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return err(key, P::FrequencyNotPositive { value });
            }
        }
        if self.omega_start == self.omega_end {
            return err(
                "omega_end",
                P::EmptyRange {
                    value: self.omega_start,
                },
            );
        }
        for (key, value) in [
            ("step", self.step),
            ("min_step", self.min_step),
            ("max_step", self.max_step),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return err(key, P::NotPositive { value });
            }
        }
        if self.min_step > self.step {
            return err(
                "min_step",
                P::AboveBound {
                    value: self.min_step,
                    bound_key: "step",
                    bound: self.step,
                },
            );
        }
        if self.step > self.max_step {
            return err(
                "step",
                P::AboveBound {
                    value: self.step,
                    bound_key: "max_step",
                    bound: self.max_step,
                },
            );
        }
        if self.max_points < 2 {
            return err(
                "max_points",
                P::TooFew {
                    value: self.max_points,
                    min: 2,
                },
            );
        }
        if self.target_iterations == 0 {
            return err(
                "target_iterations",
                P::TooFew {
                    value: self.target_iterations,
                    min: 1,
                },
            );
        }
        if !(self.max_angle > 0.0 && self.max_angle < std::f64::consts::FRAC_PI_2) {
            return err(
                "max_angle",
                P::MaxAngle {
                    value: self.max_angle,
                },
            );
        }
        if !(self.resonance_resolution > 0.0 && self.resonance_resolution <= 1.0) {
            return err(
                "resonance_resolution",
                P::ResonanceResolution {
                    value: self.resonance_resolution,
                },
            );
        }
        if !(1..=MAX_NEWTON_ITERATIONS).contains(&self.newton.max_iterations) {
            return err(
                "newton.max_iterations",
                P::NewtonIterations {
                    value: self.newton.max_iterations,
                    max: MAX_NEWTON_ITERATIONS,
                },
            );
        }
        if !(self.newton.tolerance >= MIN_NEWTON_TOLERANCE && self.newton.tolerance < 1e-2) {
            return err(
                "newton.tolerance",
                P::NewtonTolerance {
                    value: self.newton.tolerance,
                    min: MIN_NEWTON_TOLERANCE,
                    max: 1e-2,
                },
            );
        }
        Ok(())
    }
}

/// Most Newton updates per solve: twice the 53 updates in which an iteration that only halves
/// its error (linear convergence, the slowest Newton converges, at a singular root) goes from
/// an error of order one to the round-off 2⁻⁵³. A tolerance that cannot be met then costs at
/// most a hundred updates per step, not an unbounded loop.
pub const MAX_NEWTON_ITERATIONS: usize = 100;

/// Smallest Newton tolerance: the corrector's residual is relative to the point's own scale,
/// and summing a row of terms of that size in f64 leaves a few ε (2.2e-16) of it; below that
/// the tolerance asks for digits that the residual does not have (the criterion's rounding
/// term, `64ε(‖∂R/∂x‖‖x‖ + ‖∂R/∂p‖|p|)`, covers the element forces and Ω, not the load).
pub const MIN_NEWTON_TOLERANCE: f64 = 1e-15;

/// An invalid continuation setting.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{key}: {problem}")]
pub struct SettingsError {
    /// The `[continuation]` key at fault.
    pub key: &'static str,
    /// What is wrong, with the value and what is allowed.
    pub problem: SettingsProblem,
}

/// What is wrong with a continuation setting: the value given and the bound it breaks.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SettingsProblem {
    /// An end of the frequency range that is not a finite Ω > 0.
    #[error("must be a finite frequency > 0 rad/s, got {value}")]
    FrequencyNotPositive {
        /// The value given (rad/s).
        value: f64,
    },
    /// `omega_end` equal to `omega_start`.
    #[error("must differ from omega_start (both are {value})", value = crate::limits::Sig(*value))]
    EmptyRange {
        /// The common value (rad/s).
        value: f64,
    },
    /// A step length that is not finite and > 0.
    #[error("must be > 0, got {value}", value = crate::limits::Sig(*value))]
    NotPositive {
        /// The value given (scaled arclength).
        value: f64,
    },
    /// A step length above the one that bounds it (`min_step ≤ step ≤ max_step`).
    #[error("must be ≤ {bound_key} = {bound}, got {value}", bound = crate::limits::Sig(*bound), value = crate::limits::Sig(*value))]
    AboveBound {
        /// The value given (scaled arclength).
        value: f64,
        /// The key that bounds it.
        bound_key: &'static str,
        /// That key's value.
        bound: f64,
    },
    /// A count below its least value.
    #[error("must be at least {min}, got {value}")]
    TooFew {
        /// The value given.
        value: usize,
        /// The least value allowed.
        min: usize,
    },
    /// `max_angle` outside (0, π/2) rad.
    #[error("must lie in (0, π/2) rad, got {value}", value = crate::limits::Sig(*value))]
    MaxAngle {
        /// The value given (rad).
        value: f64,
    },
    /// `resonance_resolution` outside (0, 1].
    #[error("must lie in (0, 1], got {value}", value = crate::limits::Sig(*value))]
    ResonanceResolution {
        /// The value given (dimensionless).
        value: f64,
    },
    /// `newton.max_iterations` outside `1..=max`.
    #[error(
        "must lie in 1..={max}, got {value}: Newton at its slowest (linear convergence at a \
         singular root, the error halved per update) reaches round-off from an error of order \
         one in 53 updates, so more only repeat a stalled iteration"
    )]
    NewtonIterations {
        /// The value given.
        value: usize,
        /// The bound, `MAX_NEWTON_ITERATIONS` (100).
        max: usize,
    },
    /// `newton.tolerance` outside `[min, max)`.
    #[error("must lie in [{min}, {max}), got {value}: the residual is relative to the \
         point's own solution and load, and its round-off alone (a few ε = 2.2e-16 per term) \
         is about 1e-15 of that", min = crate::limits::Sig(*min), max = crate::limits::Sig(*max), value = crate::limits::Sig(*value))]
    NewtonTolerance {
        /// The value given (relative residual).
        value: f64,
        /// The bound, `MIN_NEWTON_TOLERANCE` (1e-15).
        min: f64,
        /// The largest tolerance that still asks for a converged point (exclusive).
        max: f64,
    },
}
