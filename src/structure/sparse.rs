//! Sparse structures at FE scale: the storage that the Matrix Market input ([`super::mtx`]),
//! the FE generator ([`super::fe`]), the shift-invert Lanczos modes and sparse static solves
//! ([`crate::modes::lanczos`]) and the direct receptance ([`crate::condense::sparse_direct`])
//! share, with its symmetry check and products.
//!
//! Sparse matrices are `faer::sparse::SparseColMat<usize, f64>` in full storage (both
//! triangles), exactly symmetric after [`symmetric_part`].

use crate::structure::system::{SystemError, SYMMETRY_TOLERANCE};
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;

/// Checks that `a` is finite and symmetric to `|a_ij − a_ji| ≤ SYMMETRY_TOLERANCE·max|a|`
/// (the tolerance of the dense path) and returns `(A + Aᵀ)/2`.
pub fn symmetric_part(
    name: &'static str,
    a: &SparseColMat<usize, f64>,
) -> Result<SparseColMat<usize, f64>, SystemError> {
    let mut max_abs: f64 = 0.0;
    for j in 0..a.ncols() {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            if !v.is_finite() {
                return Err(SystemError::NonFinite {
                    matrix: name,
                    row: i,
                    col: j,
                    value: v,
                });
            }
            max_abs = max_abs.max(v.abs());
        }
    }
    let at = a
        .as_ref()
        .transpose()
        .to_col_major()
        .expect("the transpose of a valid matrix");
    let mut triplets = Vec::with_capacity(a.compute_nnz());
    let value = |m: &SparseColMat<usize, f64>, i: usize, j: usize| -> f64 {
        let rows = m.row_idx_of_col_raw(j);
        match rows.binary_search(&i) {
            Ok(k) => m.val_of_col(j)[k],
            Err(_) => 0.0,
        }
    };
    for j in 0..a.ncols() {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            let w = value(&at, i, j);
            if (v - w).abs() > SYMMETRY_TOLERANCE * max_abs {
                // Report the upper-triangle position, as the dense check does.
                let (r, c, x, y) = if i < j { (i, j, v, w) } else { (j, i, w, v) };
                return Err(SystemError::NotSymmetric {
                    matrix: name,
                    row: r,
                    col: c,
                    a: x,
                    b: y,
                });
            }
        }
    }
    for j in 0..a.ncols() {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            triplets.push(Triplet::new(i, j, 0.5 * (v + value(&at, i, j))));
        }
        // Entries present only in the transpose (their mirror was an explicit zero or absent
        // within tolerance).
        for (&i, &w) in at.row_idx_of_col_raw(j).iter().zip(at.val_of_col(j)) {
            if a.row_idx_of_col_raw(j).binary_search(&i).is_err() {
                triplets.push(Triplet::new(i, j, 0.5 * w));
            }
        }
    }
    Ok(
        SparseColMat::try_new_from_triplets(a.nrows(), a.ncols(), &triplets)
            .expect("indices of a valid matrix"),
    )
}

/// True when the symmetric `a` has a sparse Cholesky factorisation `A = LLᵀ` (positive
/// definite).
pub fn is_positive_definite(a: &SparseColMat<usize, f64>) -> bool {
    a.sp_cholesky(faer::Side::Lower).is_ok()
}

/// The sparse form of a dense matrix (exact zeros dropped).
pub fn from_dense(a: &Mat<f64>) -> SparseColMat<usize, f64> {
    let mut t = Vec::new();
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            let v = a[(i, j)];
            if v != 0.0 {
                t.push(Triplet::new(i, j, v));
            }
        }
    }
    SparseColMat::try_new_from_triplets(a.nrows(), a.ncols(), &t).expect("valid indices")
}

/// `A·X` for a sparse `A` (full storage) and a dense `X`.
pub fn mul(a: &SparseColMat<usize, f64>, x: faer::MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), x.ncols());
    for c in 0..x.ncols() {
        for j in 0..a.ncols() {
            let xj = x[(j, c)];
            if xj == 0.0 {
                continue;
            }
            for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
                out[(i, c)] += v * xj;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[expect(
        clippy::float_cmp,
        reason = "symmetric storage returns the same stored number for (i, j) and (j, i)"
    )]
    #[test]
    fn symmetric_part_checks_and_symmetrises() {
        let t = [
            Triplet::new(0usize, 0usize, 2.0),
            Triplet::new(0, 1, -1.0),
            Triplet::new(1, 0, -1.0 - 1e-14),
            Triplet::new(1, 1, 2.0),
        ];
        let a = SparseColMat::try_new_from_triplets(2, 2, &t).unwrap();
        let s = symmetric_part("stiffness", &a).unwrap().to_dense();
        assert_eq!(s[(0, 1)], s[(1, 0)]);
        let t = [
            Triplet::new(0usize, 0usize, 2.0),
            Triplet::new(0, 1, -1.0),
            Triplet::new(1, 1, 2.0),
        ];
        let a = SparseColMat::try_new_from_triplets(2, 2, &t).unwrap();
        assert!(matches!(
            symmetric_part("mass", &a),
            Err(SystemError::NotSymmetric {
                matrix: "mass",
                row: 0,
                col: 1,
                ..
            })
        ));
    }
}
