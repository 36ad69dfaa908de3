//! Branch search on a problem without symmetry: the default vehicle under the 6.5 m slab
//! profile with harmonics 1–3, whose axle delays break the fore–aft symmetry. The search must
//! trace each branch once, switch at no "branch point", and still hold every solution that
//! the former search (switching at every sign change of the bordered determinant, both ways,
//! without checking a start before tracing it) found.

use railvib::config::vehicle::load_vehicle_job;
use railvib::continuation::{self, distance_to_polyline, Branch, Outcome, Silent, StopReason};
use railvib::harmonic::hb::build_condensed;
use railvib::jobs::frc::{self, BranchOrigin, BranchSearch, FrcOptions};

/// Distance (scaled units) within which a point lies on a branch: the search's own
/// `ON_BRANCH` (1.5e-3, documented in `src/jobs/frc.rs`: above the polyline's chord error, below
/// the first step of a new branch).
const ON_BRANCH: f64 = 1.5e-3;

fn track_job(from: f64, to: f64) -> railvib::config::FrcJob {
    let set: Vec<String> = railvib::config::vehicle_overrides(&[
        "excitation.kind=\"track\"".to_string(),
        "excitation.harmonics=[{order = 1, amplitude = 0.5}, {order = 2, amplitude = 0.2}, {order = 3, amplitude = 0.1}]".to_string(),
    ]);
    let v = load_vehicle_job(None, &set).unwrap();
    railvib::jobs::speed::speed_job(&v, from, to).unwrap()
}

/// The former search, rebuilt from the library's pieces: the starts from the ends and the
/// resonances, then at every sign change of the bordered determinant on them a branch traced
/// one way along each sense of the null vector, kept when its first point is on no branch
/// kept so far.
fn former_search(
    p: &mut railvib::harmonic::hb::CondensedHb,
    job: &railvib::config::FrcJob,
) -> Vec<Branch> {
    let found = frc::trace_branches(p, &job.continuation, BranchSearch::All, &mut Silent).unwrap();
    let mut out: Vec<Branch> = found.iter().map(|(_, b)| b.clone()).collect();
    let h = job.hb.harmonics;
    for (_, parent) in &found {
        let bps = railvib::analysis::branching::branch_points(
            p,
            parent,
            &[],
            h,
            &job.continuation.newton,
        )
        .unwrap();
        for bp in bps {
            for sign in [1.0, -1.0] {
                let d: Vec<f64> = bp.direction.iter().map(|v| v * sign).collect();
                let Ok(b) = continuation::trace_along(
                    p,
                    &job.continuation,
                    &bp.point.unknowns,
                    bp.point.omega,
                    &d,
                    parent.scaling,
                    &mut Silent,
                ) else {
                    continue;
                };
                let s = &b.points[0];
                if !out
                    .iter()
                    .any(|k| distance_to_polyline(k, &s.unknowns, s.omega) <= ON_BRANCH)
                {
                    out.push(b);
                }
            }
        }
    }
    out
}

/// Over 100–450 km/h (Ω = 27–121 rad/s, the case of `railvib bench`), the
/// former search traced more branches than there are distinct ones, and (before the driver
/// stopped a branch that comes back onto itself) ran two loops round to the point limit. The
/// new search:
/// - reports no branch point (the problem has no symmetry) and no run stopped by the point
///   limit;
/// - traces branches that are distinct (no branch starts on another);
/// - traces fewer branches than the former search (whose ± senses of one null vector gave
///   two branches of one sheet; here a start is traced both ways, and the other sense's start
///   lies on it);
/// - holds every solution of the former search: at 41 frequencies across the range, each
///   solution found by a fixed-Ω Newton solve from the former branches equals (to 1e-6 of the
///   scale: Newton's tolerance is 1e-10 of it) a fixed-Ω Newton solve from the new branches.
#[test]
fn delayed_track_traces_distinct_branches_and_keeps_every_solution() {
    let job = track_job(100.0, 450.0);
    assert!(
        job.symmetry.is_empty(),
        "the delays must break the symmetry"
    );
    let r = frc::run(
        &job,
        &FrcOptions {
            search: BranchSearch::All,
            stability: None,
        },
        &mut Silent,
    )
    .unwrap();
    let new: Vec<&Branch> = r.branches.iter().map(|b| &b.branch).collect();
    for b in &r.branches {
        assert!(
            !matches!(b.origin, BranchOrigin::BranchPoint { .. }),
            "switched at a branch point without symmetry: {:?}",
            b.origin
        );
        assert_ne!(b.branch.outcome, Outcome::Finished(StopReason::MaxPoints));
    }
    for (j, b) in new.iter().enumerate() {
        let s = &b.points[0];
        for (i, a) in new.iter().enumerate() {
            if i != j {
                assert!(
                    distance_to_polyline(a, &s.unknowns, s.omega) > ON_BRANCH,
                    "branch {j} starts on branch {i}"
                );
            }
        }
    }
    let (mut p, _) = build_condensed(&job.model, &job.hb).unwrap();
    let old = former_search(&mut p, &job);
    let count = |bs: &[&Branch]| bs.iter().map(|b| b.points.len()).sum::<usize>();
    let old_refs: Vec<&Branch> = old.iter().collect();
    let (old_pts, new_pts) = (count(&old_refs), count(&new));
    eprintln!(
        "former: {} branches, {old_pts} points; new: {} branches, {new_pts} points",
        old.len(),
        new.len()
    );
    assert!(
        new.len() < old.len(),
        "no duplicate start dropped: {} branches vs {}",
        new.len(),
        old.len()
    );
    let (lo, hi) = (job.continuation.omega_start, job.continuation.omega_end);
    let newton = job.continuation.newton;
    let mut checked = 0;
    for k in 0..41 {
        let omega = lo + (hi - lo) * (k as f64 + 0.5) / 41.0;
        let mine: Vec<Vec<f64>> = new
            .iter()
            .flat_map(|b| continuation::solutions_at(&mut p, b, omega, &newton))
            .collect();
        for b in &old {
            let scale = b.scaling.unknowns;
            for x in continuation::solutions_at(&mut p, b, omega, &newton) {
                checked += 1;
                assert!(
                    mine.iter()
                        .any(|y| y.iter().zip(&x).all(|(a, c)| (a - c).abs() <= 1e-6 * scale)),
                    "a former solution at Ω = {omega} rad/s is on no new branch"
                );
            }
        }
    }
    assert!(checked > 41, "too few solutions compared ({checked})");
}
