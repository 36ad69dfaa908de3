//! The friction and damper laws (`tanh_dry_friction`, `unilateral_spring`,
//! `hydraulic_damper`) on a single oscillator: the harmonic-balance curve against direct time
//! integration of the full model (`verify`: HHT-α, run to steady state) at points below, on
//! and above resonance, and their configuration keys' range checks.

mod common;

use common::duffing;
use railvib::continuation::{trace, ContinuationSettings, Silent};
use railvib::harmonic::hb::{build_condensed, HbSettings};
use railvib::jobs::verify::verify_at;
use railvib::model::nonlinear::{NonlinearKind, StopSide};
use railvib::model::Model;
use railvib::reference::timedomain::TimeSettings;

/// `q̈ + 0.05 q̇ + q + f(q, q̇) = 0.18 cos Ωt` (the Duffing structure of
/// tests/data/nlvib-duffing with its cubic spring replaced by `kind`).
fn oscillator(kind: NonlinearKind) -> Model {
    let mut m = duffing(0.0);
    m.elements[0].kind = kind;
    m.elements[0].name = "law".into();
    m
}

/// Traces Ω = 0.4–1.8 with H harmonics, then verifies every stable solution at 0.5 (below
/// resonance), at the peak of the traced curve and at 1.6 (above), and returns, per point,
/// (Ω, relative first-harmonic error of HB against the time integration).
fn verify_curve(kind: NonlinearKind, h: usize) -> Vec<(f64, f64)> {
    let model = oscillator(kind);
    let hb = HbSettings::new(h);
    let (mut p, modes) = build_condensed(&model, &hb).unwrap();
    let b = trace(&mut p, &ContinuationSettings::new(0.4, 1.8), &mut Silent).unwrap();
    let peak = b
        .points
        .iter()
        .max_by(|a, c| {
            let n = |x: &[f64]| x[1].hypot(x[2]);
            n(&a.unknowns).total_cmp(&n(&c.unknowns))
        })
        .unwrap()
        .omega;
    let mut out = Vec::new();
    for omega in [0.5, peak, 1.6] {
        let res = verify_at(
            &model,
            &hb,
            &mut p,
            &modes,
            std::slice::from_ref(&b),
            omega,
            &TimeSettings::default(),
            false,
            true,
        )
        .unwrap();
        assert!(
            !res.is_empty(),
            "no stable solution verified at Ω = {omega}"
        );
        for v in res {
            assert!(
                v.converged,
                "time integration did not settle at Ω = {omega}"
            );
            out.push((omega, v.first_harmonic_error));
        }
    }
    out
}

/// The bound on the HB–time-integration difference of the first harmonic: the harmonic
/// truncation of a law with a kink or a steep slope (its harmonics fall as k⁻² or faster, so
/// with H = 9 the neglected ones carry well under 1 % of the first, and they feed back on it at
/// second order) plus the time integration's own tolerance (1e-6 per period, far below).
const FIRST_HARMONIC_TOLERANCE: f64 = 5e-3;

fn check(kind: NonlinearKind) {
    let name = kind.name();
    for (omega, e) in verify_curve(kind, 9) {
        eprintln!("{name}: Ω = {omega:.4}: first-harmonic error {e:.2e}");
        assert!(
            e < FIRST_HARMONIC_TOLERANCE,
            "{name} at Ω = {omega}: HB and time integration differ by {e:e}"
        );
    }
}

/// μN = 0.05, below the force amplitude 0.18, so the mass slides; ε = 0.01: nearly stuck
/// off resonance (the law acts as a stiff damper μN/ε = 5 while |q̇| < ε), sliding with a
/// nearly rectangular force on resonance.
#[test]
fn tanh_friction_matches_time_integration() {
    check(NonlinearKind::TanhFriction {
        limit_force: 0.05,
        epsilon: 0.01,
    });
}

/// k = 2 beyond q = 0.1 on the positive side: in contact over part of each period at every
/// point (the linear amplitude is 0.24 at Ω = 0.5), hardening the peak.
#[test]
fn unilateral_spring_matches_time_integration() {
    check(NonlinearKind::UnilateralSpring {
        stiffness: 2.0,
        gap: 0.1,
        side: StopSide::Positive,
    });
}

