//! The AFT of a hydraulic damper in series with a rubber stiffness (a Maxwell-type element
//! with an internal state): the periodic internal force solved on the samples of the period.
//!
//! The damper's blow-off law `f = g(ḋ)` (damping c₁ up to the knee velocity v_k, c₂ above)
//! acts on its stroke `d`, and the rubber `k_s` carries the same force, `f = k_s (q − d)`. With
//! `h = g⁻¹` (`ḋ = f/c₁` for `|f| ≤ c₁v_k`, `sign f·(v_k + (|f| − c₁v_k)/c₂)` above; c₂ > 0) the
//! internal state obeys `ḟ = k_s (q̇ − h(f))`, in phase `τ = Ωt`:
//! `df/dτ = k_s (dq/dτ − h(f)/Ω)`.
//!
//! # How it is solved
//! The trapezoidal rule on the AFT grid, closed on itself over the period,
//! `G_i = f_{i+1} − f_i − k_s (q_{i+1} − q_i) + a (h(f_i) + h(f_{i+1})) = 0`, `a = k_s Δτ/(2Ω)`,
//! `i = 0..N` with `f_N = f_0`, is N equations for the N force samples. Each step is solved
//! in closed form (its left side `f + a h(f)` is increasing and piecewise linear), and the
//! periodic start `f_0` by Newton on `f_N(f_0) = f_0`, whose derivative is the product of the
//! steps' `(1 − a h'_i)/(1 + a h'_{i+1})` (each below 1 in modulus: the map contracts, and
//! Newton on a piecewise-linear map ends once the pattern of pieces settles). The error of the
//! trapezoidal rule is O(N⁻²), of the order of the AFT's own for a kinked law.
//!
//! # Jacobian
//! Differentiating `G = 0`: `α_i δf_{i+1} − β_i δf_i = k_s (δq_{i+1} − δq_i)` with
//! `α_i = 1 + a h'(f_{i+1})`, `β_i = 1 − a h'(f_i)`, a cyclic bidiagonal system solved by one
//! march and the periodic closure; with `δq` the samples of each basis function it gives the
//! columns of `∂F/∂Q` after projection, and with the right side `(a/Ω)(h_i + h_{i+1})` it gives
//! `∂F/∂Ω`. It is the exact derivative of the discrete map away from the knee.

use super::aft::{coefficient_count, harmonic_of, AftPlan};

/// The damper's inverse law `h(f)` (m/s) and its slope `h'(f)` (m/(N·s)).
fn inverse_law(f: f64, c1: f64, c2: f64, vk: f64) -> (f64, f64) {
    let knee = c1 * vk;
    if f.abs() <= knee {
        (f / c1, 1.0 / c1)
    } else {
        ((vk + (f.abs() - knee) / c2).copysign(f), 1.0 / c2)
    }
}

/// Solves `x + a h(x) = r` for `x` (h increasing, piecewise linear).
fn step(r: f64, a: f64, c1: f64, c2: f64, vk: f64) -> f64 {
    let inner = r / (1.0 + a / c1);
    if inner.abs() <= c1 * vk {
        return inner;
    }
    let mag = (r.abs() - a * vk * (1.0 - c1 / c2)) / (1.0 + a / c2);
    mag.copysign(r)
}

/// The damper in series with its rubber: c₁, c₂ (N·s/m), v_k (m/s), k_s (N/m).
#[derive(Debug, Clone, Copy)]
pub struct SeriesDamper {
    /// Damping below the knee c₁ (N·s/m, > 0).
    pub damping_low: f64,
    /// Damping above the knee c₂ (N·s/m, > 0).
    pub damping_high: f64,
    /// Knee velocity v_k (m/s, > 0).
    pub knee_velocity: f64,
    /// Series stiffness k_s (N/m, > 0).
    pub series_stiffness: f64,
}

