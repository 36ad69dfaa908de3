//! The problem a continuation traces: `R(x; p) = 0` over one scalar parameter `p`, seen
//! through a *lens* that says what `p` is. [`FrequencyLens`] makes the excitation frequency Ω
//! the parameter of any [`HbProblem`]; a lens over a configuration key at a fixed Ω belongs to
//! the job that varies that key.

use crate::harmonic::hb::{HbError, HbProblem, Resonance};
use faer::Mat;

/// A square system `R(x; p) = 0` in `n` unknowns and one parameter `p`, with its analytic
/// derivatives `∂R/∂x` (dense) and `∂R/∂p`.
pub trait ContinuationProblem {
    /// Number of real unknowns `n`.
    fn unknowns(&self) -> usize;
    /// Units of the residual per unit of the unknowns, so that a tolerance can be relative.
    fn residual_scale(&self) -> f64;
    /// `R(x; p)`.
    fn residual(&mut self, x: &[f64], p: f64, r: &mut [f64]) -> Result<(), HbError>;
    /// `R`, `∂R/∂x` and `∂R/∂p` (every entry of `jx` and `jp` is written).
    fn residual_and_jacobian(
        &mut self,
        x: &[f64],
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jp: &mut [f64],
    ) -> Result<(), HbError>;
    /// A starting guess at `p`: the solution without nonlinear forces.
    fn linear_solution(&mut self, p: f64) -> Result<Vec<f64>, HbError>;
    /// Values of `p` near which the steps are refined (with their half-widths): the
    /// resonances for Ω, none for most other parameters.
    fn resonances(&self) -> Vec<Resonance>;
}

/// The excitation frequency Ω as the parameter of a harmonic-balance problem.
pub struct FrequencyLens<'a, P: HbProblem>(pub &'a mut P);

impl<P: HbProblem> ContinuationProblem for FrequencyLens<'_, P> {
    fn unknowns(&self) -> usize {
        self.0.unknowns()
    }
    fn residual_scale(&self) -> f64 {
        self.0.residual_scale()
    }
    fn residual(&mut self, x: &[f64], p: f64, r: &mut [f64]) -> Result<(), HbError> {
        self.0.residual(x, p, r)
    }
    fn residual_and_jacobian(
        &mut self,
        x: &[f64],
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jp: &mut [f64],
    ) -> Result<(), HbError> {
        self.0.residual_and_jacobian(x, p, r, jx, jp)
    }
    fn linear_solution(&mut self, p: f64) -> Result<Vec<f64>, HbError> {
        self.0.linear_solution(p)
    }
    fn resonances(&self) -> Vec<Resonance> {
        self.0.resonances()
    }
}
