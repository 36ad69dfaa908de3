//! The nonlinear Hertz contact (`wheelset.contact = "hertz_nonlinear"`) on the vehicle:
//! - at small amplitude it reproduces the linear `hertz` contact within the effect of Hertz's
//!   curvature, estimated from the second-order term `F″ δ²/2`, `F″ = 0.75 C_H δ_s^{−1/2}`;
//! - at a contact-loss point the harmonic-balance orbit against the time integration of the
//!   full model (HHT-α, every mode, the law clipped at lift-off sample by sample): the wheel is
//!   off the rail for the same fraction of the period, and the contact force is never negative;
//! - on the flexible track the contact element reaches the rail displacement;
//! - the bad inputs: too few AFT samples, an inconsistent `contact_stiffness`, a wheel radius
//!   outside Zhai's range, a track that deflects too much under the axle load.

use railvib::continuation::{solve_at, Scaling};
use railvib::harmonic::hb::{build_condensed, CondensedHb, HbProblem, HbSettings};
use railvib::harmonic::newton::NewtonSettings;
use railvib::harmonic::response::PeriodicResponse;
use railvib::model::excitation::{ExcitationKind, ProfileHarmonic};
use railvib::model::nonlinear::hertz_static_compression;
use railvib::model::vehicle::{
    wheelset_output_name, Contact, PrimaryModel, Vehicle, VehicleParams,
};
use railvib::modes::modal::ModalBasis;
use railvib::reference::timedomain::TimeSettings;

/// The default vehicle with static primary springs and no cubic hardening (β = 0), so that the
/// contact is the only nonlinearity, on one harmonic of a rail profile of `amplitude` mm, with
/// modal damping `xi`.
fn params(contact: Contact, amplitude: f64, xi: f64) -> VehicleParams {
    let mut p = VehicleParams::default();
    p.wheelset.contact = contact;
    if contact == Contact::Hertz {
        // The linear contact at the tangent of Hertz's law, as hertz_nonlinear derives it.
        let mut q = p.clone();
        q.wheelset.contact = Contact::HertzNonlinear;
        q.primary.model = PrimaryModel::Static;
        q.primary.beta = 0.0;
        p.wheelset.contact_stiffness = Vehicle::build(&q)
            .unwrap()
            .params
            .wheelset
            .contact_stiffness;
    }
    p.primary.model = PrimaryModel::Static;
    p.primary.beta = 0.0;
    p.damping.xi0 = xi;
    p.excitation.kind = ExcitationKind::Track;
    p.excitation.harmonics = vec![ProfileHarmonic {
        order: 1,
        amplitude,
        phase: 0.0,
    }];
    p
}

fn newton() -> NewtonSettings {
    NewtonSettings {
        max_iterations: 60,
        tolerance: 1e-11,
    }
}

fn scaling(omega: f64) -> Scaling {
    Scaling {
        unknowns: 1e-4,
        omega,
        residual: 1e-4,
    }
}

/// The harmonic-balance solution at `omega` of the vehicle at `amplitude` mm, reached by
/// raising the amplitude in `steps` steps (each solve starts from the last).
fn solve(
    contact: Contact,
    amplitude: f64,
    xi: f64,
    h: usize,
    omega: f64,
    steps: usize,
) -> (Vehicle, CondensedHb, ModalBasis, Vec<f64>) {
    let mut guess: Option<Vec<f64>> = None;
    for i in 1..=steps {
        let a = amplitude * i as f64 / steps as f64;
        let v = Vehicle::build(&params(contact, a, xi)).unwrap();
        let (mut p, modes) = build_condensed(&v.model, &HbSettings::new(h)).unwrap();
        let g = guess.unwrap_or_else(|| vec![0.0; p.unknowns()]);
        let (x, _) = solve_at(&mut p, omega, &g, scaling(omega), &newton())
            .unwrap_or_else(|e| panic!("{a} mm: {e}"));
        if i == steps {
            return (v, p, modes, x);
        }
        guess = Some(x);
    }
    unreachable!("steps ≥ 1")
}

fn output(v: &Vehicle, outs: &[Vec<f64>], name: &str) -> Vec<f64> {
    let i = v
        .model
        .outputs
        .iter()
        .position(|o| o.name == name)
        .expect("output");
    outs[i].clone()
}

