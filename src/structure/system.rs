//! The linear structure: mass, stiffness and damping, and the sparse weight vectors through
//! which loads, nonlinear elements and outputs attach to it.
//!
//! `M ẍ + C ẋ + K x = p(t) − Σ_l b_l f_l(b_lᵀx, b_lᵀẋ)`, all in SI units (kg, N/m, N·s/m).

use faer::sparse::SparseColMat;
use faer::Mat;
use std::sync::OnceLock;
use thiserror::Error;

/// A sparse real vector `b` of length `len`, stored as `(index, weight)` pairs.
///
/// It selects a coordinate of the structure: `q = bᵀx`. An element to ground at DOF `i` is
/// `[(i, 1)]`, one between DOFs `i` and `j` is `[(i, 1), (j, −1)]`, and one that acts on the
/// point `z_b + l φ_b` of a rigid body is `[(z, 1), (φ, l)]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseVector {
    len: usize,
    entries: Vec<(usize, f64)>,
}

impl SparseVector {
    /// Builds the vector, summing repeated indices.
    ///
    /// # Panics
    /// If an index is not below `len` (a programming error: configs are validated first).
    pub fn new(len: usize, entries: impl IntoIterator<Item = (usize, f64)>) -> Self {
        let mut merged: Vec<(usize, f64)> = Vec::new();
        for (i, w) in entries {
            assert!(
                i < len,
                "index {i} out of range for a vector of length {len}"
            );
            match merged.iter_mut().find(|(j, _)| *j == i) {
                Some(e) => e.1 += w,
                None => merged.push((i, w)),
            }
        }
        merged.sort_by_key(|e| e.0);
        Self {
            len,
            entries: merged,
        }
    }

    /// The unit vector `e_i`.
    pub fn unit(len: usize, i: usize) -> Self {
        Self::new(len, [(i, 1.0)])
    }

    /// Length of the dense vector this represents (the number of DOFs).
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the dense vector has length zero.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The non-zero `(index, weight)` pairs, sorted by index.
    pub fn entries(&self) -> &[(usize, f64)] {
        &self.entries
    }

    /// `bᵀ x` for a dense `x`.
    pub fn dot(&self, x: &[f64]) -> f64 {
        self.entries.iter().map(|&(i, w)| w * x[i]).sum()
    }

    /// `bᵀ v` for the column `col` of a dense matrix.
    pub fn dot_col(&self, m: &Mat<f64>, col: usize) -> f64 {
        self.entries.iter().map(|&(i, w)| w * m[(i, col)]).sum()
    }

    /// Sum of `|b_i|·|x_i|`, the scale against which `bᵀx ≈ 0` is judged.
    pub fn abs_dot_col(&self, m: &Mat<f64>, col: usize) -> f64 {
        self.entries
            .iter()
            .map(|&(i, w)| (w * m[(i, col)]).abs())
            .sum()
    }

    /// The dense vector.
    pub fn to_dense(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.len];
        for &(i, w) in &self.entries {
            v[i] += w;
        }
        v
    }
}

/// Which eigensolver the modal analysis of this structure uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EigenSolver {
    /// Sparse when the structure is stored sparsely (a Matrix Market input) and has more than
    /// [`SPARSE_AUTO_DOFS`] DOFs; dense otherwise.
    #[default]
    Auto,
    /// The dense reduction of every mode (the reference).
    Dense,
    /// Shift-invert Lanczos on the sparse Cholesky factor, lowest modes only.
    Sparse,
}

/// Above this many DOFs a sparsely stored structure is solved by the sparse eigensolver under
/// [`EigenSolver::Auto`]. At 1000 DOFs the dense solve takes about a second on this machine
/// (it grows as n³: 340 ms at 850 DOFs in docs/performance.md), while the sparse one of 50
/// modes takes a fraction of that; below it the dense path, which gives every mode, is cheap.
pub const SPARSE_AUTO_DOFS: usize = 1000;

/// Modal damping ratios ξ_j, applied as `Φᵀ C Φ = diag(2 ξ_j ω_j)` (paper Eq. 14).
#[derive(Debug, Clone, PartialEq)]
pub enum ModalDamping {
    /// One ratio for every mode.
    Uniform(f64),
    /// One ratio per mode, in ascending order of frequency. Modes beyond the list are
    /// undamped where they are used.
    PerMode(Vec<f64>),
}

