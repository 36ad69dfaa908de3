//! Sparse modal analysis of the lowest modes, and sparse static solves.
//!
//! **Eigenproblem.** `K φ = λ M φ`, `λ = ω²`, for the `nev` smallest λ. With a shift
//! `σ = −s < 0` below the whole spectrum (K ≥ 0), `A = K + sM` is positive definite; its
//! sparse supernodal Cholesky factor (AMD ordering `P`) gives `P A Pᵀ = L Lᵀ`, and the
//! operator
//!
//! ```text
//! S = L⁻¹ P M Pᵀ L⁻ᵀ        (symmetric, positive definite)
//! ```
//!
//! has the eigenpairs `S y = θ y` with `θ = 1/(λ + s)` and `φ = Pᵀ L⁻ᵀ y / √θ`
//! (M-normalised: `φᵀMφ = yᵀ S y / θ = 1`). The smallest λ — rigid-body modes first, at
//! `θ = 1/s` — are the largest θ, which the Krylov–Schur restarted Lanczos of
//! `faer::matrix_free::eigen::partial_self_adjoint_eigen` finds (full reorthogonalisation,
//! locking of converged Ritz pairs).
//!
//! The shift is chosen in two stages: a first, loose run at `s₀ = 10⁻¹⁰·max_i K_ii/M_ii`
//! (safely positive definite, any rigid modes at the top) locates the lowest elastic
//! eigenvalue `λ₁`; the run that gives the modes uses `s = λ₁/2`, so that the rigid modes sit
//! at `θ = 2/λ₁`, three times above the first elastic one, and the Lanczos tolerance, absolute
//! in faer, can be set relative to the wanted θ. Two Rayleigh–Ritz steps of subspace iteration
//! with the exact K and M (`X = A⁻¹ M Φ`, `XᵀKX v = λ XᵀMX v`; Bathe, *Finite Element
//! Procedures*, §11.6) then polishes the pairs and makes `ΦᵀMΦ = I` to round-off.
//!
//! **Static solves.** The flexibility of the truncated modes `G_res = Σ_{j>h, ω_j>0} φ_j φ_jᵀ /
//! ω_j²` applied to a load `r` is `K⁻¹ r̃` with the load deflated of the retained modes,
//! `r̃ = (I − MΦ_hΦ_hᵀ) r`, when K is regular. For a free–free structure the rigid-body modes
//! are among the deflated ones (inertia relief), and `x` is the fixed point of
//! `x ← x + A⁻¹(r̃ − Kx)` with `A = K + sM`: on a truncated mode the iteration contracts by
//! `s/(ω_j² + s)`, so with `s = 10⁻³ ω₁²` each step gains three digits or more. The retained
//! modes' component of `x` is removed at every step ([`truncated_flexibility`]).

use crate::modes::modal::ModalError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::matrix_free::eigen::{
    partial_self_adjoint_eigen, partial_self_adjoint_eigen_scratch, PartialEigenParams,
};
use faer::matrix_free::LinOp;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SupernodalLltRef, CholeskySymbolicParams, LltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, MatMut, MatRef, Par, Side};

/// The sparse Cholesky factorisation `P A Pᵀ = L Lᵀ` of a symmetric positive definite `A`
/// (supernodal, AMD ordering).
#[derive(Debug)]
pub struct SparseCholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    fwd: Vec<usize>,
}

impl SparseCholesky {
    /// Factorises `a` (full or lower storage; the lower triangle is read). `None` when `a` is
    /// not numerically positive definite.
    pub fn new(a: &SparseColMat<usize, f64>) -> Option<Self> {
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            },
        )
        .ok()?;
        let mut values = vec![0.0; symbolic.len_val()];
        let mut mem = MemBuffer::new(
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
        );
        symbolic
            .factorize_numeric_llt(
                &mut values,
                a.as_ref(),
                Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .ok()?;
        let n = a.nrows();
        let fwd = match symbolic.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..n).collect(),
        };
        Some(Self {
            symbolic,
            values,
            fwd,
        })
    }

    /// Number of rows.
    pub fn dim(&self) -> usize {
        self.fwd.len()
    }

    /// Stored entries of L (a measure of the fill and of the memory).
    pub fn factor_entries(&self) -> usize {
        self.values.len()
    }

    /// `X ← A⁻¹ X`.
    pub fn solve_in_place(&self, x: MatMut<'_, f64>) {
        let llt = LltRef::new(&self.symbolic, &self.values);
        let mut mem = MemBuffer::new(llt.solve_in_place_scratch::<f64>(x.ncols(), Par::Seq));
        llt.solve_in_place_with_conj(Conj::No, x, Par::Seq, MemStack::new(&mut mem));
    }

    fn supernodal(&self) -> SupernodalLltRef<'_, usize, f64> {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => SupernodalLltRef::new(s, &self.values),
            SymbolicCholeskyRaw::Simplicial(_) => unreachable!("supernodal factorisation forced"),
        }
    }

    fn scratch(&self, k: usize) -> MemBuffer {
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => {
                MemBuffer::new(s.solve_in_place_scratch::<f64>(k, Par::Seq))
            }
            SymbolicCholeskyRaw::Simplicial(_) => unreachable!("supernodal factorisation forced"),
        }
    }

    /// `X ← L⁻¹ X` (permuted coordinates).
    fn l_solve(&self, x: MatMut<'_, f64>) {
        let mut mem = self.scratch(x.ncols());
        self.supernodal()
            .l_solve_with_conj(Conj::No, x, Par::Seq, MemStack::new(&mut mem));
    }

    /// `X ← L⁻ᵀ X` (permuted coordinates).
    fn lt_solve(&self, x: MatMut<'_, f64>) {
        let mut mem = self.scratch(x.ncols());
        self.supernodal().l_transpose_solve_with_conj(
            Conj::No,
            x,
            Par::Seq,
            MemStack::new(&mut mem),
        );
    }
}

