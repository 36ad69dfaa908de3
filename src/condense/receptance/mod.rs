//! The receptance `H(Ω) = (K − Ω²M + iΩC)⁻¹`, condensed onto the few coordinates that the
//! harmonic balance needs: `Bᵀ H(kΩ) B` (element × element), `Bᵀ H(kΩ) P_k` (element × load)
//! for every harmonic `k = 0..H`, their derivatives with respect to Ω, and the output rows
//! `Oᵀ H(kΩ) B`, `Oᵀ H(kΩ) P_k` for post-processing.
//!
//! Two evaluations are offered:
//! - **modal** (paper Eq. 19): `H(Ω) = Σ_{j≤h} φ_j φ_jᵀ / (ω_j² − Ω² + iΩ c_j) + G_res`, with
//!   `c_j = 2ξ_jω_j` and the static residual flexibility of the truncated elastic modes
//!   `G_res = Σ_{j>h, ω_j>0} φ_j φ_jᵀ / ω_j²` (equal to `K⁻¹ − Σ_{j≤h} φ_jφ_jᵀ/ω_j²` when K is
//!   regular). It is exact when every mode is retained and the damping is proportional.
//! - **direct**: one complex LU of the dynamic stiffness per harmonic and frequency, solved for
//!   the needed columns. Exact for any C; the reference in the tests.
//!
//! Rigid-body modes (ω_j = 0) drop out of harmonic 0, where only the elastic static
//! flexibility acts; that is valid because every harmonic-0 load must be orthogonal to them
//! (checked when the receptance is built).
//!
//! The modal sum (`modal`) and the direct solutions (`direct`, dense or sparse) are private
//! submodules that implement [`Receptance`]'s evaluation for their method.
//!
//! On a flexible track ([`Receptance::coupled`] with a
//! [`TrackCoupling`](crate::model::track::TrackCoupling)) the rail displacement under each wheel
//! is a condensed coordinate too: the blocks become those of the structure with its grounded
//! contact springs, updated per harmonic by a term of rank n_w (the number of wheels) through
//! the Schur complement of the track (`track`, a private submodule; docs/track.md, "Coupling
//! to the vehicle").

mod direct;
mod modal;
mod track;

use direct::{singular, sparse_direct, DirectReceptance};
use modal::ModalReceptance;

use crate::model::load::Attachments;
use crate::modes::modal::ModalBasis;
use crate::structure::system::{LinearSystem, SparseVector};
use faer::linalg::solvers::Solve;
use faer::Mat;
use num_complex::Complex64;
use thiserror::Error;

/// Which receptance evaluation to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReceptanceMethod {
    /// Modal when the damping is proportional, direct otherwise.
    Auto,
    /// Modal sum over the retained modes (paper Eq. 19).
    Modal,
    /// Direct solution of the dynamic stiffness.
    Direct,
}

/// `1/z` by Smith's algorithm (Smith, "Algorithm 116: Complex division", CACM 5(8), 1962):
/// the naive `z̄/|z|²` overflows to 0 once |z| passes 1.3e154 (a stiff mode, ω² ≥ 1e154), and
/// underflows to inf below 1e-154; scaling by the larger component avoids both. `1/0` stays
/// non-finite.
pub fn recip(z: Complex64) -> Complex64 {
    if z.re.abs() >= z.im.abs() {
        let r = z.im / z.re;
        let d = z.re + z.im * r;
        Complex64::new(1.0 / d, -r / d)
    } else {
        let r = z.re / z.im;
        let d = z.re * r + z.im;
        Complex64::new(r / d, -1.0 / d)
    }
}

