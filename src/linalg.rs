//! Dense kernels that faer does not cover as this crate needs them, and the dense LU solve
//! that every layer above uses ([`DenseLu`], reusable and allocation-free, and
//! [`lu_solve_in_place`]: faer's partial-pivot LU with a typed [`LuError`] instead of a silent
//! non-finite result).
//!
//! [`eigenvalues`] computes the eigenvalues of a real nonsymmetric matrix by Householder
//! reduction to upper Hessenberg form and the Francis double-shift QR iteration (Golub & Van
//! Loan, *Matrix Computations*, 4th ed., Alg. 7.4.2 and 7.5.2), with exceptional shifts and an
//! iteration limit. It exists because faer 0.24's nonsymmetric eigenvalue routine can fail to
//! terminate on monodromy matrices whose multipliers cluster near the unit circle; here a
//! failure to converge is an error, never a hang.

use faer::Mat;
use num_complex::Complex64;
use thiserror::Error;

/// The QR iteration did not converge.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("the QR iteration for the eigenvalues did not converge after {iterations} iterations")]
pub struct EigenError {
    /// The iterations made before giving up.
    pub iterations: usize,
}

/// A dense LU factorisation met a singular (or numerically singular) matrix.
///
/// `A = P L U` with partial pivoting: the solve is declared singular when its result is not
/// finite, and the error names the pivot `u_kk` that made it so: the first exactly zero or NaN
/// pivot (where the elimination broke down), else the smallest in magnitude (an underflow, or a
/// NaN/∞ already present in `A`).
#[derive(Debug, Error, Clone, Copy, PartialEq)]
#[error(
    "singular {n}×{n} matrix: pivot {pivot} of the LU factorisation is {size} \
     (largest pivot {largest})",
    size = crate::limits::Sig(*size),
    largest = crate::limits::Sig(*largest)
)]
pub struct LuError {
    /// Order `n` of the matrix.
    pub n: usize,
    /// Index `k` (0-based) of that pivot.
    pub pivot: usize,
    /// `|u_kk|`, the magnitude of that pivot (NaN when the matrix held a NaN).
    pub size: f64,
    /// `max_k |u_kk|`, the largest pivot magnitude, for scale.
    pub largest: f64,
}

/// Solves `A X = B` in place by LU with partial pivoting (`b`, `n × m`, is overwritten by
/// `X`), with a one-off [`DenseLu`]; keep a [`DenseLu`] instead where the solve repeats.
///
/// # Errors
/// [`LuError`] when `X` is not finite: a pivot is zero, underflowed, or `A` or `B` held a
/// non-finite entry. `b` then holds the non-finite result.
///
/// # Panics
/// When `a` is not square or `b` has not `a.nrows()` rows.
pub fn lu_solve_in_place(a: &Mat<f64>, b: &mut Mat<f64>) -> Result<(), LuError> {
    let mut lu = DenseLu::new(a.nrows());
    lu.factor_solve(a, b)
}

/// A reusable dense LU factorisation with partial pivoting, `P A = L U`, that owns its storage:
/// factoring a matrix of the size it was made for, and solving with it, allocate nothing.
///
/// The arithmetic is faer's own (`lu_in_place` and the triangular solves that
/// `faer::linalg::solvers::PartialPivLu` calls, with the same parallelism and parameters), so the results are the
/// same bits as `a.partial_piv_lu().solve_in_place(b)`; only the allocation of the factors,
/// the permutation and the scratch space on every call is gone. `L` (unit diagonal, strictly
/// below) and `U` (on and above the diagonal) share one matrix.
pub struct DenseLu {
    lu: Mat<f64>,
    fwd: Vec<usize>,
    bwd: Vec<usize>,
    mem: faer::dyn_stack::MemBuffer,
    /// Right-hand-side columns the scratch space is sized for.
    columns: usize,
    factored: bool,
}

impl std::fmt::Debug for DenseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseLu")
            .field("order", &self.order())
            .field("factored", &self.factored)
            .finish_non_exhaustive()
    }
}

impl Clone for DenseLu {
    fn clone(&self) -> Self {
        let mut c = Self::new(self.lu.nrows());
        c.lu.copy_from(&self.lu);
        c.fwd.clone_from(&self.fwd);
        c.bwd.clone_from(&self.bwd);
        c.factored = self.factored;
        c
    }
}

impl DenseLu {
    /// Storage for `n × n` matrices and single-column right-hand sides.
    pub fn new(n: usize) -> Self {
        Self {
            lu: Mat::zeros(n, n),
            fwd: vec![0; n],
            bwd: vec![0; n],
            mem: faer::dyn_stack::MemBuffer::new(Self::scratch(n, 1)),
            columns: 1,
            factored: false,
        }
    }

