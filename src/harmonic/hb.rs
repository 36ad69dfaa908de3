//! Harmonic balance: the condensed residual of the paper's §3 and the full-order reference.
//!
//! **Condensed** (unknowns: the `2H+1` Fourier coefficients of each element coordinate
//! `q_l = b_lᵀx`, element-major, `N_e·(2H+1)` in all, independent of the model size):
//!
//! `R_k(Q, Ω) = Q_k − Bᵀ H(kΩ) P_k + [Bᵀ H(kΩ) B] F_k(Q, Ω) = 0`, `k = 0..H`,
//!
//! in the real form of the crate docs: with `G = Bᵀ H B = G_r + i G_i` and `g = Bᵀ H P`,
//! `R_{c,k} = Q_{c,k} − Re g + G_r F_{c,k} + G_i F_{s,k}` and
//! `R_{s,k} = Q_{s,k} + Im g + G_r F_{s,k} − G_i F_{c,k}`. Residuals are in metres.
//!
//! **Full order** ([`super::full_order`], re-exported here): the coefficients of every DOF,
//! NLvib's formulation, kept as the reference that the condensed solver is tested against.

use crate::condense::receptance::{CondensedBlocks, OutputBlocks, Receptance, ReceptanceError};
use crate::harmonic::aft::{coefficient_count, AftPlan};
use crate::model::load::Attachments;
use crate::model::nonlinear::NonlinearElement;
use crate::modes::modal::ModalBasis;
use faer::Mat;
use num_complex::Complex64;
use std::sync::Arc;
use thiserror::Error;

pub use super::full_order::{build_full_order, FullOrderHb};

/// Errors raised while evaluating a harmonic-balance residual.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum HbError {
    /// Building or evaluating the receptance failed.
    #[error(transparent)]
    Receptance(#[from] ReceptanceError),
    /// A Fourier coefficient of the element forces from the AFT is NaN or infinite.
    #[error("the nonlinear forces are not finite at Ω = {omega} rad/s", omega = crate::limits::Sig(*omega))]
    NonFiniteForce {
        /// The excitation frequency Ω (rad/s).
        omega: f64,
    },
    /// An output's harmonics are not finite (an undamped mode resonant at a harmonic of Ω).
    #[error("output {output} (0-based) is not finite at Ω = {omega} rad/s: an undamped mode that the loads \
         or the elements drive is resonant at a harmonic of Ω there; add damping or move the range", omega = crate::limits::Sig(*omega))]
    NonFiniteResponse {
        /// The excitation frequency Ω (rad/s).
        omega: f64,
        /// Index of the output (0-based).
        output: usize,
    },
    /// A continuation parameter's model could not be rebuilt at `value`.
    #[error("cannot rebuild the model with {key} = {value}: {cause}", value = crate::limits::Sig(*value))]
    Rebuild {
        /// The configuration key `p`.
        key: String,
        /// The value of `p`, in the key's units.
        value: f64,
        /// Why the build failed (part of this error's text; boxed, to keep the error small).
        cause: RebuildCause,
    },
    /// The model stands on a flexible track, which this evaluation does not include.
    #[error(transparent)]
    FlexibleTrack(#[from] crate::model::track::FlexibleTrackUnsupported),
    /// A stage that evaluates the laws one instant at a time met a hysteretic element.
    #[error(transparent)]
    Hysteretic(#[from] crate::model::nonlinear::HystereticUnsupported),
    /// A problem that has no linear response to start from was asked for one (the extended
    /// system of a fold curve, which starts from a located fold).
    #[error("the {problem} has no linear response at p = {value} to start from: it starts from a \
         located fold", value = crate::limits::Sig(*value))]
    NoLinearResponse {
        /// Which problem (`fold system`).
        problem: &'static str,
        /// The parameter value asked for, in its units.
        value: f64,
    },
}

/// Why a continuation parameter's model could not be rebuilt at a value: the error of the
/// stage that rebuilds it (a configuration that does not load, or a model that cannot be turned
/// into a harmonic-balance problem; `jobs::parameter::RebuildError`). It is shared, so that
/// [`HbError`] stays `Clone`; [`RebuildCause::error`] gives it back, to downcast. Two causes are
/// equal when their texts are.
#[derive(Debug, Clone)]
pub struct RebuildCause(Arc<dyn std::error::Error + Send + Sync + 'static>);

impl RebuildCause {
    /// Wraps the error of the stage that rebuilds the model.
    pub fn new(error: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self(Arc::new(error))
    }

    /// The wrapped error.
    pub fn error(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.0
    }
}

impl std::fmt::Display for RebuildCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl PartialEq for RebuildCause {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0) || self.0.to_string() == other.0.to_string()
    }
}

/// A harmonic-balance residual `R(x, Ω)` with its analytic Jacobian, as the continuation sees
/// it.
pub trait HbProblem {
    /// Number of real unknowns.
    fn unknowns(&self) -> usize;
    /// Number of harmonics H.
    fn harmonics(&self) -> usize;
    /// Units of the residual per unit of the unknowns (1 for the condensed residual, a
    /// stiffness for the full-order one), so that a tolerance can be made relative.
    fn residual_scale(&self) -> f64;
    /// `R(x, Ω)`.
    fn residual(&mut self, x: &[f64], omega: f64, r: &mut [f64]) -> Result<(), HbError>;
    /// `R`, `∂R/∂x` (dense) and `∂R/∂Ω`.
    fn residual_and_jacobian(
        &mut self,
        x: &[f64],
        omega: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jw: &mut [f64],
    ) -> Result<(), HbError>;
    /// The solution without nonlinear forces (the linear response), a starting guess.
    fn linear_solution(&mut self, omega: f64) -> Result<Vec<f64>, HbError>;
    /// The resonances of the linear response: `ω_j / k` for the loaded harmonics `k`, with
    /// their half-power half-bandwidths. The continuation samples the linear response there to
    /// scale itself and refines its Ω steps near them.
    fn resonances(&self) -> Vec<Resonance>;
    /// Fourier coefficients (`2H+1`) of every output at the solution `x`.
    fn outputs(&mut self, x: &[f64], omega: f64) -> Result<Vec<Vec<f64>>, HbError>;

    /// The H+2 check of the truncation at the solution `x`: an estimate of the share of the
    /// element motion that the neglected harmonics H+1 and H+2 carry, `None` when the problem
    /// has no such estimate (the default). See [`CondensedHb`]'s implementation for how it is
    /// made.
    fn truncation(&mut self, _x: &[f64], _omega: f64) -> Result<Option<f64>, HbError> {
        Ok(None)
    }
}

/// A resonance of the linear structure as seen by the harmonic-balance frequency Ω.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Resonance {
    /// Ω at which harmonic `k` meets mode `j`: `ω_j / k` (rad/s).
    pub omega: f64,
    /// Half-power half-bandwidth in Ω, `c_j / (2k)` with `c_j = 2 ξ_j ω_j` (rad/s).
    pub half_bandwidth: f64,
}

