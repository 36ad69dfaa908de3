use railvib::continuation::*;
use railvib::frc::*;
use railvib::hb::*;
use railvib::modal::ModeSelection;
use railvib::model::vehicle::*;
use railvib::response::PeriodicResponse;

fn peak(
    p: &VehicleParams,
    resid: bool,
    lo: f64,
    hi: f64,
    out: usize,
) -> (f64, f64, usize, Vec<f64>, f64) {
    let v = Vehicle::build(p).unwrap();
    let mut s = HbSettings::new(5);
    s.modes = ModeSelection::Count(53.min(v.dofs.total));
    s.residual_correction = resid;
    let (mut prob, _) = build_condensed(&v.model, &s).unwrap();
    let w = v.derived.omega_c3;
    let c = ContinuationSettings::new(lo * w, hi * w);
    let brs = trace_branches(&mut prob, &c, BranchSearch::All, &mut Silent).unwrap();
    let mut pk = (0.0, 0.0);
    let mut folds = vec![];
    let mut maxspring: f64 = 0.0;
    for (_, b) in &brs {
        for pt in &b.points {
            let o = prob.outputs(&pt.unknowns, pt.omega).unwrap();
            let g = PeriodicResponse {
                coefficients: o[out].clone(),
                omega: pt.omega,
            }
            .amplitude(1)
                / v.derived.x0;
            let sp = PeriodicResponse {
                coefficients: o[3].clone(),
                omega: pt.omega,
            }
            .amplitude(1)
                / v.derived.x0;
            maxspring = maxspring.max(sp);
            if g > pk.1 {
                pk = (pt.omega / w, g);
            }
            if pt.kind == PointKind::Fold {
                folds.push((pt.omega / w * 1e4).round() / 1e4);
            }
        }
    }
    (pk.0, pk.1, brs.len(), folds, maxspring)
}

#[test]
fn scan() {
    let base: Vec<(&str, VehicleParams, bool)> = vec![
        ("crh3", VehicleParams::default(), true),
        (
            "crh3-nocontact",
            {
                let mut p = VehicleParams::default();
                p.wheelset.contact = Contact::None;
                p
            },
            true,
        ),
        ("paper", VehicleParams::paper(), true),
        ("paper-noresid", VehicleParams::paper(), false),
    ];
    for (name, p0, resid) in &base {
        let mut st = p0.clone();
        st.primary.model = PrimaryModel::Static;
        st.primary.beta = 0.0;
        let s = peak(&st, *resid, 0.9, 1.1, 0);
        print!("{name:16} static {:.3e}@{:.4} | ratio by ws:", s.1, s.0);
        for ws in [0.98, 0.99, 0.995, 1.0, 1.002, 1.004, 1.01, 1.02] {
            let mut d = p0.clone();
            d.primary.omega_s = ws;
            d.primary.beta = 0.0;
            let r = peak(&d, *resid, 0.9, 1.1, 0);
            print!(" {ws}:{:.1}", r.1 / s.1);
        }
        println!();
        for beta in [0.0, 2.0, 5.0, 10.0] {
            let mut d = p0.clone();
            d.primary.beta = beta;
            let r = peak(&d, *resid, 0.9, 1.15, 0);
            println!(
                "   beta {beta}: peak {:.3e}@{:.4} branches {} folds {:?} max spring q/x0 {:.3}",
                r.1, r.0, r.2, r.3, r.4
            );
        }
    }
}
