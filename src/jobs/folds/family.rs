//! The harmonic-balance residual as a family over two parameters, `R(x; Ω, p)`: the excitation
//! frequency Ω and one configuration key `p`, with `∂R/∂x`, `∂R/∂Ω` and `∂R/∂p`.
//!
//! Four ways to see `p` (chosen by [`detect`], from the models built at the two ends of the
//! range):
//! - [`FamilyKind::Elements`]: every element coefficient ∝ `p` (the vehicle's `primary.beta`,
//!   a general system's `nonlinear.N.coefficient`). With `s = p/p_r`, the linear response
//!   `g(Ω) = −R_r(0; Ω)` and `Φ = R_r − x + g` the condensed nonlinear forces at `p_r`:
//!   `R = x − g + sΦ`, `∂R/∂x = s J_r + (1 − s) I`, `∂R/∂Ω = −g' + s(∂R_r/∂Ω + g')`,
//!   `∂R/∂p = Φ/p_r`, and `∂/∂p (∂R/∂x) = (J_r − I)/p_r` — exact.
//! - [`FamilyKind::Loads`]: every load ∝ `p` (`excitation.alpha`, `force.N.amplitude`):
//!   `R = R_r + (1 − s) g`, `∂R/∂Ω = ∂R_r/∂Ω + (1 − s) g'`, `∂R/∂p = −g/p_r`, and `∂R/∂x`
//!   does not depend on `p` — exact.
//! - [`FamilyKind::Damping`]: only the modal damping changes, every modal damping coefficient
//!   ∝ `p` (the vehicle's `damping.xi0`): the mode shapes are kept and the condensed problem is
//!   rebuilt from them with `c_j = s c_{j,r}` (no eigensolve, no model build); `∂R/∂p` by
//!   central differences as for the rebuild.
//! - [`FamilyKind::Rebuild`]: any other key: the model is rebuilt at `p` (the last few values
//!   cached), `∂R/∂p = (R(p + h) − R(p − h))/2h` with `h = 1e-5·|span|` (forward where
//!   `p − h` is invalid), truncation `O(h²)`.
//!
//! `g'(Ω)` is `−∂R_r/∂Ω` at `x = 0`, where the element forces and their Ω-derivative vanish
//! (every element law has `f(0, 0) = 0`).

use crate::config::FrcJob;
use crate::harmonic::hb::{
    condensed_from_modes, CondensedHb, HbError, HbProblem, HbSettings, RebuildCause,
};
use crate::jobs::parameter::{detect_lens, scaled_elements, scaled_loads, LensKind, RebuildError};
use crate::model::Model;
use crate::modes::modal::ModalBasis;
use faer::Mat;

/// How the family sees its parameter (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FamilyKind {
    /// Every element coefficient ∝ `p`: exact, from the problem at the reference value.
    Elements,
    /// Every load ∝ `p`: exact, from the problem at the reference value.
    Loads,
    /// Every modal damping coefficient ∝ `p`: the mode shapes kept, the condensed problem rebuilt.
    Damping,
    /// Any other key: the model rebuilt at each `p`, `∂R/∂p` by central differences.
    Rebuild,
}

/// `R(x; Ω, p)` with its first derivatives.
pub trait Family {
    /// Number of unknowns `n`.
    fn unknowns(&self) -> usize;
    /// `R`, `∂R/∂x`, `∂R/∂Ω` and, when `jp` is given, `∂R/∂p`.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &mut self,
        x: &[f64],
        omega: f64,
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jw: &mut [f64],
        jp: Option<&mut [f64]>,
    ) -> Result<(), HbError>;
    /// `(∂/∂p ∂R/∂x)·v` into `out` when the family knows it exactly; `Ok(false)` asks the
    /// caller to difference `∂R/∂x` in `p`.
    fn jacobian_p_times(
        &mut self,
        _x: &[f64],
        _omega: f64,
        _p: f64,
        _v: &[f64],
        _out: &mut [f64],
    ) -> Result<bool, HbError> {
        Ok(false)
    }
    /// The step `h` for differences in `p`.
    fn p_step(&self) -> f64;
}

/// Builds the condensed problem at a value of the parameter.
pub type ProblemAt<'a> = dyn Fn(f64) -> Result<CondensedHb, HbError> + Sync + 'a;

/// The exact families: elements or loads ∝ `p`, around the problem at `p_r`.
pub struct ScaledFamily {
    problem: CondensedHb,
    p_ref: f64,
    elements: bool,
    h: f64,
    /// `(Ω, g(Ω), g'(Ω))` of the last Ω.
    linear: Option<(f64, Vec<f64>, Vec<f64>)>,
    zero: Vec<f64>,
    r0: Vec<f64>,
    j0: Mat<f64>,
}

