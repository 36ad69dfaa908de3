//! Stability of periodic solutions by Floquet multipliers: the monodromy matrix of the
//! modal-truncated system, linearised about the harmonic-balance orbit.
//!
//! With the retained elastic modes `η` (h of them; rigid-body modes decouple because every
//! nonlinear element is orthogonal to them) and `Bφ = [b_lᵀφ_j]` (N_e × h), a perturbation
//! obeys
//!
//! `δη̈ + C_m δη̇ + Λ δη = −Bφᵀ [k(t) Bφ δη + c(t) Bφ δη̇]`,
//!
//! where `k_l(t) = ∂f_l/∂q` and `c_l(t) = ∂f_l/∂q̇` along the orbit and `C_m`, `Λ` are the modal
//! damping and stiffness. The monodromy matrix `Z(T)` (2h × 2h, `T = 2π/Ω`) is integrated by a
//! Strang splitting: the linear modal part is propagated exactly (2 × 2 per mode, so stiff
//! modes cost nothing in stability of the scheme), and the rank-N_e coupling is applied as a
//! kick at each step's midpoint (implicit midpoint in the velocity for dampers). The scheme is
//! second-order; its error is reported by repeating the integration with half the step.
//!
//! On a symmetric orbit of a symmetric model (the vehicle with in-phase excitation), `Z(T)` is
//! block-diagonal over the invariant subsystems of the symmetry; [`FloquetProblem::with_symmetry`]
//! integrates and solves each block on its own, which is the same result at a fraction of the
//! cost.
//!
//! The multipliers are the eigenvalues of `Z(T)`. A point is stable when every multiplier has
//! `|μ| ≤ 1`; a real multiplier leaving through +1 marks a fold or a branch point, one through
//! −1 a period doubling, a complex pair a Neimark–Sacker bifurcation.

mod cut;
mod etd;
mod state;

use crate::harmonic::aft::{coefficient_count, derivative_coefficients};
use crate::model::load::Attachments;
use crate::model::nonlinear::NonlinearElement;
use crate::model::SymmetryBlock;
use crate::modes::modal::ModalBasis;
use faer::linalg::matmul::matmul;
use faer::reborrow::ReborrowMut;
use faer::{Accum, Mat, Par};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use state::StateBasis;
use std::f64::consts::PI;

fn default_min_steps() -> usize {
    64
}
fn default_step_phase() -> f64 {
    0.25
}
fn default_exponential_step_phase() -> f64 {
    1.0
}
fn default_margin() -> f64 {
    1e-6
}
fn default_cut_tolerance() -> f64 {
    1e-7
}
fn default_max_steps() -> usize {
    1 << 17
}
fn default_tolerance() -> f64 {
    1e-8
}
fn default_decided_tolerance() -> f64 {
    1e-7
}

/// Settings of the Floquet analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilitySettings {
    /// Fewest integration steps per period. Default 64.
    #[serde(default = "default_min_steps")]
    pub min_steps: usize,
    /// Largest phase advance `ω_j Δt` of the fastest retained mode per step (rad); with the
    /// harmonics it sets the steps per period. Default 0.25.
    #[serde(default = "default_step_phase")]
    pub max_step_phase: f64,
    /// The same for the exponential integrator ([`Integrator::Exponential`]), over the modes
    /// whose free multiplier stays above 1e-4 over the period. Its modal part is exact, and the
    /// phase only bounds the interpolation of the element forces that a lasting mode's own
    /// oscillation feeds back; the error estimate then doubles the steps where that is not
    /// enough. Default 1.0.
    #[serde(default = "default_exponential_step_phase")]
    pub exponential_step_phase: f64,
    /// `|μ| > 1 + margin` counts as unstable. Default 1e-6.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Largest estimated error of treating the fastest modes quasi-statically (see
    /// [`FloquetProblem::with_quasi_static_above`]). Default 1e-7, a tenth of the 1e-6 in |μ|
    /// that the multipliers are checked to against the full-model reference: the estimate (the
    /// dynamic part at the highest harmonic) bounds the error measured on the FE cantilever
    /// example by a factor 2–12 (tests/variational.rs).
    #[serde(default = "default_cut_tolerance")]
    pub cut_tolerance: f64,
    /// Most integration steps per period. A point that would need more is integrated with
    /// this many and labelled not confident ([`Floquet::capped`]). Default 131 072.
    #[serde(default = "default_max_steps")]
    pub max_steps: usize,
    /// Target of the time-discretisation error estimate of the largest |μ|: a point whose
    /// estimate is larger is integrated again with twice the steps, up to `max_steps`.
    /// Default 1e-8.
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// The same target at a point whose label the estimate already decides: the largest |μ|
    /// lies farther from the stability limit `1 + margin` than three times its error
    /// estimates (time discretisation and quasi-static cut). Such a point stops doubling the
    /// steps once its estimate is within this target. Default 1e-7, a tenth of the 1e-6 in
    /// |μ| that the multipliers are checked to against the full-model reference
    /// (tests/variational.rs); points near the unit circle, where folds and crossings are
    /// located, keep [`Self::tolerance`].
    #[serde(default = "default_decided_tolerance")]
    pub decided_tolerance: f64,
}

impl Default for StabilitySettings {
    fn default() -> Self {
        Self {
            min_steps: default_min_steps(),
            max_step_phase: default_step_phase(),
            exponential_step_phase: default_exponential_step_phase(),
            margin: default_margin(),
            cut_tolerance: default_cut_tolerance(),
            max_steps: default_max_steps(),
            tolerance: default_tolerance(),
            decided_tolerance: default_decided_tolerance(),
        }
    }
}

/// The Floquet multipliers of one periodic solution.
#[derive(Debug, Clone, PartialEq)]
pub struct Floquet {
    /// Every multiplier (2h of them), from the finer integration.
    pub multipliers: Vec<Complex64>,
    /// Largest |μ|.
    pub max_abs: f64,
    /// Estimated time-discretisation error of the largest |μ|. The multipliers come from the
    /// Richardson–Romberg extrapolation of the monodromy over N/4, N/2, N, … steps (both
    /// integrators are symmetric, so their error is a series in Δt²): the k-fold
    /// extrapolation is of order 2k + 2, k = 1..=3, and its error is estimated as
    /// `|Δ max|μ|| / (4^{k+1} − 1)` against the same extrapolation one level coarser. The
    /// deepest k whose estimate still decreases is reported (see `Romberg::best`).
    pub error: f64,
    /// Estimated error of the largest |μ| from the modes treated quasi-statically: the sum over
    /// those modes of `(HΩ/ω_j)²` times their share of the flexibility at the elements.
    pub truncation: f64,
    /// Steps per period of the finest integration (0 for a model without elements, whose
    /// multipliers are the closed-form `exp(λ_j T)`).
    pub steps: usize,
    /// True when the steps the point needs exceed [`StabilitySettings::max_steps`]: the
    /// multipliers were computed with fewer, and the label is not to be trusted.
    pub capped: bool,
    /// Real multipliers above 1 + margin.
    pub real_above_one: usize,
    /// Real multipliers below −1 − margin.
    pub real_below_minus_one: usize,
    /// Complex multipliers with |μ| > 1 + margin (counted singly, so pairs count 2).
    pub complex_outside: usize,
    /// True when the orbit is symmetric and the monodromy was split into the invariant
    /// subsystems of the model's symmetry ([`FloquetProblem::with_symmetry`]).
    pub by_symmetry: bool,
}

