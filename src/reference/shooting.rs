//! `verify --shooting`: the exact periodic orbit of the full model by Newton's method on its
//! period map, started from the harmonic-balance orbit.
//!
//! The period map `P(y₀) = y(T; y₀)`, `y = [x; ẋ]`, `T = 2π/Ω`, integrates every DOF of
//! `M ẍ + C ẋ + K x + Σ_l b_l f_l(b_lᵀx, b_lᵀẋ) = p(t)` over one period by the adaptive
//! Radau IIA method of [`crate::reference::radau`] (order 5, local tolerance far below the harmonic
//! truncation error). A periodic orbit is a fixed point, and Newton's method solves
//! `(I − Z) Δ = P(y₀) − y₀`, `y₀ ← y₀ + Δ`, where `Z ≈ ∂P/∂y₀`:
//!
//! - **exact** (up to [`ShootingSettings::exact_jacobian_max_dofs`] DOFs): `Z` is the monodromy
//!   matrix integrated with the state (the variational equations along the current
//!   trajectory), so the iteration converges quadratically and the final `Z` gives the
//!   multipliers of the exact orbit;
//! - **chord** (larger models, where 2n sensitivity columns cost too much): `Z` is the fast
//!   monodromy of [`crate::analysis::stability`] with every mode, at the harmonic-balance orbit, mapped to
//!   physical coordinates and factored once. The fixed point does not depend on `Z`; only the
//!   rate of convergence does (linear, at the rate `‖(I − Z)⁻¹ (Z_true − Z)‖`).
//!
//! The iteration stops when the state returns to itself over one period to
//! [`ShootingSettings::tolerance`], relative, in each of the displacement and velocity blocks.
//! The last period is sampled at equal steps and its outputs' harmonics are compared with the
//! harmonic-balance solution: their difference is the truncation error of the balance.

use crate::harmonic::hb::{build_condensed, CondensedHb, HbError, HbProblem, HbSettings};
use crate::harmonic::newton::NewtonSettings;
use crate::harmonic::response::PeriodicResponse;
use crate::model::nonlinear::NonlinearElement;
use crate::model::Model;
use crate::modes::modal::{ModalBasis, ModeSelection};
use crate::reference::compare::{compare, HarmonicComparison};
use crate::reference::radau::{
    integrate, Dynamics, RadauError, RadauSettings, RadauStats, Structure,
};
use crate::reference::timedomain::{fourier, state_from_coefficients, State};
use faer::linalg::solvers::Solve;
use faer::reborrow::ReborrowMut;
use faer::{Mat, MatMut, MatRef};
use num_complex::Complex64;
use serde::Serialize;
use std::f64::consts::PI;
use thiserror::Error;

/// Settings of the shooting method.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShootingSettings {
    /// Converged when `|y(T) − y₀|` is below this fraction of the largest `|y|`, in each block
    /// (displacements, velocities). Default 1e-10.
    pub tolerance: f64,
    /// Local error tolerance of the time integration. Default 1e-12.
    pub integration_tolerance: f64,
    /// Most Newton iterations. Default 12 (chord iterations converge linearly).
    pub max_iterations: usize,
    /// Samples per period for the harmonics of the outputs (at least `8(2H + 1)`).
    /// Default 256.
    pub samples: usize,
    /// Largest model (DOFs) that gets the exact monodromy with every period; larger ones use
    /// the chord iteration. Default 64.
    pub exact_jacobian_max_dofs: usize,
}

impl Default for ShootingSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            integration_tolerance: 1e-12,
            max_iterations: 12,
            samples: 256,
            exact_jacobian_max_dofs: 64,
        }
    }
}

/// How the Newton matrix was formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum JacobianKind {
    /// The monodromy integrated with every period (exact Newton).
    Exact,
    /// The fast every-mode monodromy at the harmonic-balance orbit, once (chord).
    Chord,
}

/// The stage shooting names when it refuses a flexible track.
pub const SHOOTING: &str = "shooting (time integration of the period map)";

