//! The direct receptance: `(K − (kΩ)²M + ikΩC)⁻¹` (m/N) by one complex LU per harmonic of
//! the dense dynamic stiffness, for damping that the modes do not diagonalise, or of the sparse
//! one ([`crate::condense::sparse_direct`]), condensed onto the elements and outputs.

use super::{CondensedBlocks, OutputBlocks, Receptance, ReceptanceError};
use crate::model::load::Attachments;
use crate::modes::modal::ModalBasis;
use crate::structure::system::{LinearSystem, SparseVector};
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64;

#[derive(Debug, Clone)]
pub(super) struct DirectReceptance {
    pub(super) mass: Mat<f64>,
    pub(super) stiffness: Mat<f64>,
    pub(super) damping: Mat<f64>,
    /// Dense B (n × n_e).
    pub(super) b: Mat<f64>,
    /// Dense load vectors, one column per load (n × n_loads).
    pub(super) p: Mat<Complex64>,
    /// Dense O (n × n_o).
    pub(super) o: Mat<f64>,
    /// Static blocks at harmonic 0 (Ω-independent): BᵀG₀B, BᵀG₀P₀, OᵀG₀B, OᵀG₀P₀ with G₀ the
    /// elastic static flexibility.
    pub(super) static_bb: Vec<f64>,
    pub(super) static_bp: Vec<f64>,
    pub(super) static_ob: Vec<f64>,
    pub(super) static_op: Vec<f64>,
}

impl Receptance {
    pub(super) fn direct_blocks(
        &self,
        d: &DirectReceptance,
        omega: f64,
        mut condensed: Option<&mut CondensedBlocks>,
        mut outputs: Option<&mut OutputBlocks>,
    ) -> Result<(), ReceptanceError> {
        let (ne, no) = (self.ne, self.no);
        let n = d.mass.nrows();
        let z = Complex64::new(0.0, 0.0);
        for k in 0..=self.harmonics {
            let load = self.load_index[k];
            if k == 0 {
                if let Some(c) = condensed.as_deref_mut() {
                    for idx in 0..ne * ne {
                        c.bb[0][idx] = Complex64::new(d.static_bb[idx], 0.0);
                        c.d_bb[0][idx] = z;
                    }
                    for l in 0..ne {
                        c.bp[0][l] = if load.is_some() {
                            Complex64::new(d.static_bp[l], 0.0)
                        } else {
                            z
                        };
                        c.d_bp[0][l] = z;
                    }
                }
                if let Some(o) = outputs.as_deref_mut() {
                    for idx in 0..no * ne {
                        o.ob[0][idx] = Complex64::new(d.static_ob[idx], 0.0);
                    }
                    for oi in 0..no {
                        o.op[0][oi] = if load.is_some() {
                            Complex64::new(d.static_op[oi], 0.0)
                        } else {
                            z
                        };
                    }
                }
                continue;
            }
            let kf = k as f64;
            let w = kf * omega;
            let dyn_stiff = Mat::<Complex64>::from_fn(n, n, |i, j| {
                Complex64::new(
                    d.stiffness[(i, j)] - w * w * d.mass[(i, j)],
                    w * d.damping[(i, j)],
                )
            });
            let ncols = ne + 1;
            let mut x = Mat::<Complex64>::zeros(n, ncols);
            for l in 0..ne {
                for i in 0..n {
                    x[(i, l)] = Complex64::new(d.b[(i, l)], 0.0);
                }
            }
            if let Some(c) = load {
                for i in 0..n {
                    x[(i, ne)] = d.p[(i, c)];
                }
            }
            let lu = dyn_stiff.partial_piv_lu();
            lu.solve_in_place(x.as_mut());
            if x.col_iter()
                .any(|c| c.iter().any(|v| !v.re.is_finite() || !v.im.is_finite()))
            {
                return Err(ReceptanceError::SingularDynamic { omega, harmonic: k });
            }
            let bc = d.b.as_ref();
            let proj = |weights: faer::MatRef<'_, f64>, row: usize, col: usize| -> Complex64 {
                (0..n).map(|i| x[(i, col)] * weights[(i, row)]).sum()
            };
            if let Some(c) = condensed.as_deref_mut() {
                // D'(Ω) X_B and D'(Ω) X_P with D' = d/dΩ [K − k²Ω²M + ikΩC] = k(−2kΩ M + i C).
                let mut dx = Mat::<Complex64>::zeros(n, ncols);
                for col in 0..ncols {
                    for j in 0..n {
                        let xj = x[(j, col)];
                        if xj == z {
                            continue;
                        }
                        for i in 0..n {
                            let dij = Complex64::new(
                                -2.0 * kf * w * d.mass[(i, j)],
                                kf * d.damping[(i, j)],
                            );
                            dx[(i, col)] += dij * xj;
                        }
                    }
                }
                for l in 0..ne {
                    for m in 0..ne {
                        c.bb[k][l * ne + m] = proj(bc, l, m);
                        let v: Complex64 = (0..n).map(|i| x[(i, l)] * dx[(i, m)]).sum();
                        c.d_bb[k][l * ne + m] = -v;
                    }
                    if load.is_some() {
                        c.bp[k][l] = proj(bc, l, ne);
                        let v: Complex64 = (0..n).map(|i| x[(i, l)] * dx[(i, ne)]).sum();
                        c.d_bp[k][l] = -v;
                    } else {
                        c.bp[k][l] = z;
                        c.d_bp[k][l] = z;
                    }
                }
            }
            if let Some(o) = outputs.as_deref_mut() {
                for oi in 0..no {
                    for l in 0..ne {
                        o.ob[k][oi * ne + l] = proj(d.o.as_ref(), oi, l);
                    }
                    o.op[k][oi] = if load.is_some() {
                        proj(d.o.as_ref(), oi, ne)
                    } else {
                        z
                    };
                }
            }
        }
        Ok(())
    }
}

