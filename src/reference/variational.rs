//! The full-model reference for the Floquet multipliers: the variational equations of every DOF
//! about a harmonic-balance orbit, integrated over one period by the adaptive Radau IIA method
//! of [`crate::reference::radau`].
//!
//! About a periodic orbit `x(t)` of `M ẍ + C ẋ + K x + Σ_l b_l f_l(b_lᵀx, b_lᵀẋ) = p(t)` a
//! perturbation obeys
//!
//! `M δẍ + C δẋ + K δx + Σ_l b_l [k_l(t) b_lᵀδx + c_l(t) b_lᵀδẋ] = 0`,
//!
//! with `k_l = ∂f_l/∂q` and `c_l = ∂f_l/∂q̇` evaluated on the element coordinates
//! `q_l(t) = b_lᵀx(t)` of the orbit. The condensed harmonic-balance unknowns are exactly the
//! Fourier coefficients of these `q_l` (crate convention, `τ = Ωt`), so the orbit enters only
//! through them, and `q̇_l = Ω dq_l/dτ`. The monodromy matrix `Φ(T)` (2n × 2n, on the state
//! `[δx; δẋ]`, `T = 2π/Ω`) is the solution at `T` from `Φ(0) = I`; its eigenvalues (by
//! [`crate::linalg::eigenvalues`]) are the multipliers.
//!
//! This shares none of the assumptions of the fast multipliers in [`crate::analysis::stability`]: the
//! physical M, C and K (C as the model defines it, dense for modal damping), every DOF, no modes,
//! no residual flexibility, no splitting of the linear and element parts, an adaptive step and
//! no use of the model's symmetry. Its cost is that of resolving every mode that the period
//! does not damp away: see `docs/verification.md`.

use crate::harmonic::aft::{coefficient_count, derivative_coefficients, evaluate_at};
use crate::model::nonlinear::NonlinearElement;
use crate::model::Model;
use crate::reference::radau::{
    integrate, Dynamics, RadauError, RadauSettings, RadauStats, Structure,
};
use crate::structure::system::Damping;
use faer::reborrow::ReborrowMut;
use faer::{Mat, MatMut, MatRef};
use num_complex::Complex64;
use std::f64::consts::PI;
use thiserror::Error;

/// Settings of the reference integration.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceSettings {
    /// Local error tolerance of the integrator. Default 1e-10.
    pub tolerance: f64,
    /// Most steps over the period. Default 200 000.
    pub max_steps: usize,
    /// Repeat the integration at 100× the tolerance and report the largest change of a
    /// multiplier's modulus as the error estimate. Default true.
    pub estimate_error: bool,
}

impl Default for ReferenceSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_steps: 200_000,
            estimate_error: true,
        }
    }
}

/// Failures of the reference.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ReferenceError {
    /// The modal analysis failed.
    #[error(transparent)]
    Modal(#[from] crate::modes::modal::ModalError),
    /// The Radau integration of the variational equations failed.
    #[error(transparent)]
    Integration(#[from] RadauError),
    /// The eigenvalues of the monodromy matrix did not converge.
    #[error("the eigenvalues of the monodromy matrix did not converge")]
    Eigen,
    /// The orbit's coefficient vector does not have N_e·(2H+1) entries.
    #[error("the orbit has {found} coefficients, but {elements} elements with {harmonics} harmonics need {expected}")]
    BadUnknowns {
        /// Coefficients given.
        found: usize,
        /// Coefficients needed, N_e·(2H+1).
        expected: usize,
        /// Nonlinear elements N_e.
        elements: usize,
        /// Harmonics H.
        harmonics: usize,
    },
    /// Ω is not positive and finite.
    #[error("Ω = {omega} rad/s: the frequency must be positive and finite", omega = crate::limits::Sig(*omega))]
    BadFrequency {
        /// The frequency given (rad/s).
        omega: f64,
    },
}

/// The reference multipliers of one orbit.
#[derive(Debug, Clone)]
pub struct ReferenceFloquet {
    /// The monodromy matrix Φ(T) (2n × 2n, state `[δx; δẋ]`).
    pub monodromy: Mat<f64>,
    /// Its 2n eigenvalues.
    pub multipliers: Vec<Complex64>,
    /// Largest |μ|.
    pub max_abs: f64,
    /// Largest change of a multiplier's modulus between the tolerance and 100× the tolerance
    /// (an upper estimate of the error of |μ|), when requested.
    pub error: Option<f64>,
    /// Largest change of a multiplier in the complex plane between the same two runs.
    pub distance_error: Option<f64>,
    /// What the integrator did at the requested tolerance.
    pub stats: RadauStats,
    /// Wall-clock seconds of the integration(s).
    pub time_s: f64,
}

/// The physical damping matrix of a model: C itself, `M Φ diag(2ξ_jω_j) Φᵀ M` over every mode
/// for modal damping (the same C as the harmonic balance and the time integration), or zero.
pub fn physical_damping(model: &Model) -> Result<Mat<f64>, crate::modes::modal::ModalError> {
    let sys = &model.system;
    Ok(match sys.damping() {
        Damping::Matrix(c) => c.clone(),
        Damping::None => Mat::zeros(sys.dofs(), sys.dofs()),
        Damping::Modal(_) => {
            crate::modes::modal::ModalBasis::new(sys, crate::modes::modal::ModeSelection::All)?
                .damping_matrix(sys)
        }
    })
}

/// The variational equations about an orbit given by its element coefficients.
pub struct OrbitLinearisation<'a> {
    structure: &'a Structure,
    elements: &'a [NonlinearElement],
    omega: f64,
    /// `q_l` and `dq_l/dτ` coefficients per element.
    q: Vec<Vec<f64>>,
    dq: Vec<Vec<f64>>,
}