impl Floquet {
    /// True when no multiplier lies outside the unit circle by more than the margin.
    pub fn is_stable(&self) -> bool {
        self.real_above_one + self.real_below_minus_one + self.complex_outside == 0
    }

    /// True when the label is trustworthy: the largest |μ| lies farther from 1 than three times
    /// its error estimate.
    pub fn is_confident(&self) -> bool {
        !self.capped && (self.max_abs - 1.0).abs() > 3.0 * (self.error + self.truncation)
    }
}

/// What a change between two neighbouring points means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BifurcationKind {
    /// A real multiplier crossed +1: a fold (turning point) or a branch point.
    RealPlusOne,
    /// A real multiplier crossed −1: period doubling.
    PeriodDoubling,
    /// A complex pair crossed the unit circle: Neimark–Sacker.
    NeimarkSacker,
}

/// The Floquet problem of a model: its retained elastic modes and element projections.
#[derive(Debug, Clone)]
pub struct FloquetProblem {
    omega: Vec<f64>,
    damping: Vec<f64>,
    /// `Bφ`, N_e × h.
    bphi: Mat<f64>,
    bphi_t: Mat<f64>,
    /// `G = Bφ Bφᵀ` (N_e × N_e), for the damper kick.
    gram: Mat<f64>,
    /// Static residual flexibility of the truncated modes at the elements, `Bᵀ G_res B`
    /// (N_e × N_e), or `None` without residual correction.
    residual: Option<Mat<f64>>,
    elements: Vec<NonlinearElement>,
    harmonics: usize,
    /// The split into invariant subsystems on symmetric orbits, if the model has one.
    reduction: Option<SymmetryReduction>,
    /// The full modal damping `C_m` (h × h, 1/s) of the retained modes when it is not
    /// diagonal; then [`Self::coupled`] propagates the modes together.
    damping_matrix: Option<Mat<f64>>,
    /// The block-diagonal form of the coupled modal state matrix (module [`state`]).
    coupled: Option<StateBasis>,
    /// `Σ share_j / ω_j²` over the modes moved to the residual flexibility (s²): the
    /// truncation estimate at Ω is `(HΩ)²` times this.
    cut_weight: f64,
    /// How the monodromy is integrated.
    integrator: Integrator,
}

/// The time integration of the monodromy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// At each point the one that needs fewer steps ([`FloquetProblem::steps`]): the
    /// exponential rule when it needs at most half the splitting's steps (one of its steps
    /// costs up to twice as much), the splitting otherwise. The default.
    Auto,
    /// The exponential trapezoidal rule (module `etd`): the linear modal part exact, the
    /// element forces linear over each step. Its error does not grow with `ω_j Δt` for the
    /// modes that follow the orbit's harmonics, so the steps resolve the harmonics and the
    /// modes whose multipliers matter, not the fastest mode.
    Exponential,
    /// The Strang splitting: exact modal propagation with the element stiffness as a kick at
    /// each step's midpoint (error growing with `ω_j Δt` of the coupled modes).
    Splitting,
}

/// The linearised element laws along one period, at the midpoint of each step.
#[derive(Clone)]
struct OrbitLaws {
    /// Rows (and columns) of each stiffness matrix: N_e, or d_g in a projected part.
    dim: usize,
    /// `k̃_n = k_n (I + G_res k_n)⁻¹` (dim × dim, column-major) at step n, one after the
    /// other; `diag(k_n)` without residual correction.
    stiffness: Vec<f64>,
    /// `c_l = ∂f_l/∂q̇` at step n, element l: `damping[n·N_e + l]`.
    damping: Vec<f64>,
    has_damper: bool,
}

/// The derivatives of the element laws along one period, at the midpoint of each step.
struct ElementRates {
    /// `k_l = ∂f_l/∂q` at step n, element l: `stiffness[n·N_e + l]`.
    stiffness: Vec<f64>,
    /// `c_l = ∂f_l/∂q̇`, the same layout.
    damping: Vec<f64>,
    has_damper: bool,
}

/// Size below which a mode's component in a symmetry block counts as zero, relative to the
/// largest mode's element coordinates.
const BLOCK_TOLERANCE: f64 = 1e-5;
/// Relative size of the cross-subsystem coupling along an orbit below which the orbit counts
/// as symmetric. Computed symmetric branches are symmetric only to the accuracy of the modal
/// basis, whose nearly degenerate symmetric/antisymmetric pairs the eigensolver separates to
/// about 1e-4: the paper vehicle's symmetric branch departs from symmetry by up to 4e-6 of its
/// scale beside its branch points. Neglecting a coupling this small moves the multipliers by
/// less than 3e-9 there (test `symmetry_split_multipliers_equal_the_whole_monodromy`), far
/// below the integration error; a symmetry-breaking branch is asymmetric at O(1) except at its
/// own branch point.
const ORBIT_TOLERANCE: f64 = 1e-5;
/// Free multiplier `|e^{λT}|` above which the exponential rule resolves a mode's own
/// oscillation ([`FloquetProblem::steps`]).
const LASTING: f64 = 1e-4;

/// The monodromy of a symmetric orbit of a symmetric model, split into invariant subsystems.
///
/// Let the symmetry blocks `S_b` (orthonormal, N_e × d_b, mutually orthogonal and spanning the
/// element space) be invariant under the linearised element laws on a symmetric orbit. A mode
/// whose element coordinates `Bφ e_j` lie in a union of blocks `A` couples through the
/// kick `Bφᵀ k̃ Bφ` only to modes whose coordinates lie in `A`, because `k̃` maps `span S_A`
/// to itself and the other blocks are orthogonal to it. Grouping the blocks that share a mode
/// (union–find) makes the monodromy block-diagonal over the groups, each group integrated on
/// its own modes; modes with `Bφ e_j = 0` keep their linear multipliers `exp(λ_j T)`. The
/// split is used only where it holds: at each step the coupling `Qᵀ k̃ Q` between different
/// groups (Q the block bases) must vanish to a relative [`ORBIT_TOLERANCE`], so a
/// symmetry-breaking orbit gets the whole monodromy.
#[derive(Debug, Clone)]
struct SymmetryReduction {
    /// Each group that has modes.
    parts: Vec<Part>,
    /// True when the parts work in block coordinates (no dampers).
    projected: bool,
    /// `(ω_j, c_j)` of the modes that no element touches.
    uncoupled: Vec<(f64, f64)>,
    /// The block bases of every group side by side (N_e × N_e, orthogonal).
    basis: Mat<f64>,
    /// The group of each column of `basis`.
    column_group: Vec<usize>,
}