/// `A + c B` for matrices in full storage.
pub fn add_scaled(
    a: &SparseColMat<usize, f64>,
    b: &SparseColMat<usize, f64>,
    c: f64,
) -> SparseColMat<usize, f64> {
    let mut t = Vec::with_capacity(a.compute_nnz() + b.compute_nnz());
    for (m, f) in [(a, 1.0), (b, c)] {
        for j in 0..m.ncols() {
            for (&i, &v) in m.row_idx_of_col_raw(j).iter().zip(m.val_of_col(j)) {
                t.push(Triplet::new(i, j, f * v));
            }
        }
    }
    SparseColMat::try_new_from_triplets(a.nrows(), a.ncols(), &t).expect("valid indices")
}

/// `S = L⁻¹ P M Pᵀ L⁻ᵀ` (see the module documentation).
#[derive(Debug)]
struct ShiftInvert<'a> {
    factor: &'a SparseCholesky,
    mass: &'a SparseColMat<usize, f64>,
}

impl ShiftInvert<'_> {
    /// `Pᵀ L⁻ᵀ Y`: from the operator's coordinates to the structure's DOFs.
    fn to_dofs(&self, y: MatRef<'_, f64>) -> Mat<f64> {
        let mut z = y.to_owned();
        self.factor.lt_solve(z.as_mut());
        let mut w = Mat::<f64>::zeros(z.nrows(), z.ncols());
        for c in 0..z.ncols() {
            for (i, &f) in self.factor.fwd.iter().enumerate() {
                w[(f, c)] = z[(i, c)];
            }
        }
        w
    }
}

impl LinOp<f64> for ShiftInvert<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> faer::dyn_stack::StackReq {
        faer::dyn_stack::StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.factor.dim()
    }
    fn ncols(&self) -> usize {
        self.factor.dim()
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _s: &mut MemStack) {
        let w = self.to_dofs(rhs);
        let u = crate::structure::sparse::mul(self.mass, w.as_ref());
        let mut out = out;
        for c in 0..u.ncols() {
            for (i, &f) in self.factor.fwd.iter().enumerate() {
                out[(i, c)] = u[(f, c)];
            }
        }
        self.factor.l_solve(out);
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, s: &mut MemStack) {
        self.apply(out, rhs, par, s)
    }
}

/// The lowest eigenpairs found by [`lowest_modes`].
#[derive(Debug, Clone)]
pub struct SparseModes {
    /// Eigenvalues λ = ω² ((rad/s)²), ascending, as Rayleigh quotients with the exact K, M.
    pub lambda: Vec<f64>,
    /// Mode shapes, M-normalised, one per column (n × nev).
    pub shapes: Mat<f64>,
    /// The final shift s (the factorised matrix is K + sM).
    pub shift: f64,
    /// Lanczos operator applications (sparse triangular solve pairs) of the final run.
    pub restarts_ok: bool,
    /// Entries of the Cholesky factor of K + sM.
    pub factor_entries: usize,
}