impl<'a> OrbitLinearisation<'a> {
    /// The linearisation about the orbit whose element coefficients are `unknowns`
    /// (element-major, `2H + 1` per element) at `omega` (rad/s).
    pub fn new(
        structure: &'a Structure,
        elements: &'a [NonlinearElement],
        harmonics: usize,
        unknowns: &[f64],
        omega: f64,
    ) -> Result<Self, ReferenceError> {
        let nc = coefficient_count(harmonics);
        let ne = elements.len();
        if unknowns.len() != nc * ne || ne != structure.elements() {
            return Err(ReferenceError::BadUnknowns {
                found: unknowns.len(),
                expected: nc * ne,
                elements: ne,
                harmonics,
            });
        }
        if !(omega.is_finite() && omega > 0.0) {
            return Err(ReferenceError::BadFrequency { omega });
        }
        let q: Vec<Vec<f64>> = unknowns.chunks(nc).map(|c| c.to_vec()).collect();
        let dq = q
            .iter()
            .map(|c| {
                let mut d = vec![0.0; nc];
                derivative_coefficients(c, &mut d);
                d
            })
            .collect();
        Ok(Self {
            structure,
            elements,
            omega,
            q,
            dq,
        })
    }

    /// `k_l(t) = ∂f_l/∂q` and `c_l(t) = ∂f_l/∂q̇` on the orbit.
    pub fn rates(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let tau = self.omega * t;
        let mut k = Vec::with_capacity(self.elements.len());
        let mut c = Vec::with_capacity(self.elements.len());
        for (l, e) in self.elements.iter().enumerate() {
            let q = evaluate_at(&self.q[l], tau);
            let qd = self.omega * evaluate_at(&self.dq[l], tau);
            let (_, kl, cl) = e.evaluate_at(q, qd, tau, self.omega);
            k.push(kl);
            c.push(cl);
        }
        (k, c)
    }
}

impl Dynamics for OrbitLinearisation<'_> {
    fn newton_rates(&self, t: f64, _y: MatRef<'_, f64>) -> (Vec<f64>, Vec<f64>) {
        self.rates(t)
    }

    fn eval(&self, t: f64, y: MatRef<'_, f64>, mut out: MatMut<'_, f64>) {
        let (k, c) = self.rates(t);
        self.structure.linear_part(y, out.rb_mut());
        self.structure.add_element_rates(&k, &c, y, out);
    }
}

/// The monodromy matrix of the variational equations about the orbit (`unknowns`, `omega`),
/// with the integrator's statistics.
pub fn monodromy(
    structure: &Structure,
    elements: &[NonlinearElement],
    harmonics: usize,
    unknowns: &[f64],
    omega: f64,
    settings: &ReferenceSettings,
) -> Result<(Mat<f64>, RadauStats), ReferenceError> {
    let lin = OrbitLinearisation::new(structure, elements, harmonics, unknowns, omega)?;
    let n = structure.n;
    let period = 2.0 * PI / omega;
    let mut y = Mat::<f64>::identity(2 * n, 2 * n);
    let mut h = period / 64.0;
    let mut stats = RadauStats::default();
    integrate(
        structure,
        &lin,
        0.0,
        period,
        &mut y,
        &mut h,
        omega,
        &RadauSettings {
            tolerance: settings.tolerance,
            max_steps: settings.max_steps,
        },
        &mut stats,
    )?;
    Ok((y, stats))
}

