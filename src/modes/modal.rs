//! Modal analysis: the generalized symmetric eigenproblem `K φ = ω² M φ` (paper Eq. 10–14).
//!
//! Modes are mass-normalised (`ΦᵀMΦ = I`, `ΦᵀKΦ = diag(ω²)`) and sorted by ascending
//! frequency. The dense path computes all `n` modes; the first `h` are *retained* for the
//! modal receptance and the rest supply its static residual flexibility. The sparse path
//! ([`crate::modes::lanczos`], for FE-sized structures) computes only the retained modes, and
//! the residual flexibility comes from sparse static solves
//! ([`ModalBasis::truncated_flexibility`]). Which path runs is the structure's
//! [`EigenSolver`]. Rigid-body modes (ω = 0) are detected and never divided by.

pub use crate::structure::system::EigenSolver;
use crate::structure::system::{Damping, LinearSystem, SPARSE_AUTO_DOFS};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use thiserror::Error;

/// A mode φ counts as a rigid-body mode when its Rayleigh quotient `φᵀKφ` is lost in the
/// cancellation of its own terms: `|φᵀKφ| ≤ RIGID_TOLERANCE · |φ|ᵀ|K||φ|`. The right side is
/// the size of the terms that sum to `φᵀKφ`, so the test is independent of the units of K and
/// M and of a scaling of the DOFs, and it never compares a mode with another one (a model with
/// modes at 1 and 1e6 rad/s has no rigid mode). Round-off leaves `|φᵀKφ|` of order
/// `√n·ε·|φ|ᵀ|K||φ|` for a null vector of K, 1e-14 for a thousand DOFs: the tolerance keeps a
/// margin of 10³ above it. An elastic mode whose stiffness is a smaller fraction of its terms
/// than that is indistinguishable from a mechanism in f64.
pub const RIGID_TOLERANCE: f64 = 1e-11;

/// Off-diagonal terms of ΦᵀCΦ above this fraction of its largest diagonal term make the
/// damping non-proportional (it couples the modes).
pub const PROPORTIONAL_TOLERANCE: f64 = 1e-8;

/// The modal damping of a projected damping matrix `ΦᵀCΦ` (h × h): its diagonal (N·s/m per
/// unit modal mass, `2ξ_jω_j` for proportional damping), the coupling `max_{i≠j}|·| / max|diag|`
/// (∞ for a zero diagonal with off-diagonal terms), and, when the coupling exceeds
/// [`PROPORTIONAL_TOLERANCE`], the symmetrised full matrix `(P + Pᵀ)/2`.
fn projected_damping(pcp: Mat<f64>) -> (Vec<f64>, f64, Option<Mat<f64>>) {
    let h = pcp.nrows();
    let diag: Vec<f64> = (0..h).map(|j| pcp[(j, j)]).collect();
    let dmax = diag.iter().fold(0.0f64, |m, &x| m.max(x.abs()));
    let mut off: f64 = 0.0;
    for j in 0..h {
        for i in 0..h {
            if i != j {
                off = off.max(pcp[(i, j)].abs());
            }
        }
    }
    let coupling = if dmax > 0.0 {
        off / dmax
    } else if off > 0.0 {
        f64::INFINITY
    } else {
        0.0
    };
    let full = (coupling > PROPORTIONAL_TOLERANCE)
        .then(|| Mat::from_fn(h, h, |i, j| 0.5 * (pcp[(i, j)] + pcp[(j, i)])));
    (diag, coupling, full)
}

/// The dense generalized symmetric eigenproblem `K φ = λ M φ` (M positive definite): every
/// λ ascending, with M-normalised φ. Every DOF is scaled by `d_i = 1/√M_ii` first (a
/// similarity that leaves the spectrum alone: the rotational DOFs of a fine beam mesh carry
/// masses ten orders of magnitude below the car body's, and the scaled M is well conditioned
/// for its Cholesky factor `L`); then `A = L⁻¹ K L⁻ᵀ` (symmetrised), `A = U Λ Uᵀ` and
/// `φ = D L⁻ᵀ u`. Both matrices are symmetrised as they are read.
pub fn generalized_eigen(m: &Mat<f64>, k: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>), ModalError> {
    let n = m.nrows();
    let d: Vec<f64> = (0..n).map(|i| 1.0 / m[(i, i)].sqrt()).collect();
    let sym = |a: &Mat<f64>, i: usize, j: usize| 0.5 * (a[(i, j)] + a[(j, i)]);
    let ms = Mat::from_fn(n, n, |i, j| d[i] * sym(m, i, j) * d[j]);
    let kscaled = Mat::from_fn(n, n, |i, j| d[i] * sym(k, i, j) * d[j]);
    let llt = ms.llt(Side::Lower).map_err(|e| match e {
        faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } => {
            ModalError::MassNotPositiveDefinite { pivot: index }
        }
    })?;
    let l = llt.L();
    // A = L⁻¹ K L⁻ᵀ: solve L Y = K, then L Aᵀ = Yᵀ.
    let mut y = kscaled;
    l.solve_lower_triangular_in_place(y.as_mut());
    let mut a = y.transpose().to_owned();
    l.solve_lower_triangular_in_place(a.as_mut());
    for j in 0..n {
        for i in 0..j {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
    let evd = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| ModalError::EigenFailed)?;
    let lambda: Vec<f64> = (0..n).map(|j| evd.S()[j]).collect();
    // φ = D L⁻ᵀ u: solve Lᵀ ψ = u, then undo the scaling.
    let mut shapes = evd.U().to_owned();
    l.transpose()
        .solve_upper_triangular_in_place(shapes.as_mut());
    for c in 0..n {
        for i in 0..n {
            shapes[(i, c)] *= d[i];
        }
    }
    Ok((lambda, shapes))
}