/// The resonances `ω_j / k` of every elastic mode for every loaded harmonic `k ≥ 1`, sorted.
pub fn resonances_of(modes: &ModalBasis, attachments: &Attachments) -> Vec<Resonance> {
    let mut out = Vec::new();
    for load in attachments.loads.iter().filter(|l| l.harmonic > 0) {
        let k = load.harmonic as f64;
        for (j, &w) in modes.omega.iter().enumerate() {
            if w > 0.0 {
                out.push(Resonance {
                    omega: w / k,
                    half_bandwidth: modes.modal_damping[j].abs() / (2.0 * k),
                });
            }
        }
    }
    out.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    out
}

/// The condensed harmonic-balance problem (paper §3.1).
#[derive(Debug, Clone)]
pub struct CondensedHb {
    h: usize,
    elements: Vec<NonlinearElement>,
    receptance: Receptance,
    aft: AftPlan,
    blocks: CondensedBlocks,
    blocks_omega: Option<f64>,
    out_blocks: OutputBlocks,
    resonances: Vec<Resonance>,
    // Workspaces, element-major.
    forces: Vec<f64>,
    force_jac: Vec<f64>,
    force_dw: Vec<f64>,
    /// The AFT on H+2 harmonics and the blocks of the truncation check, made when first asked.
    check: Option<Box<(AftPlan, CondensedBlocks)>>,
}