/// Errors in building the receptance.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ReceptanceError {
    /// A static (harmonic-0) load or a nonlinear element is not orthogonal to a rigid-body mode.
    #[error("{what} is not orthogonal to rigid-body mode {mode} (|bᵀφ| = {projection} against a \
         scale of {scale}); a static (harmonic-0) load on a free structure has no steady state. \
         Connect the structure to ground or make the load self-equilibrated", projection = crate::limits::Sig(*projection), scale = crate::limits::Sig(*scale))]
    RigidBodyLoad {
        /// The load or element, named (`static load 'x'`, `nonlinear element 'y'`).
        what: String,
        /// Index of the rigid-body mode (0-based).
        mode: usize,
        /// `|bᵀφ_r|`, in the load's or weight's units times those of the M-normalised mode.
        projection: f64,
        /// The size `|bᵀφ_r|` is measured against (same units); the tolerance is 1e-6 of it.
        scale: f64,
    },
    /// The modal receptance was asked for with a damping matrix that couples the modes.
    #[error("the damping matrix is not proportional (ΦᵀCΦ has off-diagonal terms up to {coupling} \
         of its diagonal), so the modal receptance would drop the modal coupling; use the direct \
         receptance (receptance = \"direct\" or \"auto\")", coupling = crate::limits::Sig(*coupling))]
    NonProportionalDamping {
        /// `max |(ΦᵀCΦ)_ij, i≠j| / max |(ΦᵀCΦ)_jj|` (dimensionless).
        coupling: f64,
    },
    /// Fewer modes are retained than the structure has rigid-body modes.
    #[error(
        "only {retained} modes are retained but the structure has {rigid} rigid-body modes; \
         retain at least every rigid-body mode"
    )]
    RigidModesTruncated {
        /// Modes retained.
        retained: usize,
        /// Rigid-body modes of the structure.
        rigid: usize,
    },
    /// The dynamic stiffness `K − (kΩ)²M + ikΩC` of the direct receptance (or the condensed
    /// linear system, reported as harmonic 0) is singular.
    #[error("the dynamic stiffness is singular at Ω = {omega} rad/s (harmonic {harmonic})", omega = crate::limits::Sig(*omega))]
    SingularDynamic {
        /// The excitation frequency Ω (rad/s).
        omega: f64,
        /// The harmonic `k`, so the frequency is `kΩ`.
        harmonic: usize,
    },
    /// The direct receptance was asked for (`receptance = "direct"`) on a sparse basis whose
    /// damping is given as modal ratios: the damping matrix they imply, `MΦ diag(c_j) ΦᵀM`,
    /// needs every mode.
    #[error(
        "the direct receptance of a sparse basis ({dofs} DOFs) needs the damping as a matrix \
         (system.damping), but it is given as modal ratios, which define C only through every \
         mode; use receptance = \"modal\" (exact for modal damping), or modal.eigensolver = \
         \"dense\" where the structure fits"
    )]
    DirectNeedsDense {
        /// DOFs of the structure.
        dofs: usize,
    },
    /// The symbolic sparse LU of the dynamic stiffness could not be set up (out of memory).
    #[error(
        "the sparse LU of the dynamic stiffness K − Ω²M + iΩC ({dofs} DOFs) could not be set \
         up: {message}"
    )]
    SparseLu {
        /// DOFs of the structure.
        dofs: usize,
        /// What faer's sparse LU reported.
        message: String,
    },
    /// The static solve of the residual flexibility failed.
    #[error("the static solve of the residual flexibility failed: {0}")]
    Residual(#[from] crate::modes::modal::ModalError),
}

/// `Bᵀ H(kΩ) B`, `Bᵀ H(kΩ) P_k` and their Ω-derivatives for `k = 0..=H`.
///
/// `bb[k][l·n_e + m]` is element × element; `bp[k][l]` is element × load (zero when there is
/// no load at harmonic `k`). `d_bb`, `d_bp` are `d/dΩ` of the same quantities at fixed `k`,
/// that is `k·H'(kΩ)`.
#[derive(Debug, Clone)]
pub struct CondensedBlocks {
    /// `Bᵀ H(kΩ) B` per harmonic `k`, element × element, row-major (m/N).
    pub bb: Vec<Vec<Complex64>>,
    /// `Bᵀ H(kΩ) P_k` per harmonic `k`, one entry per element (m).
    pub bp: Vec<Vec<Complex64>>,
    /// `d/dΩ` of `bb` at fixed `k` (m/N per rad/s).
    pub d_bb: Vec<Vec<Complex64>>,
    /// `d/dΩ` of `bp` at fixed `k` (m per rad/s).
    pub d_bp: Vec<Vec<Complex64>>,
}

