//! Engineering outputs of the vehicle: spring forces against the spring law, the chain's
//! force below surge against the static spring, the coil geometry's K_pz, and the units of
//! the accelerations.

use railvib::analysis::engineering::Layout;
use railvib::config::vehicle::load_vehicle_job;
use railvib::continuation::Silent;
use railvib::jobs::frc::{run, BranchSearch, FrcOptions, FrcResult};
use railvib::output::engineering::columns;

fn traced(sets: &[&str]) -> (railvib::config::vehicle::VehicleJob, FrcResult) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let job = load_vehicle_job(None, &sets).unwrap();
    let options = FrcOptions {
        search: BranchSearch::Single,
        stability: None,
    };
    let r = run(&job.job, &options, &mut Silent).unwrap();
    (job, r)
}

const COIL: [&str; 4] = [
    "vehicle.primary.coil.wire_diameter=0.04",
    "vehicle.primary.coil.mean_diameter=0.2",
    "vehicle.primary.coil.active_coils=5.3",
    "vehicle.primary.coil.count=4",
];

/// Static spring, β = 0: the force is K_pz times the relative displacement, coefficient by
/// coefficient, to rounding (a few ulps of the product); K_pz is the coils' Σ G d⁴/(8 D³ n_a)
/// (4 coils of d = 40 mm, D = 200 mm, n_a = 5.3, G = 79.2 GPa: 4 · 5.9797e5 N/m).
#[test]
fn static_spring_force_is_kpz_times_deflection() {
    let mut sets = vec![
        "vehicle.primary.model=\"static\"",
        "vehicle.primary.beta=0.0",
        "continuation.omega_norm_start=0.9",
        "continuation.omega_norm_end=0.95",
    ];
    sets.extend(COIL);
    let (job, r) = traced(&sets);
    let v = &job.vehicle;
    let g = 206.0e9 / 2.6; // E/(2(1+ν)), E = 206 GPa, ν = 0.3
    let k = 4.0 * g * 0.04f64.powi(4) / (8.0 * 0.2f64.powi(3) * 5.3);
    assert!((v.params.primary.stiffness / k - 1.0).abs() < 1e-8);
    let layout = Layout::new(v, &r.output_names).unwrap();
    let rel = r.output_names.iter().position(|n| n == "spring1").unwrap();
    for (_, row) in r.rows() {
        let f = layout.spring_force(&row.outputs, 0);
        assert_eq!(f.links.len(), 1);
        for (a, d) in f.links[0]
            .coefficients
            .iter()
            .zip(&row.outputs[rel].coefficients)
        {
            let want = v.params.primary.stiffness * d;
            assert!((a - want).abs() <= 4.0 * f64::EPSILON * want.abs().max(1e-300));
        }
    }
}

/// The dispersed chain far below its surge frequency (Ω ≈ 0.02 ω̄): every link carries
/// nearly the same force, and the wheelset end's matches the static spring's at the same Ω.
/// What separates them is the chain's own inertia: the ends' forces differ by the blocks'
/// inertial force, about m_s Ω² |u_mid| (u_mid the middle block's amplitude, the blocks moving
/// nearly together), and the static spring lacks that mass. So both differences, relative to
/// the force, are bounded by ε = 2 m_s Ω² |u_mid| / F, and ε itself is small (≈ 1 % here).
#[test]
fn chain_force_is_uniform_below_surge_and_matches_the_static_spring() {
    let range = [
        "continuation.omega_norm_start=0.02",
        "continuation.omega_norm_end=0.021",
        "vehicle.primary.blocks=10",
        "vehicle.primary.beta=0.0",
    ];
    let (jd, rd) = traced(&range);
    let mut st = range.to_vec();
    st.push("vehicle.primary.model=\"static\"");
    let (js, rs) = traced(&st);
    let ld = Layout::new(&jd.vehicle, &rd.output_names).unwrap();
    let ls = Layout::new(&js.vehicle, &rs.output_names).unwrap();
    let (row_d, row_s) = (&rd.branches[0].rows[0], &rs.branches[0].rows[0]);
    assert!((row_d.omega / row_s.omega - 1.0).abs() < 1e-12);
    let fd = ld.spring_force(&row_d.outputs, 0);
    let amps: Vec<f64> = fd.links.iter().map(|l| l.amplitude(1)).collect();
    let (lo, hi) = amps
        .iter()
        .fold((f64::INFINITY, 0.0f64), |a, &x| (a.0.min(x), a.1.max(x)));
    let mid = rd
        .output_names
        .iter()
        .position(|n| n == "spring1_mid")
        .unwrap();
    let w = row_d.omega;
    let eps = 2.0 * jd.vehicle.derived.spring_mass * w * w * row_d.outputs[mid].amplitude(1) / lo;
    assert!(eps < 0.05, "ε = {eps}");
    assert!(hi / lo - 1.0 < eps, "{amps:?}, ε = {eps}");
    let fs = ls.spring_force(&row_s.outputs, 0).end_a1();
    assert!(
        (fd.end_a1() / fs - 1.0).abs() < eps,
        "{} against {fs}, ε = {eps}",
        fd.end_a1()
    );
}

/// Units: the acceleration columns are Ω² times the displacement amplitude in m (so m/s²);
/// Wz and the Wb rms are finite and positive; the force columns are in N (a wheelset's spring
/// force ≈ K_pz |Δ| for β = 0, static spring).
#[test]
fn columns_are_in_si_units() {
    let (job, r) = traced(&[
        "continuation.omega_norm_start=0.9",
        "continuation.omega_norm_end=0.92",
        "vehicle.primary.blocks=10",
    ]);
    let cols = columns(&r, &job.vehicle);
    let col = |h: &str| &cols.iter().find(|c| c.header == h).unwrap().values;
    let ci = r.output_names.iter().position(|n| n == "carbody").unwrap();
    for (i, (_, row)) in r.rows().enumerate() {
        let want = row.omega * row.omega * row.outputs[ci].amplitude(1);
        assert!((col("carbody_acc_a1")[i] / want - 1.0).abs() < 1e-12);
        assert!(col("carbody_wz")[i] > 0.0 && col("carbody_awb_rms")[i] > 0.0);
    }
    assert!(!cols.iter().any(|c| c.header.starts_with("coil_")));
}
