//! The flexible track's cost: the same `speed` curve on the rigid rail, on the continuous
//! track and on discrete support, side by side (`railvib bench --only track`).

use super::{fmt_s, timed};
use railvib::continuation::Silent;
use railvib::model::track::cache::CachedTrack;
use railvib::model::track::{build, Support, TrackParams, TrackReceptance};
use std::fmt::Write;
use std::sync::Arc;

/// The speed curve over 100–450 km/h under the slab profile (every branch, no stability: the
/// Floquet analysis does not include the track) on the rigid rail, on the default
/// `[vehicle.track]` with continuous support (the layered wavenumber integral) and with
/// discrete support (the finite rail on seats, averaged over the bay), each track behind the
/// certified frequency table that `[vehicle.track]` uses, built afresh in every run (targets:
/// at most 1.5× and 3× the rigid rail's time).
pub(crate) fn track_cases(quick: bool) -> String {
    let mut md = String::new();
    let reps = if quick { 1 } else { 3 };
    let set: Vec<String> = vec![
        "vehicle.excitation.kind=\"track\"".into(),
        "vehicle.excitation.harmonics=[{order = 1, amplitude = 0.5}, {order = 2, amplitude = 0.2}, {order = 3, amplitude = 0.1}]".into(),
    ];
    let rigid =
        railvib::config::vehicle::load_vehicle_job(None, &set).expect("the bench configuration");
    let options = railvib::jobs::frc::FrcOptions {
        search: railvib::jobs::frc::BranchSearch::All,
        stability: None,
    };
    let _ = writeln!(md, "\n\n## Flexible track\n\n`railvib speed` over 100–450 km/h on the default vehicle under the 6.5 m slab profile (harmonics 1–3: 0.5, 0.2, 0.1 mm), every branch, without stability (the Floquet analysis does not include the track yet), on the rigid rail and on the default `[vehicle.track]` (CHN60 rail on 50 MN/m pads every 0.65 m on the CRTS II slab, docs/track.md) with continuous and with discrete support; the rail displacements under the four wheelsets are condensed coordinates. Each track answers through the certified receptance table (docs/track.md, \"The receptance cache\"), built afresh in every run and included in the time. Targets: continuous at most 1.5×, discrete at most 3× the rigid rail. Medians of {reps} runs.\n\n| case | points | time | per point | table: intervals, track evaluations, build time |\n|---|---|---|---|---|");
    let mut per_point = Vec::new();
    let mut totals = Vec::new();
    let cases: [(&str, Option<Support>); 3] = [
        ("rigid rail", None),
        ("continuous support", Some(Support::Continuous)),
        ("discrete support", Some(Support::Discrete)),
    ];
    for (name, support) in cases {
        let mut table = String::from("—");
        let (t, pts) = timed(reps, || {
            let mut v = rigid.clone();
            let cache = support.map(|support| {
                let p = TrackParams {
                    enabled: true,
                    support,
                    ..TrackParams::default()
                };
                let direct: Arc<dyn TrackReceptance> = Arc::from(build(&p, 0.0));
                let cache = Arc::new(CachedTrack::new(direct));
                v.stand_on_track(cache.clone())
                    .expect("the default vehicle has a contact spring");
                cache
            });
            let r = railvib::jobs::speed::run(&v, 100.0, 450.0, &options, &mut Silent)
                .expect("speed curve");
            if let Some(c) = cache {
                let s = c.stats();
                table = format!(
                    "{}, {}, {}",
                    s.intervals,
                    s.evaluations,
                    fmt_s(s.build_time.as_secs_f64())
                );
            }
            r.frc.branches.iter().map(|b| b.rows.len()).sum::<usize>()
        });
        per_point.push(t / pts as f64);
        totals.push(t);
        let _ = writeln!(
            md,
            "| {name} | {pts} | {} | {} | {table} |",
            fmt_s(t),
            fmt_s(t / pts as f64)
        );
    }
    let _ = writeln!(
        md,
        "\nRatios over the rigid rail: continuous {:.2}× for the curve ({:.2}× per point), \
         discrete {:.2}× ({:.2}× per point).",
        totals[1] / totals[0],
        per_point[1] / per_point[0],
        totals[2] / totals[0],
        per_point[2] / per_point[0]
    );
    md
}