/// Failures of the shooting method.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ShootingError {
    /// The implicit Radau IIA integration failed.
    #[error(transparent)]
    Integration(#[from] RadauError),
    /// Evaluating the harmonic-balance problem failed.
    #[error(transparent)]
    Hb(#[from] HbError),
    /// Building the harmonic-balance problem failed.
    #[error(transparent)]
    Build(#[from] crate::harmonic::hb::BuildError),
    /// The modal analysis failed.
    #[error(transparent)]
    Modal(#[from] crate::modes::modal::ModalError),
    /// `I − Z` (Z the monodromy) is singular: a multiplier at +1.
    #[error("the Newton matrix I − Z is singular (a multiplier at +1: the orbit is not isolated)")]
    Singular,
    /// The model has rigid-body modes (their count), so its periodic orbits are not isolated.
    #[error("the model has {0} rigid-body modes: its periodic orbits are not isolated, so shooting needs a phase condition that railvib does not have")]
    RigidBodyModes(usize),
    /// The Floquet multipliers of the harmonic-balance solution, or the monodromy of the
    /// modal model, could not be computed.
    #[error("the Floquet analysis: {0}")]
    Floquet(#[from] crate::analysis::stability::FloquetFailure),
    /// Ω is not positive and finite (the value given, rad/s).
    #[error("Ω = {0} rad/s: the frequency must be positive and finite")]
    BadFrequency(f64),
    /// The model stands on a flexible track, which the time integration of the period map
    /// does not include yet.
    #[error(transparent)]
    FlexibleTrack(#[from] crate::model::track::FlexibleTrackUnsupported),
}

/// The full model's equations of motion, on a state column and (optionally) the columns of its
/// sensitivity matrix.
struct FullModel<'a> {
    s: &'a Structure,
    elements: &'a [NonlinearElement],
    /// Dense load amplitudes per harmonic.
    loads: Vec<(usize, Vec<Complex64>)>,
    omega: f64,
}

impl<'a> FullModel<'a> {
    fn new(model: &'a Model, s: &'a Structure, omega: f64) -> Self {
        let loads = model
            .attachments()
            .loads
            .into_iter()
            .map(|l| {
                let mut v = vec![Complex64::new(0.0, 0.0); s.n];
                for (i, c) in l.vector {
                    v[i] += c;
                }
                (l.harmonic, v)
            })
            .collect();
        Self {
            s,
            elements: &model.elements,
            loads,
            omega,
        }
    }

    /// Element forces and rates at time `t` (s) and the state in column 0 of `y`.
    fn element_laws(&self, t: f64, y: MatRef<'_, f64>) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.s.n;
        let ne = self.elements.len();
        let (mut f, mut k, mut c) = (vec![0.0; ne], vec![0.0; ne], vec![0.0; ne]);
        for l in 0..ne {
            let (mut q, mut qd) = (0.0, 0.0);
            for i in 0..n {
                let b = self.s.b[(i, l)];
                if b != 0.0 {
                    q += b * y[(i, 0)];
                    qd += b * y[(n + i, 0)];
                }
            }
            (f[l], k[l], c[l]) = self.elements[l].evaluate_at(q, qd, self.omega * t, self.omega);
        }
        (f, k, c)
    }
}

impl Dynamics for FullModel<'_> {
    fn newton_rates(&self, t: f64, y: MatRef<'_, f64>) -> (Vec<f64>, Vec<f64>) {
        let (_, k, c) = self.element_laws(t, y);
        (k, c)
    }

    fn eval(&self, t: f64, y: MatRef<'_, f64>, mut out: MatMut<'_, f64>) {
        let n = self.s.n;
        let m = y.ncols();
        self.s.linear_part(y, out.rb_mut());
        let (f, k, c) = self.element_laws(t, y);
        for (h, v) in &self.loads {
            let ph = Complex64::from_polar(1.0, *h as f64 * self.omega * t);
            for i in 0..n {
                out[(n + i, 0)] += (v[i] * ph).re;
            }
        }
        for (l, fl) in f.iter().enumerate() {
            for i in 0..n {
                out[(n + i, 0)] -= self.s.b[(i, l)] * fl;
            }
        }
        if m > 1 {
            self.s.add_element_rates(
                &k,
                &c,
                y.subcols(1, m - 1),
                out.rb_mut().subcols_mut(1, m - 1),
            );
        }
    }
}

/// One evaluation of the period map.
struct PeriodMap {
    /// `y(T)` (2n).
    end: Vec<f64>,
    /// `∂y(T)/∂y₀` when integrated.
    monodromy: Option<Mat<f64>>,
    /// `o_kᵀ x(t_i)` at `t_i = iT/N`, per output; and `b_lᵀ x(t_i)` per element.
    outputs: Vec<Vec<f64>>,
    elements: Vec<Vec<f64>>,
}

fn period_map(
    model: &Model,
    dynamics: &FullModel<'_>,
    y0: &[f64],
    sensitivities: bool,
    settings: &ShootingSettings,
    h: &mut f64,
    stats: &mut RadauStats,
) -> Result<PeriodMap, RadauError> {
    let s = dynamics.s;
    let n = s.n;
    let cols = if sensitivities { 1 + 2 * n } else { 1 };
    let mut y = Mat::<f64>::zeros(2 * n, cols);
    for i in 0..2 * n {
        y[(i, 0)] = y0[i];
        if sensitivities {
            y[(i, 1 + i)] = 1.0;
        }
    }
    let period = 2.0 * PI / dynamics.omega;
    let ns = settings.samples;
    let mut outputs = vec![vec![0.0; ns]; model.outputs.len()];
    let mut elements = vec![vec![0.0; ns]; model.elements.len()];
    let record = |y: &Mat<f64>, i: usize, outputs: &mut [Vec<f64>], elements: &mut [Vec<f64>]| {
        let x: Vec<f64> = (0..n).map(|r| y[(r, 0)]).collect();
        for (o, out) in model.outputs.iter().enumerate() {
            outputs[o][i] = out.weights.dot(&x);
        }
        for (l, e) in model.elements.iter().enumerate() {
            elements[l][i] = e.weights.dot(&x);
        }
    };
    record(&y, 0, &mut outputs, &mut elements);
    let rs = RadauSettings {
        tolerance: settings.integration_tolerance,
        ..RadauSettings::default()
    };
    for i in 0..ns {
        let (a, b) = (
            period * i as f64 / ns as f64,
            period * (i + 1) as f64 / ns as f64,
        );
        integrate(s, dynamics, a, b, &mut y, h, dynamics.omega, &rs, stats)?;
        if i + 1 < ns {
            record(&y, i + 1, &mut outputs, &mut elements);
        }
    }
    Ok(PeriodMap {
        end: (0..2 * n).map(|i| y[(i, 0)]).collect(),
        monodromy: sensitivities.then(|| y.subcols(1, 2 * n).to_owned()),
        outputs,
        elements,
    })
}

/// The exact periodic orbit found by shooting.
#[derive(Debug, Clone, Serialize)]
pub struct ShootingOrbit {
    /// Ω (rad/s).
    pub omega: f64,
    /// Newton updates taken.
    pub iterations: usize,
    /// True when the last `|y(T) − y₀|` is within the shooting tolerance.
    pub converged: bool,
    /// `|y(T) − y₀|` relative (worst block) at each evaluation of the period map; the last one
    /// is that of the orbit returned.
    pub residuals: Vec<f64>,
    /// Exact (monodromy integrated with every period) or chord (fast monodromy once) Newton.
    pub jacobian: JacobianKind,
    /// The state at t = 0 (phase 0 of the excitation).
    #[serde(skip)]
    pub state: State,
    /// Harmonics of each output (H of the balance), from the samples of the last period.
    #[serde(skip)]
    pub outputs: Vec<PeriodicResponse>,
    /// Element coordinates' coefficients, element-major, H harmonics (the layout of the
    /// condensed unknowns).
    #[serde(skip)]
    pub element_coefficients: Vec<f64>,
    /// The largest amplitude of a harmonic above H among the outputs, relative to the
    /// output's first harmonic (what the balance at H leaves out), from the samples.
    pub neglected_harmonics: f64,
    /// The monodromy matrix at the orbit (exact Jacobian only).
    #[serde(skip)]
    pub monodromy: Option<Mat<f64>>,
    /// Time integration statistics over all evaluations.
    pub stats: RadauStats,
    /// Wall-clock seconds.
    pub time_s: f64,
}

/// The largest relative change per block (displacements, velocities) between `a` and `b`.
fn block_residual(a: &[f64], b: &[f64], n: usize) -> f64 {
    let mut worst: f64 = 0.0;
    for blk in 0..2 {
        let r = blk * n..(blk + 1) * n;
        let scale = a[r.clone()]
            .iter()
            .chain(&b[r.clone()])
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = a[r.clone()]
            .iter()
            .zip(&b[r])
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        if scale > 0.0 {
            worst = worst.max(diff / scale);
        }
    }
    worst
}

/// The fast monodromy of every mode at an orbit (element coefficients `unknowns`), in
/// physical coordinates: `blockdiag(Φ, Φ) Z_modal blockdiag(ΦᵀM, ΦᵀM)`.
pub fn chord_jacobian(
    model: &Model,
    harmonics: usize,
    unknowns: &[f64],
    omega: f64,
) -> Result<Mat<f64>, ShootingError> {
    let modes = ModalBasis::new(&model.system, ModeSelection::All)?;
    if modes.rigid > 0 {
        return Err(ShootingError::RigidBodyModes(modes.rigid));
    }
    let fp = crate::analysis::stability::FloquetProblem::new(
        &modes,
        &model.attachments(),
        &model.elements,
        harmonics,
        false,
    );
    let steps = fp.steps(
        omega,
        &crate::analysis::stability::StabilitySettings::default(),
    );
    let zm = fp.monodromy(unknowns, omega, steps)?;
    let n = modes.dofs();
    let phi = &modes.shapes;
    let phit_m = phi.transpose() * model.system.mass();
    let s = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => phi[(i, j)],
        (false, false) => phi[(i - n, j - n)],
        _ => 0.0,
    });
    let sinv = Mat::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => phit_m[(i, j)],
        (false, false) => phit_m[(i - n, j - n)],
        _ => 0.0,
    });
    Ok(&s * &zm * &sinv)
}

