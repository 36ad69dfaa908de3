//! The true local maximum of a quantity along a traced branch, refined between its samples.
//!
//! Near a resonance of a lightly damped structure, one mode dominates and the amplitude is
//! that of a single degree of freedom, `|z|² = c / ((ω_n² − Ω²)² + (2ξω_nΩ)²)`: so `1/|z|²` is
//! a **quadratic in Ω²**, exactly. The refinement fits that quadratic through the largest
//! sample and its two neighbours and takes its vertex; for a quantity y that grows like a
//! power of the amplitude (an acceleration ∝ |z|, Wz ∝ |z|^0.3) the fit is made on
//! `y^(1/p)`, with p that power. Where the branch turns between the three samples (near a
//! fold, where Ω is not a parameter of the branch) a parabola in the chord length along the
//! branch is fitted to y and to x instead. A maximum at the end of a branch is the end sample.

/// A refined maximum.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Peak {
    /// Where (the abscissa, such as Ω in rad/s or a speed).
    pub x: f64,
    /// The value there.
    pub y: f64,
    /// The largest sample, which the peak was refined from.
    pub sample: usize,
    /// False when the largest sample is an end point (or the fit failed) and is returned as is.
    pub refined: bool,
}

/// The refined maximum of `points` (x, y) along a branch, with y growing like the `power`-th
/// power of a resonance amplitude; `None` for no finite point.
pub fn refine_peak(points: &[(f64, f64)], power: f64) -> Option<Peak> {
    let (i, &(xs, ys)) = points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.0.is_finite() && p.1.is_finite())
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))?;
    let raw = Peak {
        x: xs,
        y: ys,
        sample: i,
        refined: false,
    };
    if i == 0 || i + 1 >= points.len() {
        return Some(raw);
    }
    let (p0, p1, p2) = (points[i - 1], points[i], points[i + 1]);
    let monotone = (p0.0 < p1.0 && p1.0 < p2.0) || (p0.0 > p1.0 && p1.0 > p2.0);
    if monotone && p0.0.min(p2.0) > 0.0 && p0.1 > 0.0 && p2.1 > 0.0 && p1.1 > 0.0 {
        if let Some((x, y)) = resonance_vertex([p0, p1, p2], power) {
            if y >= ys {
                return Some(Peak {
                    x,
                    y,
                    sample: i,
                    refined: true,
                });
            }
        }
    }
    match chord_vertex([p0, p1, p2]) {
        Some((x, y)) if y >= ys => Some(Peak {
            x,
            y,
            sample: i,
            refined: true,
        }),
        _ => Some(raw),
    }
}

/// The quadratic through three points `(t_i, v_i)`: coefficients `(a, b, c)` of
/// `a + b t + c t²` (Newton's divided differences).
fn quadratic(t: [f64; 3], v: [f64; 3]) -> Option<(f64, f64, f64)> {
    let d01 = (v[1] - v[0]) / (t[1] - t[0]);
    let d12 = (v[2] - v[1]) / (t[2] - t[1]);
    let c = (d12 - d01) / (t[2] - t[0]);
    let b = d01 - c * (t[0] + t[1]);
    let a = v[0] - b * t[0] - c * t[0] * t[0];
    [a, b, c].iter().all(|x| x.is_finite()).then_some((a, b, c))
}

/// Vertex of `g(u) = y^(−2/p)` as a quadratic in u = x², inside the three samples.
fn resonance_vertex(p: [(f64, f64); 3], power: f64) -> Option<(f64, f64)> {
    let u = p.map(|q| q.0 * q.0);
    let g = p.map(|q| q.1.powf(-2.0 / power));
    let (a, b, c) = quadratic(u, g)?;
    if c <= 0.0 {
        return None;
    }
    let us = -b / (2.0 * c);
    let (lo, hi) = (u[0].min(u[2]), u[0].max(u[2]));
    let gs = a + b * us + c * us * us;
    if !(lo..=hi).contains(&us) || gs <= 0.0 {
        return None;
    }
    Some((us.sqrt(), gs.powf(-power / 2.0)))
}