impl CondensedBlocks {
    /// Zeroed blocks for `h` harmonics and `ne` elements.
    pub fn new(h: usize, ne: usize) -> Self {
        let z = Complex64::new(0.0, 0.0);
        Self {
            bb: vec![vec![z; ne * ne]; h + 1],
            bp: vec![vec![z; ne]; h + 1],
            d_bb: vec![vec![z; ne * ne]; h + 1],
            d_bp: vec![vec![z; ne]; h + 1],
        }
    }
}

/// `Oᵀ H(kΩ) B` (`ob[k][o·n_e + l]`) and `Oᵀ H(kΩ) P_k` (`op[k][o]`) for `k = 0..=H`.
#[derive(Debug, Clone)]
pub struct OutputBlocks {
    /// `Oᵀ H(kΩ) B` per harmonic `k`, output × element, row-major (m/N).
    pub ob: Vec<Vec<Complex64>>,
    /// `Oᵀ H(kΩ) P_k` per harmonic `k`, one entry per output (m).
    pub op: Vec<Vec<Complex64>>,
}

impl OutputBlocks {
    /// Zeroed blocks for `h` harmonics, `ne` elements and `no` outputs.
    pub fn new(h: usize, ne: usize, no: usize) -> Self {
        let z = Complex64::new(0.0, 0.0);
        Self {
            ob: vec![vec![z; no * ne]; h + 1],
            op: vec![vec![z; no]; h + 1],
        }
    }
}

// One receptance exists per problem: the size of the variants does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Inner {
    Modal(ModalReceptance),
    Direct(DirectReceptance),
    /// The direct receptance of a sparse structure, by sparse complex LU per harmonic
    /// ([`crate::condense::sparse_direct`]).
    SparseDirect(crate::condense::sparse_direct::SparseDirect),
    /// The structure on a flexible track: the grounded receptance with the wheel columns and
    /// the rank-n_w update.
    Track(Box<track::Coupled>),
}

/// The condensed receptance of a structure, ready to be evaluated at any Ω.
#[derive(Debug, Clone)]
pub struct Receptance {
    inner: Inner,
    harmonics: usize,
    ne: usize,
    no: usize,
    /// `load_index[k]` is the load at harmonic k, if any.
    load_index: Vec<Option<usize>>,
}

fn dense_columns(n: usize, vectors: &[SparseVector]) -> Mat<f64> {
    let mut m = Mat::<f64>::zeros(n, vectors.len());
    for (c, v) in vectors.iter().enumerate() {
        for &(i, w) in v.entries() {
            m[(i, c)] += w;
        }
    }
    m
}

impl Receptance {
    /// Builds the receptance for harmonics `0..=harmonics`.
    ///
    /// `residual_correction` adds the static flexibility of the truncated modes to the modal
    /// sum (ignored by the direct method, which is exact). With [`ReceptanceMethod::Auto`] the
    /// modal sum is used when the damping is proportional and the direct solution otherwise;
    /// [`Receptance::is_modal`] tells which was chosen.
    pub fn new(
        system: &LinearSystem,
        modes: &ModalBasis,
        attachments: &Attachments,
        harmonics: usize,
        method: ReceptanceMethod,
        residual_correction: bool,
    ) -> Result<Self, ReceptanceError> {
        Self::coupled(
            system,
            modes,
            attachments,
            None,
            harmonics,
            method,
            residual_correction,
        )
    }

