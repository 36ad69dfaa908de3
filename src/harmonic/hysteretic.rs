//! The AFT of a hysteretic law, the Jenkins element (elastic dry friction): a spring `k_t` in
//! series with a Coulomb slider of limit `μN`, marched over the samples of the period.
//!
//! With the element coordinate sampled at `q_i = q(τ_i)`, `τ_i = 2πi/N`, the force is marched
//! by the return map of the slider: the trial `f̃_i = f_{i−1} + k_t (q_i − q_{i−1})` is kept
//! while `|f̃_i| < μN` (stick) and clamped to `μN sign f̃_i` otherwise (slip). The march
//! starts from an unstressed slider at `q = 0` (`f = k_t q_0` at the first sample, clamped)
//! and runs over two periods; the second is the periodic force.
//!
//! # Why two periods are enough
//! Let `Δq = max q − min q` over the period. If `k_t Δq ≥ 2μN`, the stretch from the
//! instant of `min q` to that of `max q` (or the reverse), which lies wholly inside the first
//! period and the start of the second, raises (lowers) the trial force by `k_t Δq ≥ 2μN`, so
//! the slider slips at `+μN` (`−μN`) there whatever the force was before: from that instant
//! on the force no longer depends on the start, and since `q` is periodic the second period
//! repeats exactly. If `k_t Δq < 2μN`, the slider may stick throughout the second period;
//! its force is then `f_a + k_t (q − q_a)` from the last slip `a` (or from the start), which
//! repeats after any period, so the second period is periodic too. Its offset is then not
//! unique (any offset inside the limits is a periodic solution of a stuck element): the
//! march picks the one reached from the unstressed start, as NLvib does.
//!
//! # Jacobian
//! On the second period each sample's force is `f_i = f_a + k_t (q_i − q_a)` with `a` the last
//! slip before `i` (`f_a = ±μN`, fixed), or `f_i = k_t q_i` when no slip has happened since
//! the start, or `f_i = ±μN` when `i` slips. So `∂f_i/∂Q_b = k_t (ψ_b(τ_i) − ψ_b(τ_a))`,
//! `k_t ψ_b(τ_i)` or 0, with `ψ_b` the basis function of coefficient `b`, and
//! `∂F/∂Q = proj(∂f/∂Q)`: the exact derivative of the marched map wherever no sample sits
//! on a stick–slip switch. The law does not depend on the rate, so `∂F/∂Ω = 0`.

use super::aft::{coefficient_count, harmonic_of, AftPlan};
use crate::model::nonlinear::NonlinearKind;

/// Where the force of one sample of the second period comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Anchor {
    /// No slip since the start: `f = k_t q`.
    Start,
    /// Stuck since the slip at sample `a`: `f = f_a + k_t (q − q_a)`.
    Stuck(usize),
    /// Slipping at this sample: `f = ±μN`.
    Slip,
}

/// The marched force samples of a Jenkins element over the second of two periods: returns
/// the force `f[i]` (N) at `τ_i` for the displacement samples `q[i]` (m), and where each comes
/// from. `stiffness` is k_t (N/m), `limit` is μN (N).
fn march(q: &[f64], stiffness: f64, limit: f64, f: &mut [f64], anchors: &mut [Anchor]) {
    let n = q.len();
    let mut force = 0.0;
    let mut q_prev = 0.0;
    let mut anchor = Anchor::Start;
    for j in 0..2 * n {
        let i = j % n;
        let trial = force + stiffness * (q[i] - q_prev);
        let here;
        if trial.abs() >= limit {
            force = limit.copysign(trial);
            here = Anchor::Slip;
            anchor = Anchor::Stuck(i);
        } else {
            force = trial;
            here = anchor;
        }
        q_prev = q[i];
        if j >= n {
            f[i] = force;
            anchors[i] = here;
        }
    }
}

/// `ψ_b(τ)`: 1, `cos kτ` or `sin kτ` for coefficient `b`.
fn basis(b: usize, tau: f64) -> f64 {
    if b == 0 {
        return 1.0;
    }
    let (s, c) = (harmonic_of(b) as f64 * tau).sin_cos();
    if b % 2 == 1 {
        c
    } else {
        s
    }
}