/// One invariant subsystem.
#[derive(Debug, Clone)]
struct Part {
    /// The Floquet problem on the group's modes; its `bphi` is in the group's block
    /// coordinates when the reduction is projected.
    problem: FloquetProblem,
    /// The columns of the reduction's basis that belong to the group.
    columns: Vec<usize>,
    /// `Q_gᵀ G_res Q_g`, the residual flexibility in the group's block coordinates (column-
    /// major), when the reduction is projected and has a residual.
    residual: Option<Vec<f64>>,
}

impl OrbitLaws {
    fn steps(&self) -> usize {
        self.stiffness.len() / (self.dim * self.dim).max(1)
    }

    /// `k̃_n`.
    fn stiffness_at(&self, n: usize) -> faer::MatRef<'_, f64> {
        let d2 = self.dim * self.dim;
        faer::MatRef::from_column_major_slice(
            &self.stiffness[n * d2..(n + 1) * d2],
            self.dim,
            self.dim,
        )
    }
}

impl SymmetryReduction {
    fn new(fp: &FloquetProblem, blocks: &[SymmetryBlock]) -> Option<Self> {
        let ne = fp.bphi.nrows();
        let nb = blocks.len();
        if nb < 2
            || blocks.iter().any(|b| b.basis.nrows() != ne)
            || blocks.iter().map(|b| b.basis.ncols()).sum::<usize>() != ne
        {
            return None;
        }
        let basis = Mat::from_fn(ne, ne, |r, c| {
            let (mut b, mut c) = (0, c);
            while c >= blocks[b].basis.ncols() {
                c -= blocks[b].basis.ncols();
                b += 1;
            }
            blocks[b].basis[(r, c)]
        });
        let block_of_column: Vec<usize> = blocks
            .iter()
            .enumerate()
            .flat_map(|(b, bl)| std::iter::repeat_n(b, bl.basis.ncols()))
            .collect();
        // The blocks must be orthonormal and mutually orthogonal.
        let qtq = basis.transpose() * &basis;
        for i in 0..ne {
            for j in 0..ne {
                let target = if i == j { 1.0 } else { 0.0 };
                if (qtq[(i, j)] - target).abs() > 1e-10 {
                    return None;
                }
            }
        }
        // Each mode's components in the blocks, after symmetry-adapting the clusters of
        // degenerate modes.
        let mut omega = fp.omega.clone();
        let mut damping = fp.damping.clone();
        let mut bphi = fp.bphi.clone();
        let mut coords = basis.transpose() * &bphi; // N_e × h
        adapt_clusters(
            &mut omega,
            &mut damping,
            &mut bphi,
            &mut coords,
            &block_of_column,
            nb,
        );
        let norms: Vec<f64> = (0..fp.modes())
            .map(|j| (0..ne).map(|r| coords[(r, j)].powi(2)).sum::<f64>().sqrt())
            .collect();
        let largest = norms.iter().fold(0.0f64, |a, &b| a.max(b));
        let mut parent: Vec<usize> = (0..nb).collect();
        fn root(p: &mut [usize], mut i: usize) -> usize {
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        let mut touched_of_mode: Vec<Option<usize>> = Vec::with_capacity(fp.modes());
        for (j, &total) in norms.iter().enumerate() {
            if total <= BLOCK_TOLERANCE * largest {
                touched_of_mode.push(None);
                continue;
            }
            let touched = blocks_touched(coords.col(j), &block_of_column, nb, largest);
            for w in touched.windows(2) {
                let (a, b) = (root(&mut parent, w[0]), root(&mut parent, w[1]));
                parent[a] = b;
            }
            touched_of_mode.push(touched.first().copied());
        }
        // The residual flexibility in block coordinates, `Qᵀ G_res Q`; it must not couple
        // blocks of different groups either.
        let residual_q = fp.residual.as_ref().map(|g| basis.transpose() * g * &basis);
        if let Some(w) = &residual_q {
            let gmax = (0..ne * ne).fold(0.0f64, |a, i| a.max(w[(i / ne, i % ne)].abs()));
            for r in 0..ne {
                for c in 0..ne {
                    let (a, b) = (block_of_column[r], block_of_column[c]);
                    if a != b && w[(r, c)].abs() > BLOCK_TOLERANCE * gmax {
                        let (a, b) = (root(&mut parent, a), root(&mut parent, b));
                        parent[a] = b;
                    }
                }
            }
        }
        let roots: Vec<usize> = (0..nb).map(|b| root(&mut parent, b)).collect();
        let mut groups: Vec<usize> = roots.clone();
        groups.sort_unstable();
        groups.dedup();
        if groups.len() < 2 {
            return None;
        }
        let group_index = |b: usize| groups.iter().position(|&g| g == roots[b]).expect("root");
        let mut parts = Vec::new();
        let mut uncoupled = Vec::new();
        let projected = !fp.elements.iter().any(|e| e.kind.depends_on_velocity());
        for g in 0..groups.len() {
            let modes: Vec<usize> = touched_of_mode
                .iter()
                .enumerate()
                .filter(|(_, t)| t.is_some_and(|b| group_index(b) == g))
                .map(|(j, _)| j)
                .collect();
            if modes.is_empty() {
                continue;
            }
            // Without dampers each part lives in its own block coordinates (d_g of them):
            // `Q_gᵀ Bφ` and `Q_gᵀ k̃ Q_g`. Dampers keep the element coordinates, where their
            // rates are diagonal.
            let columns: Vec<usize> = (0..ne)
                .filter(|&c| group_index(block_of_column[c]) == g)
                .collect();
            let sub = if projected {
                Mat::from_fn(columns.len(), modes.len(), |r, j| {
                    coords[(columns[r], modes[j])]
                })
            } else {
                Mat::from_fn(ne, modes.len(), |l, j| bphi[(l, modes[j])])
            };
            parts.push(Part {
                problem: FloquetProblem {
                    omega: modes.iter().map(|&j| omega[j]).collect(),
                    damping: modes.iter().map(|&j| damping[j]).collect(),
                    bphi_t: sub.transpose().to_owned(),
                    gram: &sub * sub.transpose(),
                    bphi: sub,
                    residual: fp.residual.clone(),
                    elements: fp.elements.clone(),
                    harmonics: fp.harmonics,
                    reduction: None,
                    damping_matrix: None,
                    coupled: None,
                    cut_weight: fp.cut_weight,
                    integrator: fp.integrator,
                },
                residual: residual_q.as_ref().filter(|_| projected).map(|gq| {
                    let mut v = Vec::with_capacity(columns.len() * columns.len());
                    for &j in &columns {
                        v.extend(columns.iter().map(|&i| gq[(i, j)]));
                    }
                    v
                }),
                columns,
            });
        }
        for (j, t) in touched_of_mode.iter().enumerate() {
            if t.is_none() {
                uncoupled.push((omega[j], damping[j]));
            }
        }
        Some(Self {
            parts,
            projected,
            uncoupled,
            column_group: block_of_column.iter().map(|&b| group_index(b)).collect(),
            basis,
        })
    }

    /// The laws of each part along the orbit, or `None` when the orbit couples different
    /// groups (it is not symmetric): at every step, `W = Qᵀ diag(k) Q` (and `Qᵀ diag(c) Q`
    /// for dampers) must vanish between groups to a relative [`ORBIT_TOLERANCE`]. In a
    /// projected part, `k̃_g = K_g (I + G_g K_g)⁻¹` with `K_g`, `G_g` the group's blocks of `W`
    /// and of the residual flexibility (both block-diagonal, so this is the group's block of
    /// the whole `k̃`); otherwise every part takes the whole `k̃` of `whole`.
    fn split(&self, rates: &ElementRates, whole: &FloquetProblem) -> Option<Vec<OrbitLaws>> {
        let ne = self.basis.nrows();
        let steps = rates.stiffness.len() / ne;
        let q: Vec<f64> = (0..ne * ne).map(|i| self.basis[(i % ne, i / ne)]).collect();
        // w = Qᵀ diag(d) Q (column-major), and whether it keeps the groups apart.
        let transformed = |d: &[f64], w: &mut [f64]| -> bool {
            for c in 0..ne {
                let qc = &q[c * ne..(c + 1) * ne];
                for r in 0..ne {
                    let qr = &q[r * ne..(r + 1) * ne];
                    w[c * ne + r] = (0..ne).map(|l| qr[l] * d[l] * qc[l]).sum();
                }
            }
            let scale = w.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            (0..ne).all(|c| {
                (0..ne).all(|r| {
                    self.column_group[r] == self.column_group[c]
                        || w[c * ne + r].abs() <= ORBIT_TOLERANCE * scale
                })
            })
        };
        let mut w = vec![0.0; ne * ne];
        if rates.has_damper && !rates.damping.chunks(ne).all(|c| transformed(c, &mut w)) {
            return None;
        }
        let mut out: Vec<OrbitLaws> = Vec::with_capacity(self.parts.len());
        if !self.projected {
            for k in rates.stiffness.chunks(ne) {
                if !transformed(k, &mut w) {
                    return None;
                }
            }
            let laws = whole.kick_laws(rates);
            out.extend(self.parts.iter().map(|_| laws.clone()));
            return Some(out);
        }
        for part in &self.parts {
            let d = part.columns.len();
            out.push(OrbitLaws {
                dim: d,
                stiffness: Vec::with_capacity(steps * d * d),
                damping: Vec::new(),
                has_damper: false,
            });
        }
        let mut a = vec![0.0; ne * ne];
        let mut inv = vec![0.0; ne * ne];
        for k in rates.stiffness.chunks(ne) {
            if !transformed(k, &mut w) {
                return None;
            }
            for (part, o) in self.parts.iter().zip(out.iter_mut()) {
                let c = &part.columns;
                let d = c.len();
                let kg = |i: usize, j: usize| w[c[j] * ne + c[i]];
                let start = o.stiffness.len();
                match &part.residual {
                    Some(g) => {
                        // A = I + G_g K_g; k̃_g = K_g A⁻¹.
                        for j in 0..d {
                            for i in 0..d {
                                a[j * d + i] = f64::from(i == j)
                                    + (0..d).map(|m| g[m * d + i] * kg(m, j)).sum::<f64>();
                            }
                        }
                        if !crate::linalg::invert_in_place(&mut a[..d * d], d, &mut inv[..d * d]) {
                            inv[..d * d].fill(f64::NAN);
                        }
                        for j in 0..d {
                            for i in 0..d {
                                o.stiffness
                                    .push((0..d).map(|m| kg(i, m) * inv[j * d + m]).sum());
                            }
                        }
                    }
                    None => {
                        for j in 0..d {
                            for i in 0..d {
                                o.stiffness.push(kg(i, j));
                            }
                        }
                    }
                }
                debug_assert_eq!(o.stiffness.len(), start + d * d);
            }
        }
        Some(out)
    }
}

impl FloquetProblem {
    /// The Floquet problem on the retained elastic modes of `modes`. With
    /// `residual_correction`, the static flexibility of the truncated modes acts at the
    /// elements as in the condensed harmonic balance: the element perturbation is
    /// `δq = (I + G_res k(t))⁻¹ Bφ δη`, so that the stability model and the harmonic-balance
    /// model are the same system (and a fold of the branch is a multiplier at +1). Dampers see
    /// the modal part of δq̇ only.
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
        let residual = (residual_correction && modes.retained < modes.dofs()).then(|| {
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
        };
        fp.build_coupled();
        fp
    }