/// c₁ = 0.3 below |q̇| = 0.2, c₂ = 0.05 above: the valve opens over part of the period near
/// resonance only.
#[test]
fn hydraulic_damper_matches_time_integration() {
    check(NonlinearKind::HydraulicDamper {
        damping_low: 0.3,
        damping_high: 0.05,
        knee_velocity: 0.2,
    });
}

/// A slow, independent time integration of `m q̈ + c q̇ + k q + f_J = P cos Ωt` with a Jenkins
/// element `f_J` (stiffness `kt`, limit `mu_n`): velocity Verlet with the damping taken
/// implicitly, and the slider's return map `f ← clamp(f + k_t Δq, ±μN)` after each step, from
/// rest with an unstressed slider. It shares nothing with the harmonic balance (no Fourier
/// series, no marching over a grid of the period). Returns the first-harmonic amplitude of
/// `q` over the last of `periods` periods, at `steps` steps per period.
fn jenkins_oscillator_a1(
    (m, c, k): (f64, f64, f64),
    (kt, mu_n): (f64, f64),
    p: f64,
    omega: f64,
    periods: usize,
    steps: usize,
) -> f64 {
    let dt = 2.0 * std::f64::consts::PI / omega / steps as f64;
    let (mut x, mut v, mut f) = (0.0f64, 0.0f64, 0.0f64);
    let mut a = p / m;
    let (mut cs, mut sn) = (0.0, 0.0);
    for n in 0..periods * steps {
        let t1 = (n + 1) as f64 * dt;
        let vh = v + 0.5 * dt * a;
        let x1 = x + dt * vh;
        let trial = f + kt * (x1 - x);
        f = if trial.abs() >= mu_n {
            mu_n.copysign(trial)
        } else {
            trial
        };
        let load = p * (omega * t1).cos() - k * x1 - f;
        v = (vh + 0.5 * dt / m * load) / (1.0 + 0.5 * dt * c / m);
        a = (load - c * v) / m;
        x = x1;
        if n >= (periods - 1) * steps {
            let tau = omega * t1;
            cs += x * tau.cos();
            sn += x * tau.sin();
        }
    }
    2.0 / steps as f64 * cs.hypot(sn)
}

/// The Jenkins oscillator `q̈ + 0.05 q̇ + q + f_J = 0.18 cos Ωt`, k_t = 2, μN = 0.1 (slip at
/// |Δq| > μN/k_t = 0.05 from the last reversal): the harmonic balance (H = 9, 512 marched
/// samples) against the slow integration above at Ω = 0.5 (below the stuck resonance √3, the
/// amplitude ≈ 0.065 slips a little each cycle), at the traced peak (mostly sliding) and at
/// Ω = 2.3 (above, stick–slip again). The tolerance is the harmonic truncation of a force
/// with kinks in its slope (harmonics ∝ k⁻²) plus the integrator's first-order error at the
/// switches (Δt = T/4000).
#[test]
fn jenkins_oscillator_matches_time_integration() {
    let (kt, mu_n) = (2.0, 0.1);
    let model = oscillator(NonlinearKind::ElasticFriction {
        stiffness: kt,
        limit_force: mu_n,
    });
    let mut hb = HbSettings::new(9);
    hb.samples = Some(512);
    let (mut p, _) = build_condensed(&model, &hb).unwrap();
    let b = trace(&mut p, &ContinuationSettings::new(0.4, 2.6), &mut Silent).unwrap();
    let amp = |x: &[f64]| x[1].hypot(x[2]);
    let peak = b
        .points
        .iter()
        .max_by(|a, c| amp(&a.unknowns).total_cmp(&amp(&c.unknowns)))
        .unwrap()
        .omega;
    let newton = railvib::harmonic::newton::NewtonSettings {
        max_iterations: 30,
        tolerance: 1e-12,
    };
    for omega in [0.5, peak, 2.3] {
        let sols = railvib::continuation::solutions_at(&mut p, &b, omega, &newton);
        assert_eq!(sols.len(), 1, "one solution expected at Ω = {omega}");
        let q = railvib::harmonic::hb::HbProblem::outputs(&mut p, &sols[0], omega)
            .unwrap()
            .remove(0);
        let a_hb = q[1].hypot(q[2]);
        let a_td = jenkins_oscillator_a1((1.0, 0.05, 1.0), (kt, mu_n), 0.18, omega, 400, 4000);
        let e = (a_hb - a_td).abs() / a_td;
        eprintln!("jenkins: Ω = {omega:.4}: a1 HB {a_hb:.6}, time {a_td:.6}, rel {e:.2e}");
        assert!(a_hb > mu_n / kt, "Ω = {omega}: no slip (a1 = {a_hb})");
        assert!(e < FIRST_HARMONIC_TOLERANCE, "Ω = {omega}: rel {e:e}");
    }
}