fn amp(c: &[f64], k: usize) -> f64 {
    c[2 * k - 1].hypot(c[2 * k])
}

/// Small amplitude: with the compression's fundamental D₁ the element carries
/// `f ≈ F″ δ²/2`, a fraction `ε = F″|D₁|/(2 k_H) = |D₁|/(4 δ_s)` of the linear contact force
/// (`k_H = 1.5 C_H δ_s^{1/2}`, `F″ = 0.75 C_H δ_s^{−1/2}`). That term lies at harmonics 0 and 2,
/// so the fundamental of every output moves only at order ε² and harmonic 2 appears at order
/// ε (relative to the fundamental): both must scale with the amplitude as ε² and ε do (×4 and
/// ×2 when the amplitude doubles, within 10 %: the next terms are O(ε) smaller), stay below
/// ε² and 2ε, and the linear model has no harmonic 2 at all.
#[test]
fn small_amplitude_reproduces_the_linear_contact_within_the_curvature() {
    // 60 Hz: between the car-body modes and the wheelset-on-contact resonance (~175 Hz).
    let omega = 2.0 * std::f64::consts::PI * 60.0;
    let h = 3;
    let mut seen = Vec::new();
    for amplitude in [0.004, 0.008] {
        let (vl, mut pl, _, xl) = solve(Contact::Hertz, amplitude, 0.02, h, omega, 1);
        let (vn, mut pn, _, xn) = solve(Contact::HertzNonlinear, amplitude, 0.02, h, omega, 1);
        let law = vn.contact_law().unwrap();
        let ds = -law.lift_off();
        let name = wheelset_output_name(1);
        let zl = output(&vl, &pl.outputs(&xl, omega).unwrap(), &name);
        let zn = output(&vn, &pn.outputs(&xn, omega).unwrap(), &name);
        // The compression's fundamental on wheelset 1: r − z_w.
        let r = vn.irregularity(h)[0].clone();
        let d1 = (r[1] - zn[1]).hypot(r[2] - zn[2]);
        let eps = d1 / (4.0 * ds);
        let moved = (amp(&zn, 1) - amp(&zl, 1)).abs() / amp(&zl, 1);
        let second = amp(&zn, 2) / amp(&zn, 1);
        eprintln!(
            "a = {amplitude} mm: δ_s = {ds:e} m, |D1| = {d1:e} m, ε = {eps:e}, \
             fundamental moved {moved:e}, harmonic 2 / 1 = {second:e}"
        );
        assert!(
            amp(&zl, 2) < 1e-12 * amp(&zl, 1),
            "the linear model is linear"
        );
        assert!(eps < 0.05, "small amplitude: ε = {eps}");
        assert!(
            moved < eps * eps,
            "fundamental moved {moved:e}, ε² = {:e}",
            eps * eps
        );
        assert!(second < 2.0 * eps, "harmonic 2 {second:e}, ε = {eps:e}");
        seen.push((moved, second));
    }
    let (m_ratio, s_ratio) = (seen[1].0 / seen[0].0, seen[1].1 / seen[0].1);
    eprintln!("doubling the amplitude: fundamental shift ×{m_ratio:.3}, harmonic 2 ×{s_ratio:.3}");
    assert!((s_ratio / 2.0 - 1.0).abs() < 0.1, "harmonic 2 ×{s_ratio}");
    assert!(
        (m_ratio / 4.0 - 1.0).abs() < 0.1,
        "fundamental shift ×{m_ratio}"
    );
}

/// Fraction of the period (on a grid of `n` phases) where the wheel is off the rail,
/// `r − z_w < −δ_s`, and the smallest total contact force there `C_H (δ_s + δ)₊^{3/2}`.
fn lift_off_fraction(r: &[f64], z: &PeriodicResponse, ds: f64, n: usize) -> f64 {
    let rr = PeriodicResponse {
        coefficients: r.to_vec(),
        omega: z.omega,
    };
    let off = (0..n)
        .filter(|&i| {
            let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64 / z.omega;
            rr.value_at(t) - z.value_at(t) < -ds
        })
        .count();
    off as f64 / n as f64
}