/// Which modes the modal receptance keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModeSelection {
    /// Every mode of the structure.
    All,
    /// The first `h` modes.
    Count(usize),
    /// Every mode with ω ≤ the cut-off (rad/s).
    Cutoff(f64),
}

/// Errors of the modal analysis.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModalError {
    /// The dense or sparse eigensolver failed to converge.
    #[error("the eigenvalue solver failed to converge")]
    EigenFailed,
    /// The mass matrix has no Cholesky factor (dense path): M, scaled by `1/√M_ii`, is not
    /// positive definite.
    #[error(
        "the mass matrix is not positive definite: its Cholesky factorisation (after scaling \
         each DOF by 1/√M_ii) meets a pivot ≤ 0 at DOF {pivot} (0-based)"
    )]
    MassNotPositiveDefinite {
        /// The DOF (0-based) whose pivot is not positive.
        pivot: usize,
    },
    /// A mode has ω² ≤ 0 but is not a rigid-body mode: K is not positive semi-definite.
    #[error("stiffness matrix is not positive semi-definite: mode {mode} has ω² = {value} (rad/s)², \
         which is not a rigid-body mode (Kφ does not vanish); a structure needs K ≥ 0", value = crate::limits::Sig(*value))]
    NegativeStiffness {
        /// Index of the mode (0-based, in ascending order of ω²).
        mode: usize,
        /// Its eigenvalue ω² ((rad/s)²).
        value: f64,
    },
    /// ω² of a mode is not a finite f64 (above 1.8e308 (rad/s)², or NaN from such a term):
    /// the stiffness and mass matrices' units are too far apart to be represented.
    #[error("mode {mode} has ω² = {value} (rad/s)², beyond the range of f64 (1.8e308): the \
         stiffness and mass matrices are in units too far apart (K/M); express them in other \
         units", value = crate::limits::Sig(*value))]
    FrequencyOverflow {
        /// Index of the mode (0-based, in ascending order of ω²).
        mode: usize,
        /// Its eigenvalue ω² ((rad/s)², infinite or NaN).
        value: f64,
    },
    /// More modes requested than the structure has DOFs.
    #[error("{requested} modes requested, but the system has only {available} DOFs")]
    TooManyModes {
        /// Modes requested.
        requested: usize,
        /// DOFs of the structure.
        available: usize,
    },
    /// The cut-off frequency is below the lowest mode.
    #[error("no mode lies below the cut-off of {cutoff} rad/s", cutoff = crate::limits::Sig(*cutoff))]
    NoModesBelowCutoff {
        /// The cut-off frequency (rad/s).
        cutoff: f64,
    },
    /// Zero modes were requested.
    #[error("the number of retained modes must be at least 1")]
    NoModes,
    /// The sparse eigensolver was asked for every mode.
    #[error(
        "the sparse eigensolver computes the lowest modes only: give modal.modes or \
         modal.cutoff (the structure has {dofs} DOFs)"
    )]
    SparseNeedsSelection {
        /// DOFs of the structure.
        dofs: usize,
    },
    /// The structure is too small for the Lanczos basis the sparse eigensolver needs.
    #[error(
        "the sparse eigensolver needs more DOFs than {needed} for {modes} modes (the Lanczos \
         basis), but the structure has {dofs}; use modal.eigensolver = \"dense\""
    )]
    SparseTooSmall {
        /// Modes to be computed.
        modes: usize,
        /// Lanczos basis size for them, `modes + max(modes/5, 4) + 33`; DOFs must exceed it.
        needed: usize,
        /// DOFs of the structure.
        dofs: usize,
    },
    /// The computed modes fail the check `max |ΦᵀMΦ − I| ≤ ORTHONORMALITY_LIMIT`.
    #[error("the modes are not M-orthonormal: max |ΦᵀMΦ − I| = {deviation} (above {limit})", deviation = crate::limits::Sig(*deviation), limit = crate::limits::Sig(*limit))]
    NotOrthonormal {
        /// `max |ΦᵀMΦ − I|` found (dimensionless).
        deviation: f64,
        /// The limit it exceeded (`ORTHONORMALITY_LIMIT`).
        limit: f64,
    },
}