/// The time integration of `verify` and the Floquet analysis carry no slider state: both
/// refuse a Jenkins element with a typed error naming it.
#[test]
fn stages_without_slider_state_refuse_the_jenkins_element() {
    let model = oscillator(NonlinearKind::ElasticFriction {
        stiffness: 2.0,
        limit_force: 0.1,
    });
    let hb = HbSettings::new(5);
    let (mut p, modes) = build_condensed(&model, &hb).unwrap();
    let b = trace(&mut p, &ContinuationSettings::new(0.4, 0.6), &mut Silent).unwrap();
    let e = verify_at(
        &model,
        &hb,
        &mut p,
        &modes,
        std::slice::from_ref(&b),
        0.5,
        &TimeSettings::default(),
        false,
        false,
    )
    .unwrap_err();
    assert!(
        matches!(e, railvib::harmonic::hb::HbError::Hysteretic(ref h) if h.element == "law"),
        "{e}"
    );
    let fp = railvib::analysis::stability::FloquetProblem::for_condensed(
        &modes,
        p.receptance(),
        &model.attachments(),
        &model.elements,
        hb.harmonics,
    );
    let x = &b.points[0].unknowns;
    let r = fp.floquet(
        x,
        b.points[0].omega,
        &railvib::analysis::stability::StabilitySettings::default(),
    );
    assert!(
        matches!(
            r,
            Err(railvib::analysis::stability::FloquetFailure::Hysteretic(_))
        ),
        "{r:?}"
    );
}

/// Missing, unused and out-of-range keys of the new kinds name the key and the range.
#[test]
fn friction_keys_are_checked() {
    use railvib::config::load_str;
    let base = "[system]\nmass = [[1.0]]\nstiffness = [[1.0]]\ndamping = [[0.05]]\n\
                [[force]]\ndof = 0\namplitude = 0.18\n[[output]]\nname = \"q\"\ndof = 0\n\
                [continuation]\nomega_start = 0.5\nomega_end = 1.6\n";
    let cases = [
        ("kind = \"tanh_dry_friction\"\nlimit_force = 0.0\nepsilon = 0.1", "limit_force", "> 0"),
        ("kind = \"tanh_dry_friction\"\nlimit_force = 1.0\nepsilon = -0.1", "epsilon", "> 0"),
        ("kind = \"tanh_dry_friction\"\nlimit_force = 1.0", "epsilon", "required"),
        ("kind = \"tanh_dry_friction\"\nlimit_force = 1.0\nepsilon = 0.1\ngap = 0.1", "gap", "not used"),
        ("kind = \"unilateral_spring\"\nstiffness = -1.0\ngap = 0.1", "stiffness", "> 0"),
        ("kind = \"unilateral_spring\"\nstiffness = 1.0\ngap = 0.1\nside = \"both\"", "side", "positive"),
        ("kind = \"hydraulic_damper\"\ndamping_low = 1.0\ndamping_high = -1.0\nknee_velocity = 0.1", "damping_high", "≥ 0"),
        ("kind = \"hydraulic_damper\"\ndamping_low = 1.0\ndamping_high = 1.0\nknee_velocity = 0.0", "knee_velocity", "> 0"),
        ("kind = \"elastic_dry_friction\"\nstiffness = 1.0\nlimit_force = -2.0", "limit_force", "> 0"),
        ("kind = \"elastic_dry_friction\"\nstiffness = 0.0\nlimit_force = 2.0", "stiffness", "> 0"),
        ("kind = \"cubic\"\ncoefficient = 1.0\nlimit_force = 2.0", "limit_force", "not used"),
    ];
    for (section, key, says) in cases {
        let text = format!("{base}[[nonlinear]]\ndofs = [0]\n{section}\n");
        let e = match load_str(&text, "test.toml", std::path::Path::new("")) {
            Ok(_) => panic!("accepted:\n{section}"),
            Err(e) => e,
        };
        assert_eq!(e.key, format!("nonlinear[0].{key}"), "{e}");
        assert!(e.to_string().contains(says), "{section}: {e}");
    }
}