/// Contact loss at 250 Hz under 0.05 mm of irregularity: above the wheelset's contact
/// resonance (about 175 Hz on the rigid rail) the wheelset moves against the rail
/// (z_w ≈ −1.2 r), so the compression is about 2.2 r and its dynamic force 2.2 k_H r ≈ 270 kN
/// against a static 143 kN; above the resonance the softening of the lift-off moves the
/// response away from it, so the amplitude can be raised in steps without a fold. The
/// harmonic-balance orbit (H = 25, the default 16·(2H+1) AFT samples) against the full model
/// integrated in time (HHT-α, 512 steps a period, every mode, from the HB orbit to steady
/// state): the two share the element law only. Measured: the wheel is off the rail for
/// 0.2126 of the period in both (difference below 1e-4), the first harmonic of the bounce
/// agrees within 4e-5. Asserted: the fraction within 0.005 on every wheelset (two grid
/// samples of the 512 steps), the first harmonic within 1e-3, and the contact force of the
/// time integration never negative.
#[test]
fn lift_off_against_time_integration() {
    let omega = 2.0 * std::f64::consts::PI * 250.0;
    let h = 25;
    let (v, mut p, modes, x) = solve(Contact::HertzNonlinear, 0.05, 0.02, h, omega, 10);
    let law = v.contact_law().unwrap();
    let ds = hertz_static_compression(
        railvib::model::contact::wheelset_coefficient(v.params.wheelset.wheel_radius),
        law.static_load(),
    );
    let hb = HbSettings::new(h);
    let outs = p.outputs(&x, omega).unwrap();
    let (start, _) = railvib::jobs::verify::start_state(
        &v.model,
        &hb,
        &mut p,
        &modes,
        &x,
        omega,
        scaling(omega),
    )
    .unwrap();
    let settings = TimeSettings {
        steps_per_period: 512,
        max_periods: 200,
        min_periods: 5,
        tolerance: 1e-7,
        ..TimeSettings::default()
    };
    let ss = railvib::jobs::verify::full_model_steady_state(
        &v.model, &modes, omega, &start, 100, &settings,
    );
    eprintln!(
        "time integration: {} periods, change per period {:e}",
        ss.periods, ss.change
    );
    assert!(
        ss.change < 1e-5,
        "time integration not steady: {}",
        ss.change
    );
    let irr = v.irregularity(100);
    let mut lifted = false;
    for (s, irr_s) in irr.iter().enumerate() {
        let name = wheelset_output_name(s + 1);
        let zh = PeriodicResponse {
            coefficients: output(&v, &outs, &name),
            omega,
        };
        let zt = ss.outputs[v.model.outputs.iter().position(|o| o.name == name).unwrap()].clone();
        let fh = lift_off_fraction(&irr_s[..2 * h + 1], &zh, ds, 4096);
        let ft = lift_off_fraction(irr_s, &zt, ds, 4096);
        let first =
            (amp(&zh.coefficients, 1) - amp(&zt.coefficients, 1)).abs() / amp(&zt.coefficients, 1);
        eprintln!(
            "wheelset {}: off the rail {fh:.6} (HB) vs {ft:.6} (time), first harmonic {first:e}",
            s + 1
        );
        lifted |= fh > 0.05;
        assert!((fh - ft).abs() < 0.005, "wheelset {}: {fh} vs {ft}", s + 1);
        assert!(first < 1e-3, "wheelset {}: {first}", s + 1);
        // The total contact force of the time-domain orbit, the linear tangent spring plus the
        // model's contact element at its coordinate q = −z_w with the irregularity its input:
        // W + k_H δ + f(δ) = C_H (δ_s + δ)₊^{3/2}, never negative (to the rounding of W).
        let e = &v.model.elements[v
            .model
            .elements
            .iter()
            .position(|e| e.name == format!("contact{}", s + 1))
            .unwrap()];
        let rr = PeriodicResponse {
            coefficients: irr_s.clone(),
            omega,
        };
        let kh = v.params.wheelset.contact_stiffness;
        let mut fmin = f64::INFINITY;
        for i in 0..4096 {
            let t = 2.0 * std::f64::consts::PI * i as f64 / 4096.0 / omega;
            let q = -zt.value_at(t);
            let (f, _, _) = e.evaluate_at(q, 0.0, omega * t, omega);
            let total = law.static_load() + kh * (q + rr.value_at(t)) + f;
            fmin = fmin.min(total);
        }
        assert!(
            fmin >= -1e-9 * law.static_load(),
            "negative contact force {fmin}"
        );
    }
    assert!(lifted, "the case must lose contact");
}