/// Modes whose residual and M-orthonormality the dense path checks (the first ones retained).
pub const DENSE_CHECKED_MODES: usize = 64;

/// Largest accepted `max |ΦᵀMΦ − I|` of the retained modes. Both paths reach round-off
/// (about 1e-14 for a thousand DOFs); 1e-8 flags a failed eigensolve without rejecting an
/// ill-conditioned but usable one.
pub const ORTHONORMALITY_LIMIT: f64 = 1e-8;

/// The modes of a linear structure.
#[derive(Debug, Clone)]
pub struct ModalBasis {
    /// Natural frequencies ω_j (rad/s), ascending; exactly 0 for rigid-body modes.
    pub omega: Vec<f64>,
    /// Mode shapes, one per column, mass-normalised: n × n on the dense path, n × retained
    /// on the sparse one ([`Self::complete`]).
    pub shapes: Mat<f64>,
    /// Modal damping coefficients `c_j = φ_jᵀ C φ_j = 2 ξ_j ω_j` (1/s), one per mode.
    pub modal_damping: Vec<f64>,
    /// The first `rigid` modes are rigid-body modes.
    pub rigid: usize,
    /// The first `retained` modes are kept by the modal receptance.
    pub retained: usize,
    /// `max |(ΦᵀCΦ)_ij, i≠j| / max |(ΦᵀCΦ)_jj|`: zero for proportional damping.
    pub damping_coupling: f64,
    /// The whole modal damping matrix `ΦᵀCΦ` (n × n, 1/s) when the damping is a matrix that
    /// is not proportional ([`Self::is_proportional`] false); `None` otherwise, where
    /// [`Self::modal_damping`] is all of it.
    pub damping_full: Option<Mat<f64>>,
    /// True when every mode of the structure is here (the dense path); false when only the
    /// retained ones are (the sparse path), whose residual flexibility then comes from
    /// [`Self::truncated_flexibility`].
    pub complete: bool,
    /// Which eigensolver produced the modes ([`EigenSolver::Dense`] or
    /// [`EigenSolver::Sparse`]).
    pub solver: EigenSolver,
    /// Relative residual of each retained mode (the first [`DENSE_CHECKED_MODES`] on the dense
    /// path): `‖Kφ − ω²Mφ‖ / ‖Kφ‖` for an elastic mode, `‖Kφ‖ / ‖|K||φ|‖` for a rigid-body one
    /// (whose ‖Kφ‖ is round-off).
    pub residuals: Vec<f64>,
    /// `max |ΦᵀMΦ − I|` over the modes of [`Self::residuals`].
    pub orthonormality: f64,
    /// ω² of the first elastic mode ((rad/s)²), for the static solves of the sparse path.
    pub first_elastic_lambda: Option<f64>,
}

/// Relative residuals and M-orthonormality of the columns of `phi` with eigenvalues `lambda`
/// (see [`ModalBasis::residuals`]); `kphi`, `mphi` and `abs_kphi` are `Kφ`, `Mφ` and `|K||φ|`.
fn mode_checks(
    phi: faer::MatRef<'_, f64>,
    kphi: &Mat<f64>,
    mphi: &Mat<f64>,
    abs_kphi: &Mat<f64>,
    omega: &[f64],
) -> (Vec<f64>, f64) {
    let h = phi.ncols();
    let res = (0..h)
        .map(|j| {
            let w2 = omega[j] * omega[j];
            let r = (kphi.col(j) - mphi.col(j) * faer::Scale(w2)).norm_l2();
            let d = if omega[j] > 0.0 {
                kphi.col(j).norm_l2()
            } else {
                abs_kphi.col(j).norm_l2()
            };
            if d > 0.0 {
                r / d
            } else {
                0.0
            }
        })
        .collect();
    let g = phi.transpose() * mphi;
    let mut dev: f64 = 0.0;
    for j in 0..h {
        for i in 0..h {
            let id = if i == j { 1.0 } else { 0.0 };
            dev = dev.max((g[(i, j)] - id).abs());
        }
    }
    (res, dev)
}
/// True when `|φᵀKφ| ≤ tol · |φ|ᵀ|K||φ|`: the quadratic form of `K` on `φ` vanishes to
/// round-off in the size of its terms (a null vector of `K`, a rigid-body mode).
pub fn is_null_mode(k: &Mat<f64>, phi: faer::ColRef<'_, f64>, tol: f64) -> bool {
    let n = k.nrows();
    let (mut q, mut s) = (0.0, 0.0);
    for c in 0..n {
        let pc = phi[c];
        if pc == 0.0 {
            continue;
        }
        for r in 0..n {
            let t = phi[r] * k[(r, c)] * pc;
            q += t;
            s += t.abs();
        }
    }
    q.abs() <= tol * s
}

/// The Lanczos basis the sparse eigensolver builds for `h` modes: `h + max(h/5, 4) + 33`
/// vectors; the structure must have more DOFs than this.
pub fn lanczos_basis(h: usize) -> usize {
    h + (h / 5).max(4) + 33
}