impl CondensedHb {
    /// Assembles the problem from its receptance and elements, with an AFT on `samples`
    /// samples per period.
    ///
    /// # Panics
    /// If the number of elements differs from the receptance's (a programming error).
    pub fn new(
        receptance: Receptance,
        elements: Vec<NonlinearElement>,
        aft: AftPlan,
        modes: &ModalBasis,
        attachments: &Attachments,
    ) -> Self {
        assert_eq!(receptance.elements(), elements.len());
        assert_eq!(receptance.harmonics(), aft.harmonics());
        let h = receptance.harmonics();
        let ne = elements.len();
        let nc = coefficient_count(h);
        let resonances = resonances_of(modes, attachments);
        Self {
            h,
            blocks: CondensedBlocks::new(h, ne),
            out_blocks: OutputBlocks::new(h, ne, receptance.outputs()),
            blocks_omega: None,
            elements,
            receptance,
            aft,
            resonances,
            forces: vec![0.0; ne * nc],
            force_jac: vec![0.0; ne * nc * nc],
            force_dw: vec![0.0; ne * nc],
            check: None,
        }
    }

    /// Number of nonlinear elements.
    pub fn elements(&self) -> &[NonlinearElement] {
        &self.elements
    }

    /// The receptance.
    pub fn receptance(&self) -> &Receptance {
        &self.receptance
    }

    /// Number of AFT samples per period.
    pub fn samples(&self) -> usize {
        self.aft.samples()
    }

    fn update_blocks(&mut self, omega: f64) -> Result<(), HbError> {
        if self.blocks_omega != Some(omega) {
            self.blocks_omega = None;
            self.receptance.condensed(omega, &mut self.blocks)?;
            self.blocks_omega = Some(omega);
        }
        Ok(())
    }

    fn element_forces(
        &mut self,
        x: &[f64],
        omega: f64,
        with_jacobian: bool,
    ) -> Result<(), HbError> {
        let nc = coefficient_count(self.h);
        for (l, e) in self.elements.iter().enumerate() {
            let q = &x[l * nc..(l + 1) * nc];
            let f = &mut self.forces[l * nc..(l + 1) * nc];
            if with_jacobian {
                let j = &mut self.force_jac[l * nc * nc..(l + 1) * nc * nc];
                let dw = &mut self.force_dw[l * nc..(l + 1) * nc];
                self.aft.element_forces(e, q, omega, f, Some(j), Some(dw));
            } else {
                self.aft.element_forces(e, q, omega, f, None, None);
            }
        }
        if self.forces.iter().any(|v| !v.is_finite()) {
            return Err(HbError::NonFiniteForce { omega });
        }
        Ok(())
    }

    /// The nonlinear force coefficients of every element at `(x, Ω)`, element-major.
    pub fn forces(&mut self, x: &[f64], omega: f64) -> Result<Vec<f64>, HbError> {
        self.element_forces(x, omega, false)?;
        Ok(self.forces.clone())
    }

    fn write_residual(&self, x: &[f64], r: &mut [f64]) {
        let ne = self.elements.len();
        let nc = coefficient_count(self.h);
        let f = &self.forces;
        for l in 0..ne {
            // k = 0
            let g0 = &self.blocks.bb[0];
            let mut v = x[l * nc] - self.blocks.bp[0][l].re;
            for m in 0..ne {
                v += g0[l * ne + m].re * f[m * nc];
            }
            r[l * nc] = v;
            for k in 1..=self.h {
                let g = &self.blocks.bb[k];
                let p = self.blocks.bp[k][l];
                let (ic, is) = (2 * k - 1, 2 * k);
                let mut rc = x[l * nc + ic] - p.re;
                let mut rs = x[l * nc + is] + p.im;
                for m in 0..ne {
                    let gm = g[l * ne + m];
                    let (fc, fs) = (f[m * nc + ic], f[m * nc + is]);
                    rc += gm.re * fc + gm.im * fs;
                    rs += gm.re * fs - gm.im * fc;
                }
                r[l * nc + ic] = rc;
                r[l * nc + is] = rs;
            }
        }
    }
}