fn load_error(text: &str) -> railvib::config::ConfigError {
    match railvib::config::load_str(text, "hertz.toml", std::path::Path::new("")) {
        Err(e) => e,
        Ok(_) => panic!("accepted:\n{text}"),
    }
}

/// Every bad input of `hertz_nonlinear` is refused with the key and the allowed range: too few
/// AFT samples for the non-smooth contact, a `contact_stiffness` that disagrees with the
/// tangent, a wheel radius outside Zhai's range, and a track that deflects more than 10 mm
/// under the axle load. A `contact_stiffness` within 1 % of the tangent is taken, and then
/// replaced by the tangent.
#[test]
fn bad_inputs_name_their_key_and_range() {
    let base = "[vehicle.wheelset]\ncontact = \"hertz_nonlinear\"\n";
    let e = load_error(&format!(
        "{base}[harmonic_balance]\nharmonics = 5\ntime_samples = 64\n"
    ));
    assert_eq!(e.key, "harmonic_balance.time_samples");
    let text = e.to_string();
    assert!(
        text.contains("88") && text.contains("hertz_nonlinear"),
        "{text}"
    );
    let e = load_error(&format!("{base}contact_stiffness = 3.0e9\n"));
    assert_eq!(e.key, "vehicle.wheelset.contact_stiffness");
    assert!(e.to_string().contains("tangent"), "{e}");
    let e = load_error(&format!("{base}wheel_radius = 2.0\n"));
    assert_eq!(e.key, "vehicle.wheelset.wheel_radius");
    assert!(e.to_string().contains("0.8"), "{e}");
    let e = load_error(&format!(
        "{base}[vehicle.track]\nenabled = true\nfoundation = \"rigid\"\n\
         [vehicle.track.pad]\nstiffness = 1.0e4\n"
    ));
    assert_eq!(e.key, "vehicle.track", "{e}");
    assert!(e.to_string().contains("0.01"), "{e}");
    // Within 1 % of the tangent: accepted, and the model carries the tangent itself.
    let loaded = railvib::config::load_str(
        &format!("{base}contact_stiffness = 2.44e9\n"),
        "h.toml",
        std::path::Path::new(""),
    )
    .unwrap();
    let v = loaded.vehicle().unwrap();
    let law = v.contact_law().unwrap();
    assert!((v.params.wheelset.contact_stiffness - law.tangent()).abs() < 1e-9 * law.tangent());
    // The default time samples are accepted.
    railvib::config::load_str(base, "h.toml", std::path::Path::new("")).unwrap();
}

/// On the flexible track the contact element's coordinate is `u_s − z_w`: the rail
/// displacement is the extended coordinate N + s of the coupled model.
#[test]
fn on_the_track_the_contact_reaches_the_rail() {
    let mut p = params(Contact::HertzNonlinear, 0.1, 0.02);
    p.track.enabled = true;
    let v = Vehicle::build(&p).unwrap();
    let n = v.dofs.total;
    for s in 0..4 {
        let e = v
            .model
            .elements
            .iter()
            .find(|e| e.name == format!("contact{}", s + 1))
            .unwrap();
        let mut entries = e.weights.entries().to_vec();
        entries.sort_by_key(|&(i, _)| i);
        assert_eq!(entries, vec![(v.dofs.wheelset[s], -1.0), (n + s, 1.0)]);
    }
    // And the coupled problem solves: at small amplitude, as the linear contact on the same
    // track does, within ε = |D₁|/(4δ_s) ≈ 1e-3 (the rail moves too, so D₁ is bounded by r).
    let omega = 2.0 * std::f64::consts::PI * 60.0;
    let fundamental = |contact| {
        let mut p = params(contact, 0.004, 0.02);
        p.track.enabled = true;
        let v = Vehicle::build(&p).unwrap();
        let (mut pr, _) = build_condensed(&v.model, &HbSettings::new(3)).unwrap();
        let g = vec![0.0; pr.unknowns()];
        let (x, _) = solve_at(&mut pr, omega, &g, scaling(omega), &newton()).unwrap();
        amp(
            &output(
                &v,
                &pr.outputs(&x, omega).unwrap(),
                &wheelset_output_name(1),
            ),
            1,
        )
    };
    let (lin, non) = (
        fundamental(Contact::Hertz),
        fundamental(Contact::HertzNonlinear),
    );
    eprintln!("flexible track, 60 Hz, 4 µm: |z_w1| {lin:e} (hertz) vs {non:e} (hertz_nonlinear)");
    assert!((lin - non).abs() < 1e-3 * lin, "{lin} vs {non}");
}