    fn scratch(n: usize, columns: usize) -> faer::dyn_stack::StackReq {
        use faer::linalg::lu::partial_pivoting::{factor, solve};
        let par = faer::get_global_parallelism();
        factor::lu_in_place_scratch::<usize, f64>(n, n, par, Default::default())
            .or(solve::solve_in_place_scratch::<usize, f64>(n, columns, par))
    }

    /// Order of the matrices this storage holds.
    pub fn order(&self) -> usize {
        self.lu.nrows()
    }

    /// True after a [`factor`](Self::factor), until [`clear`](Self::clear).
    pub fn is_factored(&self) -> bool {
        self.factored
    }

    /// Forgets the factorisation (the storage is kept).
    pub fn clear(&mut self) {
        self.factored = false;
    }

    /// Factors the square matrix `a` (copied; storage regrown if its order changed).
    pub fn factor(&mut self, a: &Mat<f64>) {
        use faer::linalg::lu::partial_pivoting::factor;
        let n = a.nrows();
        assert_eq!(n, a.ncols(), "LU of a non-square matrix");
        if n != self.order() {
            *self = Self::new(n);
        }
        self.lu.copy_from(a);
        factor::lu_in_place(
            self.lu.as_mut(),
            &mut self.fwd,
            &mut self.bwd,
            faer::get_global_parallelism(),
            faer::dyn_stack::MemStack::new(&mut self.mem),
            Default::default(),
        );
        self.factored = true;
    }

    /// Solves `A X = B` in place with the factorisation of `A`.
    ///
    /// # Errors
    /// [`LuError`] naming the smallest pivot when `X` is not finite.
    ///
    /// # Panics
    /// Without a factorisation, or when `b` has not `order()` rows.
    pub fn solve_in_place(&mut self, b: &mut Mat<f64>) -> Result<(), LuError> {
        use faer::linalg::lu::partial_pivoting::solve;
        assert!(self.factored, "DenseLu::solve_in_place before factor");
        let n = self.order();
        assert_eq!(
            b.nrows(),
            n,
            "LU solve: right-hand side has the wrong length"
        );
        if b.ncols() > self.columns {
            self.columns = b.ncols();
            self.mem = faer::dyn_stack::MemBuffer::new(Self::scratch(n, self.columns));
        }
        // SAFETY: `fwd` and `bwd` are the mutually inverse permutation that `lu_in_place`
        // wrote for this factorisation.
        let perm = unsafe { faer::perm::PermRef::new_unchecked(&self.fwd, &self.bwd, n) };
        solve::solve_in_place_with_conj(
            self.lu.as_ref(),
            self.lu.as_ref(),
            perm,
            faer::Conj::No,
            b.as_mut(),
            faer::get_global_parallelism(),
            faer::dyn_stack::MemStack::new(&mut self.mem),
        );
        if b.col_iter().all(|c| c.iter().all(|v| v.is_finite())) {
            Ok(())
        } else {
            Err(self.smallest_pivot())
        }
    }

    /// Factors `a` and solves `A X = B` in place ([`factor`](Self::factor) then
    /// [`solve_in_place`](Self::solve_in_place)).
    ///
    /// # Errors
    /// [`LuError`] naming the smallest pivot when `X` is not finite.
    pub fn factor_solve(&mut self, a: &Mat<f64>, b: &mut Mat<f64>) -> Result<(), LuError> {
        self.factor(a);
        self.solve_in_place(b)
    }

    /// The pivot `u_kk` that broke the factorisation (first zero or NaN, else the smallest), as an [`LuError`].
    pub fn smallest_pivot(&self) -> LuError {
        pivot_of(self.lu.as_ref())
    }
}

/// The first zero or NaN diagonal entry of `u`, or else its smallest-magnitude one.
fn pivot_of(u: faer::MatRef<'_, f64>) -> LuError {
    let n = u.nrows().min(u.ncols());
    let mut pivot = 0;
    let mut size = f64::INFINITY;
    let mut largest: f64 = 0.0;
    let mut broken = false;
    for k in 0..n {
        let d = u[(k, k)].abs();
        largest = largest.max(d);
        // The first exactly zero or NaN pivot is where the elimination broke down (the later
        // ones are NaN from its division); otherwise the smallest pivot.
        if !broken && (d.is_nan() || d < size) {
            pivot = k;
            size = d;
            // `d` is a magnitude: not positive means zero or NaN.
            broken = d.is_nan() || d <= 0.0;
        }
    }
    LuError {
        n,
        pivot,
        size,
        largest,
    }
}