impl ModalBasis {
    /// Solves `K φ = ω² M φ` by the Cholesky reduction of the diagonally scaled pencil:
    /// with `D = diag(1/√M_ii)`, `DMD = L Lᵀ`, `L⁻¹ DKD L⁻ᵀ u = ω² u`, `φ = D L⁻ᵀ u`.
    ///
    /// Dispatches on [`LinearSystem::eigensolver`]: under [`EigenSolver::Auto`] a sparsely
    /// stored structure of more than [`SPARSE_AUTO_DOFS`] DOFs goes to
    /// [`ModalBasis::new_sparse`].
    pub fn new(system: &LinearSystem, selection: ModeSelection) -> Result<Self, ModalError> {
        let n = system.dofs();
        let sparse = match system.eigensolver() {
            EigenSolver::Dense => false,
            EigenSolver::Sparse => true,
            EigenSolver::Auto => system.sparse().is_some() && n > SPARSE_AUTO_DOFS,
        };
        if sparse {
            return Self::new_sparse(system, selection);
        }
        Self::new_dense(system, selection)
    }

    /// The dense path (every mode), the reference for the sparse one.
    pub fn new_dense(system: &LinearSystem, selection: ModeSelection) -> Result<Self, ModalError> {
        let n = system.dofs();
        let (mut lambda, mut shapes) = generalized_eigen(system.mass(), system.stiffness())?;
        // The dense reduction is accurate to about ε·max ω² times the conditioning of M in
        // absolute terms: for a fine beam mesh (max ω² ~ 1e13) that is more than the car body's
        // lowest ω². The low modes, the ones the receptance keeps, are therefore refined by
        // subspace iteration with the exact K and M (Bathe, *Finite Element Procedures*, §11.6):
        // X = (K + σM)⁻¹ M Φ, then Rayleigh–Ritz in span X, twice.
        let nref = match selection {
            ModeSelection::All => n.min(64),
            ModeSelection::Count(h) => (h + 8).min(n),
            ModeSelection::Cutoff(c) => {
                (lambda.iter().filter(|&&l| l <= 1.44 * c * c).count() + 8).min(n)
            }
        };
        if nref > 0 && nref < n {
            refine_low_modes(system, &mut lambda, &mut shapes, nref);
        }
        // Rigid-body modes: the first modes whose Rayleigh quotient vanishes against the size
        // of its terms (see RIGID_TOLERANCE). Only modes with ω² ≤ 1e-6·max|ω²| or ω² < 0 can
        // be candidates, so the O(n²) test runs on a handful of modes.
        let lambda_max = lambda.iter().fold(0.0f64, |m, &x| m.max(x.abs()));
        let mut omega = Vec::with_capacity(n);
        let mut rigid = 0;
        for (j, &lam) in lambda.iter().enumerate() {
            // An infinite ω² (K = 1e300 on M = 1e-300) would pass the rigid test below as
            // inf ≤ inf, and a NaN would be written as a frequency.
            if !lam.is_finite() {
                return Err(ModalError::FrequencyOverflow {
                    mode: j,
                    value: lam,
                });
            }
            let candidate = lam <= 1e-6 * lambda_max;
            let is_rigid = candidate
                && rigid == j
                && is_null_mode(system.stiffness(), shapes.col(j), RIGID_TOLERANCE);
            if is_rigid {
                omega.push(0.0);
                rigid += 1;
            } else if lam <= 0.0 {
                return Err(ModalError::NegativeStiffness {
                    mode: j,
                    value: lam,
                });
            } else {
                omega.push(lam.sqrt());
            }
        }

        let retained = match selection {
            ModeSelection::All => n,
            ModeSelection::Count(0) => return Err(ModalError::NoModes),
            ModeSelection::Count(h) if h > n => {
                return Err(ModalError::TooManyModes {
                    requested: h,
                    available: n,
                })
            }
            ModeSelection::Count(h) => h,
            ModeSelection::Cutoff(c) => {
                let h = omega.iter().filter(|&&w| w <= c).count();
                if h == 0 {
                    return Err(ModalError::NoModesBelowCutoff { cutoff: c });
                }
                h
            }
        };

        let mut damping_full = None;
        let (modal_damping, damping_coupling) = match system.damping() {
            Damping::None => (vec![0.0; n], 0.0),
            Damping::Modal(md) => ((0..n).map(|j| 2.0 * md.ratio(j) * omega[j]).collect(), 0.0),
            Damping::Matrix(c) => {
                let (diag, coupling, full) = projected_damping(shapes.transpose() * c * &shapes);
                damping_full = full;
                (diag, coupling)
            }
        };

        // Checked: the first DENSE_CHECKED_MODES retained modes, so that the check costs
        // O(n²) and not the O(n³) of the solve itself when every mode is retained.
        let checked = retained.min(DENSE_CHECKED_MODES);
        let phi = shapes.subcols(0, checked);
        let kphi = system.stiffness() * phi;
        let mphi = system.mass() * phi;
        let phiabs = Mat::from_fn(n, rigid.min(checked), |i, j| shapes[(i, j)].abs());
        let mut abs_kphi = Mat::<f64>::zeros(n, checked);
        if rigid > 0 {
            let kabs = Mat::from_fn(n, n, |i, j| system.stiffness()[(i, j)].abs());
            let a = &kabs * &phiabs;
            for j in 0..a.ncols() {
                abs_kphi.col_mut(j).copy_from(a.col(j));
            }
        }
        let (residuals, orthonormality) = mode_checks(phi, &kphi, &mphi, &abs_kphi, &omega);
        let first_elastic_lambda = omega.get(rigid).map(|w| w * w);
        Ok(Self {
            omega,
            shapes,
            modal_damping,
            rigid,
            retained,
            damping_coupling,
            damping_full,
            complete: true,
            solver: EigenSolver::Dense,
            residuals,
            orthonormality,
            first_elastic_lambda,
        })
    }