    /// [`Receptance::new`] for a structure that stands on the flexible track `track`, or on the
    /// rigid rail of its grounded contact springs with `None` (then exactly
    /// [`Receptance::new`]).
    ///
    /// With a track, `system` is the grounded structure (its `N` DOFs carry the contact
    /// springs `k_H` of [`TrackCoupling::contact_stiffness`](crate::model::track::TrackCoupling)),
    /// the element and output weights of `attachments` may reach the rail displacements
    /// `N..N + n_w`, and the blocks are those of the extended system (module docs): the element
    /// coordinates see the track's receptance at every harmonic `kΩ`, static (`k = 0`)
    /// included, and the irregularity `r` loads the rail side with `−k_H r`.
    ///
    /// # Panics
    /// With a track, when a weight index lies beyond `N + n_w` or a load beyond `N` (the
    /// coupling is validated when the model is built, [`crate::model::Model::couple_track`]).
    pub fn coupled(
        system: &LinearSystem,
        modes: &ModalBasis,
        attachments: &Attachments,
        track: Option<&crate::model::track::TrackCoupling>,
        harmonics: usize,
        method: ReceptanceMethod,
        residual_correction: bool,
    ) -> Result<Self, ReceptanceError> {
        if let Some(track) = track {
            let n = system.dofs();
            let (base_attachments, rail_b, rail_o) =
                track::Coupled::split_attachments(n, track, attachments);
            let base = Self::new(
                system,
                modes,
                &base_attachments,
                harmonics,
                method,
                residual_correction,
            )?;
            let load_index = base.load_index.clone();
            let coupled = track::Coupled::new(base, track, rail_b, rail_o);
            return Ok(Self {
                inner: Inner::Track(Box::new(coupled)),
                harmonics,
                ne: attachments.elements.len(),
                no: attachments.outputs.len(),
                load_index,
            });
        }
        let n = system.dofs();
        let ne = attachments.elements.len();
        let no = attachments.outputs.len();
        let mut load_index = vec![None; harmonics + 1];
        for (i, l) in attachments.loads.iter().enumerate() {
            if l.harmonic <= harmonics {
                load_index[l.harmonic] = Some(i);
            }
        }
        check_rigid_orthogonality(modes, attachments)?;

        let use_modal = match method {
            ReceptanceMethod::Modal => {
                if !modes.is_proportional() {
                    return Err(ReceptanceError::NonProportionalDamping {
                        coupling: modes.damping_coupling,
                    });
                }
                true
            }
            ReceptanceMethod::Direct => false,
            ReceptanceMethod::Auto => modes.is_proportional(),
        };

        let b = dense_columns(n, &attachments.elements);
        let o = dense_columns(n, &attachments.outputs);
        let nl = attachments.loads.len();
        let mut p = Mat::<Complex64>::zeros(n, nl);
        for (c, l) in attachments.loads.iter().enumerate() {
            for &(i, v) in &l.vector {
                p[(i, c)] += v;
            }
        }

        let inner = if !use_modal && !modes.complete {
            Inner::SparseDirect(sparse_direct(system, modes, attachments, &load_index, p)?)
        } else if use_modal {
            let h = modes.retained;
            if h < modes.rigid {
                return Err(ReceptanceError::RigidModesTruncated {
                    retained: h,
                    rigid: modes.rigid,
                });
            }
            let phi = modes.shapes.subcols(0, h);
            let bphi_m = b.transpose() * phi; // ne × h
            let ophi_m = o.transpose() * phi; // no × h
            let mut bphi = vec![0.0; ne * h];
            let mut ophi = vec![0.0; no * h];
            for j in 0..h {
                for l in 0..ne {
                    bphi[l * h + j] = bphi_m[(l, j)];
                }
                for oi in 0..no {
                    ophi[oi * h + j] = ophi_m[(oi, j)];
                }
            }
            let pphi: Vec<Vec<Complex64>> = (0..nl)
                .map(|c| {
                    (0..h)
                        .map(|j| (0..n).map(|i| p[(i, c)] * phi[(i, j)]).sum())
                        .collect()
                })
                .collect();
            // Residual flexibility of the truncated elastic modes.
            let mut res_bb = vec![0.0; ne * ne];
            let mut res_ob = vec![0.0; no * ne];
            let mut res_bp = vec![vec![Complex64::new(0.0, 0.0); ne]; nl];
            let mut res_op = vec![vec![Complex64::new(0.0, 0.0); no]; nl];
            if residual_correction {
                // G_res [B | Re P | Im P] from static solves of the deflated load (sparse or
                // dense, [`ModalBasis::truncated_flexibility`]).
                let mut rhs = Mat::<f64>::zeros(n, ne + 2 * nl);
                for l in 0..ne {
                    rhs.col_mut(l).copy_from(b.col(l));
                }
                for c in 0..nl {
                    for i in 0..n {
                        rhs[(i, ne + 2 * c)] = p[(i, c)].re;
                        rhs[(i, ne + 2 * c + 1)] = p[(i, c)].im;
                    }
                }
                let x = modes.truncated_flexibility(system, &rhs)?;
                let btx = b.transpose() * &x;
                let otx = o.transpose() * &x;
                for l in 0..ne {
                    for m in 0..ne {
                        res_bb[l * ne + m] = 0.5 * (btx[(l, m)] + btx[(m, l)]);
                    }
                    for c in 0..nl {
                        res_bp[c][l] =
                            Complex64::new(btx[(l, ne + 2 * c)], btx[(l, ne + 2 * c + 1)]);
                    }
                }
                for oi in 0..no {
                    for m in 0..ne {
                        res_ob[oi * ne + m] = otx[(oi, m)];
                    }
                    for c in 0..nl {
                        res_op[c][oi] =
                            Complex64::new(otx[(oi, ne + 2 * c)], otx[(oi, ne + 2 * c + 1)]);
                    }
                }
            }
            Inner::Modal(ModalReceptance {
                omega: modes.omega[..h].to_vec(),
                damping: modes.modal_damping[..h].to_vec(),
                rigid: modes.rigid,
                bphi,
                ophi,
                pphi,
                res_bb,
                res_ob,
                res_bp,
                res_op,
                residual_correction,
            })
        } else {
            // Static blocks from the elastic static flexibility.
            let p0 = load_index[0].map(|c| Mat::<f64>::from_fn(n, 1, |i, _| p[(i, c)].re));
            let mut rhs = Mat::<f64>::zeros(n, ne + 1);
            for l in 0..ne {
                for i in 0..n {
                    rhs[(i, l)] = b[(i, l)];
                }
            }
            if let Some(p0) = &p0 {
                for i in 0..n {
                    rhs[(i, ne)] = p0[(i, 0)];
                }
            }
            let x = modes.elastic_static_solve(system, &rhs);
            let btx = b.transpose() * &x;
            let otx = o.transpose() * &x;
            let static_bb = (0..ne * ne).map(|idx| btx[(idx / ne, idx % ne)]).collect();
            let static_bp = (0..ne).map(|l| btx[(l, ne)]).collect();
            let static_ob = (0..no * ne).map(|idx| otx[(idx / ne, idx % ne)]).collect();
            let static_op = (0..no).map(|oi| otx[(oi, ne)]).collect();
            Inner::Direct(DirectReceptance {
                mass: system.mass().clone(),
                stiffness: system.stiffness().clone(),
                damping: modes.damping_matrix(system),
                b,
                p,
                o,
                static_bb,
                static_bp,
                static_ob,
                static_op,
            })
        };
        Ok(Self {
            inner,
            harmonics,
            ne,
            no,
            load_index,
        })
    }