/// Householder reduction of `a` (n × n, row-major `a[i*n + j]`) to upper Hessenberg form, in
/// place (the similarity is not accumulated).
fn hessenberg(a: &mut [f64], n: usize) {
    let mut v = vec![0.0; n];
    let mut w = vec![0.0; n];
    for k in 0..n.saturating_sub(2) {
        let alpha: f64 = (k + 1..n)
            .map(|i| a[i * n + k] * a[i * n + k])
            .sum::<f64>()
            .sqrt();
        if alpha == 0.0 {
            continue;
        }
        let x0 = a[(k + 1) * n + k];
        let sign = if x0 >= 0.0 { 1.0 } else { -1.0 };
        for i in k + 1..n {
            v[i] = a[i * n + k];
        }
        v[k + 1] += sign * alpha;
        let vnorm2: f64 = (k + 1..n).map(|i| v[i] * v[i]).sum();
        if vnorm2 == 0.0 {
            continue;
        }
        let beta = 2.0 / vnorm2;
        // A ← (I − βvvᵀ) A: rows k+1.., and only columns k.. (the columns before k are
        // already zero below the subdiagonal). Row-wise, so that every access is contiguous.
        let wk = &mut w[k..n];
        wk.fill(0.0);
        for i in k + 1..n {
            let vi = v[i];
            for (wj, aij) in wk.iter_mut().zip(&a[i * n + k..(i + 1) * n]) {
                *wj += vi * aij;
            }
        }
        for i in k + 1..n {
            let f = beta * v[i];
            for (aij, wj) in a[i * n + k..(i + 1) * n].iter_mut().zip(wk.iter()) {
                *aij -= f * wj;
            }
        }
        // A ← A (I − βvvᵀ): every row, columns k+1...
        let vk = &v[k + 1..n];
        for i in 0..n {
            let row = &mut a[i * n + k + 1..(i + 1) * n];
            let s = beta * row.iter().zip(vk).map(|(x, y)| x * y).sum::<f64>();
            for (aij, vj) in row.iter_mut().zip(vk) {
                *aij -= s * vj;
            }
        }
        for i in k + 2..n {
            a[i * n + k] = 0.0;
        }
    }
}

/// Eigenvalues of a real square matrix, complex pairs as conjugates (real eigenvalues have an
/// exactly zero imaginary part): Householder reduction to Hessenberg form, then the
/// double-shift QR iteration. A subdiagonal entry is set to zero when it is negligible beside
/// its two diagonal neighbours, which keeps the eigenvalues of a graded (badly scaled) matrix
/// accurate.
///
/// # Panics
/// If `m` is not square.
pub fn eigenvalues(m: &Mat<f64>) -> Result<Vec<Complex64>, EigenError> {
    let n = m.nrows();
    assert_eq!(n, m.ncols(), "eigenvalues of a non-square matrix");
    eigenvalues_row_major(
        (0..n * n).map(|idx| m[(idx / n, idx % n)]).collect(),
        n,
        Deflation::Relative,
    )
}

/// When the QR iteration sets a subdiagonal entry of the Hessenberg form to zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Deflation {
    /// Negligible beside its two diagonal neighbours (their sum unchanged by adding it).
    Relative,
    /// That, or below ε times `Σ|h_ij|` of the Hessenberg form: a perturbation of the size
    /// of the rounding in every QR step, so the backward error is that of the QR iteration.
    /// For a balanced matrix only, whose entries share one scale: the eigenvalues far below
    /// ε‖M‖ in modulus are then not resolved, and a cluster of them (the fast modes'
    /// multipliers of a damped structure) deflates at once, where the relative test alone
    /// spends about one iteration of the whole active block on each. On a graded matrix the
    /// norm-wise test perturbs the small-scale part: on the default vehicle's 500-state
    /// physical monodromy it moved multipliers by 5e-8.
    NormWise,
}