    /// Builds [`Self::coupled`] from the modal damping matrix, when there is one.
    fn build_coupled(&mut self) {
        self.coupled = self
            .damping_matrix
            .as_ref()
            .and_then(|c| StateBasis::new(&self.omega, c, &self.bphi));
    }

    /// The same problem, split into invariant subsystems on symmetric orbits by the model's
    /// symmetry blocks (the convention of [`crate::analysis::branching`]). Where the modes or the
    /// residual flexibility do not respect the blocks, the groups merge; when a single group
    /// remains, nothing changes.
    pub fn with_symmetry(mut self, blocks: &[SymmetryBlock]) -> Self {
        // Coupled modal damping need not respect the blocks; such a model is not split.
        if self.damping_matrix.is_none() {
            self.reduction = SymmetryReduction::new(&self, blocks);
        }
        self
    }

    /// The state sizes (2 × modes) of the invariant subsystems, with the count of uncoupled
    /// modes, when the problem is split by symmetry.
    pub fn subsystems(&self) -> Option<(Vec<usize>, usize)> {
        self.reduction.as_ref().map(|r| {
            (
                r.parts.iter().map(|p| 2 * p.problem.modes()).collect(),
                r.uncoupled.len(),
            )
        })
    }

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
    fn scheme(&self, omega: f64, s: &StabilitySettings) -> Integrator {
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
    fn steps_with(&self, omega: f64, s: &StabilitySettings, scheme: Integrator) -> usize {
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
    fn element_rates(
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
                let (_, kl, cl) = self.elements[l].kind.evaluate(q, qd);
                rates.stiffness.push(kl);
                rates.damping.push(cl);
            }
        }
        rates
    }

    /// The kicks `k̃_n = k_n (I + G_res k_n)⁻¹` (the element stiffness seen through the
    /// residual flexibility of the truncated modes) along the rates, for the whole problem.
    fn kick_laws(&self, rates: &ElementRates) -> OrbitLaws {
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
                if !crate::linalg::invert_in_place(&mut work, ne, &mut kt) {
                    kt.fill(f64::NAN);
                }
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
        laws
    }

    /// The monodromy matrix `Z(T)` for the orbit whose element coefficients are `unknowns`
    /// (element-major, crate ordering) at `omega`, with `steps` steps.
    /// The integrator is the one [`Self::steps`] chooses with the default settings.
    pub fn monodromy(&self, unknowns: &[f64], omega: f64, steps: usize) -> Mat<f64> {
        let scheme = self.scheme(omega, &StabilitySettings::default());
        self.monodromy_along(
            &self.kick_laws(&self.element_rates(unknowns, omega, steps, scheme)),
            omega,
            scheme,
        )
    }

