//! The set-up of the Floquet problem from the modal basis, the steps a point needs, the
//! element laws along the orbit, and the exact propagation of the linear modal part.

use super::StateBasis;
use super::{state, ElementRates, FloquetProblem, Integrator, OrbitLaws, StabilitySettings};
use crate::condense::receptance::Receptance;
use crate::harmonic::aft::{coefficient_count, derivative_coefficients};
use crate::linalg::LuError;
use crate::model::load::Attachments;
use crate::model::nonlinear::NonlinearElement;
use crate::modes::modal::ModalBasis;
use faer::Mat;
use num_complex::Complex64;
use std::f64::consts::PI;

/// Free multiplier `|e^{λT}|` above which the exponential rule resolves a mode's own
/// oscillation ([`FloquetProblem::steps`]).
const LASTING: f64 = 1e-4;

impl FloquetProblem {
    /// The Floquet problem on the retained elastic modes of `modes`. With
    /// `residual_correction`, the static flexibility of the truncated modes acts at the
    /// elements as in the condensed harmonic balance: the element perturbation is
    /// `δq = (I + G_res k(t))⁻¹ Bφ δη`, so that the stability model and the harmonic-balance
    /// model are the same system (and a fold of the branch is a multiplier at +1). Dampers see
    /// the modal part of δq̇ only.
    ///
    /// The residual flexibility is summed over the truncated modes, so it needs a complete
    /// basis ([`ModalBasis::complete`]). On an incomplete one (the sparse path, which keeps
    /// only the retained modes) use [`Self::for_condensed`], which takes it from the
    /// receptance's static solves; asked for here, it is missing, and [`Self::floquet`]
    /// refuses with [`FloquetFailure::ResidualMissing`](super::FloquetFailure::ResidualMissing)
    /// rather than analyse another system.
    pub fn new(
        modes: &ModalBasis,
        attachments: &Attachments,
        elements: &[NonlinearElement],
        harmonics: usize,
        residual_correction: bool,
    ) -> Self {
        let idx: Vec<usize> = (modes.rigid..modes.retained).collect();
        let h = idx.len();
        let ne = attachments.elements.len();
        let bphi = Mat::from_fn(ne, h, |l, j| {
            attachments.elements[l].dot_col(&modes.shapes, idx[j])
        });
        let residual_missing = residual_correction && !modes.complete;
        let residual = (residual_correction && modes.complete && modes.retained < modes.dofs())
            .then(|| {
                let mut g = Mat::<f64>::zeros(ne, ne);
                for j in modes.retained..modes.dofs() {
                    if modes.omega[j] == 0.0 {
                        continue;
                    }
                    let w2 = modes.omega[j] * modes.omega[j];
                    let b: Vec<f64> = (0..ne)
                        .map(|l| attachments.elements[l].dot_col(&modes.shapes, j))
                        .collect();
                    for l in 0..ne {
                        for m in 0..ne {
                            g[(l, m)] += b[l] * b[m] / w2;
                        }
                    }
                }
                g
            });
        let damping_matrix = modes
            .damping_full
            .as_ref()
            .map(|c| Mat::from_fn(h, h, |i, j| c[(idx[i], idx[j])]));
        let mut fp = Self {
            residual,
            residual_missing,
            omega: idx.iter().map(|&j| modes.omega[j]).collect(),
            damping: idx.iter().map(|&j| modes.modal_damping[j]).collect(),
            bphi_t: bphi.transpose().to_owned(),
            gram: &bphi * bphi.transpose(),
            bphi,
            elements: elements.to_vec(),
            harmonics,
            reduction: None,
            damping_matrix,
            coupled: None,
            cut_weight: 0.0,
            integrator: Integrator::Auto,
            exponential: std::sync::OnceLock::new(),
        };
        fp.build_coupled();
        fp
    }