pub(super) fn singular(
    e: crate::condense::sparse_direct::DirectError,
    omega: f64,
) -> ReceptanceError {
    match e {
        crate::condense::sparse_direct::DirectError::Singular { harmonic } => {
            ReceptanceError::SingularDynamic { omega, harmonic }
        }
    }
}

/// The direct receptance of a sparse basis ([`crate::condense::sparse_direct`]): the sparse K, M and C
/// (a dense system converted), the symbolic LU of their union pattern, and the harmonic-0
/// blocks from the elastic static flexibility `G₀ = Σ_{ω_j>0} φ_jφ_jᵀ/ω_j²`, by sparse static
/// solves with the rigid-body modes deflated ([`crate::modes::lanczos::truncated_flexibility`]).
pub(super) fn sparse_direct(
    system: &LinearSystem,
    modes: &ModalBasis,
    attachments: &Attachments,
    load_index: &[Option<usize>],
    p: Mat<Complex64>,
) -> Result<crate::condense::sparse_direct::SparseDirect, ReceptanceError> {
    let n = system.dofs();
    if !system.has_damping_matrix()
        && matches!(
            system.damping(),
            crate::structure::system::Damping::Modal(_)
        )
    {
        return Err(ReceptanceError::DirectNeedsDense { dofs: n });
    }
    let (m, k, c) = system.to_sparse_matrices();
    let (ne, no) = (attachments.elements.len(), attachments.outputs.len());
    let mut rhs = Mat::<f64>::zeros(n, ne + 1);
    for (l, b) in attachments.elements.iter().enumerate() {
        for &(i, w) in b.entries() {
            rhs[(i, l)] += w;
        }
    }
    if let Some(c0) = load_index[0] {
        for i in 0..n {
            rhs[(i, ne)] = p[(i, c0)].re;
        }
    }
    let rigid = modes.rigid;
    let lam1 = match (rigid, modes.first_elastic_lambda) {
        (0, l) => l.unwrap_or(1.0),
        (_, Some(l)) => l,
        (_, None) => return Err(crate::modes::modal::ModalError::EigenFailed.into()),
    };
    let x = crate::modes::lanczos::truncated_flexibility(
        &k,
        &m,
        modes.shapes.subcols(0, rigid),
        rigid,
        lam1,
        &rhs,
    )?;
    let dot = |v: &SparseVector, col: usize| -> f64 {
        v.entries().iter().map(|&(i, w)| w * x[(i, col)]).sum()
    };
    let els = &attachments.elements;
    let outs = &attachments.outputs;
    // BᵀG₀B symmetrised (G₀ is symmetric; the solves leave round-off asymmetry).
    let static_bb = (0..ne * ne)
        .map(|idx| 0.5 * (dot(&els[idx / ne], idx % ne) + dot(&els[idx % ne], idx / ne)))
        .collect();
    let static_bp = (0..ne).map(|l| dot(&els[l], ne)).collect();
    let static_ob = (0..no * ne)
        .map(|idx| dot(&outs[idx / ne], idx % ne))
        .collect();
    let static_op = (0..no).map(|o| dot(&outs[o], ne)).collect();
    crate::condense::sparse_direct::SparseDirect::new(
        &k,
        &m,
        c.as_ref(),
        els.clone(),
        outs.clone(),
        p,
        [static_bb, static_bp, static_ob, static_op],
    )
    .map_err(|e| ReceptanceError::SparseLu {
        dofs: n,
        message: format!("{e:?}"),
    })
}
