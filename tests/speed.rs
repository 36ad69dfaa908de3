//! Running speed: the track and wheel excitations, the speed curve and the map, against
//! independent references (the paper's force model, a time integration driven by the delayed
//! profile itself, the wheelbase filter's closed form) and their bad input.

use num_complex::Complex64;
use railvib::config::vehicle::{load_vehicle_job, VehicleJob};
use railvib::continuation::Silent;
use railvib::jobs::frc::{BranchSearch, FrcOptions};
use railvib::jobs::speed::{self, KMH};
use railvib::model::load::HarmonicLoad;
use std::f64::consts::PI;

fn sets(set: &[&str]) -> Vec<String> {
    railvib::config::vehicle_overrides(&set.iter().map(|s| s.to_string()).collect::<Vec<_>>())
}

/// A fresh Newton solve at Ω from the linear response, scaled by it: the independent point that
/// map cells are checked against.
fn direct_solve(p: &mut railvib::harmonic::hb::CondensedHb, omega: f64) -> Vec<f64> {
    use railvib::harmonic::hb::HbProblem;
    let guess = p.linear_solution(omega).unwrap();
    let sx = guess.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-12);
    let scaling = railvib::continuation::Scaling {
        unknowns: sx,
        omega,
        residual: sx * p.residual_scale(),
    };
    let settings = railvib::harmonic::newton::NewtonSettings::default();
    railvib::continuation::solve_at(p, omega, &guess, scaling, &settings)
        .unwrap()
        .0
}

fn job(set: &[&str]) -> VehicleJob {
    load_vehicle_job(None, &sets(set)).unwrap()
}

fn err(set: &[&str]) -> railvib::config::ConfigError {
    load_vehicle_job(None, &sets(set)).unwrap_err()
}

fn quick() -> FrcOptions {
    FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    }
}

/// With one harmonic, in-phase loads and no delays, `speed` is `frc`: a rail profile of
/// λ = 0.125 m divides every wheelset distance (0, 2.5, 17.375 and 19.875 m are 0, 20, 139 and
/// 159 wavelengths), so the delays vanish, and an amplitude a = P/k_H makes k_H·a the paper's
/// force. Traced over the speeds that map onto the default frequency range, every point equals
/// the force model's at the same Ω, to the rounding of the phases (2π·159 rad ≈ 1e3 rad,
/// rounding 1e-13) carried through Newton's 1e-10 tolerance.
#[test]
fn speed_reproduces_frc_without_delays() {
    let base = job(&[]);
    let frc = railvib::jobs::frc::run(&base.job, &quick(), &mut Silent).unwrap();
    let kh = base.vehicle.params.wheelset.contact_stiffness;
    let a_mm = base.vehicle.derived.amplitude / kh * 1e3;
    let track = job(&[
        "excitation.kind=\"track\"",
        "excitation.wavelength=0.125",
        &format!("excitation.harmonics=[{{order = 1, amplitude = {a_mm:e}}}]"),
    ]);
    assert!(
        !track.job.symmetry.is_empty(),
        "in phase: the symmetry split stays on"
    );
    let c = 2.0 * PI / 0.125;
    let (w0, w1) = (
        base.job.continuation.omega_start,
        base.job.continuation.omega_end,
    );
    let r = speed::run(&track, w0 / c * KMH, w1 / c * KMH, &quick(), &mut Silent).unwrap();
    let a = &frc.branches[0].rows;
    let b = &r.frc.branches[0].rows;
    assert_eq!(a.len(), b.len(), "the same continuation steps");
    let scale: Vec<f64> = (0..a[0].outputs.len())
        .map(|o| {
            a.iter()
                .map(|x| x.outputs[o].amplitude(1))
                .fold(0.0, f64::max)
        })
        .collect();
    let mut worst = 0.0f64;
    for (x, y) in a.iter().zip(b) {
        assert!((x.omega - y.omega).abs() <= 1e-12 * x.omega);
        assert!((r.speed_kmh(y.omega) - y.omega / c * KMH).abs() <= 1e-12 * y.omega);
        for (o, s) in scale.iter().enumerate() {
            let d = (x.outputs[o].amplitude(1) - y.outputs[o].amplitude(1)).abs() / s;
            worst = worst.max(d);
        }
    }
    assert!(worst <= 1e-8, "worst relative difference {worst:e}");
}

/// The loads of a profile as a time integration would see them: k_H z_r(vt − s_k) sampled
/// over one period at each wheelset and transformed by a direct DFT, with no use of the
/// excitation's phase formula.
fn delayed_loads(v: &VehicleJob, speed_ms: f64, harmonics: usize) -> Vec<HarmonicLoad> {
    let e = &v.vehicle.params.excitation;
    let kh = v.vehicle.params.wheelset.contact_stiffness;
    let lw = v.vehicle.params.bogie.half_wheelbase;
    let a = v.vehicle.params.body.pivot_half_distance;
    let s = [0.0, 2.0 * lw, 2.0 * a, 2.0 * a + 2.0 * lw];
    let profile = |x: f64| -> f64 {
        e.harmonics
            .iter()
            .map(|h| {
                h.amplitude * 1e-3 * (2.0 * PI * h.order as f64 * x / e.wavelength + h.phase).cos()
            })
            .sum()
    };
    let omega = 2.0 * PI * speed_ms / e.wavelength;
    let n = 256;
    (1..=harmonics)
        .map(|k| HarmonicLoad {
            harmonic: k,
            vector: (0..4)
                .map(|w| {
                    let mut acc = Complex64::new(0.0, 0.0);
                    for m in 0..n {
                        let t = 2.0 * PI / omega * m as f64 / n as f64;
                        acc += kh
                            * profile(speed_ms * t - s[w])
                            * Complex64::from_polar(2.0 / n as f64, -(k as f64) * omega * t);
                    }
                    (v.vehicle.dofs.wheelset[w], acc)
                })
                .collect(),
            name: format!("delayed profile, harmonic {k}"),
        })
        .collect()
}