/// Force coefficients, `∂F/∂Q` and `∂F/∂Ω` of a law with an internal state
/// ([`NonlinearKind::is_hysteretic`]), at the coefficients `q` (m) and frequency `omega`
/// (rad/s): the Jenkins element marched here, the damper with series rubber solved by
/// [`super::maxwell`].
///
/// # Panics
/// If `kind` has no internal state.
pub fn state_forces(
    plan: &mut AftPlan,
    kind: &NonlinearKind,
    q: &[f64],
    omega: f64,
    f_out: &mut [f64],
    jacobian: Option<&mut [f64]>,
    d_omega: Option<&mut [f64]>,
) {
    match *kind {
        NonlinearKind::ElasticFriction {
            stiffness,
            limit_force,
        } => {
            jenkins_forces(plan, stiffness, limit_force, q, f_out, jacobian);
            // Rate-independent.
            if let Some(dw) = d_omega {
                dw.fill(0.0);
            }
        }
        NonlinearKind::SeriesHydraulicDamper {
            damping_low,
            damping_high,
            knee_velocity,
            series_stiffness,
        } => super::maxwell::SeriesDamper {
            damping_low,
            damping_high,
            knee_velocity,
            series_stiffness,
        }
        .forces(plan, q, omega, f_out, jacobian, d_omega),
        _ => panic!("state_forces called for the memoryless law {}", kind.name()),
    }
}