    /// The monodromy matrix along precomputed element laws (one entry per step).
    fn monodromy_along(&self, laws: &OrbitLaws, omega: f64, scheme: Integrator) -> Mat<f64> {
        if scheme == Integrator::Exponential {
            return self.monodromy_exponential(laws, omega);
        }
        let h = self.modes();
        // Element coordinates, or block coordinates in a projected part.
        let ne = self.bphi.nrows();
        let steps = laws.steps();
        let dt = 2.0 * PI / omega / steps as f64;
        // Exact propagators of each mode on (η, η̇) (of each block of D with coupled
        // damping); between two kicks the half steps combine into one full step.
        let half = self.propagators(0.5 * dt);
        let full = self.propagators(dt);
        let mut z = Mat::<f64>::identity(2 * h, 2 * h);
        let mut bz = Mat::<f64>::zeros(ne, 2 * h);
        let mut p = Mat::<f64>::zeros(ne, 2 * h);
        let mut pv = Mat::<f64>::zeros(ne, 2 * h);
        let coupled = self.coupled.as_ref();
        for n in 0..steps {
            apply_propagators(&mut z, if n == 0 { &half } else { &full }, h);
            // Stiffness kick: η̇ −= Δt Bφᵀ k̃ Bφ η.
            match coupled {
                Some(c) => gemm(bz.as_mut(), Accum::Replace, c.wx.as_ref(), z.as_ref(), 1.0),
                None => gemm(
                    bz.as_mut(),
                    Accum::Replace,
                    self.bphi.as_ref(),
                    z.subrows(0, h),
                    1.0,
                ),
            }
            gemm(
                p.as_mut(),
                Accum::Replace,
                laws.stiffness_at(n),
                bz.as_ref(),
                -dt,
            );
            if laws.has_damper {
                let cc = &laws.damping[n * ne..(n + 1) * ne];
                // Implicit midpoint in the velocity: (I + Δt/2 W) η̇⁺ = (I − Δt/2 W) η̇ + kick,
                // W = Bφᵀ c Bφ, solved by the Woodbury form on the N_e × N_e system.
                match coupled {
                    Some(c) => gemm(pv.as_mut(), Accum::Replace, c.wv.as_ref(), z.as_ref(), 1.0),
                    None => gemm(
                        pv.as_mut(),
                        Accum::Replace,
                        self.bphi.as_ref(),
                        z.subrows(h, h),
                        1.0,
                    ),
                }
                damper_kick(&self.gram, cc, dt, &pv, &mut p);
            }
            // η̇ += Bφᵀ p, or w += E p in the coupled coordinates.
            match coupled {
                Some(c) => gemm(z.as_mut(), Accum::Add, c.e.as_ref(), p.as_ref(), 1.0),
                None => gemm(
                    z.subrows_mut(h, h),
                    Accum::Add,
                    self.bphi_t.as_ref(),
                    p.as_ref(),
                    1.0,
                ),
            }
        }
        apply_propagators(&mut z, &half, h);
        z
    }