/// The static-spring vehicle on a two-harmonic 6.5 m profile at 300 km/h, where the 2nd
/// harmonic (25.6 Hz) lies near B2 (27.6 Hz): the job, Ω, the HB problem and its branch.
fn delayed_case(
    extra: &[&str],
) -> (
    VehicleJob,
    f64,
    railvib::harmonic::hb::CondensedHb,
    railvib::modes::modal::ModalBasis,
    Vec<railvib::continuation::Branch>,
) {
    let mut set = vec![
        "primary.model=\"static\"",
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = 1, amplitude = 0.02}, {order = 2, amplitude = 0.01, phase = 0.4}]",
    ];
    set.extend_from_slice(extra);
    let v = job(&set);
    assert!(v.job.symmetry.is_empty(), "delays break the symmetry");
    let omega = 2.0 * PI * (300.0 / KMH) / 6.5;
    let mut j = v.job.clone();
    j.continuation.omega_start = omega * 0.999;
    j.continuation.omega_end = omega * 1.001;
    let (mut problem, modes) = railvib::harmonic::hb::build_condensed(&j.model, &j.hb).unwrap();
    let traced = railvib::jobs::frc::trace_branches(
        &mut problem,
        &j.continuation,
        BranchSearch::Single,
        &mut Silent,
    )
    .unwrap();
    let branches = traced.into_iter().map(|(_, b)| b).collect();
    (v, omega, problem, modes, branches)
}

/// The axle delays against a time integration of the full model driven by the delayed
/// profile itself (`delayed_loads`, a DFT of k_H z_r(vt − s_k) that never uses the
/// excitation's phase formula): `verify`'s HHT-α integration (every mode, every DOF) started
/// on the full model's orbit and run until a period repeats the last to 1e-6.
///
/// With the default ξ0 = 0.001 that run cannot settle: the start differs from the discrete
/// scheme's own orbit by its phase error, and that transient decays as exp(−ξ0 ω_n t), so the
/// car-body bounce (0.84 Hz) keeps 88 % of it after the 300 periods `verify` allows
/// (exp(−0.001 · 5.25 rad/s · 23.4 s)). Here ξ0 = 0.05 (the delays do not depend on the
/// damping), which damps it by e⁻⁶ in 300 periods, and 1024 steps per period.
///
/// The tolerance is the integration's error: HHT-α shifts a frequency by about (ωΔt)²/12,
/// which at harmonic 1 (ΩΔt = 2π/1024) is 3.1e-6, and a lightly damped structure turns a
/// frequency shift δ into an amplitude error of the order of δ/(2ξ0) = 3.1e-5; the run stops
/// with what is left of the transient (a change below 1e-6 of the peak per period) on top.
/// 3e-4 is ten times the first; measured 5.2e-5 after 12 periods. Driven in phase (every
/// wheelset given wheelset 1's load) the integration differs by 4.5 (450 %), so the check
/// can fail.
#[test]
fn delays_agree_with_time_integration_of_the_delayed_profile() {
    let (v, omega, mut problem, modes, branches) = delayed_case(&["damping.xi0=0.05"]);
    let ts = railvib::reference::timedomain::TimeSettings {
        steps_per_period: 1024,
        ..Default::default()
    };
    let mut check = |loads: Vec<HarmonicLoad>| {
        let mut model = v.job.model.clone();
        model.loads = loads;
        let r = railvib::jobs::verify::verify_at(
            &model,
            &v.job.hb,
            &mut problem,
            &modes,
            &branches,
            omega,
            &ts,
            false,
            false,
        )
        .unwrap();
        assert_eq!(r.len(), 1, "one solution at 300 km/h");
        r.into_iter().next().unwrap()
    };
    let speed_ms = 300.0 / KMH;
    let good = check(delayed_loads(&v, speed_ms, v.job.hb.harmonics));
    eprintln!(
        "delayed: {} periods, change {:.1e}, first-harmonic error {:.3e}",
        good.periods, good.change, good.first_harmonic_error
    );
    assert!(good.converged, "change per period {:e}", good.change);
    assert!(
        good.first_harmonic_error <= 3e-4,
        "HB against the delayed time integration: {:e}",
        good.first_harmonic_error
    );
    // Every wheelset in phase: the loads of wheelset 1 on all four.
    let mut same = delayed_loads(&v, speed_ms, v.job.hb.harmonics);
    for l in &mut same {
        let c = l.vector[0].1;
        for e in &mut l.vector {
            e.1 = c;
        }
    }
    let bad = check(same);
    eprintln!(
        "in phase: first-harmonic error {:.3e}",
        bad.first_harmonic_error
    );
    assert!(
        bad.first_harmonic_error > 0.1,
        "undelayed loads should not match: {:e}",
        bad.first_harmonic_error
    );
}

