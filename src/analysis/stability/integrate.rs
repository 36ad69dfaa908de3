//! The monodromy integration along the element laws of one period: the Strang splitting
//! (exact modal propagation with the element forces as kicks) and the set-up of the
//! exponential rule of module [`super::etd`].

use super::problem::apply_propagators;
use super::{etd, state, FloquetFailure, FloquetProblem, Integrator, OrbitLaws, StabilitySettings};
use crate::linalg::LuError;
use faer::linalg::matmul::matmul;
use faer::reborrow::ReborrowMut;
use faer::{Accum, Mat, Par};
use std::f64::consts::PI;

impl FloquetProblem {
    /// The monodromy matrix `Z(T)` for the orbit whose element coefficients are `unknowns`
    /// (element-major, crate ordering) at `omega`, with `steps` steps.
    /// The integrator is the one [`Self::steps`] chooses with the default settings.
    ///
    /// # Errors
    /// [`FloquetFailure::SingularLaw`] when an element law is singular along the orbit.
    pub fn monodromy(
        &self,
        unknowns: &[f64],
        omega: f64,
        steps: usize,
    ) -> Result<Mat<f64>, FloquetFailure> {
        let scheme = self.scheme(omega, &StabilitySettings::default());
        Ok(self.monodromy_along(
            &self.kick_laws(&self.element_rates(unknowns, omega, steps, scheme))?,
            omega,
            scheme,
        )?)
    }

    /// The monodromy matrix along precomputed element laws (one entry per step).
    ///
    /// # Errors
    /// [`LuError`] when the damper kick's `I + Δt/2 G c` or the exponential rule's implicit
    /// step is singular.
    pub(super) fn monodromy_along(
        &self,
        laws: &OrbitLaws,
        omega: f64,
        scheme: Integrator,
    ) -> Result<Mat<f64>, LuError> {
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
                damper_kick(&self.gram, cc, dt, &pv, &mut p)?;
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
        Ok(z)
    }

    /// The monodromy by the exponential trapezoidal rule (module `etd`) along laws at the
    /// step nodes.
    fn monodromy_exponential(&self, laws: &OrbitLaws, omega: f64) -> Result<Mat<f64>, LuError> {
        let form = self.exponential.get_or_init(|| self.exponential_form());
        let dt = 2.0 * PI / omega / laws.steps() as f64;
        let step = etd::Step::new(&form.generators, &form.input, &form.wx, &form.wv, dt);
        etd::monodromy(&step, &form.wx, &form.wv, laws)
    }

    /// The operators of the exponential rule that depend on the problem alone.
    fn exponential_form(&self) -> etd::Form {
        let h = self.modes();
        let d = self.bphi.nrows();
        match &self.coupled {
            Some(c) => etd::Form {
                generators: c
                    .pairs
                    .iter()
                    .map(|p| match *p {
                        state::Pair::Complex { re, im } => [re, im, -im, re],
                        state::Pair::Real(a, b) => [a, 0.0, 0.0, b],
                    })
                    .collect(),
                input: c.e.clone(),
                wx: c.wx.clone(),
                wv: c.wv.clone(),
            },
            None => etd::Form {
                generators: self
                    .omega
                    .iter()
                    .zip(&self.damping)
                    .map(|(&w, &c)| [0.0, 1.0, -w * w, -c])
                    .collect(),
                input: Mat::from_fn(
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
                wx: Mat::from_fn(d, 2 * h, |l, c| if c < h { self.bphi[(l, c)] } else { 0.0 }),
                wv: Mat::from_fn(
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
            },
        }
    }
}

/// `dst = α A B` (`Accum::Replace`) or `dst += α A B` (`Accum::Add`): plain loops for the small
/// products of a few modes and elements, where a library call costs more than the arithmetic;
/// faer's kernel otherwise.
pub(super) fn gemm(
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
///
/// # Errors
/// [`LuError`] when `y` is not finite: `I + Δt/2 G c` is singular, or the state already was
/// not finite.
fn damper_kick(
    g: &Mat<f64>,
    cc: &[f64],
    dt: f64,
    pv: &Mat<f64>,
    p: &mut Mat<f64>,
) -> Result<(), LuError> {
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
    crate::linalg::lu_solve_in_place(&a, &mut y)?;
    for col in 0..cols {
        for l in 0..ne {
            p[(l, col)] -= 0.5 * dt * cc[l] * (pv[(l, col)] + y[(l, col)]);
        }
    }
    Ok(())
}