    /// The monodromy by the exponential trapezoidal rule (module `etd`) along laws at the
    /// step nodes.
    fn monodromy_exponential(&self, laws: &OrbitLaws, omega: f64) -> Mat<f64> {
        let h = self.modes();
        let d = self.bphi.nrows();
        let dt = 2.0 * PI / omega / laws.steps() as f64;
        let (gen, e, wx, wv) = match &self.coupled {
            Some(c) => (
                c.pairs
                    .iter()
                    .map(|p| match *p {
                        state::Pair::Complex { re, im } => [re, im, -im, re],
                        state::Pair::Real(a, b) => [a, 0.0, 0.0, b],
                    })
                    .collect::<Vec<_>>(),
                c.e.clone(),
                c.wx.clone(),
                c.wv.clone(),
            ),
            None => (
                self.omega
                    .iter()
                    .zip(&self.damping)
                    .map(|(&w, &c)| [0.0, 1.0, -w * w, -c])
                    .collect(),
                Mat::from_fn(
                    2 * h,
                    d,
                    |r, l| {
                        if r < h {
                            0.0
                        } else {
                            self.bphi[(l, r - h)]
                        }
                    },
                ),
                Mat::from_fn(d, 2 * h, |l, c| if c < h { self.bphi[(l, c)] } else { 0.0 }),
                Mat::from_fn(
                    d,
                    2 * h,
                    |l, c| {
                        if c < h {
                            0.0
                        } else {
                            self.bphi[(l, c - h)]
                        }
                    },
                ),
            ),
        };
        let step = etd::Step::new(&gen, &e, &wx, &wv, dt);
        etd::monodromy(&step, &wx, &wv, laws)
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
    fn propagators(&self, tau: f64) -> Propagators {
        match &self.coupled {
            Some(c) => Propagators::from_blocks(c.pairs.iter().map(|p| p.propagator(tau))),
            None => Propagators::new(&self.omega, &self.damping, tau),
        }
    }

    /// The monodromy of the orbit at `steps` steps: the whole matrix, or, when the orbit is
    /// symmetric and the model has been split by [`Self::with_symmetry`], one matrix per
    /// invariant subsystem (then `true`).
    fn monodromy_at(
        &self,
        unknowns: &[f64],
        omega: f64,
        steps: usize,
        scheme: Integrator,
    ) -> (Monodromy, bool) {
        let rates = self.element_rates(unknowns, omega, steps, scheme);
        match self
            .reduction
            .as_ref()
            .and_then(|r| Some((r, r.split(&rates, self)?)))
        {
            Some((r, part_laws)) => (
                r.parts
                    .iter()
                    .zip(&part_laws)
                    .map(|(part, laws)| part.problem.monodromy_along(laws, omega, scheme))
                    .collect(),
                true,
            ),
            None => (
                vec![self.monodromy_along(&self.kick_laws(&rates), omega, scheme)],
                false,
            ),
        }
    }

    /// The whole monodromy at `steps` steps, never split.
    fn monodromy_whole(
        &self,
        unknowns: &[f64],
        omega: f64,
        steps: usize,
        scheme: Integrator,
    ) -> Monodromy {
        let laws = self.kick_laws(&self.element_rates(unknowns, omega, steps, scheme));
        vec![self.monodromy_along(&laws, omega, scheme)]
    }

    /// The multipliers of a monodromy from [`Self::monodromy_at`]: with the split, those of each
    /// subsystem and the uncoupled modes' `exp(λT)` in closed form.
    fn eigen_of(&self, z: &Monodromy, split: bool, omega: f64) -> Vec<Complex64> {
        match (split, self.reduction.as_ref()) {
            (true, Some(r)) => {
                let mut out = Vec::with_capacity(2 * self.modes());
                for (part, m) in r.parts.iter().zip(z) {
                    out.extend(part.problem.multipliers(m));
                }
                let period = 2.0 * PI / omega;
                for &(w, c) in &r.uncoupled {
                    out.extend(free_multipliers(w, c, period));
                }
                out
            }
            _ => self.multipliers(&z[0]),
        }
    }

    /// The Floquet multipliers at an orbit (see [`Floquet`] for the extrapolation and the
    /// error estimates). Needs `N`, `N/2` and `N/4` steps, `N` from [`Self::steps`] capped at
    /// [`StabilitySettings::max_steps`].
    pub fn floquet(&self, unknowns: &[f64], omega: f64, s: &StabilitySettings) -> Floquet {
        let lim = 1.0 + s.margin;
        let truncation = (self.harmonics as f64 * omega).powi(2) * self.cut_weight;
        let (multipliers, error, steps, capped, split) = if self.elements.is_empty() {
            // No element: the monodromy is exp(A T), in closed form.
            let z = self.linear_monodromy(2.0 * PI / omega);
            (self.multipliers(&z), 0.0, 0, false, false)
        } else {
            let scheme = self.scheme(omega, s);
            let need = self.steps_with(omega, s, scheme);
            let cap = s.max_steps.max(4) / 4 * 4;
            let mut n = need.min(cap);
            let (z4, s4) = self.monodromy_at(unknowns, omega, n / 4, scheme);
            let (z2, s2) = self.monodromy_at(unknowns, omega, n / 2, scheme);
            let (z1, s1) = self.monodromy_at(unknowns, omega, n, scheme);
            let consistent = s4 == s1 && s2 == s1;
            let mut split = consistent && s1;
            let whole = |m: usize| self.monodromy_whole(unknowns, omega, m, scheme);
            // When the symmetry test differs between the resolutions (an orbit at the edge of
            // its tolerance), every resolution takes the whole monodromy.
            let mut table = if consistent {
                Romberg::new(vec![z4, z2, z1])
            } else {
                Romberg::new(vec![whole(n / 4), whole(n / 2), whole(n)])
            };
            let mut best = table.best(s.tolerance, |z| self.eigen_of(z, split, omega));
            while !settled(&best, truncation, s) && 2 * n <= cap {
                n *= 2;
                let (z, sp) = self.monodromy_at(unknowns, omega, n, scheme);
                if sp != split {
                    split = false;
                    let levels = (0..=table.levels().min(2))
                        .rev()
                        .map(|i| whole(n >> i))
                        .collect();
                    table = Romberg::new(levels);
                } else {
                    table.push(z);
                }
                best = table.best(s.tolerance, |z| self.eigen_of(z, split, omega));
            }
            let Estimate {
                multipliers: fine,
                error,
                ..
            } = best;
            let capped = need > cap;
            (fine, error, n, capped, split)
        };
        let max_abs = max_modulus(&multipliers);
        // A multiplier that is not finite (a vanishing Ω, an overflowing state) leaves the
        // label untrustworthy, whatever the extrapolations agreed on.
        let finite = multipliers
            .iter()
            .all(|m| m.re.is_finite() && m.im.is_finite());
        let error = if finite { error } else { f64::INFINITY };
        let real = |m: &Complex64| m.im == 0.0;
        Floquet {
            real_above_one: multipliers.iter().filter(|m| real(m) && m.re > lim).count(),
            real_below_minus_one: multipliers
                .iter()
                .filter(|m| real(m) && m.re < -lim)
                .count(),
            complex_outside: multipliers
                .iter()
                .filter(|m| !real(m) && m.norm() > lim)
                .count(),
            multipliers,
            max_abs,
            error: if capped { f64::INFINITY } else { error },
            truncation,
            steps,
            capped,
            by_symmetry: split,
        }
    }

    /// The monodromy of the linear modal part alone over `period`, `exp(A T)`.
    fn linear_monodromy(&self, period: f64) -> Mat<f64> {
        let h = self.modes();
        let mut z = Mat::<f64>::identity(2 * h, 2 * h);
        apply_propagators(&mut z, &self.propagators(period), h);
        z
    }
}

/// True when an estimate needs no more steps: its error is within
/// [`StabilitySettings::tolerance`], or within [`StabilitySettings::decided_tolerance`] while
/// the largest |μ| lies farther from `1 + margin` than three times the error estimates
/// (`truncation` the quasi-static cut's), so that no error within the estimates changes the label.
fn settled(e: &Estimate, truncation: f64, s: &StabilitySettings) -> bool {
    if e.error <= s.tolerance {
        return true;
    }
    let distance = (max_modulus(&e.multipliers) - (1.0 + s.margin)).abs();
    e.error <= s.decided_tolerance && distance > 3.0 * (e.error + truncation)
}

/// Deepest extrapolation of [`Romberg`]: eighth order from a second-order scheme.
const MAX_EXTRAPOLATIONS: usize = 3;

/// The Richardson–Romberg table of the monodromy over step counts that double from one level
/// to the next. Both integrators are symmetric, so their error is a series in even powers of
/// Δt, `Z_N = Z + c₁Δt² + c₂Δt⁴ + …`, and the k-fold extrapolation
///
/// `T_{i,k} = T_{i,k−1} + (T_{i,k−1} − T_{i−1,k−1}) / (4^k − 1)`, `T_{i,0} = Z_{N_i}`,
///
/// is of order 2k + 2. Its error is estimated from the same extrapolation one level coarser,
/// which has 4^{k+1} times its error: `|max|μ|(T_{i,k}) − max|μ|(T_{i−1,k})| / (4^{k+1} − 1)`.
struct Romberg {
    /// `T_{i,k}`, k = 0..=min(i, [`MAX_EXTRAPOLATIONS`]), at the finest level i.
    row: Vec<Monodromy>,
    /// The same one level coarser.
    prev: Vec<Monodromy>,
    /// Largest |μ| of `row[k]`, once computed.
    row_max: Vec<Option<f64>>,
    /// Largest |μ| of `prev[k]`, once computed.
    prev_max: Vec<Option<f64>>,
    levels: usize,
}

/// The multipliers of one extrapolation in a [`Romberg`] table with their error estimate.
struct Estimate {
    multipliers: Vec<Complex64>,
    /// Estimated error of the largest |μ| (NaN when no estimate exists).
    error: f64,
}

impl Romberg {
    /// The table of the monodromies at successive doublings of the steps, coarsest first.
    fn new(levels: Vec<Monodromy>) -> Self {
        let mut t = Self {
            row: Vec::new(),
            prev: Vec::new(),
            row_max: Vec::new(),
            prev_max: Vec::new(),
            levels: 0,
        };
        for z in levels {
            t.push(z);
        }
        t
    }

    fn levels(&self) -> usize {
        self.levels
    }

    /// Adds the monodromy at twice the steps of the finest level so far.
    fn push(&mut self, z: Monodromy) {
        let depth = self.levels.min(MAX_EXTRAPOLATIONS);
        let mut row = Vec::with_capacity(depth + 1);
        row.push(z);
        for k in 1..=depth {
            let next = extrapolate(&row[k - 1], &self.row[k - 1], 4f64.powi(k as i32));
            row.push(next);
        }
        self.prev = std::mem::replace(&mut self.row, row);
        self.prev_max = std::mem::replace(&mut self.row_max, vec![None; depth + 1]);
        self.levels += 1;
    }