/// The same check at the default ξ0 = 0.001 against the exact periodic orbit (`verify
/// --shooting`: Radau IIA over one period of every DOF, Newton on the period map), which
/// needs no transient to decay. The car body has 4 elements here (18 DOFs, exact monodromy).
/// The HB (loads from the excitation's phases) and the exact orbit of the delayed profile
/// differ by the HB's truncation at H, bounded by what the orbit holds above H
/// (`neglected_harmonics`), plus the shooting's error, its last residual amplified by
/// 1/min|1 − μ|; the bound is ten times their sum. Measured: HB error 5.7e-10, neglected
/// 1.5e-9, residual 2.2e-12, min|1 − μ| 0.41, bound 1.5e-8, in 847 s (200 422 Radau steps).
#[test]
#[ignore = "about 15 minutes: Radau IIA takes 2e5 steps over the period at tolerance 1e-12; cargo test --release --test speed delays_agree_with_shooting -- --ignored --nocapture"]
fn delays_agree_with_shooting_of_the_delayed_profile() {
    use railvib::reference::shooting::{shoot_at, ShootingSettings};
    let (v, omega, mut problem, modes, branches) = delayed_case(&["body.elements=4"]);
    assert_eq!(
        modes.omega.len(),
        v.job.model.system.dofs(),
        "every mode retained"
    );
    let mut model = v.job.model.clone();
    model.loads = delayed_loads(&v, 300.0 / KMH, v.job.hb.harmonics);
    let c = shoot_at(
        &model,
        &v.job.hb,
        &mut problem,
        &modes,
        &branches,
        omega,
        &ShootingSettings::default(),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(c.len(), 1, "one solution at 300 km/h");
    let good = &c[0];
    let o = &good.orbit;
    assert!(o.converged, "shooting residuals {:?}", o.residuals);
    let gap = good
        .multipliers
        .iter()
        .map(|m| (1.0 - m).norm())
        .fold(f64::INFINITY, f64::min);
    let bound = 10.0 * (o.neglected_harmonics + o.residuals.last().unwrap() / gap);
    eprintln!(
        "delayed: HB error {:.3e}, neglected {:.1e}, residual {:.1e}, min|1 − μ| {:.2e}, bound {:.1e}, {:.0} s, {} steps",
        good.hb_error,
        o.neglected_harmonics,
        o.residuals.last().unwrap(),
        gap,
        bound,
        o.time_s,
        o.stats.steps
    );
    assert!(
        good.hb_error <= bound,
        "HB against the exact orbit of the delayed profile: {:e} > {:e}",
        good.hb_error,
        bound
    );
}

/// λ = 2·wheelbase = 5 m: each bogie's two wheelsets are half a wavelength apart, so the bounce
/// input F_1 + F_2 = 2k_H a cos(ωa/v) vanishes and only bogie pitch is driven; the cubic
/// springs are odd, so the pitch-only orbit stays pitch-only and the bogie's bounce is zero to
/// rounding, while at λ = 6.5 m it is not.
#[test]
fn bogie_bounce_cancels_at_twice_the_wheelbase() {
    let ratio = |wl: &str| {
        let v = job(&[
            "excitation.kind=\"track\"",
            &format!("excitation.wavelength={wl}"),
            "excitation.harmonics=[{order = 1, amplitude = 0.01}]",
        ]);
        let r = speed::run(&v, 300.0, 302.0, &quick(), &mut Silent).unwrap();
        let names = &r.frc.output_names;
        let bo = names.iter().position(|n| n == "bogie1").unwrap();
        let wo = names.iter().position(|n| n == "wheelset1").unwrap();
        r.frc.branches[0]
            .rows
            .iter()
            .map(|x| x.outputs[bo].max_abs() / x.outputs[wo].max_abs())
            .fold(0.0, f64::max)
    };
    let cancelled = ratio("5.0");
    let open = ratio("6.5");
    eprintln!("bounce/wheelset: λ = 5 m {cancelled:e}, λ = 6.5 m {open:e}");
    assert!(
        cancelled <= 1e-9,
        "bounce/wheelset at λ = 5 m: {cancelled:e}"
    );
    assert!(open > 1e-3, "bounce/wheelset at λ = 6.5 m: {open:e}");
}

#[test]
fn the_symmetry_split_follows_the_loads() {
    assert!(!job(&[]).job.symmetry.is_empty());
    assert!(job(&["excitation.phases=[0.0, 0.0, 0.0, 0.1]"])
        .job
        .symmetry
        .is_empty());
    let track = job(&[
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = 1, amplitude = 1.0}]",
    ]);
    assert!(track.job.symmetry.is_empty());
    let wheel = |extra: &str| {
        job(&[
            "excitation.kind=\"wheel\"",
            "excitation.harmonics=[{order = 2, amplitude = 0.1}]",
            extra,
        ])
    };
    assert!(!wheel("excitation.wheelsets=[1, 2, 3, 4]")
        .job
        .symmetry
        .is_empty());
    assert!(wheel("excitation.seed=3").job.symmetry.is_empty());
    assert!(wheel("excitation.wheelsets=[1]").job.symmetry.is_empty());
}