impl CondensedHb {
    /// Replace the grounded linear response `x = R p` by the response with every elastic dry
    /// friction element stuck, when the model has one: a Jenkins element carries its spring
    /// `k_t` until it slips, so at small amplitude its linear response solves
    /// `(I + R K_t) X = R p` per harmonic (`K_t` diagonal, `k_t` on the Jenkins elements, zero
    /// elsewhere): the complex form of the condensed residual `X + R F = R p` with
    /// `F = K_t X`. Without it the start sees a free slider and Newton does not reach the
    /// stuck orbit. Other models keep `R p` unchanged, and so does a singular `I + R K_t` (the
    /// start is only a first guess).
    fn stick_hysteretic(&self, x: &mut [f64]) {
        use crate::model::nonlinear::NonlinearKind;
        let stuck: Vec<f64> = self
            .elements
            .iter()
            .map(|e| match e.kind {
                NonlinearKind::ElasticFriction { stiffness, .. } => stiffness,
                _ => 0.0,
            })
            .collect();
        if stuck.iter().all(|&k| k == 0.0) {
            return;
        }
        let ne = self.elements.len();
        let nc = coefficient_count(self.h);
        for k in 0..=self.h {
            let g = &self.blocks.bb[k];
            // [Re −Im; Im Re] of I + G K_t, and [Re; Im] of P = R p.
            let mut a = Mat::<f64>::zeros(2 * ne, 2 * ne);
            let mut b = Mat::<f64>::zeros(2 * ne, 1);
            for l in 0..ne {
                for m in 0..ne {
                    let e = g[l * ne + m] * stuck[m] + if l == m { 1.0 } else { 0.0 };
                    a[(l, m)] = e.re;
                    a[(l, ne + m)] = -e.im;
                    a[(ne + l, m)] = e.im;
                    a[(ne + l, ne + m)] = e.re;
                }
                let p = self.blocks.bp[k][l];
                b[(l, 0)] = p.re;
                b[(ne + l, 0)] = p.im;
            }
            if crate::linalg::lu_solve_in_place(&a, &mut b).is_err() {
                return;
            }
            for l in 0..ne {
                if k == 0 {
                    x[l * nc] = b[(l, 0)];
                } else {
                    x[l * nc + 2 * k - 1] = b[(l, 0)];
                    x[l * nc + 2 * k] = -b[(ne + l, 0)];
                }
            }
        }
    }
}

impl HbProblem for CondensedHb {
    fn unknowns(&self) -> usize {
        self.elements.len() * coefficient_count(self.h)
    }

    fn harmonics(&self) -> usize {
        self.h
    }

    fn residual_scale(&self) -> f64 {
        1.0
    }

    fn residual(&mut self, x: &[f64], omega: f64, r: &mut [f64]) -> Result<(), HbError> {
        self.update_blocks(omega)?;
        self.element_forces(x, omega, false)?;
        self.write_residual(x, r);
        Ok(())
    }

    fn residual_and_jacobian(
        &mut self,
        x: &[f64],
        omega: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jw: &mut [f64],
    ) -> Result<(), HbError> {
        self.update_blocks(omega)?;
        self.element_forces(x, omega, true)?;
        self.write_residual(x, r);
        let ne = self.elements.len();
        let nc = coefficient_count(self.h);
        let f = &self.forces;
        let jf = &self.force_jac;
        let dfw = &self.force_dw;
        // ∂R/∂Q = I + Ĝ J_F, harmonic rows against element-block columns.
        for l in 0..ne {
            for m in 0..ne {
                let jm = &jf[m * nc * nc..(m + 1) * nc * nc];
                // k = 0 row
                let g0 = self.blocks.bb[0][l * ne + m].re;
                for b in 0..nc {
                    jx[(l * nc, m * nc + b)] = g0 * jm[b];
                }
                for k in 1..=self.h {
                    let g = self.blocks.bb[k][l * ne + m];
                    let (ic, is) = (2 * k - 1, 2 * k);
                    for b in 0..nc {
                        let (jc, js) = (jm[ic * nc + b], jm[is * nc + b]);
                        jx[(l * nc + ic, m * nc + b)] = g.re * jc + g.im * js;
                        jx[(l * nc + is, m * nc + b)] = g.re * js - g.im * jc;
                    }
                }
            }
        }
        for i in 0..ne * nc {
            jx[(i, i)] += 1.0;
        }
        // ∂R/∂Ω = −g' + G' F + G ∂F/∂Ω.
        for l in 0..ne {
            let mut v = -self.blocks.d_bp[0][l].re;
            for m in 0..ne {
                v += self.blocks.d_bb[0][l * ne + m].re * f[m * nc]
                    + self.blocks.bb[0][l * ne + m].re * dfw[m * nc];
            }
            jw[l * nc] = v;
            for k in 1..=self.h {
                let (ic, is) = (2 * k - 1, 2 * k);
                let dp = self.blocks.d_bp[k][l];
                let mut vc = -dp.re;
                let mut vs = dp.im;
                for m in 0..ne {
                    let g = self.blocks.bb[k][l * ne + m];
                    let dg = self.blocks.d_bb[k][l * ne + m];
                    let (fc, fs) = (f[m * nc + ic], f[m * nc + is]);
                    let (dfc, dfs) = (dfw[m * nc + ic], dfw[m * nc + is]);
                    vc += dg.re * fc + dg.im * fs + g.re * dfc + g.im * dfs;
                    vs += dg.re * fs - dg.im * fc + g.re * dfs - g.im * dfc;
                }
                jw[l * nc + ic] = vc;
                jw[l * nc + is] = vs;
            }
        }
        Ok(())
    }