    /// The static residual flexibility of the truncated modes at the elements, `Bᵀ G_res B`
    /// (N_e × N_e, m/N, symmetric), that the modal sum adds: from all the modes on a complete
    /// basis, from sparse static solves on an incomplete one. `None` for the direct solution
    /// (exact, with no truncation) and without residual correction. The stability model takes
    /// it from here, so that it linearises the system the harmonic balance solves.
    pub fn residual_flexibility(&self) -> Option<Mat<f64>> {
        match &self.inner {
            Inner::Modal(m) if m.residual_correction => {
                Some(Mat::from_fn(self.ne, self.ne, |l, k| {
                    m.res_bb[l * self.ne + k]
                }))
            }
            _ => None,
        }
    }

    /// True when the modal sum is used, false for the direct solution (on a flexible track:
    /// for the grounded structure).
    pub fn is_modal(&self) -> bool {
        match &self.inner {
            Inner::Track(t) => t.base.is_modal(),
            inner => matches!(inner, Inner::Modal(_)),
        }
    }

    /// True when the structure stands on a flexible track ([`Receptance::coupled`]).
    pub fn has_track(&self) -> bool {
        matches!(self.inner, Inner::Track(_))
    }

    /// Number of harmonics H.
    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    /// Number of nonlinear elements.
    pub fn elements(&self) -> usize {
        self.ne
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.no
    }

