//! The full-order harmonic balance over every DOF, NLvib's formulation: the reference the
//! condensed solver ([`super::hb::CondensedHb`]) is tested against.
//!
//! Unknowns: the coefficients of every DOF, DOF-major, `n·(2H+1)`. Residual:
//! `S(Ω) X + Σ_l b_l F_l(b_lᵀX) − P = 0`, where harmonic `k` of `S` is
//! `[[K − k²Ω²M, kΩC], [−kΩC, K − k²Ω²M]]` on `(X_c, X_s)`. Residuals are in newtons.

use super::hb::{
    default_samples, resonances_of, BuildError, HbError, HbProblem, HbSettings, Resonance,
};
use crate::condense::receptance::ReceptanceError;
use crate::harmonic::aft::{coefficient_count, AftPlan};
use crate::model::load::Attachments;
use crate::model::nonlinear::NonlinearElement;
use crate::modes::modal::ModalBasis;
use crate::structure::system::{LinearSystem, SparseVector};
use faer::Mat;

/// The full-order harmonic balance over every DOF (NLvib's formulation), the reference solver.
#[derive(Debug, Clone)]
pub struct FullOrderHb {
    h: usize,
    mass: Mat<f64>,
    stiffness: Mat<f64>,
    damping: Mat<f64>,
    elements: Vec<NonlinearElement>,
    /// Load coefficient vectors: `loads[i·(2H+1) + j]`.
    loads: Vec<f64>,
    outputs: Vec<SparseVector>,
    aft: AftPlan,
    resonances: Vec<Resonance>,
    stiffness_scale: f64,
    q: Vec<f64>,
    f: Vec<f64>,
    jf: Vec<f64>,
    dfw: Vec<f64>,
}

impl FullOrderHb {
    /// Builds the full-order problem. The damping matrix is the physical one implied by the
    /// modal basis (see [`ModalBasis::damping_matrix`]).
    pub fn new(
        system: &LinearSystem,
        modes: &ModalBasis,
        attachments: &Attachments,
        elements: Vec<NonlinearElement>,
        aft: AftPlan,
    ) -> Self {
        let h = aft.harmonics();
        let n = system.dofs();
        let nc = coefficient_count(h);
        let mut loads = vec![0.0; n * nc];
        for load in attachments.loads.iter().filter(|l| l.harmonic <= h) {
            for &(i, v) in &load.vector {
                if load.harmonic == 0 {
                    loads[i * nc] += v.re;
                } else {
                    loads[i * nc + 2 * load.harmonic - 1] += v.re;
                    loads[i * nc + 2 * load.harmonic] += -v.im;
                }
            }
        }
        let stiffness_scale = (0..n)
            .map(|i| system.stiffness()[(i, i)].abs())
            .fold(0.0f64, f64::max)
            .max(f64::MIN_POSITIVE);
        let resonances = resonances_of(modes, attachments);
        let ne = elements.len();
        Self {
            h,
            mass: system.mass().clone(),
            stiffness: system.stiffness().clone(),
            damping: modes.damping_matrix(system),
            elements,
            loads,
            outputs: attachments.outputs.clone(),
            aft,
            resonances,
            stiffness_scale,
            q: vec![0.0; nc],
            f: vec![0.0; ne * nc],
            jf: vec![0.0; ne * nc * nc],
            dfw: vec![0.0; ne * nc],
        }
    }

    fn dofs(&self) -> usize {
        self.mass.nrows()
    }