impl SeriesDamper {
    /// The periodic force samples `f[i]` for the displacement samples `q[i]` at frequency
    /// `omega` (rad/s), and the slopes `h'(f_i)`.
    fn periodic(&self, q: &[f64], omega: f64, f: &mut [f64], slope: &mut [f64]) {
        let (c1, c2, vk, ks) = (
            self.damping_low,
            self.damping_high,
            self.knee_velocity,
            self.series_stiffness,
        );
        let n = q.len();
        let a = ks * std::f64::consts::PI / (n as f64 * omega);
        let scale = ks * q.iter().fold(0.0f64, |m, v| m.max(v.abs())) + c1 * vk;
        let mut f0 = 0.0;
        for _ in 0..60 {
            let mut fi = f0;
            let mut deriv = 1.0;
            for i in 0..n {
                let j = (i + 1) % n;
                let (hi, si) = inverse_law(fi, c1, c2, vk);
                let next = step(fi + ks * (q[j] - q[i]) - a * hi, a, c1, c2, vk);
                let (_, sj) = inverse_law(next, c1, c2, vk);
                deriv *= (1.0 - a * si) / (1.0 + a * sj);
                fi = next;
            }
            let gap = fi - f0;
            if gap.abs() <= 1e-15 * scale {
                break;
            }
            f0 -= gap / (deriv - 1.0);
        }
        let mut fi = f0;
        for i in 0..n {
            f[i] = fi;
            let (hi, si) = inverse_law(fi, c1, c2, vk);
            slope[i] = si;
            let j = (i + 1) % n;
            fi = step(fi + ks * (q[j] - q[i]) - a * hi, a, c1, c2, vk);
        }
    }