    /// True when some load acts at harmonic `k`.
    pub fn has_load(&self, k: usize) -> bool {
        let rail = match &self.inner {
            Inner::Track(t) => t.has_rail_load(k),
            _ => false,
        };
        rail || self.load_index.get(k).is_some_and(|x| x.is_some())
    }

    /// Evaluates the condensed blocks at the fundamental frequency `omega` (rad/s).
    pub fn condensed(&self, omega: f64, out: &mut CondensedBlocks) -> Result<(), ReceptanceError> {
        match &self.inner {
            Inner::Modal(m) => {
                self.modal_condensed(m, omega, out);
                Ok(())
            }
            Inner::Direct(d) => self.direct_blocks(d, omega, Some(out), None),
            Inner::SparseDirect(d) => d
                .blocks(omega, &self.load_index, Some(out), None)
                .map_err(|e| singular(e, omega)),
            Inner::Track(t) => t.condensed(self.ne, omega, out),
        }
    }

    /// `b_lᵀ H(kΩ) b_m` for the elements `l, m ∈ first..n_e` (row-major over them) per harmonic
    /// `k`: the modal sum over those elements alone, or the whole condensed block otherwise.
    fn element_subblock(
        &self,
        omega: f64,
        first: usize,
    ) -> Result<Vec<Vec<Complex64>>, ReceptanceError> {
        let d = self.ne - first;
        let mut out = vec![vec![Complex64::new(0.0, 0.0); d * d]; self.harmonics + 1];
        if let Inner::Modal(m) = &self.inner {
            self.modal_subblock(m, omega, first, &mut out);
            return Ok(out);
        }
        let mut blocks = CondensedBlocks::new(self.harmonics, self.ne);
        self.condensed(omega, &mut blocks)?;
        for (k, g) in out.iter_mut().enumerate() {
            for i in 0..d {
                for j in 0..d {
                    g[i * d + j] = blocks.bb[k][(first + i) * self.ne + first + j];
                }
            }
        }
        Ok(out)
    }

    /// Evaluates the output blocks at `omega` (rad/s).
    pub fn output_blocks(&self, omega: f64, out: &mut OutputBlocks) -> Result<(), ReceptanceError> {
        match &self.inner {
            Inner::Modal(m) => {
                self.modal_outputs(m, omega, out);
                Ok(())
            }
            Inner::Direct(d) => self.direct_blocks(d, omega, None, Some(out)),
            Inner::SparseDirect(d) => d
                .blocks(omega, &self.load_index, None, Some(out))
                .map_err(|e| singular(e, omega)),
            Inner::Track(t) => t.output_blocks(self.ne, self.no, omega, out),
        }
    }