#[test]
fn bad_input_names_the_key_and_the_range() {
    let e = speed::check_range(0.0, 450.0).unwrap_err().to_string();
    assert!(e.starts_with("--from") && e.contains("> 0 km/h"), "{e}");
    let e = speed::check_range(100.0, -5.0).unwrap_err().to_string();
    assert!(e.starts_with("--to"), "{e}");
    let e = err(&[
        "excitation.kind=\"track\"",
        "excitation.wavelength=0",
        "excitation.harmonics=[{order = 1, amplitude = 1.0}]",
    ]);
    assert_eq!(e.key, "vehicle.excitation.wavelength");
    assert!(e.message().contains("> 0 m"), "{}", e.message());
    let e = err(&[
        "excitation.kind=\"wheel\"",
        "excitation.harmonics=[{order = 0, amplitude = 1.0}]",
    ]);
    assert_eq!(e.key, "vehicle.excitation.harmonics[0].order");
    assert!(e.message().contains("1..=200"), "{}", e.message());
    let e = err(&[
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = 1, amplitude = 1.0}, {order = 7, amplitude = 0.1}]",
    ]);
    assert_eq!(e.key, "harmonic_balance.harmonics");
    assert!(
        e.message().contains("harmonics[1].order") && e.message().contains("≥ 7"),
        "{}",
        e.message()
    );
    let e = err(&[
        "preset=\"paper\"",
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = 1, amplitude = 1.0}]",
    ]);
    assert_eq!(e.key, "vehicle.excitation.kind");
    assert!(e.message().contains("contact"), "{}", e.message());
    let e = railvib::jobs::map::parse_orders("0:30")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--order") && e.contains("1 ≤ FROM"), "{e}");
    let e = railvib::jobs::map::parse_range("7.0:1.0:5", "--wavelength")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--wavelength"), "{e}");
}

/// The typed errors of the speed range and the map's options carry the numbers that were
/// given and the bounds that apply.
#[test]
#[expect(
    clippy::float_cmp,
    reason = "the errors carry the very numbers that were given"
)]
fn bad_input_carries_the_values_and_the_bounds() {
    use railvib::jobs::map::{MapError, MapInputProblem, MAX_RANGE_VALUES};
    use railvib::jobs::speed::{SpeedError, SpeedRangeProblem};
    use railvib::model::excitation::MAX_ORDER;
    // The value given to --from.
    assert!(matches!(
        speed::check_range(0.0, 450.0),
        Err(SpeedError::Range { key, problem: SpeedRangeProblem::NotPositive { value } })
            if key == "--from" && value == 0.0
    ));
    // Both ends given as 100 km/h.
    assert!(matches!(
        speed::check_range(100.0, 100.0),
        Err(SpeedError::Range { key, problem: SpeedRangeProblem::Empty { from_kmh } })
            if key == "--to" && from_kmh == 100.0
    ));
    // FROM, TO and N as written in "7.0:1.0:5"; N ≥ 2 is the documented least count.
    assert_eq!(
        match railvib::jobs::map::parse_range("7.0:1.0:5", "--wavelength") {
            Err(MapError::Input { key, problem }) if key == "--wavelength" => problem,
            other => panic!("{other:?}"),
        },
        MapInputProblem::RangeBounds {
            text: "7.0:1.0:5".into(),
            from: 7.0,
            to: 1.0,
            count: 5,
            min_count: 2,
            max_count: MAX_RANGE_VALUES,
        }
    );
    // Orders start at 1 (once per revolution) and end at the excitation's MAX_ORDER.
    assert!(matches!(
        railvib::jobs::map::parse_orders("0:30"),
        Err(MapError::Input { problem: MapInputProblem::OrderRange { min: 1, max, .. }, .. })
            if max == MAX_ORDER
    ));
    // One speed given; a map needs the two ends of its range.
    let v = job(&[]);
    let spec = railvib::jobs::map::MapSpec {
        speeds_kmh: vec![100.0],
        rows: railvib::jobs::map::MapRows::Order(vec![1]),
        quantity: railvib::jobs::map::MapQuantity::Output {
            index: 0,
            measure: railvib::jobs::map::Measure::Max,
        },
    };
    assert!(matches!(
        railvib::jobs::map::check(&v, &spec),
        Err(MapError::Input {
            problem: MapInputProblem::TooFewSpeeds { given: 1, min: 2 },
            ..
        })
    ));
    // The output index given, and the model's own output count.
    let spec = railvib::jobs::map::MapSpec {
        speeds_kmh: vec![100.0, 120.0],
        quantity: railvib::jobs::map::MapQuantity::Output {
            index: v.job.model.outputs.len(),
            measure: railvib::jobs::map::Measure::Max,
        },
        ..spec
    };
    assert!(matches!(
        railvib::jobs::map::check(&v, &spec),
        Err(MapError::Input { problem: MapInputProblem::NoSuchOutput { index, count }, .. })
            if index == v.job.model.outputs.len() && count == v.job.model.outputs.len()
    ));
}

/// H must leave room above the highest excited harmonic: the cubic feeds j + 2.
#[test]
fn too_few_harmonics_warn() {
    let w = |order: i64| {
        job(&[
            "excitation.kind=\"track\"",
            &format!("excitation.harmonics=[{{order = {order}, amplitude = 0.1}}]"),
        ])
        .warnings
    };
    assert!(w(1).is_empty());
    assert!(w(3).is_empty());
    let w4 = w(4);
    assert_eq!(w4.len(), 1);
    assert!(w4[0].contains("at least 6"), "{}", w4[0]);
}

