//! The direct receptance of a sparse structure: one sparse complex LU of the dynamic stiffness
//! per harmonic frequency, for damping that the modes do not diagonalise.
//!
//! At the fundamental Ω (rad/s) and harmonic `k ≥ 1`, with `w = kΩ`,
//!
//! ```text
//! D(w) = K − w² M + i w C                      (N/m, complex symmetric, not Hermitian)
//! X = D(w)⁻¹ [B | P_k]                          (m/N per column of unit weight / m)
//! Bᵀ H B = Bᵀ X_B,  Bᵀ H P_k = Bᵀ X_P,  Oᵀ H B = Oᵀ X_B,  Oᵀ H P_k = Oᵀ X_P
//! ```
//!
//! and the Ω-derivatives at fixed k from `dH/dΩ = −H D' H` with
//! `D' = dD/dΩ = k(−2kΩ M + i C)` (N·s/m): `d(BᵀHB)/dΩ = −X_Bᵀ D' X_B`,
//! `d(BᵀHP)/dΩ = −X_Bᵀ D' X_P` (plain transposes, since D is symmetric, `Hᵀ = H`).
//!
//! D has one sparsity pattern at every frequency (the union of the patterns of K, M and C),
//! so the symbolic LU (COLAMD column ordering, elimination tree, supernodes) is computed once,
//! when the receptance is built; each evaluation assembles the values, factorises them
//! numerically with partial pivoting and solves for the `n_e + 1` columns. A point costs
//! `H` sparse complex factorisations, against the O(h·n_e²·H) of the modal sum: this is the
//! exact path, for structures whose damping is a matrix that is not proportional.
//!
//! Harmonic 0 is the static case `w = 0`: `D = K`, singular for a free structure. There only
//! the elastic static flexibility acts, `G₀ = Σ_{ω_j > 0} φ_jφ_jᵀ/ω_j²` (rigid-body motion
//! carries no static load that is self-equilibrated, which [`crate::condense::receptance`] checks), and
//! it comes from the sparse static solves of [`crate::modes::lanczos::truncated_flexibility`] with only
//! the rigid-body modes deflated; being Ω-independent it is computed once.

use crate::condense::receptance::{CondensedBlocks, OutputBlocks};
use crate::structure::system::SparseVector;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuSymbolicParams, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, Triplet};
use faer::{Conj, Mat, Par};
use num_complex::Complex64;

/// Why a direct evaluation failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DirectError {
    /// The numeric LU of `D(kΩ)` met a zero pivot (an undamped mode exactly at `kΩ`), or the
    /// solution is not finite.
    Singular {
        /// The harmonic k.
        harmonic: usize,
    },
}

/// The sparse dynamic stiffness and its symbolic LU, with the attachment vectors (see the
/// module documentation).
#[derive(Debug, Clone)]
pub struct SparseDirect {
    /// The union pattern of K, M and C (n × n).
    pattern: SymbolicSparseColMat<usize>,
    /// K, M and C values on `pattern` (N/m, kg, N·s/m; zero where a matrix has no entry).
    k: Vec<f64>,
    m: Vec<f64>,
    c: Vec<f64>,
    symbolic: SymbolicLu<usize>,
    /// Element weight vectors (the columns of B).
    elements: Vec<SparseVector>,
    /// Output weight vectors (the columns of O).
    outputs: Vec<SparseVector>,
    /// Load vectors, one dense complex column per load (N).
    loads: Mat<Complex64>,
    /// Harmonic-0 blocks `BᵀG₀B`, `BᵀG₀P₀`, `OᵀG₀B`, `OᵀG₀P₀` (m/N, m), row-major as the
    /// condensed blocks.
    static_bb: Vec<f64>,
    static_bp: Vec<f64>,
    static_ob: Vec<f64>,
    static_op: Vec<f64>,
}

/// The values of `a` on the (sorted, superset) pattern `p`.
fn values_on(p: &SymbolicSparseColMat<usize>, a: Option<&SparseColMat<usize, f64>>) -> Vec<f64> {
    let mut out = vec![0.0; p.compute_nnz()];
    let Some(a) = a else { return out };
    let col_ptr = p.col_ptr();
    for j in 0..p.ncols() {
        let rows = &p.row_idx()[col_ptr[j]..col_ptr[j + 1]];
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            let pos = rows
                .binary_search(&i)
                .expect("the pattern holds every matrix's entries");
            out[col_ptr[j] + pos] += v;
        }
    }
    out
}