    /// The outputs' harmonics for the element forces `forces[k][l]` (complex harmonic k of
    /// element l), `X_{o,k} = Oᵀ H(kΩ) P_k − Oᵀ H(kΩ) B F_k`, written to `out[k][o]`.
    ///
    /// With a modal receptance this goes through the modal coordinates,
    /// `q_{j,k} = (φ_jᵀP_k − Σ_l b_lᵀφ_j F_{l,k}) / (ω_j² − (kΩ)² + i kΩ c_j)` and
    /// `X_{o,k} = Σ_j o_oᵀφ_j q_{j,k}` plus the residual flexibility, so it costs
    /// O(modes·(n_e + n_o)) per harmonic instead of the O(modes·n_e·n_o) of
    /// [`Self::output_blocks`]; it equals the blocks' product to rounding. A term whose
    /// numerator is exactly zero adds nothing, even through an infinite receptance (an
    /// undamped mode at a harmonic of Ω that nothing excites). The direct receptance falls back
    /// to the blocks, evaluated into `blocks`. On a flexible track it costs two such products of
    /// the grounded receptance and the wheels' block (module `track`).
    pub fn output_response(
        &self,
        omega: f64,
        forces: &[Vec<Complex64>],
        blocks: &mut OutputBlocks,
        out: &mut [Vec<Complex64>],
    ) -> Result<(), ReceptanceError> {
        let (ne, no) = (self.ne, self.no);
        let z = Complex64::new(0.0, 0.0);
        let m = match &self.inner {
            Inner::Modal(m) => m,
            Inner::Track(t) => return t.output_response(self.ne, self.no, omega, forces, out),
            Inner::Direct(_) | Inner::SparseDirect(_) => {
                self.output_blocks(omega, blocks)?;
                for k in 0..=self.harmonics {
                    for o in 0..no {
                        let mut v = blocks.op[k][o];
                        for l in 0..ne {
                            let fk = forces[k][l];
                            if fk != z {
                                v -= blocks.ob[k][o * ne + l] * fk;
                            }
                        }
                        out[k][o] = v;
                    }
                }
                return Ok(());
            }
        };
        let h = m.omega.len();
        for k in 0..=self.harmonics {
            let w = k as f64 * omega;
            let load = self.load_index[k];
            let fk = &forces[k];
            let xk = &mut out[k];
            // Residual flexibility: OᵀG_resP_k − OᵀG_resB F_k.
            for (o, x) in xk.iter_mut().enumerate() {
                let mut v = match load {
                    Some(c) => m.res_op[c][o],
                    None => z,
                };
                for (l, f) in fk.iter().enumerate() {
                    if *f != z {
                        v -= m.res_ob[o * ne + l] * f;
                    }
                }
                *x = v;
            }
            let first = if k == 0 { m.rigid } else { 0 };
            for j in first..h {
                let mut g = match load {
                    Some(c) => m.pphi[c][j],
                    None => z,
                };
                for (l, f) in fk.iter().enumerate() {
                    let bl = m.bphi[l * h + j];
                    if bl != 0.0 && *f != z {
                        g -= f * bl;
                    }
                }
                if g == z {
                    continue;
                }
                let q = g * recip(Complex64::new(
                    m.omega[j] * m.omega[j] - w * w,
                    w * m.damping[j],
                ));
                for (o, x) in xk.iter_mut().enumerate() {
                    let oj = m.ophi[o * h + j];
                    if oj != 0.0 {
                        *x += q * oj;
                    }
                }
            }
        }
        Ok(())
    }
}

/// Relative size below which `|bᵀφ_r|` counts as zero, against `max(Σ|b_i φ_ri|, Σ|b_i|·max|φ_r|)`. The rigid-body
/// modes of a stiff assembly (a cluster of zero eigenvalues beside ω² of 1e8 and more) come out
/// of the eigensolver accurate to about 1e-8 relative, not to ε; a load that really is not
/// self-equilibrated gives a ratio of order one.
const ORTHOGONALITY_TOLERANCE: f64 = 1e-6;

fn check_rigid_orthogonality(
    modes: &ModalBasis,
    attachments: &Attachments,
) -> Result<(), ReceptanceError> {
    for r in 0..modes.rigid {
        // The size a projection would have on a DOF the mode moves: a vertical element on a
        // body whose rigid mode is a horizontal translation sees only the mode's round-off
        // there, which must not count against the round-off itself.
        let mode_size = modes.shapes.col(r).norm_max();
        for (l, b) in attachments.elements.iter().enumerate() {
            let projection = b.dot_col(&modes.shapes, r).abs();
            let weights: f64 = b.entries().iter().map(|e| e.1.abs()).sum();
            let scale = b.abs_dot_col(&modes.shapes, r).max(weights * mode_size);
            if projection > ORTHOGONALITY_TOLERANCE * scale.max(f64::MIN_POSITIVE) {
                return Err(ReceptanceError::RigidBodyLoad {
                    what: format!("nonlinear element '{}'", attachments.element_names[l]),
                    mode: r,
                    projection,
                    scale,
                });
            }
        }
        for load in attachments.loads.iter().filter(|l| l.harmonic == 0) {
            let projection = load
                .vector
                .iter()
                .map(|&(i, v)| v * modes.shapes[(i, r)])
                .sum::<Complex64>()
                .norm();
            let scale: f64 = load
                .vector
                .iter()
                .map(|&(i, v)| (v * modes.shapes[(i, r)]).norm())
                .sum::<f64>()
                .max(load.vector.iter().map(|e| e.1.norm()).sum::<f64>() * mode_size);
            if projection > ORTHOGONALITY_TOLERANCE * scale.max(f64::MIN_POSITIVE) {
                return Err(ReceptanceError::RigidBodyLoad {
                    what: format!("static load '{}'", load.name),
                    mode: r,
                    projection,
                    scale,
                });
            }
        }
    }
    Ok(())
}