    fn linear_solution(&mut self, omega: f64) -> Result<Vec<f64>, HbError> {
        self.update_blocks(omega)?;
        let ne = self.elements.len();
        let nc = coefficient_count(self.h);
        let mut x = vec![0.0; ne * nc];
        for l in 0..ne {
            x[l * nc] = self.blocks.bp[0][l].re;
            for k in 1..=self.h {
                let p = self.blocks.bp[k][l];
                x[l * nc + 2 * k - 1] = p.re;
                x[l * nc + 2 * k] = -p.im;
            }
        }
        self.stick_hysteretic(&mut x);
        Ok(x)
    }

    fn resonances(&self) -> Vec<Resonance> {
        self.resonances.clone()
    }

    /// The H+2 check: with the solution's coefficients `Q` (harmonics 0..H, those above set to
    /// zero), the element forces are evaluated by the AFT on H+2 harmonics, on
    /// `max(N, default_samples(H+2))` samples, and their harmonics H+1 and H+2 are sent through
    /// the condensed receptance once, `Q̂_{H+j} = −Bᵀ H((H+j)Ω) B F_{H+j}(Q)`, j = 1, 2: the
    /// first Newton step of the harmonic balance on H+2 harmonics from `Q`, with the
    /// Jacobian's nonlinear coupling between the new harmonics left out (exact to first order
    /// in the neglected harmonics). The estimate is
    /// `max_l ‖Q̂_{l,H+1..H+2}‖ / max_l ‖Q_{l,1..H}‖` (the norm of the complex amplitudes),
    /// relative to the largest dynamic motion of any element so that an element that barely
    /// moves does not dominate. Loads at harmonics above H are not in the harmonic balance and
    /// not in the check. Cost: one AFT per element on H+2 harmonics and two evaluations of
    /// the condensed blocks (at Ω' = (H+j)Ω/H, whose harmonic H is (H+j)Ω), about one Newton
    /// iteration's worth per point.
    fn truncation(&mut self, x: &[f64], omega: f64) -> Result<Option<f64>, HbError> {
        let h = self.h;
        let ne = self.elements.len();
        if h == 0 || ne == 0 || omega <= 0.0 || omega.is_nan() {
            return Ok(None);
        }
        let nc = coefficient_count(h);
        let nc2 = coefficient_count(h + 2);
        if self.check.is_none() {
            let n = self
                .aft
                .samples()
                .max(default_samples(&self.elements, h + 2));
            let plan = AftPlan::new(h + 2, n).expect("enough samples for H+2 harmonics");
            self.check = Some(Box::new((plan, CondensedBlocks::new(h, ne))));
        }
        let mut check = self.check.take().expect("made above");
        let (plan, blocks) = &mut *check;
        let mut f = vec![0.0; ne * nc2];
        let mut q = vec![0.0; nc2];
        for (l, e) in self.elements.iter().enumerate() {
            q[..nc].copy_from_slice(&x[l * nc..(l + 1) * nc]);
            plan.element_forces(e, &q, omega, &mut f[l * nc2..(l + 1) * nc2], None, None);
        }
        let mut above = vec![0.0f64; ne];
        for j in 1..=2usize {
            let k = h + j;
            let w = omega * k as f64 / h as f64;
            // The blocks at Ω' hold every harmonic 0..H of Ω', of which only H is wanted: a
            // singular one among the others (an undamped mode at kΩ') leaves no estimate
            // rather than failing the point.
            if self.receptance.condensed(w, blocks).is_err() {
                self.check = Some(check);
                return Ok(None);
            }
            let g = &blocks.bb[h];
            for l in 0..ne {
                let mut qk = Complex64::new(0.0, 0.0);
                for m in 0..ne {
                    let fk = Complex64::new(f[m * nc2 + 2 * k - 1], -f[m * nc2 + 2 * k]);
                    qk -= g[l * ne + m] * fk;
                }
                above[l] += qk.norm_sqr();
            }
        }
        self.check = Some(check);
        let motion = (0..ne)
            .map(|l| {
                (1..=h)
                    .map(|k| x[l * nc + 2 * k - 1].powi(2) + x[l * nc + 2 * k].powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0f64, f64::max);
        let top = above.iter().map(|a| a.sqrt()).fold(0.0f64, f64::max);
        if !top.is_finite() {
            return Err(HbError::NonFiniteForce { omega });
        }
        Ok(Some(if motion > 0.0 { top / motion } else { 0.0 }))
    }

    /// `X_{o,k} = Oᵀ H(kΩ) P_k − [Oᵀ H(kΩ) B] F_k` ([`Receptance::output_response`]).
    fn outputs(&mut self, x: &[f64], omega: f64) -> Result<Vec<Vec<f64>>, HbError> {
        self.element_forces(x, omega, false)?;
        let ne = self.elements.len();
        let no = self.receptance.outputs();
        let nc = coefficient_count(self.h);
        let forces: Vec<Vec<Complex64>> = (0..=self.h)
            .map(|k| {
                (0..ne)
                    .map(|l| {
                        if k == 0 {
                            Complex64::new(self.forces[l * nc], 0.0)
                        } else {
                            Complex64::new(
                                self.forces[l * nc + 2 * k - 1],
                                -self.forces[l * nc + 2 * k],
                            )
                        }
                    })
                    .collect()
            })
            .collect();
        let mut xk = vec![vec![Complex64::new(0.0, 0.0); no]; self.h + 1];
        self.receptance
            .output_response(omega, &forces, &mut self.out_blocks, &mut xk)?;
        let mut out = vec![vec![0.0; nc]; no];
        for (o, coeffs) in out.iter_mut().enumerate() {
            coeffs[0] = xk[0][o].re;
            for k in 1..=self.h {
                coeffs[2 * k - 1] = xk[k][o].re;
                coeffs[2 * k] = -xk[k][o].im;
            }
        }
        Ok(out)
    }
}

/// How to discretise and condense a [`Model`](crate::model::Model).
#[derive(Debug, Clone, PartialEq)]
pub struct HbSettings {
    /// Number of harmonics H ≥ 1.
    pub harmonics: usize,
    /// AFT samples per period; `None` picks [`default_samples`].
    pub samples: Option<usize>,
    /// Modes kept by the modal receptance.
    pub modes: crate::modes::modal::ModeSelection,
    /// Modal or direct receptance.
    pub receptance: crate::condense::receptance::ReceptanceMethod,
    /// Static residual flexibility of the truncated modes (modal receptance only).
    pub residual_correction: bool,
}

impl HbSettings {
    /// `harmonics` harmonics, default samples, every mode, automatic receptance with residual
    /// correction.
    pub fn new(harmonics: usize) -> Self {
        Self {
            harmonics,
            samples: None,
            modes: crate::modes::modal::ModeSelection::All,
            receptance: crate::condense::receptance::ReceptanceMethod::Auto,
            residual_correction: true,
        }
    }
}

/// The default number of AFT samples: exact for the highest polynomial degree among the
/// elements, `(d+1)·H + 1`; for a non-smooth law (a stop), `max(256, 16·(2H+1))`, where the
/// error of the force coefficients falls as N⁻² (a kink in the force's slope).
pub fn default_samples(elements: &[NonlinearElement], harmonics: usize) -> usize {
    let mut n = 2 * harmonics + 1;
    for e in elements {
        n = n.max(match e.kind.degree() {
            Some(d) => crate::harmonic::aft::exact_sample_count(harmonics, d),
            None => 256.max(16 * (2 * harmonics + 1)),
        });
    }
    n
}

/// Errors in turning a model into a harmonic-balance problem.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum BuildError {
    /// The modal analysis failed.
    #[error(transparent)]
    Modal(#[from] crate::modes::modal::ModalError),
    /// The receptance could not be built.
    #[error(transparent)]
    Receptance(#[from] ReceptanceError),
    /// The AFT plan could not be made.
    #[error(transparent)]
    Aft(#[from] crate::harmonic::aft::AftError),
    /// The model stands on a flexible track, which this problem does not include.
    #[error(transparent)]
    FlexibleTrack(#[from] crate::model::track::FlexibleTrackUnsupported),
    /// A load acts at a harmonic above those of the balance.
    #[error("a load acts at harmonic {load}, above the {harmonics} harmonics of the balance")]
    LoadAboveHarmonics {
        /// The load's harmonic.
        load: usize,
        /// Harmonics H of the balance.
        harmonics: usize,
    },
}

/// The modal basis and condensed problem of a model.
pub fn build_condensed(
    model: &crate::model::Model,
    settings: &HbSettings,
) -> Result<(CondensedHb, ModalBasis), BuildError> {
    let modes = ModalBasis::new(&model.system, settings.modes)?;
    let problem = condensed_from_modes(model, &modes, settings)?;
    Ok((problem, modes))
}

/// The condensed problem of a model whose modes are already known.
pub fn condensed_from_modes(
    model: &crate::model::Model,
    modes: &ModalBasis,
    settings: &HbSettings,
) -> Result<CondensedHb, BuildError> {
    let h = settings.harmonics;
    if model.highest_load_harmonic() > h {
        return Err(BuildError::LoadAboveHarmonics {
            load: model.highest_load_harmonic(),
            harmonics: h,
        });
    }
    let attachments = model.attachments();
    let receptance = Receptance::coupled(
        &model.system,
        modes,
        &attachments,
        model.track.as_ref(),
        h,
        settings.receptance,
        settings.residual_correction,
    )?;
    let samples = settings
        .samples
        .unwrap_or_else(|| default_samples(&model.elements, h));
    let aft = AftPlan::new(h, samples)?;
    Ok(CondensedHb::new(
        receptance,
        model.elements.clone(),
        aft,
        modes,
        &attachments,
    ))
}

/// Fourier coefficients of every DOF (`[dof][coefficient]`) at a condensed solution `x`:
/// `X_k = H(kΩ)(P_k − B F_k)`, with the same receptance as the condensed problem — the retained
/// modes dynamically and, with residual correction, the truncated elastic modes statically; or
/// the direct solution of the dynamic stiffness when the problem's receptance is direct. The
/// element forces come from the problem's AFT; `H(kΩ)` from [`crate::condense::receptance::full_vector`].
/// Refused on a flexible track ([`HbError::FlexibleTrack`]); the outputs
/// ([`HbProblem::outputs`]) include it.
pub fn full_response(
    problem: &mut CondensedHb,
    model: &crate::model::Model,
    modes: &ModalBasis,
    residual_correction: bool,
    x: &[f64],
    omega: f64,
) -> Result<Vec<Vec<f64>>, HbError> {
    model.refuse_track(
        "the response of every DOF",
        "use the outputs of the condensed problem",
    )?;
    let h = problem.h;
    let nc = coefficient_count(h);
    let n = model.system.dofs();
    let forces = problem.forces(x, omega)?;
    let loads = model.attachments().loads;
    let direct = !problem.receptance.is_modal();
    let damping = if direct {
        Some(modes.damping_matrix(&model.system))
    } else {
        None
    };
    let mut out = vec![vec![0.0; nc]; n];
    for k in 0..=h {
        // r = P_k − B F_k (complex amplitude).
        let mut r = vec![Complex64::new(0.0, 0.0); n];
        for l in loads.iter().filter(|l| l.harmonic == k) {
            for &(i, v) in &l.vector {
                r[i] += v;
            }
        }
        for (l, e) in model.elements.iter().enumerate() {
            let f = if k == 0 {
                Complex64::new(forces[l * nc], 0.0)
            } else {
                Complex64::new(forces[l * nc + 2 * k - 1], -forces[l * nc + 2 * k])
            };
            for &(i, w) in e.weights.entries() {
                r[i] -= f * w;
            }
        }
        let xk = crate::condense::receptance::full_vector(
            &model.system,
            modes,
            damping.as_ref(),
            residual_correction,
            k,
            omega,
            &r,
        );
        for i in 0..n {
            if k == 0 {
                out[i][0] = xk[i].re;
            } else {
                out[i][2 * k - 1] = xk[i].re;
                out[i][2 * k] = -xk[i].im;
            }
        }
    }
    Ok(out)
}