impl SparseDirect {
    /// Builds the pattern of `K − w²M + iwC` and its symbolic LU. `static_blocks` are the
    /// harmonic-0 blocks (`BᵀG₀B` n_e × n_e, `BᵀG₀P₀` n_e, `OᵀG₀B` n_o × n_e, `OᵀG₀P₀` n_o,
    /// row-major), computed by the caller from the static solves.
    ///
    /// # Panics
    /// If the matrices are not all `n × n`, or a weight vector or load is not of length n.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        k: &SparseColMat<usize, f64>,
        m: &SparseColMat<usize, f64>,
        c: Option<&SparseColMat<usize, f64>>,
        elements: Vec<SparseVector>,
        outputs: Vec<SparseVector>,
        loads: Mat<Complex64>,
        static_blocks: [Vec<f64>; 4],
    ) -> Result<Self, faer::sparse::FaerError> {
        let n = k.nrows();
        assert!(m.nrows() == n && c.is_none_or(|c| c.nrows() == n) && loads.nrows() == n);
        let mut t = Vec::with_capacity(k.compute_nnz() + m.compute_nnz());
        for a in [Some(k), Some(m), c].into_iter().flatten() {
            for j in 0..n {
                for &i in a.row_idx_of_col_raw(j) {
                    t.push(Triplet::new(i, j, 0.0f64));
                }
            }
        }
        let pattern = SparseColMat::try_new_from_triplets(n, n, &t)
            .expect("indices of valid matrices")
            .symbolic()
            .to_owned()
            .expect("a copy of a valid pattern");
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), LuSymbolicParams::default())?;
        let [static_bb, static_bp, static_ob, static_op] = static_blocks;
        Ok(Self {
            k: values_on(&pattern, Some(k)),
            m: values_on(&pattern, Some(m)),
            c: values_on(&pattern, c),
            pattern,
            symbolic,
            elements,
            outputs,
            loads,
            static_bb,
            static_bp,
            static_ob,
            static_op,
        })
    }

    /// `X = D(w)⁻¹ R` for the columns of `rhs` (overwritten), `w` in rad/s.
    fn solve(&self, w: f64, rhs: &mut Mat<Complex64>, harmonic: usize) -> Result<(), DirectError> {
        let vals: Vec<Complex64> = (0..self.k.len())
            .map(|p| Complex64::new(self.k[p] - w * w * self.m[p], w * self.c[p]))
            .collect();
        let d = SparseColMatRef::new(self.pattern.as_ref(), &vals);
        let mut mem = MemBuffer::new(StackReq::any_of(&[
            self.symbolic
                .factorize_numeric_lu_scratch::<Complex64>(Par::Seq, Default::default()),
            self.symbolic
                .solve_in_place_scratch::<Complex64>(rhs.ncols(), Par::Seq),
        ]));
        let mut numeric = NumericLu::<usize, Complex64>::new();
        let lu = self
            .symbolic
            .factorize_numeric_lu(
                &mut numeric,
                d,
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|_| DirectError::Singular { harmonic })?;
        let r0 = rhs.clone();
        lu.solve_in_place_with_conj(Conj::No, rhs.as_mut(), Par::Seq, MemStack::new(&mut mem));
        // One step of iterative refinement, X ← X + D⁻¹(R − DX): the sparse LU's threshold
        // pivoting leaves a backward error of some 1e-12 near a resonance, which the Newton
        // corrector sees as noise; one step brings it to the round-off of the residual.
        let mut d = r0 - self.mul_complex(&vals, rhs);
        lu.solve_in_place_with_conj(Conj::No, d.as_mut(), Par::Seq, MemStack::new(&mut mem));
        *rhs += &d;
        if rhs
            .col_iter()
            .any(|c| c.iter().any(|v| !v.re.is_finite() || !v.im.is_finite()))
        {
            return Err(DirectError::Singular { harmonic });
        }
        Ok(())
    }

    /// `D·X` for the complex values of D on the pattern.
    fn mul_complex(&self, vals: &[Complex64], x: &Mat<Complex64>) -> Mat<Complex64> {
        self.apply(x, |p, xj| vals[p] * xj)
    }

    /// `A·X` for A given by its real values on the pattern, X complex.
    fn mul(&self, vals: &[f64], x: &Mat<Complex64>) -> Mat<Complex64> {
        self.apply(x, |p, xj| xj * vals[p])
    }

    /// `Σ_p term(p, x_j)` into row `rows[p]` over the stored entries `p` of each column `j` of
    /// the pattern: the product of a matrix on the pattern with `x`.
    fn apply(
        &self,
        x: &Mat<Complex64>,
        term: impl Fn(usize, Complex64) -> Complex64,
    ) -> Mat<Complex64> {
        let mut out = Mat::<Complex64>::zeros(x.nrows(), x.ncols());
        let col_ptr = self.pattern.col_ptr();
        let rows = self.pattern.row_idx();
        for c in 0..x.ncols() {
            for j in 0..x.nrows() {
                let xj = x[(j, c)];
                for p in col_ptr[j]..col_ptr[j + 1] {
                    out[(rows[p], c)] += term(p, xj);
                }
            }
        }
        out
    }

    /// Evaluates the condensed and/or output blocks at the fundamental `omega` (rad/s) for
    /// harmonics `0..load_index.len()`; `load_index[k]` is the column of the load at harmonic k.
    pub fn blocks(
        &self,
        omega: f64,
        load_index: &[Option<usize>],
        mut condensed: Option<&mut CondensedBlocks>,
        mut outputs: Option<&mut OutputBlocks>,
    ) -> Result<(), DirectError> {
        let (ne, no) = (self.elements.len(), self.outputs.len());
        let n = self.loads.nrows();
        let z = Complex64::new(0.0, 0.0);
        let dot = |v: &SparseVector, x: &Mat<Complex64>, col: usize| -> Complex64 {
            v.entries().iter().map(|&(i, w)| x[(i, col)] * w).sum()
        };
        for (k, load) in load_index.iter().enumerate() {
            if k == 0 {
                if let Some(c) = condensed.as_deref_mut() {
                    for idx in 0..ne * ne {
                        c.bb[0][idx] = Complex64::new(self.static_bb[idx], 0.0);
                        c.d_bb[0][idx] = z;
                    }
                    for l in 0..ne {
                        c.bp[0][l] = match load {
                            Some(_) => Complex64::new(self.static_bp[l], 0.0),
                            None => z,
                        };
                        c.d_bp[0][l] = z;
                    }
                }
                if let Some(o) = outputs.as_deref_mut() {
                    for idx in 0..no * ne {
                        o.ob[0][idx] = Complex64::new(self.static_ob[idx], 0.0);
                    }
                    for oi in 0..no {
                        o.op[0][oi] = match load {
                            Some(_) => Complex64::new(self.static_op[oi], 0.0),
                            None => z,
                        };
                    }
                }
                continue;
            }
            let kf = k as f64;
            let w = kf * omega;
            let mut x = Mat::<Complex64>::zeros(n, ne + 1);
            for (l, b) in self.elements.iter().enumerate() {
                for &(i, v) in b.entries() {
                    x[(i, l)] += Complex64::new(v, 0.0);
                }
            }
            if let Some(c) = *load {
                x.col_mut(ne).copy_from(self.loads.col(c));
            }
            self.solve(w, &mut x, k)?;
            if let Some(cb) = condensed.as_deref_mut() {
                // D'X = k(−2kΩ MX + i CX).
                let mx = self.mul(&self.m, &x);
                let cx = self.mul(&self.c, &x);
                let dx = |i: usize, col: usize| -> Complex64 {
                    (mx[(i, col)] * (-2.0 * w) + cx[(i, col)] * Complex64::new(0.0, 1.0)) * kf
                };
                let xtdx = |a: usize, b: usize| -> Complex64 {
                    (0..n).map(|i| x[(i, a)] * dx(i, b)).sum()
                };
                for (l, bl) in self.elements.iter().enumerate() {
                    for m in 0..ne {
                        cb.bb[k][l * ne + m] = dot(bl, &x, m);
                        cb.d_bb[k][l * ne + m] = -xtdx(l, m);
                    }
                    if load.is_some() {
                        cb.bp[k][l] = dot(bl, &x, ne);
                        cb.d_bp[k][l] = -xtdx(l, ne);
                    } else {
                        cb.bp[k][l] = z;
                        cb.d_bp[k][l] = z;
                    }
                }
            }
            if let Some(o) = outputs.as_deref_mut() {
                for (oi, ov) in self.outputs.iter().enumerate() {
                    for l in 0..ne {
                        o.ob[k][oi * ne + l] = dot(ov, &x, l);
                    }
                    o.op[k][oi] = if load.is_some() { dot(ov, &x, ne) } else { z };
                }
            }
        }
        Ok(())
    }
}
