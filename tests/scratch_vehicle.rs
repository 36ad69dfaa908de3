use railvib::model::vehicle::*;
use railvib::hb::*;
use railvib::modal::ModeSelection;
use railvib::continuation::*;
use railvib::response::PeriodicResponse;

fn curve(p: &VehicleParams, resid: bool, lo: f64, hi: f64) -> (usize, f64, f64, Vec<f64>, usize) {
    let v = Vehicle::build(p).unwrap();
    let mut s = HbSettings::new(5);
    s.modes = ModeSelection::Count(53.min(v.dofs.total));
    s.residual_correction = resid;
    let (mut prob, _) = build_condensed(&v.model, &s).unwrap();
    let w = v.derived.omega_c3;
    let mut c = ContinuationSettings::new(lo * w, hi * w);
    c.max_points = 20000;
    let b = trace(&mut prob, &c, &mut Silent).unwrap();
    let mut peak = (0.0, 0.0);
    let mut folds = vec![];
    for pt in &b.points {
        let o = prob.outputs(&pt.unknowns, pt.omega).unwrap();
        let g = PeriodicResponse { coefficients: o[0].clone(), omega: pt.omega }.amplitude(1) / v.derived.x0;
        if g > peak.1 { peak = (pt.omega / w, g); }
        if pt.kind == PointKind::Fold { folds.push(pt.omega / w); }
    }
    (b.points.len(), peak.0, peak.1, folds, matches!(b.outcome, Outcome::Finished(_)) as usize)
}

#[test]
fn explore() {
    let variants: Vec<(&str, Box<dyn Fn(&mut VehicleParams)>, bool)> = vec![
        ("default", Box::new(|_p: &mut VehicleParams| {}), true),
        ("no-resid", Box::new(|_p: &mut VehicleParams| {}), false),
        ("no-contact", Box::new(|p: &mut VehicleParams| p.wheelset.contact = Contact::None), true),
        ("no-contact,no-resid", Box::new(|p: &mut VehicleParams| p.wheelset.contact = Contact::None), false),
        ("table1+pivot", Box::new(|p: &mut VehicleParams| { *p = VehicleParams::paper(); p.wheelset.contact = Contact::Hertz; }), true),
        ("paper(no-contact)", Box::new(|p: &mut VehicleParams| { *p = VehicleParams::paper(); }), true),
        ("paper,no-resid", Box::new(|p: &mut VehicleParams| { *p = VehicleParams::paper(); }), false),
    ];
    for (name, f, resid) in &variants {
        let mut st = VehicleParams::default(); f(&mut st); st.primary.model = PrimaryModel::Static; st.primary.beta = 0.0;
        let mut d = VehicleParams::default(); f(&mut d); d.primary.omega_s = 1.004; d.primary.beta = 0.0;
        let rs = curve(&st, *resid, 0.9, 1.1);
        let rd = curve(&d, *resid, 0.9, 1.1);
        let mut n5 = VehicleParams::default(); f(&mut n5); n5.primary.beta = 5.0;
        let r5 = curve(&n5, *resid, 0.9, 1.15);
        let mut n0 = VehicleParams::default(); f(&mut n0); n0.primary.beta = 0.0;
        let r0 = curve(&n0, *resid, 0.9, 1.15);
        println!("{name:22} static peak {:.3e}@{:.4} | ws=1.004 peak {:.3e}@{:.4} ratio {:.1} | b=0 peak {:.3e}@{:.4} | b=5 peak {:.3e}@{:.4} folds {:?} pts {} ok {}",
            rs.2, rs.1, rd.2, rd.1, rd.2/rs.2, r0.2, r0.1, r5.2, r5.1, r5.3, r5.0, r5.4);
    }
}