    /// The Floquet problem of the condensed harmonic balance that `receptance` evaluates: the
    /// retained elastic modes of `modes` with the residual flexibility `Bᵀ G_res B` that the
    /// receptance adds ([`Receptance::residual_flexibility`]: from every truncated mode on a
    /// complete basis, from sparse static solves on an incomplete one, none for the direct
    /// solution). The stability model is then the system the harmonic balance solved, whatever
    /// the eigensolver.
    pub fn for_condensed(
        modes: &ModalBasis,
        receptance: &Receptance,
        attachments: &Attachments,
        elements: &[NonlinearElement],
        harmonics: usize,
    ) -> Self {
        let mut fp = Self::new(modes, attachments, elements, harmonics, false);
        fp.residual = receptance.residual_flexibility();
        fp
    }

    /// Builds [`Self::coupled`] from the modal damping matrix, when there is one, and empties
    /// [`Self::exponential`], which is built from the modes on first use.
    pub(super) fn build_coupled(&mut self) {
        self.exponential = std::sync::OnceLock::new();
        self.coupled = self
            .damping_matrix
            .as_ref()
            .and_then(|c| StateBasis::new(&self.omega, c, &self.bphi));
    }

    /// The same problem, split into invariant subsystems on symmetric orbits by the model's
    /// Number of modes h (the state has 2h entries).
    pub fn modes(&self) -> usize {
        self.omega.len()
    }

    /// The fastest rate of the linear modal part (rad/s): the highest retained frequency, or
    /// with coupled damping the largest |λ| of the modal state matrix.
    fn fastest(&self) -> f64 {
        match &self.coupled {
            Some(c) => c.pairs.iter().fold(0.0f64, |a, p| a.max(p.rate())),
            None => self.omega.iter().fold(0.0f64, |a, &w| a.max(w)),
        }
    }

    /// The fastest rate (rad/s) among the modes whose free multiplier `|e^{λT}|` over
    /// `period` is at least [`LASTING`]: the modes whose own oscillation the exponential rule
    /// must resolve. A mode that decays below that within the period follows its forcing, which
    /// the rule integrates without resolving the mode.
    fn fastest_lasting(&self, period: f64) -> f64 {
        let lasting = |decay: f64| (-decay * period).exp() >= LASTING;
        match &self.coupled {
            Some(c) => c
                .pairs
                .iter()
                .filter(|p| match **p {
                    state::Pair::Complex { re, .. } => lasting(-re),
                    state::Pair::Real(a, b) => lasting(-a.max(b)),
                })
                .fold(0.0f64, |a, p| a.max(p.rate())),
            None => self
                .omega
                .iter()
                .zip(&self.damping)
                .filter(|&(&w, &c)| {
                    let disc = w * w - 0.25 * c * c;
                    let decay = 0.5 * c - if disc < 0.0 { (-disc).sqrt() } else { 0.0 };
                    lasting(decay)
                })
                .fold(0.0f64, |a, (&w, _)| a.max(w)),
        }
    }

    /// Steps per period at `omega` (rad/s) that the point needs, before the cap
    /// [`StabilitySettings::max_steps`]: enough for the fastest mode
    /// ([`StabilitySettings::max_step_phase`]) and for the orbit's harmonics (16 per harmonic),
    /// at least `min_steps`, and a multiple of 4 (the coarser integrations take
    /// N/2 and N/4). Saturates at `usize::MAX` for a vanishing Ω.
    pub fn steps(&self, omega: f64, s: &StabilitySettings) -> usize {
        self.steps_with(omega, s, self.scheme(omega, s))
    }

    /// The integrator at `omega` (rad/s): [`Self::with_integrator`]'s, or for
    /// [`Integrator::Auto`] the one its docs say.
    pub(super) fn scheme(&self, omega: f64, s: &StabilitySettings) -> Integrator {
        match self.integrator {
            Integrator::Auto => {
                let e = self.steps_with(omega, s, Integrator::Exponential);
                let k = self.steps_with(omega, s, Integrator::Splitting);
                if e.saturating_mul(2) <= k {
                    Integrator::Exponential
                } else {
                    Integrator::Splitting
                }
            }
            other => other,
        }
    }