impl ScaledFamily {
    /// The family of `kind` (elements or loads) around `problem` at `p_ref`.
    pub fn new(problem: CondensedHb, p_ref: f64, elements: bool, span: f64) -> Self {
        let n = problem.unknowns();
        Self {
            problem,
            p_ref,
            elements,
            h: 1e-5 * span.abs(),
            linear: None,
            zero: vec![0.0; n],
            r0: vec![0.0; n],
            j0: Mat::zeros(n, n),
        }
    }

    /// `g(Ω)` and `g'(Ω)`, cached for the last Ω.
    #[expect(
        clippy::float_cmp,
        reason = "a cache keyed by the exact Ω it was computed at"
    )]
    fn linear_at(&mut self, omega: f64) -> Result<(), HbError> {
        if self.linear.as_ref().is_some_and(|(w, _, _)| *w == omega) {
            return Ok(());
        }
        let n = self.zero.len();
        let mut dw = vec![0.0; n];
        self.problem.residual_and_jacobian(
            &self.zero,
            omega,
            &mut self.r0,
            &mut self.j0,
            &mut dw,
        )?;
        let g = self.r0.iter().map(|v| -v).collect();
        let dg = dw.iter().map(|v| -v).collect();
        self.linear = Some((omega, g, dg));
        Ok(())
    }
}

impl Family for ScaledFamily {
    fn unknowns(&self) -> usize {
        self.zero.len()
    }
    fn p_step(&self) -> f64 {
        self.h
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        omega: f64,
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jw: &mut [f64],
        jp: Option<&mut [f64]>,
    ) -> Result<(), HbError> {
        self.linear_at(omega)?;
        self.problem.residual_and_jacobian(x, omega, r, jx, jw)?;
        let (_, g, dg) = self.linear.as_ref().expect("just set");
        let s = p / self.p_ref;
        let n = r.len();
        let mut jp = jp;
        if self.elements {
            for i in 0..n {
                let phi = r[i] - x[i] + g[i];
                r[i] = x[i] - g[i] + s * phi;
                jw[i] = -dg[i] + s * (jw[i] + dg[i]);
                if let Some(jp) = jp.as_deref_mut() {
                    jp[i] = phi / self.p_ref;
                }
            }
            for j in 0..n {
                for i in 0..n {
                    jx[(i, j)] *= s;
                }
                jx[(j, j)] += 1.0 - s;
            }
        } else {
            for i in 0..n {
                r[i] += (1.0 - s) * g[i];
                jw[i] += (1.0 - s) * dg[i];
                if let Some(jp) = jp.as_deref_mut() {
                    jp[i] = -g[i] / self.p_ref;
                }
            }
        }
        Ok(())
    }
    fn jacobian_p_times(
        &mut self,
        x: &[f64],
        omega: f64,
        _p: f64,
        v: &[f64],
        out: &mut [f64],
    ) -> Result<bool, HbError> {
        if !self.elements {
            out.fill(0.0);
            return Ok(true);
        }
        let n = v.len();
        let mut jw = vec![0.0; n];
        self.problem
            .residual_and_jacobian(x, omega, &mut self.r0, &mut self.j0, &mut jw)?;
        for i in 0..n {
            let mut acc = -v[i];
            for j in 0..n {
                acc += self.j0[(i, j)] * v[j];
            }
            out[i] = acc / self.p_ref;
        }
        Ok(true)
    }
}

/// The families that rebuild the condensed problem at each value (damping and rebuild), with
/// `∂R/∂p` by central differences.
pub struct RebuildFamily<'a> {
    build: &'a ProblemAt<'a>,
    n: usize,
    h: f64,
    /// The problems at the last few values, most recent last.
    cache: Vec<(f64, CondensedHb)>,
    r2: Vec<f64>,
}

impl<'a> RebuildFamily<'a> {
    /// The family over `build`, differencing with `h = 1e-5·span`, seeded with one problem.
    pub fn new(build: &'a ProblemAt<'a>, span: f64, at: (f64, CondensedHb)) -> Self {
        let n = at.1.unknowns();
        Self {
            build,
            n,
            h: 1e-5 * span.abs(),
            cache: vec![at],
            r2: vec![0.0; n],
        }
    }

    #[expect(
        clippy::float_cmp,
        reason = "a cache keyed by the exact parameter value it was built at"
    )]
    fn at(&mut self, p: f64) -> Result<&mut CondensedHb, HbError> {
        match self.cache.iter().position(|(q, _)| *q == p) {
            Some(i) => {
                let e = self.cache.remove(i);
                self.cache.push(e);
            }
            None => {
                let c = (self.build)(p)?;
                if self.cache.len() >= 6 {
                    self.cache.remove(0);
                }
                self.cache.push((p, c));
            }
        }
        Ok(&mut self.cache.last_mut().expect("just pushed").1)
    }
}