    /// The most modes the sparse path can compute for a structure of `dofs` DOFs: the largest
    /// h whose Lanczos basis [`lanczos_basis`] is below `dofs` (0 when none is).
    pub fn max_sparse_modes(dofs: usize) -> usize {
        (0..dofs)
            .rev()
            .find(|&h| lanczos_basis(h) < dofs)
            .unwrap_or(0)
    }

    /// The sparse path: the lowest modes by shift-invert Lanczos on the sparse Cholesky factor
    /// of `K + sM` ([`crate::modes::lanczos::lowest_modes`]); only the retained modes are kept.
    /// A dense system is converted. Rigid-body modes are the leading modes that pass the
    /// null-mode test of [`RIGID_TOLERANCE`], as on the dense path.
    pub fn new_sparse(system: &LinearSystem, selection: ModeSelection) -> Result<Self, ModalError> {
        use crate::modes::lanczos;
        let n = system.dofs();
        let (m, k, c) = system.to_sparse_matrices();
        let fits = |h: usize| lanczos_basis(h) < n;
        let (lambda, shapes, retained) = match selection {
            ModeSelection::All => return Err(ModalError::SparseNeedsSelection { dofs: n }),
            ModeSelection::Count(0) => return Err(ModalError::NoModes),
            ModeSelection::Count(h) => {
                if !fits(h) {
                    return Err(ModalError::SparseTooSmall {
                        modes: h,
                        needed: lanczos_basis(h),
                        dofs: n,
                    });
                }
                let (modes, _) = lanczos::lowest_modes(&k, &m, h)?;
                (modes.lambda, modes.shapes, h)
            }
            ModeSelection::Cutoff(cut) => {
                let mut nev = 16;
                loop {
                    if !fits(nev) {
                        return Err(ModalError::SparseTooSmall {
                            modes: nev,
                            needed: lanczos_basis(nev),
                            dofs: n,
                        });
                    }
                    let (modes, _) = lanczos::lowest_modes(&k, &m, nev)?;
                    let below = modes.lambda.iter().filter(|&&l| l <= cut * cut).count();
                    if below < nev {
                        if below == 0 {
                            return Err(ModalError::NoModesBelowCutoff { cutoff: cut });
                        }
                        break (modes.lambda, modes.shapes, below);
                    }
                    nev *= 2;
                }
            }
        };
        let mut omega = Vec::with_capacity(lambda.len());
        let mut rigid = 0;
        for (j, &lam) in lambda.iter().enumerate() {
            if !lam.is_finite() {
                return Err(ModalError::FrequencyOverflow {
                    mode: j,
                    value: lam,
                });
            }
            if rigid == j && lanczos::is_null_mode(&k, shapes.col(j), RIGID_TOLERANCE) {
                omega.push(0.0);
                rigid += 1;
            } else if lam <= 0.0 {
                return Err(ModalError::NegativeStiffness {
                    mode: j,
                    value: lam,
                });
            } else {
                omega.push(lam.sqrt());
            }
        }
        let first_elastic_lambda = lambda.get(rigid).copied();
        let shapes = shapes.subcols(0, retained).to_owned();
        omega.truncate(retained);
        let mut damping_full = None;
        let (modal_damping, damping_coupling) = match (&c, system.damping()) {
            (Some(c), _) => {
                let (diag, coupling, full) = projected_damping(
                    shapes.transpose() * crate::structure::sparse::mul(c, shapes.as_ref()),
                );
                damping_full = full;
                (diag, coupling)
            }
            (None, Damping::Modal(md)) => (
                (0..retained)
                    .map(|j| 2.0 * md.ratio(j) * omega[j])
                    .collect(),
                0.0,
            ),
            (None, _) => (vec![0.0; retained], 0.0),
        };
        let kphi = crate::structure::sparse::mul(&k, shapes.as_ref());
        let mphi = crate::structure::sparse::mul(&m, shapes.as_ref());
        let mut abs_kphi = Mat::<f64>::zeros(n, retained);
        for c in 0..rigid.min(retained) {
            for j in 0..n {
                let pj = shapes[(j, c)].abs();
                for (&i, &v) in k.row_idx_of_col_raw(j).iter().zip(k.val_of_col(j)) {
                    abs_kphi[(i, c)] += v.abs() * pj;
                }
            }
        }
        let (residuals, orthonormality) =
            mode_checks(shapes.as_ref(), &kphi, &mphi, &abs_kphi, &omega);
        if orthonormality.is_nan() || orthonormality > ORTHONORMALITY_LIMIT {
            return Err(ModalError::NotOrthonormal {
                deviation: orthonormality,
                limit: ORTHONORMALITY_LIMIT,
            });
        }
        Ok(Self {
            omega,
            shapes,
            modal_damping,
            rigid,
            retained,
            damping_coupling,
            damping_full,
            complete: false,
            solver: EigenSolver::Sparse,
            residuals,
            orthonormality,
            first_elastic_lambda,
        })
    }