/// Newton's method on the period map of `model` at `omega` from `start`. `chord` is the
/// Newton matrix's `Z` for the chord iteration; without it the monodromy is integrated with
/// every period (exact Newton).
pub fn shoot(
    model: &Model,
    structure: &Structure,
    start: &State,
    omega: f64,
    harmonics: usize,
    chord: Option<&Mat<f64>>,
    settings: &ShootingSettings,
) -> Result<ShootingOrbit, ShootingError> {
    model.refuse_track(SHOOTING, "check the harmonic balance without shooting")?;
    if !(omega.is_finite() && omega > 0.0) {
        return Err(ShootingError::BadFrequency(omega));
    }
    let t0 = std::time::Instant::now();
    let n = structure.n;
    let dynamics = FullModel::new(model, structure, omega);
    let chord_lu = chord.map(|z| (Mat::<f64>::identity(2 * n, 2 * n) - z).partial_piv_lu());
    let mut y0: Vec<f64> = start.x.iter().chain(&start.v).copied().collect();
    let mut h = 2.0 * PI / omega / settings.samples as f64;
    let mut stats = RadauStats::default();
    let mut residuals = Vec::new();
    let mut iterations = 0;
    let (map, converged) = loop {
        let map = period_map(
            model,
            &dynamics,
            &y0,
            chord.is_none(),
            settings,
            &mut h,
            &mut stats,
        )?;
        let res = block_residual(&map.end, &y0, n);
        residuals.push(res);
        if res <= settings.tolerance || iterations >= settings.max_iterations || !res.is_finite() {
            break (map, res <= settings.tolerance);
        }
        // (I − Z) Δ = y(T) − y₀.
        let mut rhs = Mat::from_fn(2 * n, 1, |i, _| map.end[i] - y0[i]);
        match (&chord_lu, &map.monodromy) {
            (Some(lu), _) => lu.solve_in_place(rhs.as_mut()),
            (None, Some(z)) => {
                let a = Mat::<f64>::identity(2 * n, 2 * n) - z;
                a.partial_piv_lu().solve_in_place(rhs.as_mut());
            }
            (None, None) => unreachable!("the exact Jacobian is integrated"),
        }
        if (0..2 * n).any(|i| !rhs[(i, 0)].is_finite()) {
            return Err(ShootingError::Singular);
        }
        for i in 0..2 * n {
            y0[i] += rhs[(i, 0)];
        }
        iterations += 1;
    };
    let mut neglected: f64 = 0.0;
    let outputs: Vec<PeriodicResponse> = map
        .outputs
        .iter()
        .map(|s| {
            let all = fourier(s, settings.samples / 2 - 1);
            let a1 = all[1].hypot(all[2]).max(f64::MIN_POSITIVE);
            for k in harmonics + 1..settings.samples / 2 {
                neglected = neglected.max(all[2 * k - 1].hypot(all[2 * k]) / a1);
            }
            PeriodicResponse {
                coefficients: all[..2 * harmonics + 1].to_vec(),
                omega,
            }
        })
        .collect();
    let element_coefficients = map
        .elements
        .iter()
        .flat_map(|s| fourier(s, harmonics))
        .collect();
    Ok(ShootingOrbit {
        omega,
        iterations,
        converged,
        residuals,
        jacobian: if chord.is_some() {
            JacobianKind::Chord
        } else {
            JacobianKind::Exact
        },
        state: State {
            x: y0[..n].to_vec(),
            v: y0[n..].to_vec(),
        },
        outputs,
        element_coefficients,
        neglected_harmonics: neglected,
        monodromy: map.monodromy,
        stats,
        time_s: t0.elapsed().as_secs_f64(),
    })
}