/// Runs the Lanczos of `S` for `nev` pairs at shift `s`, returning (λ, φ) unsorted-safe
/// (ascending λ). `rel_tol` is relative to the largest wanted θ.
fn lanczos(
    factor: &SparseCholesky,
    mass: &SparseColMat<usize, f64>,
    nev: usize,
    s: f64,
    theta_scale: f64,
    rel_tol: f64,
) -> Result<(Vec<f64>, Mat<f64>), ModalError> {
    let n = factor.dim();
    let op = ShiftInvert { factor, mass };
    let params = PartialEigenParams {
        min_dim: (2 * nev).max(nev + 16).min(n - 1),
        max_dim: (3 * nev).max(nev + 32).max(64).min(n - 1),
        max_restarts: 400,
        ..Default::default()
    };
    // A deterministic start vector with a component on every DOF (a structure's modes are
    // never orthogonal to it by accident the way they can be to a constant vector).
    let v0 = faer::Col::<f64>::from_fn(n, |i| 1.0 + ((i as f64 * 0.618_033_988_75) % 1.0));
    let mut vecs = Mat::<f64>::zeros(n, nev);
    let mut vals = vec![0.0; nev];
    let mut mem = MemBuffer::new(partial_self_adjoint_eigen_scratch::<f64>(
        &op,
        nev,
        Par::Seq,
        params,
    ));
    let info = partial_self_adjoint_eigen(
        vecs.as_mut(),
        &mut vals,
        &op,
        v0.as_ref(),
        rel_tol * theta_scale,
        Par::Seq,
        MemStack::new(&mut mem),
        params,
    );
    let got = info.n_converged_eigen;
    if got == 0 {
        return Err(ModalError::EigenFailed);
    }
    let y = vecs.subcols(0, got);
    let phi = op.to_dofs(y);
    let lam: Vec<f64> = vals[..got].iter().map(|&t| 1.0 / t - s).collect();
    Ok((lam, phi))
}

/// Rayleigh–Ritz of `K φ = λ M φ` on the span of `X` (n × p), by a scaled Cholesky of `XᵀMX`;
/// returns ascending λ and M-normalised φ.
pub fn rayleigh_ritz(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    x: &Mat<f64>,
) -> Result<(Vec<f64>, Mat<f64>), ModalError> {
    let kx = crate::structure::sparse::mul(k, x.as_ref());
    let mx = crate::structure::sparse::mul(m, x.as_ref());
    let kr = x.transpose() * &kx;
    let mr = x.transpose() * &mx;
    let (lam, v) = crate::modes::modal::generalized_eigen(&mr, &kr)?;
    Ok((lam, x * &v))
}

/// True when `|φᵀKφ| ≤ tol·|φ|ᵀ|K||φ|` (see [`crate::modes::modal::RIGID_TOLERANCE`]).
pub fn is_null_mode(k: &SparseColMat<usize, f64>, phi: faer::ColRef<'_, f64>, tol: f64) -> bool {
    let (mut q, mut s) = (0.0, 0.0);
    for j in 0..k.ncols() {
        let pj = phi[j];
        if pj == 0.0 {
            continue;
        }
        for (&i, &v) in k.row_idx_of_col_raw(j).iter().zip(k.val_of_col(j)) {
            let t = phi[i] * v * pj;
            q += t;
            s += t.abs();
        }
    }
    q.abs() <= tol * s
}

/// The `nev` lowest eigenpairs of `K φ = λ M φ` (see the module documentation), with the
/// factorisation of `K + sM` that produced them, for the static solves that follow.
///
/// # Panics
/// If `nev == 0` or `nev + 32 ≥ n` (the caller uses the dense path for such small problems).
pub fn lowest_modes(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    nev: usize,
) -> Result<(SparseModes, SparseCholesky), ModalError> {
    let n = k.nrows();
    assert!(
        nev > 0 && nev + 32 < n,
        "sparse eigensolve of {nev} modes of {n}"
    );
    let diag = |a: &SparseColMat<usize, f64>, j: usize| {
        let rows = a.row_idx_of_col_raw(j);
        rows.binary_search(&j)
            .map(|p| a.val_of_col(j)[p])
            .unwrap_or(0.0)
    };
    let top = (0..n)
        .map(|j| diag(k, j) / diag(m, j))
        .fold(0.0f64, f64::max);
    if !top.is_finite() || top <= 0.0 {
        return Err(ModalError::EigenFailed);
    }
    // Stage 1: locate the first elastic eigenvalue.
    let s0 = 1e-10 * top;
    let a0 = add_scaled(k, m, s0);
    let f0 = SparseCholesky::new(&a0).ok_or(ModalError::NegativeStiffness {
        mode: 0,
        value: -s0,
    })?;
    let nev0 = nev.min(12);
    let (lam0, phi0) = lanczos(&f0, m, nev0, s0, 1.0 / s0, 1e-9)?;
    let first_elastic = (0..lam0.len())
        .filter(|&j| !is_null_mode(k, phi0.col(j), crate::modes::modal::RIGID_TOLERANCE * 1e3))
        .map(|j| lam0[j])
        .fold(f64::INFINITY, f64::min);
    let (s, factor) = if first_elastic.is_finite() && first_elastic > 2.0 * s0 {
        let s = 0.5 * first_elastic;
        let a = add_scaled(k, m, s);
        match SparseCholesky::new(&a) {
            Some(f) => (s, f),
            None => (s0, f0),
        }
    } else {
        (s0, f0)
    };
    // Stage 2: the wanted pairs, with a few guard pairs so that the last wanted one is
    // converged as well as the first.
    let guard = (nev / 5).max(4);
    let want = (nev + guard).min(n - 33);
    let (lam, phi) = lanczos(&factor, m, want, s, 1.0 / s, 1e-12)?;
    if lam.len() < nev {
        return Err(ModalError::EigenFailed);
    }
    // Rayleigh–Ritz polish with X = A⁻¹ M Φ, twice (as the dense path refines its low modes).
    let _ = lam;
    let mut phi_r = phi;
    let mut lam_r = Vec::new();
    for _ in 0..2 {
        let mut x = crate::structure::sparse::mul(m, phi_r.as_ref());
        factor.solve_in_place(x.as_mut());
        let (l, p) = rayleigh_ritz(k, m, &x)?;
        lam_r = l;
        phi_r = p;
    }
    let lambda: Vec<f64> = lam_r[..nev].to_vec();
    let shapes = phi_r.subcols(0, nev).to_owned();
    let factor_entries = factor.factor_entries();
    Ok((
        SparseModes {
            lambda,
            shapes,
            shift: s,
            restarts_ok: true,
            factor_entries,
        },
        factor,
    ))
}