impl Family for RebuildFamily<'_> {
    fn unknowns(&self) -> usize {
        self.n
    }
    fn p_step(&self) -> f64 {
        self.h
    }
    fn evaluate(
        &mut self,
        x: &[f64],
        omega: f64,
        p: f64,
        r: &mut [f64],
        jx: &mut Mat<f64>,
        jw: &mut [f64],
        jp: Option<&mut [f64]>,
    ) -> Result<(), HbError> {
        self.at(p)?.residual_and_jacobian(x, omega, r, jx, jw)?;
        let Some(jp) = jp else { return Ok(()) };
        let h = self.h;
        let mut plus = vec![0.0; self.n];
        self.at(p + h)?.residual(x, omega, &mut plus)?;
        let mut r2 = std::mem::take(&mut self.r2);
        let minus = match self.at(p - h) {
            Ok(m) => Some(m.residual(x, omega, &mut r2)),
            Err(_) => None,
        };
        self.r2 = r2;
        let minus = minus.transpose()?;
        for i in 0..self.n {
            jp[i] = match minus {
                Some(()) => (plus[i] - self.r2[i]) / (2.0 * h),
                None => (plus[i] - r[i]) / h,
            };
        }
        Ok(())
    }
}

/// Which family is exact for a key, from the jobs at `p_ref` and at `p_other`: the exact
/// scalings of [`crate::jobs::parameter::detect_lens`], then a damping that is the only change and
/// scales every modal damping coefficient, then the rebuild.
pub fn detect(
    at_ref: &FrcJob,
    at_other: &FrcJob,
    modes_ref: &ModalBasis,
    p_ref: f64,
    p_other: f64,
) -> FamilyKind {
    match detect_lens(at_ref, at_other, p_ref, p_other) {
        LensKind::Elements => return FamilyKind::Elements,
        LensKind::Loads => return FamilyKind::Loads,
        LensKind::Rebuild => {}
    }
    let (a, b) = (&at_ref.model, &at_other.model);
    let same = |x: String, y: String| x == y;
    let unchanged = p_ref != 0.0
        && same(format!("{:?}", a.elements), format!("{:?}", b.elements))
        && same(format!("{:?}", a.loads), format!("{:?}", b.loads))
        && a.outputs == b.outputs
        && at_ref.hb == at_other.hb
        && a.system.mass() == b.system.mass()
        && a.system.stiffness() == b.system.stiffness();
    if !unchanged || !modes_ref.is_proportional() || modes_ref.damping_full.is_some() {
        return FamilyKind::Rebuild;
    }
    let Ok(modes_other) = ModalBasis::new(&b.system, at_other.hb.modes) else {
        return FamilyKind::Rebuild;
    };
    let s = p_other / p_ref;
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1e-300);
    let scaled = modes_other.is_proportional()
        && modes_other.damping_full.is_none()
        && modes_other.omega.len() == modes_ref.omega.len()
        && modes_other
            .omega
            .iter()
            .zip(&modes_ref.omega)
            .all(|(x, y)| close(*x, *y))
        && modes_other
            .modal_damping
            .iter()
            .zip(&modes_ref.modal_damping)
            .all(|(x, y)| close(*x, s * y));
    if scaled {
        FamilyKind::Damping
    } else {
        FamilyKind::Rebuild
    }
}

/// The model and modes of the family at `p`, for the exact and damping families (from the
/// reference model at `p_ref` and its modes, without an eigensolve): `None` for the rebuild.
pub fn scaled_model(
    kind: FamilyKind,
    model: &Model,
    modes: &ModalBasis,
    p_ref: f64,
    p: f64,
) -> Option<(Model, ModalBasis)> {
    let s = p / p_ref;
    match kind {
        FamilyKind::Elements => Some((scaled_elements(model, s), modes.clone())),
        FamilyKind::Loads => Some((scaled_loads(model, s), modes.clone())),
        FamilyKind::Damping => {
            let mut m = modes.clone();
            m.modal_damping.iter_mut().for_each(|c| *c *= s);
            Some((model.clone(), m))
        }
        FamilyKind::Rebuild => None,
    }
}

/// The condensed problem of the family at `p` from the reference (see [`scaled_model`]).
pub fn scaled_problem(
    key: &str,
    kind: FamilyKind,
    model: &Model,
    modes: &ModalBasis,
    hb: &HbSettings,
    p_ref: f64,
    p: f64,
) -> Option<Result<CondensedHb, HbError>> {
    let (m, md) = scaled_model(kind, model, modes, p_ref, p)?;
    Some(
        condensed_from_modes(&m, &md, hb).map_err(|e| HbError::Rebuild {
            key: key.to_string(),
            value: p,
            cause: RebuildCause::new(RebuildError::from(e)),
        }),
    )
}