    /// `Σ_{j ≥ retained, ω_j > 0} φ_j φ_jᵀ R / ω_j²`, the static flexibility of the truncated
    /// elastic modes applied to the columns of `rhs`, from static solves of the load deflated
    /// of the retained modes: on the sparse path by sparse solves (inertia relief for a
    /// free–free structure, [`crate::modes::lanczos::truncated_flexibility`]), on the dense
    /// path by [`Self::dense_truncated_flexibility`]. Only where the dense factorisation
    /// fails is it the sum over the truncated eigenvectors, whose mid-spectrum vectors carry
    /// errors of ε‖K‖ over their gaps (a few 1e-9 of `G_res` on the 1000-DOF frame body).
    pub fn truncated_flexibility(
        &self,
        system: &LinearSystem,
        rhs: &Mat<f64>,
    ) -> Result<Mat<f64>, ModalError> {
        let n = system.dofs();
        if !self.complete {
            let (m, k, _) = system.to_sparse_matrices();
            let lam1 = self.first_elastic_lambda.ok_or(ModalError::EigenFailed)?;
            return crate::modes::lanczos::truncated_flexibility(
                &k,
                &m,
                self.shapes.subcols(0, self.retained),
                self.rigid,
                lam1,
                rhs,
            );
        }
        if let Some(x) = self.dense_truncated_flexibility(system, rhs) {
            return Ok(x);
        }
        let mut x = Mat::<f64>::zeros(n, rhs.ncols());
        for j in self.retained.max(self.rigid)..self.dofs() {
            let phi = self.shapes.col(j);
            let w2 = self.omega[j] * self.omega[j];
            let coef = phi.transpose() * rhs;
            for c in 0..rhs.ncols() {
                let f = coef[c] / w2;
                for i in 0..n {
                    x[(i, c)] += phi[i] * f;
                }
            }
        }
        Ok(x)
    }

    /// The truncated flexibility by a dense static solve: with `Φ_r` the retained modes
    /// (rigid-body modes first) and `K̃ = K + M Φ₀ Φ₀ᵀ M` (the rigid-body modes `Φ₀` given the
    /// eigenvalue 1, so that `K̃⁻¹ = Σ_j φ_j φ_jᵀ / λ̃_j` exists),
    ///
    /// `G_res R = (I − Φ_r Φ_rᵀ M) K̃⁻¹ (I − M Φ_r Φ_rᵀ) R`,
    ///
    /// exactly `Σ_{j ≥ retained} φ_j φ_jᵀ R / ω_j²`, since the projectors remove the retained
    /// modes and keep the others. The load is deflated before the solve and the solution after
    /// it, so no cancellation against the retained modes' part loses digits, and two steps of
    /// iterative refinement take the solve to its round-off floor. `None` when `K̃` has no
    /// Cholesky factor.
    pub fn dense_truncated_flexibility(
        &self,
        system: &LinearSystem,
        rhs: &Mat<f64>,
    ) -> Option<Mat<f64>> {
        let (m, k) = (system.mass(), system.stiffness());
        let retained = self.shapes.subcols(0, self.retained.max(self.rigid));
        let mphi = m * retained;
        let mut kt = k.clone();
        if self.rigid > 0 {
            let mphi0 = mphi.subcols(0, self.rigid);
            kt += mphi0 * mphi0.transpose();
        }
        let llt = kt.llt(Side::Lower).ok()?;
        let deflate_load = |r: &mut Mat<f64>| {
            let c = retained.transpose() * &*r;
            *r -= &mphi * &c;
        };
        let deflate_disp = |x: &mut Mat<f64>| {
            let c = mphi.transpose() * &*x;
            *x -= retained * &c;
        };
        let mut load = rhs.clone();
        deflate_load(&mut load);
        let mut x = Mat::<f64>::zeros(rhs.nrows(), rhs.ncols());
        for _ in 0..3 {
            let mut d = &load - &kt * &x;
            deflate_load(&mut d);
            llt.solve_in_place(d.as_mut());
            deflate_disp(&mut d);
            x += &d;
        }
        let finite = x.col_iter().all(|c| c.iter().all(|v| v.is_finite()));
        finite.then_some(x)
    }