/// Relative size of a correction at which the static refinement of [`truncated_flexibility`]
/// has converged.
pub const REFINEMENT_TOLERANCE: f64 = 1e-15;

/// Most steps of the static refinement of [`truncated_flexibility`].
pub const MAX_REFINEMENTS: usize = 60;

/// `G_res R = Σ_{j>h, ω_j>0} φ_j φ_jᵀ R / ω_j²` for the columns of `rhs`, the static
/// flexibility of the modes beyond the retained ones `Φ_h` (n × h, M-normalised, rigid-body
/// modes first, `rigid` of them), by sparse static solves (see the module documentation).
///
/// The load is deflated before the solve, `R̃ = (I − MΦ_hΦ_hᵀ) R`, and the solution after it,
/// `x ← (I − Φ_hΦ_hᵀM) x`, so that no cancellation between `K⁻¹R` and the retained modes' part
/// loses digits. The solve is iterative refinement preconditioned by `A = K + sM`:
/// `x ← x + (I − Φ_hΦ_hᵀM) A⁻¹ (I − MΦ_hΦ_hᵀ)(R̃ − Kx)`, with `s = 0` (A = K) when there are no
/// rigid-body modes and `s = 10⁻³ first_elastic` otherwise (inertia relief: the iteration
/// contracts by `s/(ω_j² + s)` on the truncated modes); it stops when a correction is below
/// [`REFINEMENT_TOLERANCE`] of the solution, when a correction no longer halves (the solve's
/// round-off floor: with `A = K` the second correction is already there), or after
/// [`MAX_REFINEMENTS`] steps.
pub fn truncated_flexibility(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    retained: MatRef<'_, f64>,
    rigid: usize,
    first_elastic: f64,
    rhs: &Mat<f64>,
) -> Result<Mat<f64>, ModalError> {
    let mphi = crate::structure::sparse::mul(m, retained);
    // Load deflation: r ← r − MΦ (Φᵀ r).
    let deflate_load = |r: &mut Mat<f64>| {
        let c = retained.transpose() * &*r;
        *r -= &mphi * &c;
    };
    // Displacement deflation: x ← x − Φ (Φᵀ M x) = x − Φ ((MΦ)ᵀ x).
    let deflate_disp = |x: &mut Mat<f64>| {
        let c = mphi.transpose() * &*x;
        *x -= retained * &c;
    };
    let s = if rigid > 0 { 1e-3 * first_elastic } else { 0.0 };
    let f = if s > 0.0 {
        SparseCholesky::new(&add_scaled(k, m, s))
    } else {
        SparseCholesky::new(k)
    }
    .ok_or(ModalError::EigenFailed)?;
    let mut r = rhs.clone();
    deflate_load(&mut r);
    let mut x = Mat::<f64>::zeros(rhs.nrows(), rhs.ncols());
    let mut previous = f64::INFINITY;
    for it in 0..MAX_REFINEMENTS {
        let mut d = &r - crate::structure::sparse::mul(k, x.as_ref());
        deflate_load(&mut d);
        f.solve_in_place(d.as_mut());
        deflate_disp(&mut d);
        x += &d;
        let size = d.norm_l2();
        // Converged, or at the round-off floor: a correction that no longer halves is the
        // solve's own rounding (the contraction `s/(ω_j² + s)` is at most 1e-3 above it).
        if it >= 1 && (size <= REFINEMENT_TOLERANCE * x.norm_l2() || size > 0.5 * previous) {
            break;
        }
        previous = size;
    }
    Ok(x)
}