    /// Linear part `S(Ω) X − P` into `r`; with `jx`, `S(Ω)` into `jx` and `∂S/∂Ω X` into `jw`.
    fn linear_part(
        &self,
        x: &[f64],
        omega: f64,
        r: &mut [f64],
        mut jac: Option<(&mut Mat<f64>, &mut [f64])>,
    ) {
        let n = self.dofs();
        let nc = coefficient_count(self.h);
        for (ri, li) in r.iter_mut().zip(&self.loads) {
            *ri = -li;
        }
        if let Some((jx, jw)) = jac.as_mut() {
            jx.fill(0.0);
            jw.fill(0.0);
        }
        for i in 0..n {
            for j in 0..n {
                let (k, m, c) = (
                    self.stiffness[(i, j)],
                    self.mass[(i, j)],
                    self.damping[(i, j)],
                );
                if k == 0.0 && m == 0.0 && c == 0.0 {
                    continue;
                }
                r[i * nc] += k * x[j * nc];
                if let Some((jx, _)) = jac.as_mut() {
                    jx[(i * nc, j * nc)] = k;
                }
                for kk in 1..=self.h {
                    let kf = kk as f64;
                    let w = kf * omega;
                    let (ic, is) = (2 * kk - 1, 2 * kk);
                    let a = k - w * w * m;
                    let b = w * c;
                    let (xc, xs) = (x[j * nc + ic], x[j * nc + is]);
                    r[i * nc + ic] += a * xc + b * xs;
                    r[i * nc + is] += a * xs - b * xc;
                    if let Some((jx, jw)) = jac.as_mut() {
                        jx[(i * nc + ic, j * nc + ic)] = a;
                        jx[(i * nc + ic, j * nc + is)] = b;
                        jx[(i * nc + is, j * nc + ic)] = -b;
                        jx[(i * nc + is, j * nc + is)] = a;
                        let da = -2.0 * kf * w * m;
                        let db = kf * c;
                        jw[i * nc + ic] += da * xc + db * xs;
                        jw[i * nc + is] += da * xs - db * xc;
                    }
                }
            }
        }
    }