/// Force coefficients `F(Q)` (N) of a Jenkins element of stiffness `stiffness` (k_t, N/m) and
/// limit `limit` (μN, N) for the coefficients `q` (m) of its coordinate, marched on the plan's
/// samples, and, if asked, the Jacobian `∂F/∂Q` (row-major `(2H+1)²`, N/m).
pub fn jenkins_forces(
    plan: &mut AftPlan,
    stiffness: f64,
    limit: f64,
    q: &[f64],
    f_out: &mut [f64],
    jacobian: Option<&mut [f64]>,
) {
    let n = plan.samples();
    let nc = coefficient_count(plan.harmonics());
    let mut qs = vec![0.0; n];
    plan.to_time(q, &mut qs);
    let mut fs = vec![0.0; n];
    let mut anchors = vec![Anchor::Start; n];
    march(&qs, stiffness, limit, &mut fs, &mut anchors);
    plan.to_coefficients(&fs, f_out);
    if let Some(jac) = jacobian {
        let tau = |i: usize| 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        let mut g = vec![0.0; n];
        let mut col = vec![0.0; nc];
        for b in 0..nc {
            for (i, gi) in g.iter_mut().enumerate() {
                *gi = match anchors[i] {
                    Anchor::Start => stiffness * basis(b, tau(i)),
                    Anchor::Stuck(a) => stiffness * (basis(b, tau(i)) - basis(b, tau(a))),
                    Anchor::Slip => 0.0,
                };
            }
            plan.to_coefficients(&g, &mut col);
            for (a, &v) in col.iter().enumerate() {
                jac[a * nc + b] = v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harmonic::aft::evaluate_at;
    use std::f64::consts::PI;

    /// Energy dissipated over one period, `∮ f dq`, from the marched samples of a harmonic
    /// displacement `a cos τ`, by the trapezoidal rule on the closed loop.
    fn loop_energy(a: f64, k: f64, mu_n: f64, n: usize) -> f64 {
        let q: Vec<f64> = (0..n)
            .map(|i| a * (2.0 * PI * i as f64 / n as f64).cos())
            .collect();
        let mut f = vec![0.0; n];
        let mut an = vec![Anchor::Start; n];
        march(&q, k, mu_n, &mut f, &mut an);
        (0..n)
            .map(|i| {
                let j = (i + 1) % n;
                0.5 * (f[i] + f[j]) * (q[j] - q[i])
            })
            .sum::<f64>()
            .abs()
    }

    /// The closed-form loop of a Jenkins element under `q = a cos τ`: the force runs
    /// `±μN` on the slips and rises by `k_t` on the sticks, a parallelogram of height `2μN` and
    /// width `2(a − μN/k_t)`, so `∮ f dq = 4μN(a − μN/k_t)` for `a > μN/k_t`, and zero below
    /// (pure stick). The trapezoidal loop integral on N samples errs by O(N⁻²) at the corners.
    #[test]
    fn dissipated_energy_is_the_closed_form_loop() {
        let (k, mu_n) = (20.0, 1.0);
        for &a in &[0.06, 0.1, 0.3, 2.0] {
            let exact = 4.0 * mu_n * (a - mu_n / k);
            let e = loop_energy(a, k, mu_n, 4096);
            assert!(
                (e - exact).abs() < 1e-4 * exact,
                "a = {a}: {e} vs {exact} (rel {:e})",
                (e - exact).abs() / exact
            );
        }
        // Below the slip amplitude μN/k_t = 0.05 the loop closes on a line.
        let e = loop_energy(0.049, k, mu_n, 4096);
        assert!(e < 1e-12, "stuck element dissipates {e}");
    }

    /// The first harmonic of the marched force against the closed-form describing function of
    /// a Jenkins element (Caughey's bilinear hysteresis): with `a_c = μN/k_t`, `β` from
    /// `cos β = 1 − 2a_c/a`, the in-phase part is `F_c = (k_t a/π)(β − sin 2β / 2)` and the
    /// quadrature part `F_s = −(k_t a/π) sin²β = −(4μN/π)(1 − a_c/a)` (T. K. Caughey,
    /// "Sinusoidal excitation of a system with bilinear hysteresis", J. Appl. Mech. 27, 1960).
    #[test]
    fn first_harmonic_is_the_describing_function() {
        let (k, mu_n, a) = (20.0, 1.0, 0.3);
        let h = 3;
        let mut plan = AftPlan::new(h, 4096).unwrap();
        let mut q = vec![0.0; coefficient_count(h)];
        q[1] = a;
        let mut f = vec![0.0; q.len()];
        jenkins_forces(&mut plan, k, mu_n, &q, &mut f, None);
        let ac = mu_n / k;
        let beta = (1.0 - 2.0 * ac / a).acos();
        let fc = k * a / PI * (beta - (2.0 * beta).sin() / 2.0);
        let fs = -4.0 * mu_n / PI * (1.0 - ac / a);
        // The energy per cycle is −π a F_s: the sign of F_s follows the slip direction.
        assert!((f[1] - fc).abs() < 1e-3 * fc, "F_c {} vs {fc}", f[1]);
        assert!(
            (f[2].abs() - fs.abs()).abs() < 1e-3 * fs.abs(),
            "F_s {} vs {fs}",
            f[2]
        );
        assert!((PI * a * f[2].abs() - 4.0 * mu_n * (a - ac)).abs() < 1e-3);
    }

    /// The analytic Jacobian of the marched AFT against central differences of the marched
    /// AFT itself, on a multi-harmonic orbit with stick and slip, with an even and an odd
    /// sample count. A step of 1e-7 moves no stick–slip switch between samples at these
    /// coefficients (checked: the largest difference is round-off, not a jump).
    #[test]
    fn jacobian_matches_finite_differences_of_the_march() {
        let (k, mu_n) = (20.0, 1.0);
        for &(h, n) in &[(3usize, 256usize), (5, 301)] {
            let nc = coefficient_count(h);
            let mut plan = AftPlan::new(h, n).unwrap();
            let q: Vec<f64> = (0..nc)
                .map(|j| {
                    if j == 1 {
                        0.25
                    } else {
                        0.03 * ((j * 5 + 1) % 7) as f64 - 0.08
                    }
                })
                .collect();
            let mut f = vec![f64::NAN; nc];
            let mut jac = vec![f64::NAN; nc * nc];
            jenkins_forces(&mut plan, k, mu_n, &q, &mut f, Some(&mut jac));
            let step = 1e-7;
            for b in 0..nc {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[b] += step;
                qm[b] -= step;
                let (mut fp, mut fm) = (vec![0.0; nc], vec![0.0; nc]);
                jenkins_forces(&mut plan, k, mu_n, &qp, &mut fp, None);
                jenkins_forces(&mut plan, k, mu_n, &qm, &mut fm, None);
                for a in 0..nc {
                    let fd = (fp[a] - fm[a]) / (2.0 * step);
                    assert!(
                        (fd - jac[a * nc + b]).abs() < 1e-6 * k,
                        "H={h} N={n} ∂F{a}/∂Q{b}: {} vs {fd}",
                        jac[a * nc + b]
                    );
                }
            }
        }
    }

    /// The second period is periodic: marching a third period gives the same forces.
    #[test]
    fn two_periods_reach_the_periodic_force() {
        let (k, mu_n, n) = (20.0, 1.0, 512);
        // A mean offset and a second harmonic, so the slips are not symmetric.
        let qc = [0.4, 0.3, 0.1, 0.05, -0.02];
        let q: Vec<f64> = (0..n)
            .map(|i| evaluate_at(&qc, 2.0 * PI * i as f64 / n as f64))
            .collect();
        let mut f2 = vec![0.0; n];
        let mut an = vec![Anchor::Start; n];
        march(&q, k, mu_n, &mut f2, &mut an);
        // Third period by hand from the end of the second.
        let mut force = f2[n - 1];
        let mut q_prev = q[n - 1];
        for i in 0..n {
            let trial = force + k * (q[i] - q_prev);
            force = if trial.abs() >= mu_n {
                mu_n.copysign(trial)
            } else {
                trial
            };
            q_prev = q[i];
            assert!(
                (force - f2[i]).abs() < 1e-12,
                "sample {i}: {force} vs {}",
                f2[i]
            );
        }
    }
}