/// The check of one harmonic-balance solution by shooting.
#[derive(Debug, Clone, Serialize)]
pub struct ShootingCheck {
    /// The excitation frequency Ω (rad/s).
    pub omega: f64,
    /// The branch the solution lies on.
    pub branch: usize,
    /// The exact orbit found by shooting from the harmonic-balance solution.
    pub orbit: ShootingOrbit,
    /// Harmonic by harmonic, the balance as traced against the exact orbit.
    pub comparisons: Vec<HarmonicComparison>,
    /// Worst `|X_exact − X_hb| / |X_hb,1|` over the outputs and harmonics 0..H: the
    /// truncation error of the balance as traced.
    pub hb_error: f64,
    /// The same against the balance with every mode (no modal truncation, no residual
    /// correction): the error of truncating at H harmonics alone.
    pub hb_all_modes_error: Option<f64>,
    /// Relative difference of the first-harmonic amplitude, worst over the outputs.
    pub first_harmonic_error: f64,
    /// Multipliers of the exact orbit: from its exact monodromy, or (chord iteration) the fast
    /// multipliers of every mode at the exact orbit's element harmonics.
    #[serde(skip)]
    pub multipliers: Vec<Complex64>,
    /// Largest `|μ|` of `multipliers` (dimensionless).
    pub max_multiplier: f64,
    /// True when `max_multiplier ≤ 1 + margin` of the stability settings.
    pub stable: bool,
    /// Largest |μ| of the fast multipliers (as the continuation computes them) at the
    /// harmonic-balance solution.
    pub hb_max_multiplier: f64,
}