/// [`eigenvalues`] of the n × n matrix held row-major in `a` (`a[i·n + j]`), which it works
/// on in place, with the deflation test `deflation`.
///
/// # Panics
/// If `a` does not hold n × n entries.
#[expect(
    clippy::float_cmp,
    reason = "the standard deflation test: the subdiagonal is negligible when adding it does not change s in floating point"
)]
pub fn eigenvalues_row_major(
    mut a: Vec<f64>,
    n: usize,
    deflation: Deflation,
) -> Result<Vec<Complex64>, EigenError> {
    assert_eq!(a.len(), n * n, "eigenvalues of a non-square matrix");
    hessenberg(&mut a, n);
    let at = |a: &Vec<f64>, i: usize, j: usize| a[i * n + j];
    let mut out = vec![Complex64::new(0.0, 0.0); n];
    let anorm: f64 = (0..n)
        .flat_map(|i| (i.saturating_sub(1)..n).map(move |j| (i, j)))
        .map(|(i, j)| a[i * n + j].abs())
        .sum();
    let norm_wise = deflation == Deflation::NormWise;
    let max_iterations = 30 * n.max(1);
    let mut total_iterations = 0;
    let mut nn = n as isize - 1;
    let mut t = 0.0;
    while nn >= 0 {
        let mut its = 0;
        loop {
            let u = nn as usize;
            // Find a negligible subdiagonal element.
            let mut l = u;
            while l > 0 {
                let mut s = at(&a, l - 1, l - 1).abs() + at(&a, l, l).abs();
                if s == 0.0 {
                    s = anorm;
                }
                let sub = at(&a, l, l - 1).abs();
                if sub + s == s || (norm_wise && sub <= f64::EPSILON * anorm) {
                    a[l * n + l - 1] = 0.0;
                    break;
                }
                l -= 1;
            }
            let x = at(&a, u, u);
            if l == u {
                out[u] = Complex64::new(x + t, 0.0);
                nn -= 1;
                break;
            }
            let y = at(&a, u - 1, u - 1);
            let w = at(&a, u, u - 1) * at(&a, u - 1, u);
            if l + 1 == u {
                // A 2 × 2 block: two real eigenvalues or a complex pair.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                let xs = x + t;
                if q >= 0.0 {
                    let z = p + z.copysign(p);
                    out[u - 1] = Complex64::new(xs + z, 0.0);
                    out[u] = Complex64::new(if z != 0.0 { xs - w / z } else { xs + z }, 0.0);
                } else {
                    out[u - 1] = Complex64::new(xs + p, z);
                    out[u] = Complex64::new(xs + p, -z);
                }
                nn -= 2;
                break;
            }
            if its >= max_iterations {
                return Err(EigenError {
                    iterations: total_iterations,
                });
            }
            let (mut x, mut y, mut w) = (x, y, w);
            if its == 10 || its == 20 {
                // Exceptional shift.
                t += x;
                for i in 0..=u {
                    a[i * n + i] -= x;
                }
                let s = at(&a, u, u - 1).abs() + at(&a, u - 1, u - 2).abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            total_iterations += 1;
            // Look for two consecutive small subdiagonal elements.
            let mut m = u - 2;
            let (mut p, mut q, mut r);
            loop {
                let z = at(&a, m, m);
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / at(&a, m + 1, m) + at(&a, m, m + 1);
                q = at(&a, m + 1, m + 1) - z - rr - ss;
                r = at(&a, m + 2, m + 1);
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let uu = at(&a, m, m - 1).abs() * (q.abs() + r.abs());
                let vv =
                    p.abs() * (at(&a, m - 1, m - 1).abs() + z.abs() + at(&a, m + 1, m + 1).abs());
                if uu + vv == vv {
                    break;
                }
                m -= 1;
            }
            for i in m + 2..=u {
                a[i * n + i - 2] = 0.0;
                if i != m + 2 {
                    a[i * n + i - 3] = 0.0;
                }
            }
            // The double QR step on rows l..=u and columns m..=u.
            let mut k = m;
            while k < u {
                let mut xk = 0.0;
                if k != m {
                    p = at(&a, k, k - 1);
                    q = at(&a, k + 1, k - 1);
                    r = if k + 1 != u {
                        at(&a, k + 2, k - 1)
                    } else {
                        0.0
                    };
                    xk = p.abs() + q.abs() + r.abs();
                    if xk != 0.0 {
                        p /= xk;
                        q /= xk;
                        r /= xk;
                    }
                }
                let s = (p * p + q * q + r * r).sqrt().copysign(p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            a[k * n + k - 1] = -a[k * n + k - 1];
                        }
                    } else {
                        a[k * n + k - 1] = -s * xk;
                    }
                    p += s;
                    let xx = p / s;
                    let yy = q / s;
                    let zz = r / s;
                    q /= p;
                    r /= p;
                    // Rows k, k+1 (and k+2) on the columns k..=u of the active block, as
                    // zipped row slices (contiguous, no index checks in the loop).
                    let (head, tail) = a.split_at_mut((k + 1) * n);
                    let r0 = &mut head[k * n + k..=k * n + u];
                    if k + 1 != u {
                        let (r1, r2) = tail.split_at_mut(n);
                        for ((x0, x1), x2) in r0.iter_mut().zip(&mut r1[k..=u]).zip(&mut r2[k..=u])
                        {
                            let pp = *x0 + q * *x1 + r * *x2;
                            *x2 -= pp * zz;
                            *x1 -= pp * yy;
                            *x0 -= pp * xx;
                        }
                    } else {
                        for (x0, x1) in r0.iter_mut().zip(&mut tail[k..=u]) {
                            let pp = *x0 + q * *x1;
                            *x1 -= pp * yy;
                            *x0 -= pp * xx;
                        }
                    }
                    // Columns k, k+1 (and k+2) on the rows l..=min(u, k+3).
                    let mmin = if u < k + 3 { u } else { k + 3 };
                    let rows = a[l * n..(mmin + 1) * n].chunks_exact_mut(n);
                    if k + 1 != u {
                        for row in rows {
                            let c = &mut row[k..k + 3];
                            let pp = xx * c[0] + yy * c[1] + zz * c[2];
                            c[2] -= pp * r;
                            c[1] -= pp * q;
                            c[0] -= pp;
                        }
                    } else {
                        for row in rows {
                            let c = &mut row[k..k + 2];
                            let pp = xx * c[0] + yy * c[1];
                            c[1] -= pp * q;
                            c[0] -= pp;
                        }
                    }
                }
                k += 1;
            }
        }
    }
    Ok(out)
}