impl ModalDamping {
    /// The ratio of mode `j` (0-based, ascending frequency).
    pub fn ratio(&self, j: usize) -> f64 {
        match self {
            ModalDamping::Uniform(x) => *x,
            ModalDamping::PerMode(v) => v.get(j).copied().unwrap_or(0.0),
        }
    }
}

/// How the structure dissipates energy.
#[derive(Debug, Clone, PartialEq)]
pub enum Damping {
    /// No linear damping at all.
    None,
    /// Modal damping ratios.
    Modal(ModalDamping),
    /// A viscous damping matrix C (N·s/m), symmetric.
    Matrix(Mat<f64>),
}

/// Errors in the definition of the linear structure.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SystemError {
    /// A matrix is not square.
    #[error("{matrix} matrix is {rows}×{cols}, but it must be square")]
    NotSquare {
        /// Which matrix (`mass`, `stiffness` or `damping`).
        matrix: &'static str,
        /// Its number of rows.
        rows: usize,
        /// Its number of columns.
        cols: usize,
    },
    /// A dense matrix's size differs from the mass matrix's.
    #[error("{matrix} matrix is {found}×{found}, but the mass matrix is {expected}×{expected}")]
    SizeMismatch {
        /// Which matrix (`stiffness` or `damping`).
        matrix: &'static str,
        /// Size of the mass matrix (DOFs).
        expected: usize,
        /// Size of the offending matrix.
        found: usize,
    },
    /// A matrix entry is NaN or infinite.
    #[error("{matrix} matrix has a non-finite entry ({value}) at row {row}, column {col}", value = crate::limits::Sig(*value))]
    NonFinite {
        /// Which matrix (`mass`, `stiffness` or `damping`).
        matrix: &'static str,
        /// Row of the entry (0-based).
        row: usize,
        /// Column of the entry (0-based).
        col: usize,
        /// The non-finite value.
        value: f64,
    },
    /// `|a_ij − a_ji|` exceeds `SYMMETRY_TOLERANCE`·max|a|.
    #[error("{matrix} matrix is not symmetric: entry ({row},{col}) = {a} but ({col},{row}) = {b}", a = crate::limits::Sig(*a), b = crate::limits::Sig(*b))]
    NotSymmetric {
        /// Which matrix (`mass`, `stiffness` or `damping`).
        matrix: &'static str,
        /// Row i of the entry (0-based).
        row: usize,
        /// Column j of the entry (0-based).
        col: usize,
        /// Entry a_ij, in the matrix's units.
        a: f64,
        /// Entry a_ji, in the matrix's units.
        b: f64,
    },
    /// A sparse matrix's size differs from the stiffness matrix's.
    #[error(
        "{matrix} matrix is {found}×{found}, but the stiffness matrix is {expected}×{expected}"
    )]
    SparseSizeMismatch {
        /// Which matrix (`mass` or `damping`).
        matrix: &'static str,
        /// Size of the stiffness matrix (DOFs).
        expected: usize,
        /// Size of the offending matrix.
        found: usize,
    },
    /// The Cholesky factorisation of M failed: M is not symmetric positive definite.
    #[error("mass matrix is not positive definite (its Cholesky factorisation failed)")]
    MassNotPositiveDefinite,
    /// The matrices have zero rows.
    #[error("the system has no degrees of freedom")]
    Empty,
    /// A modal damping ratio is NaN or outside [0, 1).
    #[error("modal damping ratio {value} for mode {mode} is outside the allowed range [0, 1)", value = crate::limits::Sig(*value))]
    BadDampingRatio {
        /// Mode index (0-based; 0 for a uniform ratio).
        mode: usize,
        /// The ratio given (dimensionless).
        value: f64,
    },
}

/// A linear structure `M ẍ + C ẋ + K x`, validated on construction.
///
/// The matrices are stored densely ([`LinearSystem::new`]) or sparsely
/// ([`LinearSystem::new_sparse`], what a Matrix Market input gives). A sparse system keeps
/// M, K and C in compressed-column form from the file to the sparse modal analysis; the dense
/// accessors ([`LinearSystem::mass`], …) build dense copies on first use, for the consumers
/// that need them (time integration, Floquet, the full-order reference), and only where they
/// fit in memory.
#[derive(Debug, Clone)]
pub struct LinearSystem {
    storage: Storage,
    damping: Damping,
    eigensolver: EigenSolver,
}