/// A small wheel-order map: every cell has a solution, and a single-solution cell's value is
/// the solution of a fresh Newton solve at that speed to within the interpolation between
/// continuation points (steps of at most 2 % of the scaled plot: 1 %).
#[test]
fn wheel_order_map_cells_match_direct_solves() {
    use railvib::harmonic::hb::HbProblem;
    use railvib::jobs::map::{MapQuantity, MapRows, MapSpec, Measure};
    let v = job(&[
        "excitation.kind=\"wheel\"",
        "excitation.harmonics=[{order = 2, amplitude = 0.05}]",
        "excitation.wheelsets=[1]",
    ]);
    // Orders 1 and 2 at 160–240 km/h excite 15–46 Hz, below the surge mode and B3, where the
    // linear response is a good Newton start.
    let speeds: Vec<f64> = (0..9).map(|i| 160.0 + 10.0 * i as f64).collect();
    let out = v
        .job
        .model
        .outputs
        .iter()
        .position(|o| o.name == "spring1")
        .unwrap();
    let spec = MapSpec {
        speeds_kmh: speeds.clone(),
        rows: MapRows::Order(vec![1, 2]),
        quantity: MapQuantity::Output {
            index: out,
            measure: Measure::A1,
        },
    };
    let r = railvib::jobs::map::run(&v, &spec, &|_| {}).unwrap();
    assert_eq!(r.rows.len(), 2);
    for (ri, row) in r.rows.iter().enumerate() {
        assert!(row.failure.is_none());
        let rj = railvib::jobs::map::row_job(&v, &spec.rows, ri).unwrap();
        let (mut p, _) = railvib::harmonic::hb::build_condensed(&rj.job.model, &rj.job.hb).unwrap();
        let c = rj.vehicle.params.excitation.omega_per_speed();
        for (cell, &s) in row.cells.iter().zip(&speeds) {
            assert!(cell.solutions >= 1, "row {ri} at {s} km/h has no solution");
            if cell.solutions > 1 {
                continue;
            }
            let omega = c * s / KMH;
            let x = direct_solve(&mut p, omega);
            let direct = p.outputs(&x, omega).unwrap()[out].clone();
            let a = direct[1].hypot(direct[2]);
            assert!(
                (cell.value - a).abs() <= 1e-2 * a,
                "row {ri} at {s} km/h: map {} against {a}",
                cell.value
            );
        }
    }
}

const COIL: [&str; 4] = [
    "primary.coil.wire_diameter=0.04",
    "primary.coil.mean_diameter=0.2",
    "primary.coil.active_coils=5.3",
    "primary.coil.count=4",
];

/// The Wahl-corrected shear stress τ = K_W·8FD/(πd³) of one of the 4 coils (d = 40 mm,
/// D = 200 mm) carrying a quarter of the wheelset's spring force F, with
/// K_W = (4C − 1)/(4C − 4) + 0.615/C, C = D/d (Wahl 1963), written out here apart from the
/// library's coil code.
fn coil_stress_of(wheelset_force: f64) -> f64 {
    let (d, dm) = (0.04, 0.2);
    let c = dm / d;
    let kw = (4.0 * c - 1.0) / (4.0 * c - 4.0) + 0.615 / c;
    kw * 8.0 * (wheelset_force / 4.0) * dm / (PI * d * d * d)
}