    /// [`Self::steps`] for the resolved integrator `scheme`.
    pub(super) fn steps_with(
        &self,
        omega: f64,
        s: &StabilitySettings,
        scheme: Integrator,
    ) -> usize {
        let period = 2.0 * PI / omega;
        let (fastest, phase) = match scheme {
            Integrator::Exponential => (self.fastest_lasting(period), s.exponential_step_phase),
            _ => (self.fastest(), s.max_step_phase),
        };
        let by_phase = (fastest * period / phase).ceil();
        let by_harmonics = 16.0 * self.harmonics.max(1) as f64;
        let n = by_phase.max(by_harmonics).max(s.min_steps as f64);
        if n.is_finite() && n < (usize::MAX / 8) as f64 {
            (n as usize).div_ceil(4) * 4
        } else {
            usize::MAX
        }
    }

    /// The element rates `k_l`, `c_l` at the midpoints of `steps` steps over one period of
    /// the orbit whose element coefficients are `unknowns` (element-major, crate ordering).
    ///
    /// With the exponential integrator the rates are taken at the step nodes `nΔt` instead.
    pub(super) fn element_rates(
        &self,
        unknowns: &[f64],
        omega: f64,
        steps: usize,
        scheme: Integrator,
    ) -> ElementRates {
        let offset = match scheme {
            Integrator::Exponential => 0.0,
            _ => 0.5,
        };
        let ne = self.elements.len();
        let nc = coefficient_count(self.harmonics);
        let nh = self.harmonics;
        let dt = 2.0 * PI / omega / steps as f64;
        let mut dq = vec![0.0; nc];
        let derivs: Vec<Vec<f64>> = (0..ne)
            .map(|l| {
                derivative_coefficients(&unknowns[l * nc..(l + 1) * nc], &mut dq);
                dq.clone()
            })
            .collect();
        let mut cos_k = vec![0.0; nh + 1];
        let mut sin_k = vec![0.0; nh + 1];
        let mut rates = ElementRates {
            stiffness: Vec::with_capacity(steps * ne),
            damping: Vec::with_capacity(steps * ne),
            has_damper: self.elements.iter().any(|e| e.kind.depends_on_velocity()),
        };
        // cos τ and sin τ at the successive nodes by the rotation through Ωdt, taken afresh
        // from `sin_cos` every `ANCHOR` steps (the recurrence's rounding grows by about one
        // ulp per step).
        const ANCHOR: usize = 32;
        let (sr, cr) = (omega * dt).sin_cos();
        let (mut s1, mut c1) = (0.0, 1.0);
        for n in 0..steps {
            // cos kτ and sin kτ once for every element, by the angle-addition recurrence.
            if n % ANCHOR == 0 {
                (s1, c1) = (omega * (n as f64 + offset) * dt).sin_cos();
            } else {
                (s1, c1) = (s1 * cr + c1 * sr, c1 * cr - s1 * sr);
            }
            (cos_k[0], sin_k[0]) = (1.0, 0.0);
            for j in 1..=nh {
                cos_k[j] = cos_k[j - 1] * c1 - sin_k[j - 1] * s1;
                sin_k[j] = sin_k[j - 1] * c1 + cos_k[j - 1] * s1;
            }
            let at = |c: &[f64]| {
                (1..=nh).fold(c[0], |v, j| {
                    v + c[2 * j - 1] * cos_k[j] + c[2 * j] * sin_k[j]
                })
            };
            for l in 0..ne {
                let q = at(&unknowns[l * nc..(l + 1) * nc]);
                let qd = omega * at(&derivs[l]);
                let tau = omega * (n as f64 + offset) * dt;
                let (_, kl, cl) = self.elements[l].evaluate_at(q, qd, tau, omega);
                rates.stiffness.push(kl);
                rates.damping.push(cl);
            }
        }
        rates
    }

