//! The cusps of the fold curves: the turning points in `p` of a curve, a cusp where the
//! tangent's Ω part vanishes with its `p` part (two folds are born there), a smooth turn
//! otherwise.

use super::result::{CurveKind, Cusp, FoldCurve, TurnKind};
use crate::continuation::PointKind;

/// `|t_Ω| / |t_x|` below which a turning point in `p` is a cusp. At a located turning point
/// `t_p` vanishes to 1e-13; at a cusp `t_Ω` vanishes at the same arclength (both `p` and Ω are
/// stationary there), so it is as small, while a smooth turn keeps `t_Ω` of order one.
pub(super) const CUSP_RATE: f64 = 1e-3;

/// The turning points of the curves in `p`, classified.
pub(super) fn turning_points(curves: &[FoldCurve]) -> Vec<Cusp> {
    let mut out = Vec::new();
    for (ci, c) in curves.iter().enumerate() {
        if c.kind != CurveKind::Fold {
            continue;
        }
        for (pi, q) in c.points.iter().enumerate() {
            if q.kind != PointKind::Fold {
                continue;
            }
            out.push(Cusp {
                kind: if q.omega_rate <= CUSP_RATE {
                    TurnKind::Cusp
                } else {
                    TurnKind::Turning
                },
                curve: ci,
                point: pi,
                value: q.value,
                omega: q.omega,
                omega_rate: q.omega_rate,
            });
        }
    }
    out
}
