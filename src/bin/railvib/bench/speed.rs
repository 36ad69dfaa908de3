//! Running speed: `speed` curves over 100–450 km/h and a speed × wavelength `map` on the
//! default vehicle (`railvib bench --only speed`).

use super::{fmt_s, timed};
use railvib::continuation::Silent;
use std::fmt::Write;
use std::time::Instant;

/// The running-speed cases: a speed curve with stability (target: 400 points in under 1 s) and
/// a 40 × 400 speed × wavelength map on two threads (target: under 30 s).
pub(crate) fn speed_cases(quick: bool) -> String {
    let mut md = String::new();
    let reps = if quick { 1 } else { 3 };
    let track = |extra: &[&str]| {
        let mut set: Vec<String> = vec![
            "vehicle.excitation.kind=\"track\"".into(),
            "vehicle.excitation.harmonics=[{order = 1, amplitude = 0.5}, {order = 2, amplitude = 0.2}, {order = 3, amplitude = 0.1}]".into(),
        ];
        set.extend(extra.iter().map(|s| s.to_string()));
        railvib::config::vehicle::load_vehicle_job(None, &set).expect("the bench configuration")
    };
    let single = railvib::jobs::frc::FrcOptions {
        search: railvib::jobs::frc::BranchSearch::Single,
        ..Default::default()
    };
    let every_branch = railvib::jobs::frc::FrcOptions {
        search: railvib::jobs::frc::BranchSearch::All,
        stability: None,
    };
    let _ = writeln!(md, "\n\n## Running speed\n\n`railvib speed` over 100–450 km/h and `railvib map`, on the default vehicle. Track: the 6.5 m slab profile with harmonics 1–3 (0.5, 0.2, 0.1 mm), whose axle delays switch the symmetry split off. Force: the paper's in-phase force read as a 6.5 m wavelength (split on). The speed-curve target (400 points with stability in < 1 s) is for the curve from the lowest speed (`--single`, with stability); the search for every branch is timed without stability. Medians of {reps} runs.\n\n| case | points | time | per point | 400 points at this rate |\n|---|---|---|---|---|");
    for (name, v, opts, lo, hi) in [
        (
            "track, 100–450 km/h, --single, stability",
            track(&[]),
            &single,
            100.0,
            450.0,
        ),
        (
            "force, 100–450 km/h, --single, stability",
            railvib::config::vehicle::load_vehicle_job(None, &[]).expect("default"),
            &single,
            100.0,
            450.0,
        ),
        (
            "track, 250–350 km/h, --single, stability",
            track(&[]),
            &single,
            250.0,
            350.0,
        ),
        (
            "track, 100–450 km/h, every branch, no stability",
            track(&[]),
            &every_branch,
            100.0,
            450.0,
        ),
    ] {
        let (t, pts) = timed(reps, || {
            let r = railvib::jobs::speed::run(&v, lo, hi, opts, &mut Silent).expect("speed curve");
            r.frc.branches.iter().map(|b| b.rows.len()).sum::<usize>()
        });
        let _ = writeln!(
            md,
            "| {name} | {pts} | {} | {} | {} |",
            fmt_s(t),
            fmt_s(t / pts as f64),
            fmt_s(400.0 * t / pts as f64)
        );
    }
    let v = track(&["vehicle.excitation.harmonics=[{order = 1, amplitude = 0.5}]"]);
    let rows = if quick { 4 } else { 40 };
    let spec = railvib::jobs::map::MapSpec {
        speeds_kmh: (0..400).map(|i| 100.0 + 350.0 * i as f64 / 399.0).collect(),
        rows: railvib::jobs::map::MapRows::Wavelength(
            (0..rows)
                .map(|i| 1.0 + 6.0 * i as f64 / (rows - 1) as f64)
                .collect(),
        ),
        quantity: railvib::jobs::map::MapQuantity::Output {
            index: v
                .job
                .model
                .outputs
                .iter()
                .position(|o| o.name == "spring1_mid")
                .unwrap_or(0),
            measure: railvib::jobs::map::Measure::Max,
        },
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("thread pool");
    let t0 = Instant::now();
    let r = pool
        .install(|| railvib::jobs::map::run(&v, &spec, &|_| {}))
        .expect("map");
    let t = t0.elapsed().as_secs_f64();
    let points: usize = r.rows.iter().map(|x| x.points).sum();
    let floquet: usize = r.rows.iter().map(|x| x.floquet_points).sum();
    let bistable: usize = r
        .rows
        .iter()
        .map(|x| x.cells.iter().filter(|c| c.bistable).count())
        .sum();
    let _ = writeln!(md, "\n`railvib map --speed 100:450:400 --wavelength 1.0:7.0:{rows}` (one 0.5 mm harmonic, spring 1's middle block), two threads, one run: {} ({} rows × 400 cells; target for 40 rows < 30 s); {points} continuation points, {floquet} Floquet evaluations (only where a cell holds two or more solutions), {bistable} bistable cells.", fmt_s(t), rows);
    md
}