    /// Force coefficients `F(Q, Ω)` (N) for the coefficients `q` (m) of the element
    /// coordinate, and, if asked, `∂F/∂Q` (row-major `(2H+1)²`, N/m) and `∂F/∂Ω` (N·s).
    pub fn forces(
        &self,
        plan: &mut AftPlan,
        q: &[f64],
        omega: f64,
        f_out: &mut [f64],
        jacobian: Option<&mut [f64]>,
        d_omega: Option<&mut [f64]>,
    ) {
        let n = plan.samples();
        let nc = coefficient_count(plan.harmonics());
        let mut qs = vec![0.0; n];
        plan.to_time(q, &mut qs);
        let mut fs = vec![0.0; n];
        let mut slope = vec![0.0; n];
        self.periodic(&qs, omega, &mut fs, &mut slope);
        plan.to_coefficients(&fs, f_out);
        if jacobian.is_none() && d_omega.is_none() {
            return;
        }
        let ks = self.series_stiffness;
        let a = ks * std::f64::consts::PI / (n as f64 * omega);
        let alpha: Vec<f64> = (0..n).map(|i| 1.0 + a * slope[(i + 1) % n]).collect();
        let beta: Vec<f64> = (0..n).map(|i| 1.0 - a * slope[i]).collect();
        // δf of the cyclic system α_i δf_{i+1} − β_i δf_i = r_i, into `out`.
        let solve = |r: &[f64], out: &mut [f64]| {
            let (mut s, mut p) = (0.0, 1.0);
            for i in 0..n {
                s = (beta[i] * s + r[i]) / alpha[i];
                p *= beta[i] / alpha[i];
            }
            let mut d = s / (1.0 - p);
            // d is δf_0 = δf_N; march again to fill the samples.
            for i in 0..n {
                out[i] = d;
                d = (beta[i] * d + r[i]) / alpha[i];
            }
        };
        let mut r = vec![0.0; n];
        let mut df = vec![0.0; n];
        let mut col = vec![0.0; nc];
        if let Some(jac) = jacobian {
            let tau = |i: usize| 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let psi = |b: usize, t: f64| {
                if b == 0 {
                    1.0
                } else {
                    let (s, c) = (harmonic_of(b) as f64 * t).sin_cos();
                    if b % 2 == 1 {
                        c
                    } else {
                        s
                    }
                }
            };
            for b in 0..nc {
                for (i, ri) in r.iter_mut().enumerate() {
                    *ri = ks * (psi(b, tau((i + 1) % n)) - psi(b, tau(i)));
                }
                solve(&r, &mut df);
                plan.to_coefficients(&df, &mut col);
                for (row, &v) in col.iter().enumerate() {
                    jac[row * nc + b] = v;
                }
            }
        }
        if let Some(dw) = d_omega {
            let (c1, c2, vk) = (self.damping_low, self.damping_high, self.knee_velocity);
            for (i, ri) in r.iter_mut().enumerate() {
                let hi = inverse_law(fs[i], c1, c2, vk).0;
                let hj = inverse_law(fs[(i + 1) % n], c1, c2, vk).0;
                *ri = a / omega * (hi + hj);
            }
            solve(&r, &mut df);
            plan.to_coefficients(&df, dw);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn damper() -> SeriesDamper {
        SeriesDamper {
            damping_low: 3.0,
            damping_high: 0.6,
            knee_velocity: 0.15,
            series_stiffness: 8.0,
        }
    }

    fn orbit(nc: usize) -> Vec<f64> {
        (0..nc)
            .map(|j| {
                if j == 1 {
                    0.3
                } else {
                    0.04 * ((j * 3 + 2) % 5) as f64 - 0.07
                }
            })
            .collect()
    }

    /// ∂F/∂Q and ∂F/∂Ω against central differences of the solved AFT, with the valve
    /// opening over part of the period.
    #[test]
    fn jacobian_matches_finite_differences() {
        let d = damper();
        for &(h, n, omega) in &[(3usize, 256usize, 1.3), (4, 301, 0.7)] {
            let nc = coefficient_count(h);
            let mut plan = AftPlan::new(h, n).unwrap();
            let q = orbit(nc);
            let mut f = vec![f64::NAN; nc];
            let mut jac = vec![f64::NAN; nc * nc];
            let mut dw = vec![f64::NAN; nc];
            d.forces(&mut plan, &q, omega, &mut f, Some(&mut jac), Some(&mut dw));
            let step = 1e-6;
            let eval = |plan: &mut AftPlan, q: &[f64], w: f64| {
                let mut out = vec![0.0; nc];
                d.forces(plan, q, w, &mut out, None, None);
                out
            };
            for b in 0..=nc {
                let (fp, fm) = if b < nc {
                    let (mut qp, mut qm) = (q.clone(), q.clone());
                    qp[b] += step;
                    qm[b] -= step;
                    (eval(&mut plan, &qp, omega), eval(&mut plan, &qm, omega))
                } else {
                    (
                        eval(&mut plan, &q, omega + step),
                        eval(&mut plan, &q, omega - step),
                    )
                };
                for a in 0..nc {
                    let fd = (fp[a] - fm[a]) / (2.0 * step);
                    let an = if b < nc { jac[a * nc + b] } else { dw[a] };
                    assert!(
                        (fd - an).abs() < 1e-6 * (1.0 + an.abs()),
                        "H={h} N={n} column {b} row {a}: {an} vs {fd}"
                    );
                }
            }
            // The valve opens: some samples above the knee force c₁v_k = 0.45.
            let mut qs = vec![0.0; n];
            plan.to_time(&q, &mut qs);
            let (mut fs, mut sl) = (vec![0.0; n], vec![0.0; n]);
            d.periodic(&qs, omega, &mut fs, &mut sl);
            assert!(fs.iter().any(|v| v.abs() > 0.45) && fs.iter().any(|v| v.abs() < 0.45));
        }
    }

    /// A stiff rubber leaves the damper alone: with k_s → ∞ the force tends to the blow-off
    /// law of the damper's own velocity, `g(q̇)`. At k_s = 1e6 the rubber's compliance shifts
    /// the force by O(ġ/k_s) ≈ 1e-6 of it, far below the 1e-3 checked.
    #[test]
    fn stiff_rubber_gives_the_blow_off_law() {
        let h = 3;
        let nc = coefficient_count(h);
        let n = 2048;
        let mut plan = AftPlan::new(h, n).unwrap();
        let q = orbit(nc);
        let omega = 1.1;
        let mut stiff = damper();
        stiff.series_stiffness = 1e6;
        let mut f = vec![0.0; nc];
        stiff.forces(&mut plan, &q, omega, &mut f, None, None);
        let e = crate::model::nonlinear::NonlinearElement {
            name: "d".into(),
            kind: crate::model::nonlinear::NonlinearKind::HydraulicDamper {
                damping_low: 3.0,
                damping_high: 0.6,
                knee_velocity: 0.15,
            },
            weights: crate::structure::system::SparseVector::unit(1, 0),
        };
        let mut g = vec![0.0; nc];
        plan.element_forces(&e, &q, omega, &mut g, None, None);
        let scale = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..nc {
            assert!(
                (f[j] - g[j]).abs() < 1e-3 * scale,
                "{j}: {} vs {}",
                f[j],
                g[j]
            );
        }
    }
}