fn csv_of(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let headers = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| {
            x.unwrap()
                .iter()
                .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (headers, rows)
}

/// The engineering outputs ride along the speed curve: `speed.csv` carries the coil stress,
/// the spring forces, the accelerations and Wz; the stress is the Wahl stress of the largest
/// spring force (to the CSV's printed digits, 1e-12 relative here is well above the 17
/// significant digits written); `speed.json` gives each refined peak its speed, and the
/// panel figure is written.
#[test]
fn speed_files_carry_the_engineering_outputs() {
    let mut set = vec![
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = 4, amplitude = 0.002}]",
        "harmonic_balance.harmonics=6",
    ];
    set.extend(COIL);
    let v = job(&set);
    let r = speed::run(&v, 300.0, 330.0, &quick(), &mut Silent).unwrap();
    let dir = std::env::temp_dir().join(format!("railvib-speed-eng-{}", std::process::id()));
    railvib::output::speed::files(&v, &r, "test")
        .unwrap()
        .commit(&dir)
        .unwrap();
    let (h, rows) = csv_of(&dir.join("speed.csv"));
    let col = |name: &str| {
        h.iter()
            .position(|x| x == name)
            .unwrap_or_else(|| panic!("speed.csv lacks {name}"))
    };
    let (stress, kmh) = (col("coil_stress"), col("speed_kmh"));
    let forces: Vec<usize> = (1..=4)
        .map(|s| col(&format!("spring{s}_force_max")))
        .collect();
    for name in [
        "carbody_acc_max",
        "carbody_wz",
        "carbody_pivot1_wz",
        "bogie1_acc_a4",
    ] {
        col(name);
    }
    assert!(!h.iter().any(|x| x.starts_with('_')), "no internal outputs");
    assert_eq!(rows.len(), r.frc.branches[0].rows.len());
    for (row, fr) in rows.iter().zip(&r.frc.branches[0].rows) {
        assert!((row[kmh] - r.speed_kmh(fr.omega)).abs() <= 1e-9 * row[kmh]);
        let f = forces.iter().map(|&c| row[c]).fold(0.0, f64::max);
        let want = coil_stress_of(f);
        assert!(
            (row[stress] - want).abs() <= 1e-12 * want,
            "{} against {want}",
            row[stress]
        );
    }
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("speed.json")).unwrap()).unwrap();
    let p = &j["extra"]["engineering"]["peaks"]["coil_stress"];
    let (w, s) = (
        p["omega"].as_f64().unwrap(),
        p["speed_kmh"].as_f64().unwrap(),
    );
    assert!((s - r.speed_kmh(w)).abs() <= 1e-9 * s, "{p}");
    assert!((300.0..=330.0).contains(&s));
    assert!(dir.join("speed_engineering.png").exists());
    assert!(dir.join("speed_engineering.svg").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A map coloured by engineering quantities: each single-solution cell's coil stress, car-body
/// peak acceleration and Wz equal those of a fresh Newton solve at that speed (the same
/// quantities of the solve's outputs), to within the interpolation between continuation
/// points (1 %, as for the amplitude map); and an unknown name is refused, naming `--output`.
#[test]
fn engineering_map_cells_match_direct_solves() {
    use railvib::harmonic::hb::HbProblem;
    use railvib::jobs::map::{MapQuantity, MapRows, MapSpec};
    let mut set = vec![
        "excitation.kind=\"wheel\"",
        "excitation.harmonics=[{order = 2, amplitude = 0.05}]",
        "excitation.wheelsets=[1]",
    ];
    set.extend(COIL);
    let v = job(&set);
    let speeds: Vec<f64> = (0..9).map(|i| 160.0 + 10.0 * i as f64).collect();
    let rows = MapRows::Order(vec![2]);
    let rj = railvib::jobs::map::row_job(&v, &rows, 0).unwrap();
    let (mut p, _) = railvib::harmonic::hb::build_condensed(&rj.job.model, &rj.job.hb).unwrap();
    let names: Vec<String> = rj
        .job
        .model
        .outputs
        .iter()
        .map(|o| o.name.clone())
        .collect();
    let layout = railvib::analysis::engineering::Layout::new(&rj.vehicle, &names).unwrap();
    let c = rj.vehicle.params.excitation.omega_per_speed();
    let direct: Vec<railvib::analysis::engineering::RowQuantities> = speeds
        .iter()
        .map(|&s| {
            let omega = c * s / KMH;
            let x = direct_solve(&mut p, omega);
            let row = railvib::jobs::frc::FrcRow {
                omega,
                kind: railvib::continuation::PointKind::Regular,
                iterations: 0,
                residual: 0.0,
                outputs: p
                    .outputs(&x, omega)
                    .unwrap()
                    .into_iter()
                    .map(
                        |coefficients| railvib::harmonic::response::PeriodicResponse {
                            coefficients,
                            omega,
                        },
                    )
                    .collect(),
                floquet: None,
                truncation: None,
            };
            layout.quantities(&row.outputs)
        })
        .collect();
    for (name, want) in [
        (
            "coil_stress",
            direct
                .iter()
                .map(|q| coil_stress_of(q.springs.iter().map(|f| f.max()).fold(0.0, f64::max)))
                .collect::<Vec<_>>(),
        ),
        (
            "carbody_acc_max",
            direct
                .iter()
                .map(|q| q.accelerations[0].max_abs())
                .collect(),
        ),
        ("carbody_wz", direct.iter().map(|q| q.wz[0]).collect()),
    ] {
        let spec = MapSpec {
            speeds_kmh: speeds.clone(),
            rows: rows.clone(),
            quantity: MapQuantity::Engineering(name.into()),
        };
        let r = railvib::jobs::map::run(&v, &spec, &|_| {}).unwrap();
        assert_eq!(r.output_name, name);
        for ((cell, &s), w) in r.rows[0].cells.iter().zip(&speeds).zip(&want) {
            assert_eq!(cell.solutions, 1, "{name} at {s} km/h");
            assert!(
                (cell.value - w).abs() <= 1e-2 * w,
                "{name} at {s} km/h: map {} against {w}",
                cell.value
            );
        }
    }
    let bad = MapSpec {
        speeds_kmh: speeds.clone(),
        rows,
        quantity: MapQuantity::Engineering("coil_strain".into()),
    };
    let e = railvib::jobs::map::run(&v, &bad, &|_| {})
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("--output") && e.contains("coil_stress"),
        "{e}"
    );
}

/// The bad input of a map and of the profile not covered above: a speed ≤ 0 on `--speed`, a
/// wavelength ≤ 0 on `--wavelength`, a negative λ and a negative order in the configuration.
#[test]
fn map_and_profile_bad_input_names_the_key() {
    use railvib::jobs::map::{MapQuantity, MapRows, MapSpec, Measure};
    let v = job(&[
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = 1, amplitude = 0.01}]",
    ]);
    let spec = |speeds: Vec<f64>, rows: Vec<f64>| MapSpec {
        speeds_kmh: speeds,
        rows: MapRows::Wavelength(rows),
        quantity: MapQuantity::Output {
            index: 0,
            measure: Measure::Max,
        },
    };
    let e = railvib::jobs::map::check(&v, &spec(vec![0.0, 100.0], vec![6.5]))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--speed") && e.contains("> 0 km/h"), "{e}");
    let e = railvib::jobs::map::check(&v, &spec(vec![-10.0, 100.0], vec![6.5]))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--speed") && e.contains("> 0 km/h"), "{e}");
    let e = railvib::jobs::map::check(&v, &spec(vec![100.0, 200.0], vec![-1.0, 6.5]))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--wavelength") && e.contains("> 0 m"), "{e}");
    let e = railvib::jobs::map::check(&v, &spec(vec![100.0, 200.0], vec![0.0]))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("--wavelength") && e.contains("> 0 m"), "{e}");
    let e = err(&[
        "excitation.kind=\"track\"",
        "excitation.wavelength=-6.5",
        "excitation.harmonics=[{order = 1, amplitude = 1.0}]",
    ]);
    assert_eq!(e.key, "vehicle.excitation.wavelength");
    assert!(e.message().contains("> 0 m"), "{}", e.message());
    let e = err(&[
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = -2, amplitude = 1.0}]",
    ]);
    assert_eq!(e.key, "vehicle.excitation.harmonics[0].order");
    assert!(e.message().contains("1..=200"), "{}", e.message());
    let e = speed::check_range(f64::NAN, 100.0).unwrap_err().to_string();
    assert!(e.starts_with("--from") && e.contains("> 0 km/h"), "{e}");
}