/// The lift-off case of [`lift_off_against_time_integration`] (21 % of the period off the
/// rail) converges in the AFT samples and in H. AFT: the contact element's force coefficients
/// at N = 4, 8, 16, 32 × (2H+1) samples against N = 2¹⁶ (the force is C¹ with a jump of its
/// curvature, so the error falls about as N^{−2.5}; measured 1.1e-6, 1.9e-7, 3.0e-8 and
/// 4.2e-9 W); at the minimum 8·(2H+1) that `hertz_nonlinear` accepts it must be below 1e-6 W. H: the fraction off the rail and the
/// bounce's first harmonic at H = 9, 11, …, 23 against H = 25, the differences falling as H
/// grows (each H+2 step at most as large as the one before, over the pairs).
#[test]
fn lift_off_converges_in_samples_and_harmonics() {
    use railvib::harmonic::aft::{coefficient_count, AftPlan};
    let omega = 2.0 * std::f64::consts::PI * 250.0;
    let run = |h: usize| {
        let (v, mut p, _, x) = solve(Contact::HertzNonlinear, 0.05, 0.02, h, omega, 10);
        let law = v.contact_law().unwrap();
        let ds = -law.lift_off();
        let z = PeriodicResponse {
            coefficients: output(&v, &p.outputs(&x, omega).unwrap(), &wheelset_output_name(1)),
            omega,
        };
        let frac = lift_off_fraction(&v.irregularity(h)[0], &z, ds, 8192);
        (v, x, frac, amp(&z.coefficients, 1))
    };
    let h = 25;
    let (v, x, frac_ref, z_ref) = run(h);
    let nc = coefficient_count(h);
    let l = v
        .model
        .elements
        .iter()
        .position(|e| e.name == "contact1")
        .unwrap();
    let e = &v.model.elements[l];
    let q = &x[l * nc..(l + 1) * nc];
    let w = v.contact_law().unwrap().static_load();
    let forces = |n: usize| {
        let mut plan = AftPlan::new(h, n).unwrap();
        let mut f = vec![0.0; nc];
        plan.element_forces(e, q, omega, &mut f, None, None);
        f
    };
    let reference = forces(1 << 16);
    let mut last = f64::INFINITY;
    for m in [4usize, 8, 16, 32] {
        let n = m * (2 * h + 1);
        let err = forces(n)
            .iter()
            .zip(&reference)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()))
            / w;
        eprintln!("AFT N = {n} ({m}·(2H+1)): max force-coefficient error {err:e} W");
        assert!(err < last, "the AFT error must fall with N");
        if m == 8 {
            assert!(err < 1e-6, "at the minimum sample count: {err:e} W");
        }
        last = err;
    }
    let mut diffs = Vec::new();
    for hh in (9..h).step_by(2) {
        let (_, _, frac, z1) = run(hh);
        let d = ((frac - frac_ref).abs(), (z1 - z_ref).abs() / z_ref);
        eprintln!(
            "H = {hh}: off the rail {frac:.6} (H = 25: {frac_ref:.6}), first harmonic differs {:e}",
            d.1
        );
        diffs.push(d);
    }
    // Convergence over pairs of H+2 steps: the first-harmonic difference at least halves from
    // H = 9 to H = 23, and the fraction off the rail is within 0.005 from H = 15 on.
    assert!(diffs.last().unwrap().1 < 0.5 * diffs[0].1, "{diffs:?}");
    for (i, d) in diffs.iter().enumerate() {
        if 9 + 2 * i >= 15 {
            assert!(d.0 < 0.005, "H = {}: {d:?}", 9 + 2 * i);
        }
    }
}