    /// Number of DOFs (and of modes).
    pub fn dofs(&self) -> usize {
        self.omega.len()
    }

    /// True when the damping is proportional (ΦᵀCΦ diagonal within
    /// [`PROPORTIONAL_TOLERANCE`]), so that the modal receptance is exact in its damping.
    pub fn is_proportional(&self) -> bool {
        self.damping_coupling <= PROPORTIONAL_TOLERANCE
    }

    /// Damping ratio ξ_j = c_j / (2 ω_j); zero for rigid-body modes.
    pub fn damping_ratio(&self, j: usize) -> f64 {
        if self.omega[j] > 0.0 {
            self.modal_damping[j] / (2.0 * self.omega[j])
        } else {
            0.0
        }
    }

    /// The physical damping matrix that these modes imply:
    /// `C = M Φ diag(c_j) Φᵀ M`, over all modes. For a matrix C that is proportional this
    /// returns C itself (to round-off).
    pub fn damping_matrix(&self, system: &LinearSystem) -> Mat<f64> {
        if let Damping::Matrix(c) = system.damping() {
            return c.clone();
        }
        let n = self.dofs();
        let mphi = system.mass() * &self.shapes;
        let mut scaled = mphi.clone();
        for j in 0..n {
            for i in 0..n {
                scaled[(i, j)] *= self.modal_damping[j];
            }
        }
        let mut c = &scaled * mphi.transpose();
        for j in 0..n {
            for i in 0..j {
                let v = 0.5 * (c[(i, j)] + c[(j, i)]);
                c[(i, j)] = v;
                c[(j, i)] = v;
            }
        }
        c
    }

    /// Solves `(K + M Φ_r Φ_rᵀ M) X = R` for the given right-hand sides and returns
    /// `X − Φ_r Φ_rᵀ R`, the response of the elastic modes to a static load `R`:
    /// `Σ_{ω_j>0} φ_j φ_jᵀ R / ω_j²`. With no rigid-body modes this is `K⁻¹ R`.
    pub fn elastic_static_solve(&self, system: &LinearSystem, rhs: &Mat<f64>) -> Mat<f64> {
        let n = self.dofs();
        let mut ks = system.stiffness().clone();
        if self.rigid > 0 {
            let mphi_r = system.mass() * self.shapes.subcols(0, self.rigid);
            ks += &mphi_r * mphi_r.transpose();
        }
        let phi_r = self.shapes.subcols(0, self.rigid);
        let mut x = rhs.clone();
        match ks.llt(Side::Lower) {
            Ok(llt) => llt.solve_in_place(x.as_mut()),
            Err(_) => {
                // Fall back to the modal sum over all elastic modes.
                let mut acc = Mat::<f64>::zeros(n, rhs.ncols());
                for j in self.rigid..n {
                    let phi = self.shapes.col(j);
                    let w2 = self.omega[j] * self.omega[j];
                    let coef = phi.transpose() * rhs;
                    for c in 0..rhs.ncols() {
                        for i in 0..n {
                            acc[(i, c)] += phi[i] * coef[c] / w2;
                        }
                    }
                }
                return acc;
            }
        }
        if self.rigid > 0 {
            let proj = phi_r * (phi_r.transpose() * rhs);
            x -= proj;
        }
        x
    }
}