/// Inverts the n × n matrix `a` (column-major, `a[j·n + i]`, destroyed) into `inv` (also
/// column-major) by Gauss–Jordan elimination with partial pivoting, without allocating.
///
/// # Errors
/// [`LuError`] naming the elimination step `k` whose largest candidate pivot is zero or not
/// finite (a singular matrix, or a NaN/∞ in `a`), with the largest pivot before it for scale;
/// `inv` is then unspecified.
///
/// # Panics
/// When `a` or `inv` does not hold n × n entries.
pub fn invert_in_place(a: &mut [f64], n: usize, inv: &mut [f64]) -> Result<(), LuError> {
    assert!(a.len() == n * n && inv.len() == n * n);
    if n <= 2 {
        return invert_small(a, n, inv);
    }
    for (i, v) in inv.iter_mut().enumerate() {
        *v = f64::from(i % n == i / n);
    }
    let mut largest: f64 = 0.0;
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[k * n + i].abs().total_cmp(&a[k * n + j].abs()))
            .expect("non-empty range");
        let pivot = a[k * n + p];
        if pivot == 0.0 || !pivot.is_finite() {
            return Err(LuError {
                n,
                pivot: k,
                size: pivot.abs(),
                largest,
            });
        }
        largest = largest.max(pivot.abs());
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
                inv.swap(j * n + k, j * n + p);
            }
        }
        let r = 1.0 / pivot;
        for j in 0..n {
            a[j * n + k] *= r;
            inv[j * n + k] *= r;
        }
        // Row i −= a_ik · row k, for every column but k (whose factors a_ik are needed
        // throughout), then column k becomes e_k.
        for j in 0..n {
            let (ak, ik) = (a[j * n + k], inv[j * n + k]);
            for i in 0..n {
                if i != k {
                    let f = a[k * n + i];
                    if j != k {
                        a[j * n + i] -= f * ak;
                    }
                    inv[j * n + i] -= f * ik;
                }
            }
        }
        for i in 0..n {
            a[k * n + i] = f64::from(i == k);
        }
    }
    Ok(())
}

/// [`invert_in_place`] for n ≤ 2 in closed form (the element laws of a few elements are
/// inverted at every step of a monodromy): the same pivots and the same errors.
fn invert_small(a: &mut [f64], n: usize, inv: &mut [f64]) -> Result<(), LuError> {
    let fail = |pivot: usize, size: f64, largest: f64| LuError {
        n,
        pivot,
        size,
        largest,
    };
    let usable = |p: f64| p != 0.0 && p.is_finite();
    match n {
        0 => Ok(()),
        1 => {
            if !usable(a[0]) {
                return Err(fail(0, a[0].abs(), 0.0));
            }
            inv[0] = 1.0 / a[0];
            a[0] = 1.0;
            Ok(())
        }
        _ => {
            // Column-major [a00, a10, a01, a11]; the first pivot is the larger of column 0.
            let [a00, a10, a01, a11] = [a[0], a[1], a[2], a[3]];
            let p0 = if a10.abs() > a00.abs() { a10 } else { a00 };
            if !usable(p0) || a10.is_nan() || a00.is_nan() {
                return Err(fail(0, p0.abs(), 0.0));
            }
            let det = a00 * a11 - a01 * a10;
            let p1 = det / p0;
            if !(usable(p1) && a01.is_finite() && a11.is_finite()) {
                return Err(fail(1, p1.abs(), p0.abs()));
            }
            let r = 1.0 / det;
            inv.copy_from_slice(&[a11 * r, -a10 * r, -a01 * r, a00 * r]);
            a.copy_from_slice(&[1.0, 0.0, 0.0, 1.0]);
            Ok(())
        }
    }
}