    /// The kicks `k̃_n = k_n (I + G_res k_n)⁻¹` (the element stiffness seen through the
    /// residual flexibility of the truncated modes) along the rates, for the whole problem.
    ///
    /// # Errors
    /// [`LuError`] when `I + G_res k_n` is singular at a step.
    pub(super) fn kick_laws(&self, rates: &ElementRates) -> Result<OrbitLaws, LuError> {
        let ne = self.elements.len();
        let steps = rates.stiffness.len() / ne.max(1);
        let mut work = vec![0.0; ne * ne];
        let mut kt = vec![0.0; ne * ne];
        let mut laws = OrbitLaws {
            dim: ne,
            stiffness: Vec::with_capacity(steps * ne * ne),
            damping: rates.damping.clone(),
            has_damper: rates.has_damper,
        };
        for k in rates.stiffness.chunks(ne) {
            if let Some(g) = &self.residual {
                for m in 0..ne {
                    for l in 0..ne {
                        work[m * ne + l] = f64::from(l == m) + g[(l, m)] * k[m];
                    }
                }
                crate::linalg::invert_in_place(&mut work, ne, &mut kt)?;
            } else {
                for (i, v) in kt.iter_mut().enumerate() {
                    *v = f64::from(i % ne == i / ne);
                }
            }
            for m in 0..ne {
                for (v, kl) in kt[m * ne..(m + 1) * ne].iter_mut().zip(k) {
                    *v *= kl;
                }
            }
            laws.stiffness.extend_from_slice(&kt);
        }
        Ok(laws)
    }

    /// The same problem with another integrator (the symmetry parts follow).
    pub fn with_integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        if let Some(r) = &mut self.reduction {
            for p in &mut r.parts {
                p.problem.integrator = integrator;
            }
        }
        self
    }

    /// The exact propagators of the linear modal part over `tau`.
    pub(super) fn propagators(&self, tau: f64) -> Propagators {
        match &self.coupled {
            Some(c) => Propagators::from_blocks(c.pairs.iter().map(|p| p.propagator(tau))),
            None => Propagators::new(&self.omega, &self.damping, tau),
        }
    }

    /// The monodromy of the linear modal part alone over `period`, `exp(A T)`.
    pub(super) fn linear_monodromy(&self, period: f64) -> Mat<f64> {
        let h = self.modes();
        let mut z = Mat::<f64>::identity(2 * h, 2 * h);
        apply_propagators(&mut z, &self.propagators(period), h);
        z
    }
}

/// The two multipliers `exp(λ T)` of an uncoupled mode `η̈ + c η̇ + ω² η = 0`.
pub(super) fn free_multipliers(omega: f64, c: f64, period: f64) -> [Complex64; 2] {
    let disc = omega * omega - 0.25 * c * c;
    let decay = -0.5 * c * period;
    if disc > 0.0 {
        let z = Complex64::from_polar(decay.exp(), disc.sqrt() * period);
        [z, z.conj()]
    } else {
        let r = (-disc).sqrt() * period;
        [
            Complex64::new((decay + r).exp(), 0.0),
            Complex64::new((decay - r).exp(), 0.0),
        ]
    }
}

/// `exp(τ [[0, 1], [−ω², −c]])` as `[a, b, c, d]` (row-major).
pub(super) fn oscillator_propagator(omega: f64, c: f64, tau: f64) -> [f64; 4] {
    let s = -0.5 * c;
    let disc = omega * omega - 0.25 * c * c;
    let e = (s * tau).exp();
    // e^{sτ}[cos(wτ) I + sin(wτ)/w (A − s I)], with cos/sin → cosh/sinh when overdamped.
    let (co, si_over_w) = if disc > 0.0 {
        let w = disc.sqrt();
        ((w * tau).cos(), (w * tau).sin() / w)
    } else if disc < 0.0 {
        let w = (-disc).sqrt();
        ((w * tau).cosh(), (w * tau).sinh() / w)
    } else {
        (1.0, tau)
    };
    // A − sI = [[−s, 1], [−ω², −c − s]]
    [
        e * (co - s * si_over_w),
        e * si_over_w,
        e * (-omega * omega * si_over_w),
        e * (co + (-c - s) * si_over_w),
    ]
}