/// Worst complex difference, relative to each output's first harmonic.
fn worst_difference(c: &[HarmonicComparison]) -> f64 {
    c.iter().map(|x| x.difference).fold(0.0, f64::max)
}

/// Shoots from every solution of `branches` at `omega`: the exact orbit of the full model
/// beside each harmonic-balance solution.
#[allow(clippy::too_many_arguments)]
pub fn shoot_at(
    model: &Model,
    hb: &HbSettings,
    problem: &mut CondensedHb,
    modes: &ModalBasis,
    branches: &[crate::continuation::Branch],
    omega: f64,
    settings: &ShootingSettings,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<ShootingCheck>, ShootingError> {
    model.refuse_track(SHOOTING, "check the harmonic balance without shooting")?;
    let names: Vec<String> = model.outputs.iter().map(|o| o.name.clone()).collect();
    let newton = NewtonSettings {
        max_iterations: 20,
        tolerance: 1e-11,
    };
    let structure = Structure::new(
        model,
        crate::reference::variational::physical_damping(model)?,
    );
    let exact = model.system.dofs() <= settings.exact_jacobian_max_dofs;
    let fast = crate::analysis::stability::FloquetProblem::for_condensed(
        modes,
        problem.receptance(),
        &model.attachments(),
        &model.elements,
        hb.harmonics,
    );
    let mut all_modes = hb.clone();
    all_modes.modes = ModeSelection::All;
    let mut refined = build_condensed(model, &all_modes).ok();
    let stab = crate::analysis::stability::StabilitySettings::default();
    let mut out = Vec::new();
    for (bi, x) in crate::continuation::distinct_solutions_at(problem, branches, omega, &newton) {
        let b = &branches[bi];
        let hbo: Vec<PeriodicResponse> = problem
            .outputs(&x, omega)?
            .into_iter()
            .map(|c| PeriodicResponse {
                coefficients: c,
                omega,
            })
            .collect();
        let full = crate::harmonic::hb::full_response(
            problem,
            model,
            modes,
            hb.residual_correction,
            &x,
            omega,
        )?;
        let start = state_from_coefficients(&full, omega);
        // The same solution with every mode, for the harmonic truncation error alone.
        let all = refined.as_mut().and_then(|(pa, _)| {
            let (xa, _) = crate::continuation::solve_at(pa, omega, &x, b.scaling, &newton).ok()?;
            pa.outputs(&xa, omega).ok()
        });
        let chord = if exact {
            None
        } else {
            Some(chord_jacobian(model, hb.harmonics, &x, omega)?)
        };
        let orbit = shoot(
            model,
            &structure,
            &start,
            omega,
            hb.harmonics,
            chord.as_ref(),
            settings,
        )?;
        let (comparisons, first_harmonic_error) = compare(&names, &hbo, &orbit.outputs);
        let hb_all_modes_error = all.map(|a| {
            let ao: Vec<PeriodicResponse> = a
                .into_iter()
                .map(|c| PeriodicResponse {
                    coefficients: c,
                    omega,
                })
                .collect();
            worst_difference(&compare(&names, &ao, &orbit.outputs).0)
        });
        let multipliers = match &orbit.monodromy {
            Some(z) => crate::linalg::eigenvalues(z)
                .map_err(crate::analysis::stability::FloquetFailure::Eigenvalues)?,
            None => {
                let modes_all = ModalBasis::new(&model.system, ModeSelection::All)?;
                crate::analysis::stability::FloquetProblem::new(
                    &modes_all,
                    &model.attachments(),
                    &model.elements,
                    hb.harmonics,
                    false,
                )
                .floquet(&orbit.element_coefficients, omega, &stab)?
                .multipliers
            }
        };
        let max_multiplier = multipliers.iter().map(|m| m.norm()).fold(0.0, f64::max);
        out.push(ShootingCheck {
            omega,
            branch: bi,
            hb_error: worst_difference(&comparisons),
            comparisons,
            hb_all_modes_error,
            first_harmonic_error,
            stable: max_multiplier <= 1.0 + stab.margin,
            max_multiplier,
            multipliers,
            hb_max_multiplier: fast.floquet(&x, omega, &stab)?.max_abs,
            orbit,
        });
        progress(out.len());
    }
    Ok(out)
}