// One storage per structure: the size of the variants does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Storage {
    Dense {
        mass: Mat<f64>,
        stiffness: Mat<f64>,
    },
    Sparse {
        mass: SparseColMat<usize, f64>,
        stiffness: SparseColMat<usize, f64>,
        damping: Option<SparseColMat<usize, f64>>,
        dense: OnceLock<Box<DenseCopy>>,
    },
}

#[derive(Debug, Clone)]
struct DenseCopy {
    mass: Mat<f64>,
    stiffness: Mat<f64>,
    damping: Damping,
}

/// `(M, K, C)` as sparse matrices (C when the damping is a matrix).
pub type SparseTriple = (
    SparseColMat<usize, f64>,
    SparseColMat<usize, f64>,
    Option<SparseColMat<usize, f64>>,
);

/// The sparse matrices of a sparse [`LinearSystem`], full storage (both triangles), exactly
/// symmetric.
#[derive(Debug, Clone, Copy)]
pub struct SparseParts<'a> {
    /// M (kg).
    pub mass: &'a SparseColMat<usize, f64>,
    /// K (N/m).
    pub stiffness: &'a SparseColMat<usize, f64>,
    /// C (N·s/m), when the damping is a matrix.
    pub damping: Option<&'a SparseColMat<usize, f64>>,
}

/// Relative tolerance for symmetry: `|a_ij − a_ji| ≤ tol · max|a|`. It admits the round-off of
/// an assembly (about 1e-15 relative); a matrix that is symmetric in its source stays exactly
/// symmetric when printed, since equal numbers print alike.
pub const SYMMETRY_TOLERANCE: f64 = 1e-10;

fn check_matrix(name: &'static str, m: &Mat<f64>, n: Option<usize>) -> Result<(), SystemError> {
    if m.nrows() != m.ncols() {
        return Err(SystemError::NotSquare {
            matrix: name,
            rows: m.nrows(),
            cols: m.ncols(),
        });
    }
    if let Some(n) = n {
        if m.nrows() != n {
            return Err(SystemError::SizeMismatch {
                matrix: name,
                expected: n,
                found: m.nrows(),
            });
        }
    }
    let mut max_abs: f64 = 0.0;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let v = m[(i, j)];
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
    for j in 0..m.ncols() {
        for i in 0..j {
            let (a, b) = (m[(i, j)], m[(j, i)]);
            if (a - b).abs() > SYMMETRY_TOLERANCE * max_abs {
                return Err(SystemError::NotSymmetric {
                    matrix: name,
                    row: i,
                    col: j,
                    a,
                    b,
                });
            }
        }
    }
    Ok(())
}

/// Replaces `m` by `(m + mᵀ)/2`, removing round-off asymmetry.
fn symmetrize(m: &mut Mat<f64>) {
    let n = m.nrows();
    for j in 0..n {
        for i in 0..j {
            let a = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = a;
            m[(j, i)] = a;
        }
    }
}

impl LinearSystem {
    /// Validates and builds the structure: M and K (and C, if given) must be square, of equal
    /// size, finite and symmetric; M must be positive definite. K may be singular (rigid-body
    /// modes); that is handled by the modal analysis.
    pub fn new(
        mut mass: Mat<f64>,
        mut stiffness: Mat<f64>,
        mut damping: Damping,
    ) -> Result<Self, SystemError> {
        check_matrix("mass", &mass, None)?;
        let n = mass.nrows();
        if n == 0 {
            return Err(SystemError::Empty);
        }
        check_matrix("stiffness", &stiffness, Some(n))?;
        match &mut damping {
            Damping::Matrix(c) => {
                check_matrix("damping", c, Some(n))?;
                symmetrize(c);
            }
            Damping::Modal(md) => {
                let ratios: Vec<f64> = match md {
                    ModalDamping::Uniform(x) => vec![*x],
                    ModalDamping::PerMode(v) => v.clone(),
                };
                for (mode, &value) in ratios.iter().enumerate() {
                    if !(value.is_finite() && (0.0..1.0).contains(&value)) {
                        return Err(SystemError::BadDampingRatio { mode, value });
                    }
                }
            }
            Damping::None => {}
        }
        symmetrize(&mut mass);
        symmetrize(&mut stiffness);
        if mass.llt(faer::Side::Lower).is_err() {
            return Err(SystemError::MassNotPositiveDefinite);
        }
        Ok(Self {
            storage: Storage::Dense { mass, stiffness },
            damping,
            eigensolver: EigenSolver::Auto,
        })
    }