/// Refines the lowest `nref` eigenpairs of `K φ = λ M φ` in place by two steps of subspace
/// iteration with the shift `σ` (small against the refined eigenvalues, so that the
/// factorisation of K + σM exists when K is singular), keeping `ΦᵀMΦ = I` and the ascending
/// order. Pairs whose refinement fails are left as they were.
fn refine_low_modes(system: &LinearSystem, lambda: &mut [f64], shapes: &mut Mat<f64>, nref: usize) {
    let n = system.dofs();
    let (m, k) = (system.mass(), system.stiffness());
    let top = lambda[..nref].iter().fold(0.0f64, |a, &x| a.max(x.abs()));
    let sigma = 1e-6 * top.max(f64::MIN_POSITIVE);
    let ks = Mat::from_fn(n, n, |i, j| k[(i, j)] + sigma * m[(i, j)]);
    let Ok(llt) = ks.llt(Side::Lower) else { return };
    let mut phi = shapes.subcols(0, nref).to_owned();
    let mut lam = lambda[..nref].to_vec();
    for _ in 0..2 {
        let mut x = m * &phi;
        llt.solve_in_place(x.as_mut());
        // Rayleigh–Ritz: Kr v = λ Mr v with Kr = XᵀKX, Mr = XᵀMX, by a scaled Cholesky of Mr.
        let kr = x.transpose() * k * &x;
        let mr = x.transpose() * m * &x;
        let d: Vec<f64> = (0..nref).map(|i| 1.0 / mr[(i, i)].sqrt()).collect();
        let mrs = Mat::from_fn(nref, nref, |i, j| d[i] * mr[(i, j)] * d[j]);
        let krs = Mat::from_fn(nref, nref, |i, j| d[i] * kr[(i, j)] * d[j]);
        let Ok(lr) = mrs.llt(Side::Lower) else { return };
        let l = lr.L();
        let mut y = krs;
        l.solve_lower_triangular_in_place(y.as_mut());
        let mut a = y.transpose().to_owned();
        l.solve_lower_triangular_in_place(a.as_mut());
        for j in 0..nref {
            for i in 0..j {
                let v = 0.5 * (a[(i, j)] + a[(j, i)]);
                a[(i, j)] = v;
                a[(j, i)] = v;
            }
        }
        let Ok(evd) = a.self_adjoint_eigen(Side::Lower) else {
            return;
        };
        let mut v = evd.U().to_owned();
        l.transpose().solve_upper_triangular_in_place(v.as_mut());
        for c in 0..nref {
            for i in 0..nref {
                v[(i, c)] *= d[i];
            }
        }
        phi = &x * &v;
        lam = (0..nref).map(|j| evd.S()[j]).collect();
    }
    // M-normalise (Rayleigh–Ritz already gives it up to round-off) and write back.
    for c in 0..nref {
        let col = phi.col(c).to_owned();
        let norm = (col.transpose() * m * &col).sqrt();
        for i in 0..n {
            shapes[(i, c)] = phi[(i, c)] / norm;
        }
        lambda[c] = lam[c];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structure::system::ModalDamping;

    /// A mass matrix that is not positive definite is named as such, with the DOF whose
    /// pivot fails: M = [[1, 2], [2, 1]] (eigenvalues 3 and −1; after the unit diagonal
    /// scaling the second Cholesky pivot is 1 − 2² = −3).
    #[test]
    fn an_indefinite_mass_matrix_is_reported_as_such() {
        let m = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
        let k = Mat::<f64>::identity(2, 2);
        let e = generalized_eigen(&m, &k).unwrap_err();
        assert_eq!(e, ModalError::MassNotPositiveDefinite { pivot: 1 });
        assert!(
            e.to_string()
                .starts_with("the mass matrix is not positive definite"),
            "{e}"
        );
    }

    /// A chain of three unit masses between walls with unit springs: ω² = 2 − √2, 2, 2 + √2
    /// (the standard fixed–fixed chain result, 2 − 2cos(jπ/4)).
    #[test]
    fn three_mass_chain_frequencies_and_orthogonality() {
        let m = Mat::<f64>::identity(3, 3);
        let k = Mat::from_fn(3, 3, |i, j| {
            if i == j {
                2.0
            } else if i.abs_diff(j) == 1 {
                -1.0
            } else {
                0.0
            }
        });
        let sys = LinearSystem::new(m, k, Damping::None).unwrap();
        let b = ModalBasis::new(&sys, ModeSelection::All).unwrap();
        let expected = [2.0 - 2f64.sqrt(), 2.0, 2.0 + 2f64.sqrt()];
        for j in 0..3 {
            assert!((b.omega[j] * b.omega[j] - expected[j]).abs() < 1e-14);
        }
        let ptmp = b.shapes.transpose() * sys.mass() * &b.shapes;
        for i in 0..3 {
            for j in 0..3 {
                let id = if i == j { 1.0 } else { 0.0 };
                assert!((ptmp[(i, j)] - id).abs() < 1e-14);
            }
        }
        assert_eq!(b.rigid, 0);
    }

    /// Two free masses joined by a spring: one rigid mode, one at ω² = k(1/m1 + 1/m2).
    #[expect(
        clippy::float_cmp,
        reason = "a free mode's frequency and damping are set to exactly zero"
    )]
    #[test]
    fn free_free_pair_has_one_rigid_mode() {
        let m = Mat::from_fn(2, 2, |i, j| if i == j { [1.0, 3.0][i] } else { 0.0 });
        let k = Mat::from_fn(2, 2, |i, j| if i == j { 5.0 } else { -5.0 });
        let sys = LinearSystem::new(m, k, Damping::Modal(ModalDamping::Uniform(0.01))).unwrap();
        let b = ModalBasis::new(&sys, ModeSelection::All).unwrap();
        assert_eq!(b.rigid, 1);
        assert_eq!(b.omega[0], 0.0);
        assert!((b.omega[1].powi(2) - 5.0 * (1.0 + 1.0 / 3.0)).abs() < 1e-12);
        assert_eq!(b.damping_ratio(0), 0.0);
        assert!((b.damping_ratio(1) - 0.01).abs() < 1e-15);
    }

    #[test]
    fn selection_errors() {
        let sys = LinearSystem::new(
            Mat::<f64>::identity(2, 2),
            Mat::<f64>::identity(2, 2),
            Damping::None,
        )
        .unwrap();
        assert!(matches!(
            ModalBasis::new(&sys, ModeSelection::Count(3)),
            Err(ModalError::TooManyModes { .. })
        ));
        assert!(matches!(
            ModalBasis::new(&sys, ModeSelection::Cutoff(0.5)),
            Err(ModalError::NoModesBelowCutoff { .. })
        ));
    }
}