    /// The extrapolation to report: the deepest k (from 1) along which the error estimates
    /// decrease, stopping at the first whose estimate is within `target`. The estimate of a
    /// deeper extrapolation is trusted only while it is smaller than the shallower one's (an
    /// extrapolation beyond the asymptotic range of the error series makes it larger).
    fn best(&mut self, target: f64, mut eig: impl FnMut(&Monodromy) -> Vec<Complex64>) -> Estimate {
        let deepest = self.row.len().min(self.prev.len()) - 1;
        let mut best: Option<Estimate> = None;
        for k in 1..=deepest {
            let fine = eig(&self.row[k]);
            let fine_max = max_modulus(&fine);
            self.row_max[k] = Some(fine_max);
            let coarse_max = match self.prev_max[k] {
                Some(m) => m,
                None => {
                    let m = max_modulus(&eig(&self.prev[k]));
                    self.prev_max[k] = Some(m);
                    m
                }
            };
            let error = (fine_max - coarse_max).abs() / (4f64.powi(k as i32 + 1) - 1.0);
            if let Some(b) = &best {
                // A larger estimate, or one that is not a number, stops the climb.
                if error.is_nan() || error > b.error {
                    break;
                }
            }
            best = Some(Estimate {
                multipliers: fine,
                error,
            });
            if error <= target {
                break;
            }
        }
        best.unwrap_or_else(|| Estimate {
            multipliers: eig(&self.row[0]),
            error: f64::NAN,
        })
    }
}

/// `(r Z_fine − Z_coarse) / (r − 1)` for each matrix of the pair (one Richardson step that
/// removes the error term growing as `r` per doubling); the parts of a split monodromy are
/// extrapolated part by part.
fn extrapolate(fine: &Monodromy, coarse: &Monodromy, r: f64) -> Monodromy {
    fine.iter()
        .zip(coarse)
        .map(|(f, c)| {
            let mut out = f.clone();
            for j in 0..out.ncols() {
                for i in 0..out.nrows() {
                    out[(i, j)] = (r * f[(i, j)] - c[(i, j)]) / (r - 1.0);
                }
            }
            out
        })
        .collect()
}

/// The largest |μ|.
fn max_modulus(v: &[Complex64]) -> f64 {
    v.iter().map(|m| m.norm()).fold(0.0, f64::max)
}

/// A monodromy: the whole matrix, or one matrix per invariant subsystem.
type Monodromy = Vec<Mat<f64>>;

/// The kinds of bifurcation between two neighbouring points, from their multiplier counts,
/// with how many multipliers crossed.
pub fn bifurcation_between(a: &Floquet, b: &Floquet) -> Vec<(BifurcationKind, usize)> {
    let mut out = Vec::new();
    let d = |x: usize, y: usize| x.abs_diff(y);
    if a.real_above_one != b.real_above_one {
        out.push((
            BifurcationKind::RealPlusOne,
            d(a.real_above_one, b.real_above_one),
        ));
    }
    if a.real_below_minus_one != b.real_below_minus_one {
        out.push((
            BifurcationKind::PeriodDoubling,
            d(a.real_below_minus_one, b.real_below_minus_one),
        ));
    }
    if a.complex_outside != b.complex_outside {
        out.push((
            BifurcationKind::NeimarkSacker,
            d(a.complex_outside, b.complex_outside),
        ));
    }
    out
}

/// Where between two points a multiplier reaches the unit circle: the fraction `f ∈ [0, 1]`
/// of the way from `a` to `b`, by linear interpolation of the multiplier closest to the
/// crossing (+1, −1, or |μ| = 1 for a complex pair).
#[expect(
    clippy::float_cmp,
    reason = "equal test-function values (including both exactly zero) give no crossing to interpolate"
)]
pub fn crossing_fraction(a: &Floquet, b: &Floquet, kind: BifurcationKind) -> f64 {
    let key = |f: &Floquet| -> f64 {
        let it = f.multipliers.iter();
        match kind {
            BifurcationKind::RealPlusOne => it
                .filter(|m| m.im == 0.0)
                .map(|m| m.re - 1.0)
                .min_by(|x, y| x.abs().total_cmp(&y.abs())),
            BifurcationKind::PeriodDoubling => it
                .filter(|m| m.im == 0.0)
                .map(|m| -m.re - 1.0)
                .min_by(|x, y| x.abs().total_cmp(&y.abs())),
            BifurcationKind::NeimarkSacker => it
                .filter(|m| m.im != 0.0)
                .map(|m| m.norm() - 1.0)
                .min_by(|x, y| x.abs().total_cmp(&y.abs())),
        }
        .unwrap_or(0.0)
    };
    let (ga, gb) = (key(a), key(b));
    if ga == gb || ga * gb > 0.0 {
        0.5
    } else {
        (ga / (ga - gb)).clamp(0.0, 1.0)
    }
}

impl FloquetProblem {
    /// Eigenvalues of a monodromy matrix, after the similarity `(η, η̇) → (η, η̇/ω_j)` that
    /// brings both halves of the state to one scale. A QR iteration that does not converge
    /// yields NaN multipliers, which count as neither stable nor unstable.
    fn multipliers(&self, z: &Mat<f64>) -> Vec<Complex64> {
        let h = self.modes();
        let mut m = z.clone();
        // The coupled coordinates are already balanced (unit eigenvector columns).
        for j in (0..h).filter(|_| self.coupled.is_none()) {
            let w = self.omega[j];
            for c in 0..2 * h {
                m[(h + j, c)] /= w;
            }
            for r in 0..2 * h {
                m[(r, h + j)] *= w;
            }
        }
        crate::linalg::eigenvalues(&m)
            .unwrap_or_else(|_| vec![Complex64::new(f64::NAN, 0.0); 2 * h])
    }
}

/// Relative frequency gap below which neighbouring modes are candidates for one cluster.
const CLUSTER_GAP: f64 = 1e-3;
/// Largest modal coupling `|(Rᵀ Λ R)_ij| / max λ` (and the same for the damping) that a
/// cluster rotation may leave off the diagonal.
const ROTATION_TOLERANCE: f64 = 1e-9;