/// The propagators of every mode as four columns `[a], [b], [c], [d]` (structure of arrays,
/// so that applying them vectorises).
pub(super) struct Propagators([Vec<f64>; 4]);

impl Propagators {
    fn new(omega: &[f64], damping: &[f64], tau: f64) -> Self {
        let p: Vec<[f64; 4]> = omega
            .iter()
            .zip(damping)
            .map(|(&w, &c)| oscillator_propagator(w, c, tau))
            .collect();
        Self(std::array::from_fn(|k| p.iter().map(|e| e[k]).collect()))
    }

    /// From the 2 × 2 propagators `[a, b, c, d]` of each block.
    fn from_blocks(blocks: impl Iterator<Item = [f64; 4]>) -> Self {
        let p: Vec<[f64; 4]> = blocks.collect();
        Self(std::array::from_fn(|k| p.iter().map(|e| e[k]).collect()))
    }
}

/// `(η, η̇) ← P (η, η̇)` mode by mode, for every column of `z` (2h × cols).
pub(super) fn apply_propagators(z: &mut Mat<f64>, props: &Propagators, h: usize) {
    for col in 0..z.ncols() {
        let (x, v) = z.col_as_slice_mut(col).split_at_mut(h);
        propagate(x, v, props);
    }
}

/// `(η, η̇) ← P (η, η̇)` mode by mode for one state.
fn propagate(x: &mut [f64], v: &mut [f64], props: &Propagators) {
    let h = x.len();
    let [a, b, c, d] = &props.0;
    let (v, a, b, c, d) = (&mut v[..h], &a[..h], &b[..h], &c[..h], &d[..h]);
    for j in 0..h {
        let (xj, vj) = (x[j], v[j]);
        x[j] = a[j] * xj + b[j] * vj;
        v[j] = c[j] * xj + d[j] * vj;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The propagator is the matrix exponential: compared with a fine explicit Taylor series.
    #[test]
    fn oscillator_propagator_is_the_exponential() {
        for &(w, c, t) in &[
            (3.0, 0.2, 0.7),
            (1.0, 3.0, 0.4),
            (2.0, 4.0, 0.3),
            (5.0, 0.0, 1.1),
        ] {
            let p = oscillator_propagator(w, c, t);
            // exp by Taylor with scaling and squaring.
            let a = [[0.0, 1.0], [-w * w, -c]];
            let s = 2f64.powi(10);
            let mut term = [[1.0, 0.0], [0.0, 1.0]];
            let mut sum = term;
            for k in 1..30 {
                let mut nt = [[0.0; 2]; 2];
                for i in 0..2 {
                    for j in 0..2 {
                        nt[i][j] = (term[i][0] * a[0][j] + term[i][1] * a[1][j]) * t / s / k as f64;
                    }
                }
                term = nt;
                for i in 0..2 {
                    for j in 0..2 {
                        sum[i][j] += term[i][j];
                    }
                }
            }
            for _ in 0..10 {
                let mut sq = [[0.0; 2]; 2];
                for i in 0..2 {
                    for j in 0..2 {
                        sq[i][j] = sum[i][0] * sum[0][j] + sum[i][1] * sum[1][j];
                    }
                }
                sum = sq;
            }
            let flat = [sum[0][0], sum[0][1], sum[1][0], sum[1][1]];
            for k in 0..4 {
                assert!(
                    (p[k] - flat[k]).abs() < 1e-10 * (1.0 + flat[k].abs()),
                    "ω={w} c={c}: {p:?} vs {flat:?}"
                );
            }
        }
    }
}