    fn add_forces(
        &mut self,
        x: &[f64],
        omega: f64,
        r: &mut [f64],
        mut jac: Option<(&mut Mat<f64>, &mut [f64])>,
    ) -> Result<(), HbError> {
        let nc = coefficient_count(self.h);
        for (l, e) in self.elements.iter().enumerate() {
            self.q.fill(0.0);
            for &(i, w) in e.weights.entries() {
                for j in 0..nc {
                    self.q[j] += w * x[i * nc + j];
                }
            }
            let f = &mut self.f[l * nc..(l + 1) * nc];
            if jac.is_some() {
                let jf = &mut self.jf[l * nc * nc..(l + 1) * nc * nc];
                let dw = &mut self.dfw[l * nc..(l + 1) * nc];
                self.aft
                    .element_forces(e, &self.q, omega, f, Some(jf), Some(dw));
            } else {
                self.aft.element_forces(e, &self.q, omega, f, None, None);
            }
            if f.iter().any(|v| !v.is_finite()) {
                return Err(HbError::NonFiniteForce { omega });
            }
            for &(i, wi) in e.weights.entries() {
                for a in 0..nc {
                    r[i * nc + a] += wi * f[a];
                }
                if let Some((jx, jw)) = jac.as_mut() {
                    let jf = &self.jf[l * nc * nc..(l + 1) * nc * nc];
                    for a in 0..nc {
                        jw[i * nc + a] += wi * self.dfw[l * nc + a];
                        for &(j, wj) in e.weights.entries() {
                            for b in 0..nc {
                                jx[(i * nc + a, j * nc + b)] += wi * wj * jf[a * nc + b];
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

impl FullOrderHb {
    /// The residual and the nonzeros of `∂R/∂x` as triplets (for a sparse factorisation):
    /// the harmonic blocks of `S(Ω)` from the nonzeros of M, K and C, plus each element's
    /// `b bᵀ ⊗ ∂F/∂Q`.
    pub fn residual_and_sparse_jacobian(
        &mut self,
        x: &[f64],
        omega: f64,
        r: &mut [f64],
    ) -> Result<Vec<faer::sparse::Triplet<usize, usize, f64>>, HbError> {
        use faer::sparse::Triplet;
        let n = self.dofs();
        let nc = coefficient_count(self.h);
        self.residual(x, omega, r)?;
        let mut t = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (k, m, c) = (
                    self.stiffness[(i, j)],
                    self.mass[(i, j)],
                    self.damping[(i, j)],
                );
                if k == 0.0 && m == 0.0 && c == 0.0 {
                    continue;
                }
                t.push(Triplet::new(i * nc, j * nc, k));
                for kk in 1..=self.h {
                    let w = kk as f64 * omega;
                    let (ic, is) = (2 * kk - 1, 2 * kk);
                    let a = k - w * w * m;
                    let b = w * c;
                    t.push(Triplet::new(i * nc + ic, j * nc + ic, a));
                    t.push(Triplet::new(i * nc + is, j * nc + is, a));
                    if b != 0.0 {
                        t.push(Triplet::new(i * nc + ic, j * nc + is, b));
                        t.push(Triplet::new(i * nc + is, j * nc + ic, -b));
                    }
                }
            }
        }
        for (l, e) in self.elements.iter().enumerate() {
            self.q.fill(0.0);
            for &(i, w) in e.weights.entries() {
                for j in 0..nc {
                    self.q[j] += w * x[i * nc + j];
                }
            }
            let f = &mut self.f[l * nc..(l + 1) * nc];
            let jf = &mut self.jf[l * nc * nc..(l + 1) * nc * nc];
            let dw = &mut self.dfw[l * nc..(l + 1) * nc];
            self.aft
                .element_forces(e, &self.q, omega, f, Some(jf), Some(dw));
            for &(i, wi) in e.weights.entries() {
                for &(j, wj) in e.weights.entries() {
                    for a in 0..nc {
                        for b in 0..nc {
                            let v = wi * wj * jf[a * nc + b];
                            if v != 0.0 {
                                t.push(Triplet::new(i * nc + a, j * nc + b, v));
                            }
                        }
                    }
                }
            }
        }
        Ok(t)
    }
}

impl HbProblem for FullOrderHb {
    fn unknowns(&self) -> usize {
        self.dofs() * coefficient_count(self.h)
    }

    fn harmonics(&self) -> usize {
        self.h
    }

    fn residual_scale(&self) -> f64 {
        self.stiffness_scale
    }

    fn residual(&mut self, x: &[f64], omega: f64, r: &mut [f64]) -> Result<(), HbError> {
        self.linear_part(x, omega, r, None);
        self.add_forces(x, omega, r, None)
    }

    fn residual_and_jacobian(
        &mut self,
        x: &[f64],
        omega: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jw: &mut [f64],
    ) -> Result<(), HbError> {
        self.linear_part(x, omega, r, Some((jx, jw)));
        self.add_forces(x, omega, r, Some((jx, jw)))
    }

    fn linear_solution(&mut self, omega: f64) -> Result<Vec<f64>, HbError> {
        let n = self.unknowns();
        let x0 = vec![0.0; n];
        let mut r = vec![0.0; n];
        let mut jx = Mat::<f64>::zeros(n, n);
        let mut jw = vec![0.0; n];
        self.linear_part(&x0, omega, &mut r, Some((&mut jx, &mut jw)));
        let mut rhs = Mat::<f64>::from_fn(n, 1, |i, _| -r[i]);
        if let Err(e) = crate::linalg::lu_solve_in_place(&jx, &mut rhs) {
            // The linear part's Jacobian is the dynamic stiffness, block-diagonal in the
            // harmonics: singular only at an undamped resonance of one harmonic. Partial
            // pivoting permutes rows only, so pivot k is unknown k, coefficient k mod (2H+1)
            // of its DOF, harmonic ⌈(k mod (2H+1))/2⌉.
            return Err(HbError::Receptance(ReceptanceError::SingularDynamic {
                omega,
                harmonic: (e.pivot % coefficient_count(self.h)).div_ceil(2),
            }));
        }
        Ok((0..n).map(|i| rhs[(i, 0)]).collect())
    }

    fn resonances(&self) -> Vec<Resonance> {
        self.resonances.clone()
    }

    fn outputs(&mut self, x: &[f64], _omega: f64) -> Result<Vec<Vec<f64>>, HbError> {
        let nc = coefficient_count(self.h);
        Ok(self
            .outputs
            .iter()
            .map(|o| {
                let mut c = vec![0.0; nc];
                for &(i, w) in o.entries() {
                    for j in 0..nc {
                        c[j] += w * x[i * nc + j];
                    }
                }
                c
            })
            .collect())
    }
}

/// The full-order reference problem of a model. Refused on a flexible track
/// ([`BuildError::FlexibleTrack`]): its unknowns are the structure's DOFs alone.
pub fn build_full_order(
    model: &crate::model::Model,
    settings: &HbSettings,
) -> Result<FullOrderHb, BuildError> {
    model.refuse_track(
        "the full-order harmonic balance",
        "use the condensed harmonic balance",
    )?;
    let modes = ModalBasis::new(&model.system, crate::modes::modal::ModeSelection::All)?;
    let h = settings.harmonics;
    if model.highest_load_harmonic() > h {
        return Err(BuildError::LoadAboveHarmonics {
            load: model.highest_load_harmonic(),
            harmonics: h,
        });
    }
    let samples = settings
        .samples
        .unwrap_or_else(|| default_samples(&model.elements, h));
    let aft = AftPlan::new(h, samples)?;
    Ok(FullOrderHb::new(
        &model.system,
        &modes,
        &model.attachments(),
        model.elements.clone(),
        aft,
    ))
}