/// A slow, independent integration of `q̈ + c q̇ + k q + f = P cos Ωt` with the damper in series
/// with a rubber, `ḟ = k_s (q̇ − g⁻¹(f))` (g the blow-off law c₁ / c₂ with knee v_k): classical
/// RK4 on the state (q, q̇, f) from rest, `steps` per period. Returns the first-harmonic
/// amplitude of q over the last of `periods` periods.
fn series_damper_oscillator_a1(
    (c1, c2, vk, ks): (f64, f64, f64, f64),
    omega: f64,
    periods: usize,
    steps: usize,
) -> f64 {
    let (m, c, k, p) = (1.0, 0.05, 1.0, 0.18);
    let hinv = |f: f64| {
        if f.abs() <= c1 * vk {
            f / c1
        } else {
            (vk + (f.abs() - c1 * vk) / c2).copysign(f)
        }
    };
    let rhs = |t: f64, y: [f64; 3]| {
        [
            y[1],
            (p * (omega * t).cos() - c * y[1] - k * y[0] - y[2]) / m,
            ks * (y[1] - hinv(y[2])),
        ]
    };
    let dt = 2.0 * std::f64::consts::PI / omega / steps as f64;
    let mut y = [0.0f64; 3];
    let (mut cs, mut sn) = (0.0, 0.0);
    for n in 0..periods * steps {
        let t = n as f64 * dt;
        let add =
            |y: [f64; 3], k: [f64; 3], s: f64| [y[0] + s * k[0], y[1] + s * k[1], y[2] + s * k[2]];
        let k1 = rhs(t, y);
        let k2 = rhs(t + 0.5 * dt, add(y, k1, 0.5 * dt));
        let k3 = rhs(t + 0.5 * dt, add(y, k2, 0.5 * dt));
        let k4 = rhs(t + dt, add(y, k3, dt));
        for i in 0..3 {
            y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if n >= (periods - 1) * steps {
            let tau = omega * (t + dt);
            cs += y[0] * tau.cos();
            sn += y[0] * tau.sin();
        }
    }
    2.0 / steps as f64 * cs.hypot(sn)
}

/// The hydraulic damper in series with its rubber (c₁ = 0.3, c₂ = 0.05 above v_k = 0.2,
/// k_s = 2) on the oscillator: the harmonic balance (H = 9, 512 samples, the internal force
/// solved periodic on the grid) against the RK4 integration above, below, on and above
/// resonance, with the valve opening near resonance. Same tolerance as the memoryless laws:
/// harmonic truncation of a kinked law, plus the trapezoidal rule's O(N⁻²) on the grid.
#[test]
fn series_hydraulic_damper_matches_time_integration() {
    let law = (0.3, 0.05, 0.2, 2.0);
    let model = oscillator(NonlinearKind::SeriesHydraulicDamper {
        damping_low: law.0,
        damping_high: law.1,
        knee_velocity: law.2,
        series_stiffness: law.3,
    });
    let mut hb = HbSettings::new(9);
    hb.samples = Some(512);
    let (mut p, _) = build_condensed(&model, &hb).unwrap();
    let b = trace(&mut p, &ContinuationSettings::new(0.4, 2.2), &mut Silent).unwrap();
    let amp = |x: &[f64]| x[1].hypot(x[2]);
    let peak = b
        .points
        .iter()
        .max_by(|a, c| amp(&a.unknowns).total_cmp(&amp(&c.unknowns)))
        .unwrap()
        .omega;
    let newton = railvib::harmonic::newton::NewtonSettings {
        max_iterations: 30,
        tolerance: 1e-12,
    };
    for omega in [0.5, peak, 2.0] {
        let sols = railvib::continuation::solutions_at(&mut p, &b, omega, &newton);
        assert_eq!(sols.len(), 1, "one solution expected at Ω = {omega}");
        let q = railvib::harmonic::hb::HbProblem::outputs(&mut p, &sols[0], omega)
            .unwrap()
            .remove(0);
        let a_hb = q[1].hypot(q[2]);
        let a_td = series_damper_oscillator_a1(law, omega, 400, 2000);
        let e = (a_hb - a_td).abs() / a_td;
        eprintln!("series damper: Ω = {omega:.4}: a1 HB {a_hb:.6}, time {a_td:.6}, rel {e:.2e}");
        assert!(e < FIRST_HARMONIC_TOLERANCE, "Ω = {omega}: rel {e:e}");
    }
}