/// Vertex of the parabola y(t) in the chord length t along the branch (x and y relative to
/// the middle sample), with x(t) interpolated by the parabola through the same t.
fn chord_vertex(p: [(f64, f64); 3]) -> Option<(f64, f64)> {
    let (sx, sy) = (
        p[1].0.abs().max(f64::MIN_POSITIVE),
        p[1].1.abs().max(f64::MIN_POSITIVE),
    );
    let d = |a: (f64, f64), b: (f64, f64)| ((a.0 - b.0) / sx).hypot((a.1 - b.1) / sy);
    let t = [-d(p[0], p[1]), 0.0, d(p[1], p[2])];
    let (a, b, c) = quadratic(t, p.map(|q| q.1))?;
    if c >= 0.0 {
        return None;
    }
    let ts = -b / (2.0 * c);
    if !(t[0]..=t[2]).contains(&ts) {
        return None;
    }
    let (ax, bx, cx) = quadratic(t, p.map(|q| q.0))?;
    Some((ax + bx * ts + cx * ts * ts, a + b * ts + c * ts * ts))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sdof(w: f64) -> f64 {
        let (wn, xi) = (10.0f64, 0.001);
        1.0 / ((wn * wn - w * w).powi(2) + (2.0 * xi * wn * w).powi(2)).sqrt()
    }

    /// On a single-mode resonance the fit is exact: the peak of |z| lies at
    /// ω_n √(1 − 2ξ²) with |z| = 1/(2ξ ω_n² √(1 − ξ²)) (the textbook SDOF maximum), whatever
    /// the sampling; the largest sample misses it by far more.
    #[test]
    fn exact_on_a_single_mode() {
        let (wn, xi): (f64, f64) = (10.0, 0.001);
        let wp = wn * (1.0 - 2.0 * xi * xi).sqrt();
        let zp = 1.0 / (2.0 * xi * wn * wn * (1.0 - xi * xi).sqrt());
        let pts: Vec<(f64, f64)> = (0..41)
            .map(|i| 9.9 + 0.0051 * i as f64)
            .map(|w| (w, sdof(w)))
            .collect();
        let p = refine_peak(&pts, 1.0).unwrap();
        assert!(p.refined);
        // Round-off of the divided differences on values of size 1/(2ξω²): ~1e-12 relative.
        assert!((p.x / wp - 1.0).abs() < 1e-10, "{} against {wp}", p.x);
        assert!((p.y / zp - 1.0).abs() < 1e-9, "{} against {zp}", p.y);
        let sampled = pts.iter().map(|q| q.1).fold(0.0, f64::max);
        assert!(zp / sampled - 1.0 > 1e-3);
        // For y = |z|^0.3 with power 0.3 the same vertex results.
        let pw: Vec<(f64, f64)> = pts.iter().map(|&(w, z)| (w, z.powf(0.3))).collect();
        let q = refine_peak(&pw, 0.3).unwrap();
        assert!((q.x / wp - 1.0).abs() < 1e-10);
        assert!((q.y / zp.powf(0.3) - 1.0).abs() < 1e-9);
    }

    /// Where the form in x² does not apply, the chord parabola: the circle y = √(1 − x²)
    /// sampled at angles 80°, 95°, 110° has its top at (0, 1); the chord parabola recovers it
    /// to the sampling error (a step h = 15° ≈ 0.26 rad: x within O(h²)·0.1 ≈ 0.01, y below 1
    /// off by O(h⁴) ≈ 1e-3). At a fold the branch turns back in x: along x = 1 − s²,
    /// y = 1 − (s − 0.05)² sampled at s = −0.2, 0, 0.2 the top is y = 1 at x = 0.9975; the chord
    /// length is s to O(s³), so the vertex comes within a few 1e-3.
    #[expect(
        clippy::float_cmp,
        reason = "the end point's value is the input's 1.0, copied"
    )]
    #[test]
    fn through_a_turn_and_at_an_end() {
        let pts: Vec<(f64, f64)> = [80.0f64, 95.0, 110.0, 100.0]
            .iter()
            .map(|d| (d.to_radians().cos(), d.to_radians().sin()))
            .collect();
        // x changes sign across the three samples, so the form in x² does not apply and the
        // chord form is used.
        let p = refine_peak(&pts[..3], 1.0).unwrap();
        assert!(p.refined);
        assert!(p.y >= pts[1].1, "{p:?}");
        assert!(p.x.abs() < 0.01 && (p.y - 1.0).abs() < 1e-3, "{p:?}");
        let turn: Vec<(f64, f64)> = [-0.2f64, 0.0, 0.2]
            .iter()
            .map(|s| (1.0 - s * s, 1.0 - (s - 0.05).powi(2)))
            .collect();
        let t = refine_peak(&turn, 1.0).unwrap();
        assert!(
            t.refined && (t.y - 1.0).abs() < 3e-3 && (t.x - 0.9975).abs() < 3e-3,
            "{t:?}"
        );
        let end = refine_peak(&[(0.0, 1.0), (1.0, 0.5)], 1.0).unwrap();
        assert!(!end.refined && end.y == 1.0);
        assert!(refine_peak(&[], 1.0).is_none());
    }
}