/// The determinant of a square matrix by LU with partial pivoting (own elimination, so that the
/// sign is exact: faer does not expose its pivot parity).
pub fn determinant(m: &Mat<f64>) -> f64 {
    let n = m.nrows();
    assert_eq!(n, m.ncols(), "determinant of a non-square matrix");
    let mut a: Vec<f64> = (0..n * n).map(|idx| m[(idx / n, idx % n)]).collect();
    let mut det = 1.0;
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .expect("non-empty range");
        if a[p * n + k] == 0.0 {
            return 0.0;
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
            det = -det;
        }
        let pivot = a[k * n + k];
        det *= pivot;
        for i in k + 1..n {
            let f = a[i * n + k] / pivot;
            if f != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= f * a[k * n + j];
                }
            }
        }
    }
    det
}

/// A unit vector spanning (approximately) the null space of a nearly singular square matrix,
/// by inverse iteration from a fixed start.
pub fn null_vector(m: &Mat<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut v = Mat::<f64>::from_fn(n, 1, |i, _| 1.0 + 0.1 * ((i * 7919) % 13) as f64);
    // A solve that fails (an exactly zero pivot) or a vanishing iterate ends the iteration
    // with the last finite iterate.
    for _ in 0..4 {
        let mut w = v.clone();
        if lu_solve_in_place(m, &mut w).is_err() {
            break;
        }
        let nw = (0..n).map(|i| w[(i, 0)] * w[(i, 0)]).sum::<f64>().sqrt();
        if !(nw.is_finite() && nw > 0.0) {
            break;
        }
        for i in 0..n {
            v[(i, 0)] = w[(i, 0)] / nw;
        }
    }
    (0..n).map(|i| v[(i, 0)]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reusable LU gives the same bits as faer's `PartialPivLu` (the same kernels on the
    /// same data), on a matrix that needs pivoting, and again after a refactorisation in the
    /// same storage; a second right-hand-side width regrows the scratch space.
    #[test]
    fn dense_lu_matches_faer_bit_for_bit() {
        use faer::linalg::solvers::Solve;
        let n = 37;
        let mut lu = DenseLu::new(n);
        for round in 0..2 {
            let a = Mat::<f64>::from_fn(n, n, |i, j| {
                ((i * 31 + j * 17 + round * 7) % 23) as f64 / 23.0 - 0.5 + f64::from(i == j + 1)
            });
            for cols in [1, 3] {
                let b = Mat::<f64>::from_fn(n, cols, |i, j| (i as f64 + 1.0).sin() + j as f64);
                let mut ours = b.clone();
                lu.factor_solve(&a, &mut ours).unwrap();
                let mut faers = b.clone();
                a.partial_piv_lu().solve_in_place(faers.as_mut());
                for j in 0..cols {
                    for i in 0..n {
                        // Bit-for-bit: the same kernels on the same data.
                        assert_eq!(ours[(i, j)].to_bits(), faers[(i, j)].to_bits(), "{i} {j}");
                    }
                }
            }
        }
    }

    /// A singular matrix is an error naming its zero pivot, with the largest pivot for scale;
    /// a NaN entry is reported as a NaN pivot.
    #[test]
    fn singular_matrix_names_its_pivot() {
        // Rank 2 of 3: the second row is half the first, and every multiplier is a power of
        // two, so the elimination is exact and leaves an exactly zero pivot.
        let a = Mat::<f64>::from_fn(3, 3, |i, j| {
            let r = [[2.0, 4.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 1.0]];
            r[i][j]
        });
        let mut b = Mat::<f64>::from_fn(3, 1, |i, _| i as f64 + 1.0);
        let e = lu_solve_in_place(&a, &mut b).unwrap_err();
        // The zero pivot appears at step 1 or 2, depending on which of the two zero
        // candidates of column 1 the pivoting takes.
        assert_eq!(e.n, 3);
        assert!(e.pivot >= 1 && e.size < 1e-300 && e.largest >= 2.0, "{e:?}");
        assert!(
            e.to_string()
                .contains(&format!("pivot {} of the LU factorisation", e.pivot)),
            "{e}"
        );
        let mut nan = Mat::<f64>::identity(2, 2);
        nan[(1, 1)] = f64::NAN;
        let e = lu_solve_in_place(&nan, &mut Mat::<f64>::ones(2, 1)).unwrap_err();
        assert!(e.size.is_nan() && e.pivot == 1, "{e:?}");
    }

    /// The Gauss–Jordan inverse times the matrix is the identity, on a matrix that needs
    /// pivoting (zero leading entry), at the closed-form orders 1 and 2 and the eliminated 4.
    #[test]
    fn gauss_jordan_inverse() {
        for n in [1, 2, 4] {
            let m = Mat::<f64>::from_fn(n, n, |i, j| {
                if i == 0 && j == 0 && n > 1 {
                    0.0
                } else {
                    1.0 / (1.0 + i as f64 + 2.0 * j as f64) + f64::from(i == j)
                }
            });
            let mut a: Vec<f64> = (0..n * n).map(|idx| m[(idx % n, idx / n)]).collect();
            let mut flat = vec![0.0; n * n];
            invert_in_place(&mut a, n, &mut flat).unwrap();
            let inv = Mat::<f64>::from_fn(n, n, |i, j| flat[j * n + i]);
            let p = &m * &inv;
            for i in 0..n {
                for j in 0..n {
                    assert!(
                        (p[(i, j)] - f64::from(i == j)).abs() < 1e-13,
                        "{n}: {i} {j}"
                    );
                }
            }
        }
        let e = invert_in_place(&mut [0.0], 1, &mut [0.0]).unwrap_err();
        assert!(e.n == 1 && e.pivot == 0 && e.size == 0.0, "{e:?}");
        // Rank 1: the second column is twice the first, and the elimination (one step with the
        // pivot 2) leaves an exactly zero second pivot.
        let mut singular = vec![1.0, 2.0, 2.0, 4.0];
        let e = invert_in_place(&mut singular, 2, &mut [0.0; 4]).unwrap_err();
        assert!(
            e.n == 2 && e.pivot == 1 && e.size == 0.0 && (e.largest - 2.0).abs() < 1e-15,
            "{e:?}"
        );
        let mut nan = vec![1.0, 0.0, 0.0, f64::NAN];
        let e = invert_in_place(&mut nan, 2, &mut [0.0; 4]).unwrap_err();
        assert!(e.pivot == 1 && e.size.is_nan(), "{e:?}");
    }
    use faer::linalg::solvers::Solve;

    fn sorted(mut v: Vec<Complex64>) -> Vec<Complex64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    /// Writes `ρ R(θ)` into rows and columns i, i + 1 of `d`; its eigenvalues `ρ e^{±iθ}`.
    fn rotation_block(d: &mut Mat<f64>, i: usize, rho: f64, th: f64) -> [Complex64; 2] {
        d[(i, i)] = rho * th.cos();
        d[(i, i + 1)] = -rho * th.sin();
        d[(i + 1, i)] = rho * th.sin();
        d[(i + 1, i + 1)] = rho * th.cos();
        [
            Complex64::from_polar(rho, th),
            Complex64::from_polar(rho, -th),
        ]
    }

    /// `S D S⁻¹` with `S = 2I + R`, R uniform in [−0.5, 0.5) from `seed` (well conditioned).
    fn hidden_by_similarity(d: &Mat<f64>, mut seed: u64) -> Mat<f64> {
        let n = d.nrows();
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let s = Mat::from_fn(n, n, |i, j| if i == j { 2.0 } else { 0.0 } + rnd());
        let mut sinv = Mat::<f64>::identity(n, n);
        s.partial_piv_lu().solve_in_place(sinv.as_mut());
        &s * d * &sinv
    }

    /// A block-diagonal matrix with known eigenvalues (real ones and rotation-scaled pairs),
    /// hidden by a similarity `S D S⁻¹` with a random well-conditioned S.
    #[test]
    fn known_spectrum_under_similarity() {
        let n = 9;
        let mut d = Mat::<f64>::zeros(n, n);
        let mut expect = Vec::new();
        for (i, &r) in [0.3, -1.7, 2.5].iter().enumerate() {
            d[(i, i)] = r;
            expect.push(Complex64::new(r, 0.0));
        }
        for (b, &(rho, th)) in [(0.99f64, 0.4f64), (1.01, 2.9), (0.5, 1.2)]
            .iter()
            .enumerate()
        {
            expect.extend(rotation_block(&mut d, 3 + 2 * b, rho, th));
        }
        let a = hidden_by_similarity(&d, 7);
        let got = sorted(eigenvalues(&a).unwrap());
        let exp = sorted(expect);
        for (g, e) in got.iter().zip(&exp) {
            assert!((g - e).norm() < 1e-12, "{g} vs {e}");
        }
    }

    /// The spectrum of a damped structure's monodromy (the FE beam example's at Ω = 149.7:
    /// two pairs of moduli 0.94 and 0.089, twelve between 6e-9 and 2e-26) under a similarity
    /// `S D S⁻¹`, with the norm-wise deflation ([`Deflation::NormWise`]): every eigenvalue
    /// within 1e-13, absolutely. The moduli below about 1e-15, the rounding of every entry,
    /// are not resolved.
    #[test]
    fn monodromy_like_spectrum_with_a_cluster_at_zero() {
        let n = 16;
        let mut d = Mat::<f64>::zeros(n, n);
        let mut dominant = Vec::new();
        for (b, &(rho, th)) in [(0.94f64, 0.7f64), (0.089, 2.1)].iter().enumerate() {
            dominant.extend(rotation_block(&mut d, 2 * b, rho, th));
        }
        for i in 4..n {
            d[(i, i)] = 6e-9 * 10f64.powi(-(i as i32 - 4) * 3 / 2);
        }
        let a = hidden_by_similarity(&d, 5);
        let rows = (0..n * n).map(|idx| a[(idx / n, idx % n)]).collect();
        let mut got = eigenvalues_row_major(rows, n, Deflation::NormWise).unwrap();
        got.sort_by(|x, y| y.norm().total_cmp(&x.norm()));
        for e in &dominant {
            let nearest = got[..4]
                .iter()
                .map(|g| (g - e).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 1e-13, "{e}: nearest {nearest:e} in {got:?}");
        }
        let tail: Vec<f64> = (4..n).map(|i| d[(i, i)]).collect();
        for (g, t) in got[4..].iter().zip(&tail) {
            assert!((g.norm() - t).abs() < 1e-13, "{g} against {t:e}");
        }
    }

    /// The companion matrix of (x − 1)(x − 2)(x − 3)(x² + 1): roots 1, 2, 3, ±i.
    #[test]
    fn companion_matrix_roots() {
        // x⁵ − 6x⁴ + 12x³ − 12x² + 11x − 6
        let c = [-6.0, 11.0, -12.0, 12.0, -6.0]; // c0..c4 of x⁵ + c4x⁴ + … + c0
        let n = 5;
        let a = Mat::from_fn(n, n, |i, j| {
            if j == n - 1 {
                -c[i]
            } else if i == j + 1 {
                1.0
            } else {
                0.0
            }
        });
        let got = sorted(eigenvalues(&a).unwrap());
        let exp = sorted(vec![
            Complex64::new(1.0, 0.0),
            Complex64::new(2.0, 0.0),
            Complex64::new(3.0, 0.0),
            Complex64::new(0.0, 1.0),
            Complex64::new(0.0, -1.0),
        ]);
        for (g, e) in got.iter().zip(&exp) {
            assert!((g - e).norm() < 1e-10, "{g} vs {e}");
        }
    }

    /// Against faer's own nonsymmetric eigenvalues on random matrices (uniform entries in
    /// [−0.5, 0.5), orders 5 to 106, the largest the vehicle's whole monodromy), where faer's
    /// routine terminates: every eigenvalue within 1e-10 of the spectral radius of faer's
    /// nearest unmatched one, and conjugate pairs exactly conjugate.
    #[test]
    fn agrees_with_faer_on_random_matrices() {
        let mut seed = 11u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in [5, 20, 61, 106] {
            let a = Mat::from_fn(n, n, |_, _| rnd());
            let ours = eigenvalues(&a).unwrap();
            let theirs: Vec<Complex64> = a
                .eigenvalues()
                .unwrap()
                .iter()
                .map(|z| Complex64::new(z.re, z.im))
                .collect();
            let radius = theirs.iter().map(|z| z.norm()).fold(0.0, f64::max);
            let mut used = vec![false; n];
            for z in &ours {
                let (j, d) = theirs
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| !used[*j])
                    .map(|(j, w)| (j, (w - z).norm()))
                    .min_by(|x, y| x.1.total_cmp(&y.1))
                    .unwrap();
                used[j] = true;
                assert!(
                    d <= 1e-10 * radius,
                    "n = {n}: {z} is {d:e} from faer's {}",
                    theirs[j]
                );
                if z.im != 0.0 {
                    assert!(
                        ours.contains(&z.conj()),
                        "n = {n}: {z} without its conjugate"
                    );
                }
            }
        }
    }

    #[test]
    fn tiny_and_empty() {
        assert!(eigenvalues(&Mat::<f64>::zeros(0, 0)).unwrap().is_empty());
        let one = Mat::from_fn(1, 1, |_, _| 4.5);
        assert_eq!(eigenvalues(&one).unwrap(), vec![Complex64::new(4.5, 0.0)]);
        let rot = Mat::from_fn(2, 2, |i, j| [[0.0, -1.0], [1.0, 0.0]][i][j]);
        let e = sorted(eigenvalues(&rot).unwrap());
        assert!(
            (e[0] - Complex64::new(0.0, -1.0)).norm() < 1e-15
                && (e[1] - Complex64::new(0.0, 1.0)).norm() < 1e-15
        );
    }
}
