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
        let err = |key: &'static str, message: String| Err(SettingsError { key, message });
        for (key, v) in [
            ("omega_start", self.omega_start),
            ("omega_end", self.omega_end),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(
                    key,
                    format!("must be a finite frequency > 0 rad/s, got {v}"),
                );
            }
        }
        if self.omega_start == self.omega_end {
            return err(
                "omega_end",
                format!(
                    "must differ from omega_start (both are {})",
                    self.omega_start
                ),
            );
        }
        for (key, v) in [
            ("step", self.step),
            ("min_step", self.min_step),
            ("max_step", self.max_step),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return err(key, format!("must be > 0, got {v}"));
            }
        }
        if self.min_step > self.step {
            return err(
                "min_step",
                format!("must be ≤ step = {}, got {}", self.step, self.min_step),
            );
        }
        if self.step > self.max_step {
            return err(
                "step",
                format!("must be ≤ max_step = {}, got {}", self.max_step, self.step),
            );
        }
        if self.max_points < 2 {
            return err(
                "max_points",
                format!("must be at least 2, got {}", self.max_points),
            );
        }
        if self.target_iterations == 0 {
            return err("target_iterations", "must be at least 1".into());
        }
        if !(self.max_angle > 0.0 && self.max_angle < std::f64::consts::FRAC_PI_2) {
            return err(
                "max_angle",
                format!("must lie in (0, π/2) rad, got {}", self.max_angle),
            );
        }
        if !(self.resonance_resolution > 0.0 && self.resonance_resolution <= 1.0) {
            return err(
                "resonance_resolution",
                format!("must lie in (0, 1], got {}", self.resonance_resolution),
            );
        }
        if !(1..=MAX_NEWTON_ITERATIONS).contains(&self.newton.max_iterations) {
            return err(
                "newton.max_iterations",
                format!(
                    "must lie in 1..={MAX_NEWTON_ITERATIONS}, got {}: Newton at its slowest \
                     (linear convergence at a singular root, the error halved per update) \
                     reaches round-off from an error of order one in 53 updates, so more \
                     only repeat a stalled iteration",
                    self.newton.max_iterations
                ),
            );
        }
        if !(self.newton.tolerance >= MIN_NEWTON_TOLERANCE && self.newton.tolerance < 1e-2) {
            return err(
                "newton.tolerance",
                format!(
                    "must lie in [{MIN_NEWTON_TOLERANCE:e}, 1e-2), got {:e}: the residual is \
                     relative to the point's own solution and load, and its round-off alone \
                     (a few ε = 2.2e-16 per term) is about 1e-15 of that",
                    self.newton.tolerance
                ),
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
#[error("{key}: {message}")]
pub struct SettingsError {
    /// The `[continuation]` key at fault.
    pub key: &'static str,
    /// What is wrong and what is allowed.
    pub message: String,
}