/// The map's labels inferred between evaluated points (`railvib map --label-stride 8`) against
/// every label evaluated by its own Floquet analysis: the default vehicle at β = 10 on the
/// paper's force read as λ = 2 m, over the 0.1 km/h around 386.4 km/h where the bogies' surge
/// response folds (Ω/ω_c3 ≈ 0.993, the bistable band of `railvib frc --set primary.beta=10`),
/// so that the cells hold several solutions and some are bistable. Every cell's count of stable
/// solutions must agree, with fewer Floquet evaluations.
#[test]
fn map_labels_inferred_along_branches_match_every_label_evaluated() {
    use railvib::jobs::map::{MapQuantity, MapRows, MapSpec, Measure};
    let v = job(&["primary.beta=10"]);
    let spec = MapSpec {
        speeds_kmh: (0..40).map(|i| 386.37 + 0.1 * i as f64 / 39.0).collect(),
        rows: MapRows::Wavelength(vec![2.0, 2.0001]),
        quantity: MapQuantity::Output {
            index: 0,
            measure: Measure::Max,
        },
    };
    let every = railvib::jobs::map::run(&v, &spec, &|_| {}).unwrap();
    let sampled = railvib::jobs::map::run_with(&v, &spec, 8, &|_| {}).unwrap();
    let mut inferred = 0;
    let mut bistable = 0;
    for (a, b) in every.rows.iter().zip(&sampled.rows) {
        assert_eq!(a.labels_inferred, 0);
        assert!(b.floquet_points < a.floquet_points);
        inferred += b.labels_inferred;
        for (i, (ca, cb)) in a.cells.iter().zip(&b.cells).enumerate() {
            assert_eq!(ca.solutions, cb.solutions);
            assert_eq!(
                ca.stable, cb.stable,
                "row {} cell {i}: {} stable evaluated, {} inferred",
                a.value, ca.stable, cb.stable
            );
            bistable += usize::from(ca.bistable);
        }
    }
    assert!(
        inferred > 0 && bistable > 0,
        "{inferred} inferred, {bistable} bistable"
    );
}

/// `label_only`, the map's labels, against the default settings on a curve whose monodromy the
/// axle delays keep whole (106 states): the track speed curve from 100 km/h (6.5 m slab,
/// harmonics of 0.5, 0.2 and 0.1 mm), at its points with Ω in [107, 119] rad/s
/// (399–443 km/h). There, tables of about 350 steps are not yet in the asymptotic range of
/// their error series: they gave |μ| = 1.15–1.30 with estimates of 0.01–0.08 at the 14 stable
/// points of the window, whose converged |μ| is 0.9997, and the divided estimate called those
/// points unstable. Every label must be the default's. The default's largest |μ| at the
/// point nearest Ω = 112.17 rad/s is checked against the Strang splitting at 16 384 steps, an
/// integrator that shares only the modal model with the exponential rule.
#[test]
fn label_only_gives_the_default_labels_on_the_delayed_track_curve() {
    use railvib::analysis::stability::{FloquetProblem, Integrator, StabilitySettings};
    let v = job(&[
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = 1, amplitude = 0.5}, {order = 2, amplitude = 0.2}, {order = 3, amplitude = 0.1}]",
    ]);
    let fj = speed::speed_job(&v, 100.0, 450.0).unwrap();
    assert!(fj.symmetry.is_empty(), "the delays switch the split off");
    let (mut p, modes) = railvib::harmonic::hb::build_condensed(&fj.model, &fj.hb).unwrap();
    let b = railvib::continuation::trace(&mut p, &fj.continuation, &mut Silent).unwrap();
    // The stability model `railvib map` builds.
    let fp = FloquetProblem::for_condensed(
        &modes,
        p.receptance(),
        &fj.model.attachments(),
        &fj.model.elements,
        fj.hb.harmonics,
    )
    .with_symmetry(&fj.symmetry);
    let default = StabilitySettings::default();
    let label = StabilitySettings {
        label_only: true,
        ..Default::default()
    };
    let window: Vec<_> = b
        .points
        .iter()
        .filter(|q| (107.0..=119.0).contains(&q.omega))
        .collect();
    let (mut stable, mut steps_default, mut steps_label) = (0, 0, 0);
    for q in &window {
        let d = fp.floquet(&q.unknowns, q.omega, &default).unwrap();
        let l = fp.floquet(&q.unknowns, q.omega, &label).unwrap();
        assert_eq!(
            d.is_stable(),
            l.is_stable(),
            "Ω = {:.4} rad/s: default max|μ| {:.7} ± {:.1e}, label_only {:.7} ± {:.1e} ({} steps)",
            q.omega,
            d.max_abs,
            d.error,
            l.max_abs,
            l.error,
            l.steps
        );
        stable += usize::from(d.is_stable());
        steps_default += d.steps;
        steps_label += l.steps;
    }
    eprintln!(
        "{} points, {stable} stable: {steps_default} steps with the default settings, \
         {steps_label} label-only",
        window.len()
    );
    assert!(
        window.len() >= 40 && stable >= 10 && stable < window.len(),
        "{} points, {stable} stable: the window must hold both labels",
        window.len()
    );
    let q = window
        .iter()
        .min_by(|a, b| {
            (a.omega - 112.17)
                .abs()
                .total_cmp(&(b.omega - 112.17).abs())
        })
        .unwrap();
    let d = fp.floquet(&q.unknowns, q.omega, &default).unwrap();
    let fine = StabilitySettings {
        min_steps: 16384,
        max_steps: 16384,
        ..Default::default()
    };
    let s = fp
        .clone()
        .with_integrator(Integrator::Splitting)
        .floquet(&q.unknowns, q.omega, &fine)
        .unwrap();
    eprintln!(
        "Ω = {:.4} rad/s: max|μ| {:.10} (exponential rule, {} steps), {:.10} (splitting, {} steps)",
        q.omega, d.max_abs, d.steps, s.max_abs, s.steps
    );
    assert!(d.is_stable() && (d.max_abs - s.max_abs).abs() <= 1e-6);
}