/// Symmetry-adapts each cluster of nearly degenerate modes.
///
/// Modes whose frequencies nearly agree (a front and a rear spring's surge modes, the two
/// bogies' pitch) come out of the eigensolver mixed within their cluster: exactly degenerate
/// ones arbitrarily, nearly degenerate ones by the solver's error, which grows as the gap
/// shrinks. An orthogonal rotation `R` of the cluster, the eigenvectors of `Σ_b w_b C_bᵀ C_b`
/// (`C_b` the cluster's coordinates in block b, distinct weights `w_b`), makes every mode's
/// element coordinates lie in one block. It is kept only if it does, and if the modal
/// stiffness and damping stay diagonal: the rotated modes take `ω_i² = (RᵀΛR)_ii` and
/// `c_i = (Rᵀ diag(c) R)_ii`, and the off-diagonal terms dropped (the rotation angle times the
/// gap) must stay below [`ROTATION_TOLERANCE`].
fn adapt_clusters(
    omega: &mut [f64],
    damping: &mut [f64],
    bphi: &mut Mat<f64>,
    coords: &mut Mat<f64>,
    block_of_row: &[usize],
    blocks: usize,
) {
    let h = omega.len();
    let ne = coords.nrows();
    let scale = (0..h)
        .map(|j| coords.col(j).norm_l2())
        .fold(0.0f64, f64::max);
    let mut start = 0;
    while start < h {
        let mut end = start + 1;
        while end < h && (omega[end] - omega[end - 1]).abs() <= CLUSTER_GAP * omega[end] {
            end += 1;
        }
        let m = end - start;
        if m > 1 {
            let weight = |b: usize| 1.0 + 0.754_877_666_246_692_7 * b as f64;
            let a = Mat::from_fn(m, m, |i, j| {
                (0..ne)
                    .map(|r| {
                        weight(block_of_row[r]) * coords[(r, start + i)] * coords[(r, start + j)]
                    })
                    .sum::<f64>()
            });
            if let Ok(evd) = a.self_adjoint_eigen(faer::Side::Lower) {
                let rot = evd.U().to_owned();
                let c = coords.subcols(start, m) * &rot;
                let congruence = |d: &dyn Fn(usize) -> f64| {
                    Mat::from_fn(m, m, |i, j| {
                        (0..m)
                            .map(|k| rot[(k, i)] * rot[(k, j)] * d(start + k))
                            .sum::<f64>()
                    })
                };
                let stiffness = congruence(&|k| omega[k] * omega[k]);
                let rates = congruence(&|k| damping[k]);
                let diagonal = |x: &Mat<f64>| {
                    let top = (0..m).fold(0.0f64, |t, i| t.max(x[(i, i)].abs()));
                    (0..m).all(|i| {
                        (0..m).all(|j| i == j || x[(i, j)].abs() <= ROTATION_TOLERANCE * top)
                    })
                };
                let clean = (0..m)
                    .all(|j| blocks_touched(c.col(j), block_of_row, blocks, scale).len() <= 1);
                if clean && diagonal(&stiffness) && diagonal(&rates) {
                    let b = bphi.subcols(start, m) * &rot;
                    for i in 0..m {
                        omega[start + i] = stiffness[(i, i)].sqrt();
                        damping[start + i] = rates[(i, i)];
                        for r in 0..ne {
                            coords[(r, start + i)] = c[(r, i)];
                            bphi[(r, start + i)] = b[(r, i)];
                        }
                    }
                }
            }
        }
        start = end;
    }
}

/// The blocks in which the element coordinates `c` (in the block basis) have a part above
/// [`BLOCK_TOLERANCE`] times `scale` (the largest mode's), in increasing order.
fn blocks_touched(
    c: faer::ColRef<'_, f64>,
    block_of_row: &[usize],
    blocks: usize,
    scale: f64,
) -> Vec<usize> {
    let mut in_block = vec![0.0f64; blocks];
    for (r, v) in c.iter().enumerate() {
        in_block[block_of_row[r]] += v * v;
    }
    (0..blocks)
        .filter(|&b| in_block[b].sqrt() > BLOCK_TOLERANCE * scale)
        .collect()
}

/// `dst = α A B` (`Accum::Replace`) or `dst += α A B` (`Accum::Add`): plain loops for the small
/// products of a few modes and elements, where a library call costs more than the arithmetic;
/// faer's kernel otherwise.
fn gemm(
    mut dst: faer::MatMut<'_, f64>,
    accum: Accum,
    a: faer::MatRef<'_, f64>,
    b: faer::MatRef<'_, f64>,
    alpha: f64,
) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    if m * k * n > 2048 {
        matmul(dst, accum, a, b, alpha, Par::Seq);
        return;
    }
    if a.row_stride() == 1 && b.row_stride() == 1 && dst.row_stride() == 1 {
        // Column slices: an axpy per column of `a` for tall `a`, dot products for the few
        // rows of a wide one.
        for j in 0..n {
            let bj = b
                .col(j)
                .try_as_col_major()
                .expect("unit row stride")
                .as_slice();
            let mut dcol = dst.rb_mut().col_mut(j);
            let d = dcol
                .rb_mut()
                .try_as_col_major_mut()
                .expect("unit row stride")
                .as_slice_mut();
            if m >= 4 {
                if accum == Accum::Replace {
                    d.fill(0.0);
                }
                for (l, &bl) in bj.iter().enumerate() {
                    let s = alpha * bl;
                    let al = a
                        .col(l)
                        .try_as_col_major()
                        .expect("unit row stride")
                        .as_slice();
                    for (x, &y) in d.iter_mut().zip(al) {
                        *x += s * y;
                    }
                }
            } else {
                for (i, x) in d.iter_mut().enumerate() {
                    let v: f64 = a.row(i).iter().zip(bj).map(|(p, q)| p * q).sum();
                    match accum {
                        Accum::Replace => *x = alpha * v,
                        Accum::Add => *x += alpha * v,
                    }
                }
            }
        }
        return;
    }
    for j in 0..n {
        for i in 0..m {
            let mut v = 0.0;
            for l in 0..k {
                v += a[(i, l)] * b[(l, j)];
            }
            match accum {
                Accum::Replace => dst[(i, j)] = alpha * v,
                Accum::Add => dst[(i, j)] += alpha * v,
            }
        }
    }
}

/// The damper part of a kick by the implicit midpoint rule in the velocity: on entry `p` is
/// the stiffness kick `−Δt k̃ Bφ η` and `pv = Bφ η̇` (both N_e × cols); on exit `p` is the whole
/// kick `u`, with `η̇⁺ = η̇ + Bφᵀ u`. With `G = Bφ Bφᵀ` and `c` the element damping rates,
/// `y = Bφ η̇⁺` solves `(I + Δt/2 G c) y = pv − Δt/2 G c pv + G p`, and
/// `u = p − Δt/2 c (pv + y)`.
fn damper_kick(g: &Mat<f64>, cc: &[f64], dt: f64, pv: &Mat<f64>, p: &mut Mat<f64>) {
    let ne = g.nrows();
    let cols = p.ncols();
    let mut rhs = pv.clone();
    for col in 0..cols {
        for l in 0..ne {
            let mut v = 0.0;
            for m in 0..ne {
                v += g[(l, m)] * (-0.5 * dt * cc[m] * pv[(m, col)] + p[(m, col)]);
            }
            rhs[(l, col)] += v;
        }
    }
    let a = Mat::from_fn(
        ne,
        ne,
        |l, m| if l == m { 1.0 } else { 0.0 } + 0.5 * dt * g[(l, m)] * cc[m],
    );
    let mut y = rhs;
    // A singular `I + Δt/2 G c` leaves `y` non-finite, and with it the monodromy matrix,
    // which the multipliers' own check then reports; the solve's error adds nothing there.
    let _ = crate::linalg::lu_solve_in_place(&a, &mut y);
    for col in 0..cols {
        for l in 0..ne {
            p[(l, col)] -= 0.5 * dt * cc[l] * (pv[(l, col)] + y[(l, col)]);
        }
    }
}

/// The two multipliers `exp(λ T)` of an uncoupled mode `η̈ + c η̇ + ω² η = 0`.
fn free_multipliers(omega: f64, c: f64, period: f64) -> [Complex64; 2] {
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
fn oscillator_propagator(omega: f64, c: f64, tau: f64) -> [f64; 4] {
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
struct Propagators([Vec<f64>; 4]);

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
fn apply_propagators(z: &mut Mat<f64>, props: &Propagators, h: usize) {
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
