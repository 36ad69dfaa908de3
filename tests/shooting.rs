//! `verify --shooting` (`railvib::reference::shooting`): the exact periodic orbit of the full model against
//! the harmonic balance.

mod common;

use common::duffing;
use railvib::continuation::{trace, ContinuationSettings, Silent};
use railvib::harmonic::hb::{build_condensed, HbSettings};
use railvib::reference::shooting::{shoot_at, ShootingCheck, ShootingSettings};

fn duffing_checks(h: usize, omega: f64) -> Vec<ShootingCheck> {
    let model = duffing(0.1);
    let hb = HbSettings::new(h);
    let (mut p, modes) = build_condensed(&model, &hb).unwrap();
    let b = trace(&mut p, &ContinuationSettings::new(0.5, 1.6), &mut Silent).unwrap();
    shoot_at(
        &model,
        &hb,
        &mut p,
        &modes,
        &[b],
        omega,
        &ShootingSettings::default(),
        &mut |_| {},
    )
    .unwrap()
}

/// Duffing (NLvib example 01) at Ω = 1.2, where three solutions coexist: shooting converges
/// from each HB solution to 1e-10 in a few Newton iterations, and the difference from the
/// balance falls with H (the truncation error). At H = 21 the balance's truncation error is
/// below round-off (the exact orbit's harmonics above 21 are below 1e-13 of the first), so
/// the two independent methods must agree to shooting's own error: the integration tolerance
/// 1e-12 amplified by at most 1/(1 − |μ|) ≈ 3 at these orbits, so 1e-10 with margin.
#[test]
fn duffing_shooting_converges_and_agrees_with_hb() {
    let mut errors: Vec<Vec<f64>> = Vec::new();
    for h in [1, 3, 5, 7, 21] {
        let checks = duffing_checks(h, 1.2);
        assert_eq!(checks.len(), 3, "three solutions at Ω = 1.2 for H = {h}");
        let mut row = Vec::new();
        for c in &checks {
            let o = &c.orbit;
            eprintln!(
                "H = {h:2}: branch point max|μ| {:.6} (HB {:.6}), {} iterations, residuals {:?}, HB error {:.3e}, neglected {:.1e}, {:.2} s, {} steps",
                c.max_multiplier, c.hb_max_multiplier, o.iterations, o.residuals, c.hb_error, o.neglected_harmonics, o.time_s, o.stats.steps
            );
            assert!(o.converged, "H = {h}: {:?}", o.residuals);
            assert!(o.iterations <= 6, "H = {h}: {} iterations", o.iterations);
            row.push(c.hb_error);
        }
        row.sort_by(f64::total_cmp);
        errors.push(row);
    }
    // The worst of the three solutions falls by at least 10× from each H to the next odd one
    // (the Duffing orbit's odd harmonics fall by ~30× per step at this amplitude).
    for w in errors.windows(2).take(3) {
        assert!(w[1][2] < 0.1 * w[0][2], "{errors:?}");
    }
    let last = &errors[errors.len() - 1];
    assert!(last[2] < 1e-10, "H = 21 against shooting: {last:?}");
}

/// The multipliers of the exact orbit (from its monodromy, integrated with the orbit) equal
/// the fast multipliers at a harmonic-balance solution that is exact to round-off (H = 21),
/// to the fast method's own error (its default step gives about 1e-7 here).
#[test]
fn duffing_exact_orbit_multipliers() {
    for c in duffing_checks(21, 1.2) {
        eprintln!(
            "max|μ| exact orbit {:.10}, fast at HB {:.10}",
            c.max_multiplier, c.hb_max_multiplier
        );
        assert!(
            (c.max_multiplier - c.hb_max_multiplier).abs() < 1e-6,
            "{} against {}",
            c.max_multiplier,
            c.hb_max_multiplier
        );
    }
}

/// The default vehicle at ω/ω_c3 = 0.995 (H = 5, 53 modes with residual correction, as
/// `railvib verify --at 0.995 --shooting` runs it): shooting converges (chord iteration with
/// the fast every-mode monodromy) to 1e-10, and the traced balance agrees with the exact orbit
/// to its truncation error. The bound 1e-5 is the expectation at H = 5; against the
/// balance with every mode (no modal truncation) the difference is the harmonic truncation
/// alone, bounded by the exact orbit's harmonics above H (1e-9 with margin). Takes minutes:
/// `cargo test --release --test shooting default_vehicle -- --ignored --nocapture`.
#[test]
#[ignore = "minutes: one period of the 250-DOF vehicle per chord iteration at tolerance 1e-12"]
fn default_vehicle_shooting() {
    use railvib::model::vehicle::{Vehicle, VehicleParams};
    use railvib::modes::modal::ModeSelection;
    let v = Vehicle::build(&VehicleParams::default()).unwrap();
    let mut hb = HbSettings::new(5);
    hb.modes = ModeSelection::Count(53);
    let w = v.derived.omega_c3;
    let (mut p, modes) = build_condensed(&v.model, &hb).unwrap();
    let b = trace(
        &mut p,
        &ContinuationSettings::new(0.98 * w, 1.0 * w),
        &mut Silent,
    )
    .unwrap();
    let checks = shoot_at(
        &v.model,
        &hb,
        &mut p,
        &modes,
        &[b],
        0.995 * w,
        &ShootingSettings::default(),
        &mut |_| {},
    )
    .unwrap();
    assert!(!checks.is_empty());
    for c in &checks {
        let o = &c.orbit;
        eprintln!(
            "vehicle: {} chord iterations, residuals {:?}, HB error {:.3e} (every mode {:?}), neglected {:.1e}, max|μ| {:.9} (HB {:.9}), {:.1} s, {:?}",
            o.iterations, o.residuals, c.hb_error, c.hb_all_modes_error, o.neglected_harmonics, c.max_multiplier, c.hb_max_multiplier, o.time_s, o.stats
        );
        assert!(o.converged && o.iterations <= 5, "{:?}", o.residuals);
        assert!(c.hb_error <= 1e-5, "{}", c.hb_error);
        assert!(c.hb_all_modes_error.unwrap() <= 1e-9);
    }
}