/// `speed.json`'s peaks under a harmonic-4 track excitation. With loads on HB harmonic 4 only,
/// the cubic spring maps multiples of 4 onto multiples of 4 (the products of cos 4kτ are
/// cosines of multiples of 4τ), so the exact harmonic-1 response is zero: the `*_a1` columns
/// hold round-off, which the CSV shows (below 1e-9 of the `force_max` columns), and no peak of
/// them is reported. Every reported peak names its base frequency Ω/2π and its response
/// harmonic, here 4, and the response frequency 4·Ω/2π. The x tick labels of `speed.svg`
/// (three panels over 290–340 km/h, the range of the documented slab case) stand apart by at
/// least half their glyphs' height, about a space: before, eleven labels per panel stood 2 px
/// apart and read as one string.
#[test]
fn speed_peaks_are_of_responding_columns_at_their_harmonic() {
    let mut set = vec![
        "excitation.kind=\"track\"",
        "excitation.harmonics=[{order = 4, amplitude = 0.002}]",
        "harmonic_balance.harmonics=6",
    ];
    set.extend(COIL);
    let v = job(&set);
    let r = speed::run(&v, 290.0, 340.0, &quick(), &mut Silent).unwrap();
    let dir = std::env::temp_dir().join(format!("railvib-speed-peaks-{}", std::process::id()));
    railvib::output::speed::files(&v, &r, "test")
        .unwrap()
        .commit(&dir)
        .unwrap();
    let (h, rows) = csv_of(&dir.join("speed.csv"));
    let largest = |name: &str| {
        let c = h.iter().position(|x| x == name).unwrap();
        rows.iter().map(|r| r[c].abs()).fold(0.0, f64::max)
    };
    for s in 1..=4 {
        let a1 = largest(&format!("spring{s}_force_a1"));
        let max = largest(&format!("spring{s}_force_max"));
        assert!(
            max > 0.0 && a1 <= 1e-9 * max,
            "spring {s}: {a1} against {max}"
        );
    }
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("speed.json")).unwrap()).unwrap();
    let svg = std::fs::read_to_string(dir.join("speed.svg")).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let labels = numeric_labels(&svg);
    assert!(labels.len() > 10, "{labels:?}");
    for (i, a) in labels.iter().enumerate() {
        for b in &labels[i + 1..] {
            let same_row = a.2 < b.3 && b.2 < a.3;
            let gap = 0.5 * (a.3 - a.2).max(b.3 - b.2);
            let apart = a.1 + gap <= b.0 || b.1 + gap <= a.0;
            assert!(!same_row || apart, "tick labels overlap: {a:?} and {b:?}");
        }
    }
    let peaks = j["extra"]["engineering"]["peaks"].as_object().unwrap();
    assert!(peaks.contains_key("coil_stress") && peaks.contains_key("carbody_wz"));
    for (name, p) in peaks {
        assert!(!name.ends_with("_a1"), "a peak of round-off: {name} {p}");
        let w = p["omega"].as_f64().unwrap();
        let base = p["base_frequency_hz"].as_f64().unwrap();
        let resp = p["response_frequency_hz"].as_f64().unwrap();
        assert_eq!(p["harmonic"].as_u64(), Some(4), "{name} {p}");
        assert!((base - w / (2.0 * std::f64::consts::PI)).abs() <= 1e-12 * base);
        assert!((resp - 4.0 * base).abs() <= 1e-12 * resp, "{name} {p}");
    }
    // The comfort figure names the standard whose constants it uses.
    let unit = j["extra"]["engineering"]["units"]["awb_rms"]
        .as_str()
        .unwrap();
    assert!(
        unit.contains("EN 12299") && !unit.contains("2631"),
        "{unit}"
    );
}

/// The bounding boxes `(x_min, x_max, y_min, y_max, text)` (px) of the numeric labels of an
/// SVG that railvib writes: each label is a `<path>` of glyph outlines with its text as
/// `<title>`, and every command of its `d` attribute (M, L, Q, C, Z) lists x y pairs, whose
/// extent is the label's box.
fn numeric_labels(svg: &str) -> Vec<(f64, f64, f64, f64, String)> {
    let mut out = Vec::new();
    for line in svg.lines() {
        let (Some(d), Some(t)) = (
            line.strip_prefix("<path d=\"")
                .and_then(|l| l.split('"').next()),
            line.split("<title>")
                .nth(1)
                .and_then(|t| t.split("</title>").next()),
        ) else {
            continue;
        };
        if t.parse::<f64>().is_err() {
            continue;
        }
        let nums: Vec<f64> = d
            .split(|c: char| c.is_ascii_alphabetic() || c == ' ')
            .filter_map(|x| x.parse().ok())
            .collect();
        let (mut bx, mut by) = (
            (f64::INFINITY, f64::NEG_INFINITY),
            (f64::INFINITY, f64::NEG_INFINITY),
        );
        for p in nums.chunks_exact(2) {
            bx = (bx.0.min(p[0]), bx.1.max(p[0]));
            by = (by.0.min(p[1]), by.1.max(p[1]));
        }
        out.push((bx.0, bx.1, by.0, by.1, t.to_string()));
    }
    out
}