    /// Validates and builds a sparsely stored structure: M, K (and C) square, of the size of
    /// K, finite and symmetric (`|a_ij − a_ji| ≤ SYMMETRY_TOLERANCE·max|a|`, then replaced by
    /// `(A + Aᵀ)/2`), and M positive definite (its sparse Cholesky factorisation exists).
    /// `damping` is `None` for no damping or modal ratios given in `modal`.
    pub fn new_sparse(
        mass: SparseColMat<usize, f64>,
        stiffness: SparseColMat<usize, f64>,
        damping: Option<SparseColMat<usize, f64>>,
        modal: Damping,
    ) -> Result<Self, SystemError> {
        let n = stiffness.nrows();
        let check = |name: &'static str, a: &SparseColMat<usize, f64>| {
            if a.nrows() != a.ncols() {
                return Err(SystemError::NotSquare {
                    matrix: name,
                    rows: a.nrows(),
                    cols: a.ncols(),
                });
            }
            if a.nrows() != n {
                return Err(SystemError::SparseSizeMismatch {
                    matrix: name,
                    expected: n,
                    found: a.nrows(),
                });
            }
            crate::structure::sparse::symmetric_part(name, a)
        };
        if n == 0 {
            return Err(SystemError::Empty);
        }
        let stiffness = check("stiffness", &stiffness)?;
        let mass = check("mass", &mass)?;
        let damping = damping.map(|c| check("damping", &c)).transpose()?;
        if let Damping::Modal(md) = &modal {
            let ratios: Vec<f64> = match md {
                ModalDamping::Uniform(x) => vec![*x],
                ModalDamping::PerMode(v) => v.clone(),
            };
            for (mode, &value) in ratios.iter().enumerate() {
                if !(value.is_finite() && (0.0..1.0).contains(&value)) {
                    return Err(SystemError::BadDampingRatio { mode, value });
                }
            }
        }
        if !crate::structure::sparse::is_positive_definite(&mass) {
            return Err(SystemError::MassNotPositiveDefinite);
        }
        let modal = if damping.is_some() {
            Damping::None
        } else {
            modal
        };
        Ok(Self {
            storage: Storage::Sparse {
                mass,
                stiffness,
                damping,
                dense: OnceLock::new(),
            },
            damping: modal,
            eigensolver: EigenSolver::Auto,
        })
    }

    /// Number of degrees of freedom.
    pub fn dofs(&self) -> usize {
        match &self.storage {
            Storage::Dense { mass, .. } => mass.nrows(),
            Storage::Sparse { stiffness, .. } => stiffness.nrows(),
        }
    }

    /// The sparse matrices, for a sparsely stored system.
    pub fn sparse(&self) -> Option<SparseParts<'_>> {
        match &self.storage {
            Storage::Dense { .. } => None,
            Storage::Sparse {
                mass,
                stiffness,
                damping,
                ..
            } => Some(SparseParts {
                mass,
                stiffness,
                damping: damping.as_ref(),
            }),
        }
    }

    /// The sparse matrices, converting a dense system (its exact zeros dropped).
    pub fn to_sparse_matrices(&self) -> SparseTriple {
        if let Some(p) = self.sparse() {
            return (p.mass.clone(), p.stiffness.clone(), p.damping.cloned());
        }
        let c = match &self.damping {
            Damping::Matrix(c) => Some(crate::structure::sparse::from_dense(c)),
            _ => None,
        };
        (
            crate::structure::sparse::from_dense(self.mass()),
            crate::structure::sparse::from_dense(self.stiffness()),
            c,
        )
    }

    fn dense_copy(&self) -> Option<&DenseCopy> {
        match &self.storage {
            Storage::Dense { .. } => None,
            Storage::Sparse {
                mass,
                stiffness,
                damping,
                dense,
            } => Some(dense.get_or_init(|| {
                let n = stiffness.nrows();
                if let Err(m) = crate::limits::check_dense_dofs(n) {
                    panic!("a dense copy of the sparse structure was asked for, but it {m}");
                }
                Box::new(DenseCopy {
                    mass: mass.to_dense(),
                    stiffness: stiffness.to_dense(),
                    damping: match damping {
                        Some(c) => Damping::Matrix(c.to_dense()),
                        None => self.damping.clone(),
                    },
                })
            })),
        }
    }

    /// Mass matrix M (kg), dense.
    ///
    /// # Panics
    /// For a sparse system too large for a dense copy ([`crate::limits::max_dense_dofs`]):
    /// the sparse paths use [`LinearSystem::sparse`] instead.
    pub fn mass(&self) -> &Mat<f64> {
        match &self.storage {
            Storage::Dense { mass, .. } => mass,
            Storage::Sparse { .. } => &self.dense_copy().expect("sparse storage").mass,
        }
    }

    /// Stiffness matrix K (N/m), dense.
    ///
    /// # Panics
    /// As [`LinearSystem::mass`].
    pub fn stiffness(&self) -> &Mat<f64> {
        match &self.storage {
            Storage::Dense { stiffness, .. } => stiffness,
            Storage::Sparse { .. } => &self.dense_copy().expect("sparse storage").stiffness,
        }
    }

    /// The damping as given (a sparse C as a dense matrix: see [`LinearSystem::mass`] for
    /// when that panics; [`LinearSystem::sparse`] gives it without a copy).
    pub fn damping(&self) -> &Damping {
        match &self.storage {
            Storage::Sparse {
                damping: Some(_), ..
            } => &self.dense_copy().expect("sparse storage").damping,
            _ => &self.damping,
        }
    }

    /// The eigensolver the modal analysis uses.
    pub fn eigensolver(&self) -> EigenSolver {
        self.eigensolver
    }

    /// Sets the eigensolver (the `modal.eigensolver` key).
    pub fn set_eigensolver(&mut self, solver: EigenSolver) {
        self.eigensolver = solver;
    }

    /// True when the damping is a matrix C (dense or sparse).
    pub fn has_damping_matrix(&self) -> bool {
        match &self.storage {
            Storage::Sparse {
                damping: Some(_), ..
            } => true,
            _ => matches!(self.damping, Damping::Matrix(_)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mat(rows: &[&[f64]]) -> Mat<f64> {
        Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
    }

    #[test]
    fn rejects_bad_matrices() {
        let k = mat(&[&[2.0, -1.0], &[-1.0, 2.0]]);
        let e = LinearSystem::new(mat(&[&[1.0, 0.5], &[0.4, 1.0]]), k.clone(), Damping::None)
            .unwrap_err();
        assert!(matches!(
            e,
            SystemError::NotSymmetric { matrix: "mass", .. }
        ));
        let e = LinearSystem::new(mat(&[&[1.0, 2.0], &[2.0, 1.0]]), k.clone(), Damping::None)
            .unwrap_err();
        assert_eq!(e, SystemError::MassNotPositiveDefinite);
        let e = LinearSystem::new(mat(&[&[1.0]]), k.clone(), Damping::None).unwrap_err();
        assert!(matches!(e, SystemError::SizeMismatch { .. }));
        let e =
            LinearSystem::new(mat(&[&[1.0, 0.0], &[0.0, f64::NAN]]), k, Damping::None).unwrap_err();
        assert!(matches!(e, SystemError::NonFinite { row: 1, col: 1, .. }));
    }

    #[expect(
        clippy::float_cmp,
        reason = "small integers: the dot product is exact in floating point"
    )]
    #[test]
    fn sparse_vector_merges_and_sorts() {
        let b = SparseVector::new(4, [(3, 1.0), (1, -1.0), (3, 0.5)]);
        assert_eq!(b.entries(), &[(1, -1.0), (3, 1.5)]);
        assert_eq!(b.dot(&[1.0, 2.0, 3.0, 4.0]), -2.0 + 6.0);
    }
}