/// The reference multipliers of `model` about the harmonic-balance orbit with element
/// coefficients `unknowns` (`harmonics` harmonics) at `omega` (rad/s).
pub fn reference_floquet(
    model: &Model,
    harmonics: usize,
    unknowns: &[f64],
    omega: f64,
    settings: &ReferenceSettings,
) -> Result<ReferenceFloquet, ReferenceError> {
    let structure = Structure::new(model, physical_damping(model)?);
    reference_floquet_of(
        &structure,
        &model.elements,
        harmonics,
        unknowns,
        omega,
        settings,
    )
}

/// As [`reference_floquet`], on a prepared structure.
pub fn reference_floquet_of(
    structure: &Structure,
    elements: &[NonlinearElement],
    harmonics: usize,
    unknowns: &[f64],
    omega: f64,
    settings: &ReferenceSettings,
) -> Result<ReferenceFloquet, ReferenceError> {
    let t0 = std::time::Instant::now();
    let (z, stats) = monodromy(structure, elements, harmonics, unknowns, omega, settings)?;
    let multipliers = crate::linalg::eigenvalues(&z).map_err(|_| ReferenceError::Eigen)?;
    let (error, distance_error) = if settings.estimate_error {
        let loose = ReferenceSettings {
            tolerance: 100.0 * settings.tolerance,
            ..settings.clone()
        };
        let (zl, _) = monodromy(structure, elements, harmonics, unknowns, omega, &loose)?;
        let ml = crate::linalg::eigenvalues(&zl).map_err(|_| ReferenceError::Eigen)?;
        let c = compare_multipliers(&ml, &multipliers, 0.0);
        (Some(c.worst_modulus), Some(c.worst_distance))
    } else {
        (None, None)
    };
    Ok(ReferenceFloquet {
        monodromy: z,
        max_abs: multipliers.iter().map(|m| m.norm()).fold(0.0, f64::max),
        multipliers,
        error,
        distance_error,
        stats,
        time_s: t0.elapsed().as_secs_f64(),
    })
}

/// The agreement of a set of multipliers with the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiplierComparison {
    /// Worst `||μ| − |μ_ref||` over the multipliers, each matched to the nearest reference
    /// multiplier in the complex plane.
    pub worst_modulus: f64,
    /// Worst `|μ − μ_ref|` of the same matches.
    pub worst_distance: f64,
    /// Worst `||μ_ref| − |μ||` over the reference multipliers with `|μ_ref| ≥ floor`, each
    /// matched to the nearest multiplier: a reference multiplier that has no counterpart
    /// (a mode the fast method dropped) shows here.
    pub worst_reference_modulus: f64,
    /// The multiplier (of the set compared) with the worst modulus difference.
    pub worst_at: Complex64,
}

/// Matches every multiplier of `fast` to the nearest of `reference` (and every reference
/// multiplier with `|μ| ≥ floor` to the nearest of `fast`) and reports the worst differences.
pub fn compare_multipliers(
    fast: &[Complex64],
    reference: &[Complex64],
    floor: f64,
) -> MultiplierComparison {
    let nearest = |m: &Complex64, set: &[Complex64]| -> Complex64 {
        *set.iter()
            .min_by(|a, b| (*a - m).norm().total_cmp(&(*b - m).norm()))
            .unwrap_or(&Complex64::new(0.0, 0.0))
    };
    let mut out = MultiplierComparison {
        worst_modulus: 0.0,
        worst_distance: 0.0,
        worst_reference_modulus: 0.0,
        worst_at: Complex64::new(0.0, 0.0),
    };
    for m in fast {
        let r = nearest(m, reference);
        let dm = (m.norm() - r.norm()).abs();
        if dm > out.worst_modulus {
            out.worst_modulus = dm;
            out.worst_at = *m;
        }
        out.worst_distance = out.worst_distance.max((m - r).norm());
    }
    for r in reference.iter().filter(|r| r.norm() >= floor) {
        let m = nearest(r, fast);
        out.worst_reference_modulus = out.worst_reference_modulus.max((m.norm() - r.norm()).abs());
    }
    out
}