/// The receptance applied to a full load vector at harmonic `k` of `omega` (rad/s):
/// `x = H(kΩ) r` for every DOF, the uncondensed counterpart of [`Receptance::output_response`].
///
/// - With `damping = Some(C)` (the direct receptance) and `k > 0`: one complex LU of the
///   dynamic stiffness, `x = (K − (kΩ)²M + ikΩC)⁻¹ r`; exact for any C. It needs every DOF
///   of a dense structure.
/// - Otherwise (modal, and harmonic 0 of either): the modal sum over every computed mode,
///   `x = Σ_{j≤h} φ_j (φ_jᵀr) / (ω_j² − (kΩ)² + ikΩc_j)` over the retained modes (rigid ones
///   left out of harmonic 0, where no load may excite them) plus, with
///   `residual_correction`, the static flexibility `Σ_{j>h, ω_j>0} φ_j (φ_jᵀr) / ω_j²` of the
///   truncated elastic modes.
///
/// `r` has one complex amplitude per DOF (N or m, whatever unit the load carries) and the
/// result is in the unit of the response (m for a force in N).
///
/// # Panics
/// When `r` does not have one entry per DOF of `system`.
pub fn full_vector(
    system: &LinearSystem,
    modes: &ModalBasis,
    damping: Option<&Mat<f64>>,
    residual_correction: bool,
    k: usize,
    omega: f64,
    r: &[Complex64],
) -> Vec<Complex64> {
    let n = system.dofs();
    assert_eq!(r.len(), n, "one load amplitude per DOF");
    let w = k as f64 * omega;
    match damping {
        Some(c) if k > 0 => {
            let (m, kk) = (system.mass(), system.stiffness());
            let d = Mat::<Complex64>::from_fn(n, n, |i, j| {
                Complex64::new(kk[(i, j)] - w * w * m[(i, j)], w * c[(i, j)])
            });
            let mut rhs = Mat::<Complex64>::from_fn(n, 1, |i, _| r[i]);
            d.partial_piv_lu().solve_in_place(rhs.as_mut());
            (0..n).map(|i| rhs[(i, 0)]).collect()
        }
        _ => {
            let mut xk = vec![Complex64::new(0.0, 0.0); n];
            for j in 0..n {
                // Exact: a rigid-body mode is stored with ω = 0 exactly (see ModalBasis).
                #[allow(clippy::float_cmp)]
                let rigid = modes.omega[j] == 0.0;
                let factor = if j < modes.retained {
                    if k == 0 && rigid {
                        continue;
                    }
                    recip(Complex64::new(
                        modes.omega[j] * modes.omega[j] - w * w,
                        w * modes.modal_damping[j],
                    ))
                } else if residual_correction && !rigid {
                    Complex64::new(1.0 / (modes.omega[j] * modes.omega[j]), 0.0)
                } else {
                    continue;
                };
                let cj: Complex64 = (0..n)
                    .map(|i| r[i] * modes.shapes[(i, j)])
                    .sum::<Complex64>()
                    * factor;
                for i in 0..n {
                    xk[i] += cj * modes.shapes[(i, j)];
                }
            }
            xk
        }
    }
}
