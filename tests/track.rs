//! The track's receptance at the wheel contacts against references that share none of its
//! code: the closed form of the smeared support (for the discrete model's limit), and the
//! residue sum of the moving-load integral, whose poles are the roots of a polynomial in the
//! wavenumber found here by Durand–Kerner iteration (for the adaptive quadrature of
//! src/model/track/quadrature.rs).

// Polynomial kernels index several arrays with one loop variable.
#![allow(clippy::needless_range_loop)]

use num_complex::Complex64;
use railvib::model::track::discrete::{BayPosition, DiscreteTrack, SeatFoundation};
use railvib::model::track::wavenumber::{Layer, LayeredTrack, RailBeam};
use railvib::model::track::{build, p2_frequency, ContinuousRail, TrackParams, TrackReceptance};
use std::f64::consts::PI;

/// The default rail (CHN60, src/model/track/params.rs) on the default pads smeared over 0.65 m.
const EI: f64 = 6.62702e6;
const M: f64 = 60.64;
const KF: f64 = 5.0e7 / 0.65;
const CF: f64 = 3.625e4 / 0.65;

/// The CRH3 wheelsets' distances behind the leading one (m): 2 l_w = 2.5, 2a = 17.375.
const WHEELSETS: [f64; 4] = [0.0, 2.5, 17.375, 19.875];

fn omega(f: f64) -> Complex64 {
    Complex64::new(2.0 * PI * f, 0.0)
}

fn closed() -> ContinuousRail {
    ContinuousRail {
        bending_stiffness: EI,
        mass_per_length: M,
        foundation_stiffness: KF,
        foundation_damping: CF,
    }
}

/// Discrete seats tend to the smeared layer (the closed form of the Euler–Bernoulli rail on
/// k_f, c_f per metre) as the spacing d shrinks with k_pad = k_f d and c_pad = c_f d. The
/// rail's response to the seats differs from its response to the smeared layer by the error
/// of a trapezoidal sum of the smooth α(x)² over the seats at step d, which the Euler–Maclaurin
/// formula makes O(d⁴) because α''' jumps under the load (the shear force does); the beam
/// elements (d/4 long, cubic shapes) add an O(d⁴) error too. So the error falls about 16-fold
/// per halving: asserted at least 10-fold, at 10, 150 and 400 Hz (below and above the
/// cut-on at √(k_f/m)/2π = 180 Hz), above a seat and at mid-span. The model's margin is 40 m,
/// where the least-decaying wave at 400 Hz (0.29 Np/m) has fallen by e^{-23}.
#[test]
fn discrete_support_tends_to_continuous() {
    let spacings = [0.65, 0.325, 0.1625, 0.08125];
    for position in [BayPosition::AboveSupport, BayPosition::MidSpan] {
        for f in [10.0, 150.0, 400.0] {
            let w = omega(f);
            let exact = 0.5 * closed().rail_receptance(w, 0.0);
            let errors: Vec<f64> = spacings
                .iter()
                .map(|&d| {
                    let t = DiscreteTrack {
                        rail: RailBeam::EulerBernoulli {
                            bending_stiffness: EI,
                            mass_per_length: M,
                        },
                        pad_stiffness: KF * d,
                        pad_damping: CF * d,
                        spacing: d,
                        foundation: SeatFoundation::Rigid,
                        position,
                        margin: 40.0,
                        elements_per_bay: 4,
                    };
                    (t.matrix(w, &[0.0])[(0, 0)] - exact).norm() / exact.norm()
                })
                .collect();
            let rates: Vec<f64> = errors.windows(2).map(|e| e[0] / e[1]).collect();
            eprintln!("{position:?} {f} Hz: errors {errors:?}, ratios per halving {rates:?}");
            assert!(errors[0] < 0.1, "{position:?} {f} Hz: {errors:?}");
            for r in &rates {
                assert!(*r > 10.0, "{position:?} {f} Hz: {errors:?}");
            }
        }
    }
}

/// A polynomial in k, coefficients in ascending powers.
#[derive(Clone, Debug)]
struct Poly(Vec<Complex64>);

impl Poly {
    fn c(v: Complex64) -> Self {
        Poly(vec![v])
    }
    fn add(&self, o: &Poly) -> Poly {
        let n = self.0.len().max(o.0.len());
        Poly(
            (0..n)
                .map(|i| {
                    self.0.get(i).copied().unwrap_or_default()
                        + o.0.get(i).copied().unwrap_or_default()
                })
                .collect(),
        )
    }
    fn mul(&self, o: &Poly) -> Poly {
        let mut r = vec![Complex64::new(0.0, 0.0); self.0.len() + o.0.len() - 1];
        for i in 0..self.0.len() {
            for j in 0..o.0.len() {
                r[i + j] += self.0[i] * o.0[j];
            }
        }
        Poly(r)
    }
    fn scale(&self, s: Complex64) -> Poly {
        Poly(self.0.iter().map(|v| v * s).collect())
    }
    fn eval(&self, k: Complex64) -> Complex64 {
        self.0
            .iter()
            .rev()
            .fold(Complex64::new(0.0, 0.0), |a, &c| a * k + c)
    }
    fn derivative(&self) -> Poly {
        Poly((1..self.0.len()).map(|i| self.0[i] * i as f64).collect())
    }
    /// All roots: Durand–Kerner on the polynomial in u = k/s (s the geometric scale of the
    /// roots, |c₀/c_n|^{1/n}), then Newton steps on the original.
    fn roots(&self) -> Vec<Complex64> {
        let n = self.0.len() - 1;
        let lead = self.0[n];
        let s = (self.0[0] / lead).norm().powf(1.0 / n as f64);
        let q: Vec<Complex64> = (0..=n)
            .map(|i| self.0[i] * s.powi(i as i32) / (lead * s.powi(n as i32)))
            .collect();
        let qp = Poly(q);
        let mut z: Vec<Complex64> = (0..n)
            .map(|j| Complex64::from_polar(1.0, 0.4 + 2.0 * PI * j as f64 / n as f64))
            .collect();
        for _ in 0..500 {
            for j in 0..n {
                let mut den = Complex64::new(1.0, 0.0);
                for l in 0..n {
                    if l != j {
                        den *= z[j] - z[l];
                    }
                }
                let zj = z[j];
                z[j] = zj - qp.eval(zj) / den;
            }
        }
        let d = self.derivative();
        z.iter()
            .map(|&u| {
                let mut k = u * s;
                for _ in 0..3 {
                    k -= self.eval(k) / d.eval(k);
                }
                k
            })
            .collect()
    }
}

/// `(1/2π) ∫ e^{ikξ} N(k)/P(k) dk` by residues, for deg P ≥ deg N + 2: the poles above the
/// real axis for ξ ≥ 0 (the arc above vanishes), those below for ξ < 0, `P` with half its
/// roots on each side (a load below the critical speed).
fn residues(num: &Poly, den: &Poly, xi: f64) -> Complex64 {
    let roots = den.roots();
    let upper = roots.iter().filter(|k| k.im > 0.0).count();
    assert_eq!(2 * upper, roots.len(), "roots {roots:?}");
    let dp = den.derivative();
    let i = Complex64::i();
    let mut sum = Complex64::new(0.0, 0.0);
    for &k in &roots {
        if (xi >= 0.0) == (k.im > 0.0) {
            sum += (i * k * xi).exp() * num.eval(k) / dp.eval(k);
        }
    }
    if xi >= 0.0 {
        i * sum
    } else {
        -i * sum
    }
}

/// The one-rail flexibility `1/D(k, ω − kv)` as `N(k)/P(k)` for the Euler–Bernoulli rail on
/// pads over a rigid base or over the slab beam, written from the equations of motion:
/// rail `EI k⁴ − m w²`, pads `p = k_f + i w c_f`, slab `S = EI_s k⁴ − m_s w² + k_m + i w c_m`,
/// `w = ω − kv`; `1/D = (p + S)/((EI k⁴ − m w²)(p + S) + p S)` with the slab, `1/(EIk⁴ − mw² + p)`
/// without.
fn moving_flexibility(w0: Complex64, v: f64, slab: Option<[f64; 4]>) -> (Poly, Poly) {
    let i = Complex64::i();
    let c = |x: f64| Complex64::new(x, 0.0);
    // w = ω − v k
    let w = Poly(vec![w0, c(-v)]);
    let k4 = Poly(vec![c(0.0), c(0.0), c(0.0), c(0.0), c(1.0)]);
    let rail = k4.scale(c(EI)).add(&w.mul(&w).scale(c(-M)));
    let pad = Poly::c(c(KF)).add(&w.scale(i * CF));
    match slab {
        None => (Poly::c(c(1.0)), rail.add(&pad)),
        Some([ms, eis, km, cm]) => {
            let s = k4
                .scale(c(eis))
                .add(&w.mul(&w).scale(c(-ms)))
                .add(&Poly::c(c(km)))
                .add(&w.scale(i * cm));
            let num = pad.add(&s);
            (num.clone(), rail.mul(&num).add(&pad.mul(&s)))
        }
    }
}

fn layered(v: f64, layer: Layer) -> LayeredTrack {
    LayeredTrack {
        rail: RailBeam::EulerBernoulli {
            bending_stiffness: EI,
            mass_per_length: M,
        },
        pad_stiffness: KF,
        pad_damping: CF,
        layer,
        speed: v,
    }
}

const SLAB: [f64; 4] = [600.0, 2.88e7, 1.5e9, 8.3e4];

fn slab_layer() -> Layer {
    Layer::Slab {
        mass_per_length: SLAB[0],
        bending_stiffness: SLAB[1],
        stiffness: SLAB[2],
        damping: SLAB[3],
    }
}

/// The residue sum itself against the closed form at v = 0 (the Euler–Bernoulli rail on a
/// rigid base): the reference is checked before it judges the quadrature. Its error is the
/// rounding of the roots, ~1e-13 of |α(0)|; asserted 1e-10.
#[test]
fn residue_reference_reproduces_the_closed_form() {
    for f in [5.0, 60.0, 300.0] {
        let w = omega(f);
        let (num, den) = moving_flexibility(w, 0.0, None);
        let a0 = closed().rail_receptance(w, 0.0).norm();
        for x in [0.0, 2.5, -17.375] {
            let e = (residues(&num, &den, x) - closed().rail_receptance(w, x)).norm() / a0;
            assert!(e < 1e-10, "{f} Hz, ξ = {x}: {e:.2e}");
        }
    }
}

/// The moving-load receptance of the wavenumber quadrature at 350 km/h against the residue
/// sum, on the rigid base and on the default slab, at the point and at ±2.5 m and ±17.375 m,
/// from 5 to 500 Hz. The quadrature aims at 1e-10 of the point receptance
/// (src/model/track/wavenumber.rs); asserted 1e-8 of |α(0)|.
#[test]
fn moving_receptance_matches_the_residue_sum() {
    let v = 350.0 / 3.6;
    let xs = [0.0, 2.5, -2.5, 17.375, -17.375];
    let mut worst: f64 = 0.0;
    for (layer, slab) in [(Layer::Rigid, None), (slab_layer(), Some(SLAB))] {
        for f in [5.0, 30.0, 60.0, 150.0, 500.0] {
            let w = omega(f);
            let (a, _, _) = layered(v, layer).receptances(w, &xs);
            let (num, den) = moving_flexibility(w, v, slab);
            for (j, &x) in xs.iter().enumerate() {
                let reference = residues(&num, &den, x);
                let e = (a[j] - reference).norm() / a[0].norm();
                worst = worst.max(e);
                assert!(
                    e < 1e-8,
                    "{layer:?} {f} Hz, ξ = {x}: {} against {reference} ({e:.2e})",
                    a[j]
                );
            }
        }
    }
    eprintln!("moving receptance at 350 km/h: worst error against residues {worst:.2e}");
}

/// The moving receptance tends to the stationary closed form as v → 0: the change is odd in v
/// at a distance (first order) and even at the point (the O(v) term of the integrand is odd
/// in k there), so over a decade of v the cross change falls ≈ 10-fold and the point change
/// ≈ 100-fold; asserted 7 and 70. At 0.1 m/s (v/c ≈ 1e-4 of the critical speed
/// c = (4EIk_f/m²)^{1/4} ≈ 860 m/s) the point change is below 1e-7 and the cross ones, of
/// first order, below 1e-4.
#[test]
fn moving_receptance_tends_to_stationary() {
    let xs = [0.0, 2.5, -2.5];
    for f in [20.0, 100.0] {
        let w = omega(f);
        let a0 = closed().rail_receptance(w, 0.0);
        let change = |v: f64| -> Vec<f64> {
            let (a, _, _) = layered(v, Layer::Rigid).receptances(w, &xs);
            xs.iter()
                .enumerate()
                .map(|(j, &x)| (a[j] - closed().rail_receptance(w, x)).norm() / a0.norm())
                .collect()
        };
        let (c10, c1, c01) = (change(10.0), change(1.0), change(0.1));
        eprintln!("{f} Hz: change at 10, 1, 0.1 m/s: {c10:?} {c1:?} {c01:?}");
        for (hi, lo) in [(&c10, &c1), (&c1, &c01)] {
            assert!(
                hi[0] / lo[0] > 70.0,
                "point, {f} Hz: {c10:?} {c1:?} {c01:?}"
            );
            for j in 1..xs.len() {
                assert!(hi[j] / lo[j] > 7.0, "ξ = {}, {f} Hz: {hi:?} {lo:?}", xs[j]);
            }
        }
        assert!(
            c01[0] < 1e-7 && c01[1..].iter().all(|&c| c < 1e-4),
            "{f} Hz: {c01:?}"
        );
    }
}

/// How much the moving load changes the default track's receptance per wheelset
/// (src/model/track/params.rs: CHN60 on 50 MN/m pads every 0.65 m on the CRTS II slab) at
/// 350 km/h, at the P2 frequency of the CRH3 wheelset (1800 kg unsprung on k_H = 2.44 GN/m)
/// and at 5, 20, 100 and 300 Hz: the point receptance and the cross receptances between the
/// leading wheelset and the others (ahead and behind differ once the load moves). The figures
/// go to docs/track.md; the test asserts that the moving matrix is the residue sum's (so the
/// figures are resolved: each change is compared with the verification error) and that the
/// changes stay small below the critical speed, under 10 % at the point.
#[test]
fn moving_load_difference_at_350_kmh_on_the_default_track() {
    let p = TrackParams::default();
    let mut moving_p = p.clone();
    moving_p.moving = true;
    let v = 350.0 / 3.6;
    let stationary = build(&p, v);
    let moving = build(&moving_p, v);
    let p2 = p2_frequency(stationary.as_ref(), 1800.0, 2.44e9)
        .receptance_hz
        .expect("a P2 root");
    for f in [5.0, 20.0, p2, 100.0, 300.0] {
        let w = omega(f);
        let s = stationary.matrix(w, &WHEELSETS);
        let m = moving.matrix(w, &WHEELSETS);
        // The residue reference at the same distances: contact i sees the load at j at
        // ξ = s_j − s_i ahead (positions count backwards).
        let (num, den) = moving_flexibility(w, v, Some(SLAB));
        let mut line = format!("{f:7.2} Hz:");
        for (i, j, name) in [
            (0, 0, "A11"),
            (0, 1, "A12"),
            (1, 0, "A21"),
            (0, 2, "A13"),
            (2, 0, "A31"),
        ] {
            let reference = 0.5 * residues(&num, &den, WHEELSETS[j] - WHEELSETS[i]);
            let err = (m[(i, j)] - reference).norm() / m[(0, 0)].norm();
            assert!(
                err < 1e-8,
                "{f} Hz {name}: {} against {reference}",
                m[(i, j)]
            );
            let change = (m[(i, j)] - s[(i, j)]).norm() / s[(i, j)].norm();
            let phase = (m[(i, j)] / s[(i, j)]).arg().to_degrees();
            let of_point = (m[(i, j)] - s[(i, j)]).norm() / s[(0, 0)].norm();
            line += &format!(
                " {name} {:.2} % ({phase:+.2}°, {:.3} % of |A11|)",
                100.0 * change,
                100.0 * of_point
            );
            assert!(
                change > 100.0 * err,
                "{f} Hz {name}: unresolved change {change:.2e}"
            );
            if i == j {
                assert!(change < 0.1, "{f} Hz: point change {change:.3}");
            }
        }
        eprintln!("{line}");
    }
}

/// The certified table of src/model/track/cache.rs against direct evaluation on the default
/// slab track, continuous and discrete, at the CRH3 wheelsets, over 0–200 Hz (the harmonics of
/// a speed curve up to 450 km/h on the 6.5 m slab, ten of them) at frequencies that are
/// neither nodes nor check points: value and derivative within the table's tolerances (1e-7
/// and 1e-5) of the largest point receptance (and its derivative) at that frequency. Prints the cost of the
/// build against one direct evaluation.
#[test]
fn cache_matches_direct_evaluation_on_the_default_tracks() {
    use railvib::model::track::cache::{CachedTrack, DERIVATIVE_TOLERANCE, TOLERANCE};
    use railvib::model::track::Support;
    use std::sync::Arc;
    use std::time::Instant;
    for support in [Support::Continuous, Support::Discrete] {
        let p = TrackParams {
            support,
            ..TrackParams::default()
        };
        let direct: Arc<dyn TrackReceptance> = Arc::from(build(&p, 0.0));
        let cached = CachedTrack::new(direct.clone());
        let (mut worst, mut worst_d): (f64, f64) = (0.0, 0.0);
        let mut direct_time = std::time::Duration::ZERO;
        let samples = 61;
        for s in 0..samples {
            // An irrational stride: never a dyadic node or check point.
            let f = 200.0 * ((s as f64 * std::f64::consts::SQRT_2).fract() * 0.999 + 0.0005);
            let w = omega(f);
            let t0 = Instant::now();
            let (a, d) = (
                direct.matrix(w, &WHEELSETS),
                direct.derivative(w, &WHEELSETS),
            );
            direct_time += t0.elapsed();
            let (ac, dc) = (
                cached.matrix(w, &WHEELSETS),
                cached.derivative(w, &WHEELSETS),
            );
            let diag =
                |m: &faer::Mat<Complex64>| (0..4).fold(0.0f64, |x, i| x.max(m[(i, i)].norm()));
            let diff = |x: &faer::Mat<Complex64>, y: &faer::Mat<Complex64>| {
                let mut e: f64 = 0.0;
                for i in 0..4 {
                    for j in 0..4 {
                        e = e.max((x[(i, j)] - y[(i, j)]).norm());
                    }
                }
                e
            };
            worst = worst.max(diff(&a, &ac) / diag(&a));
            worst_d = worst_d.max(diff(&d, &dc) / diag(&d));
        }
        let st = cached.stats();
        let per_direct = direct_time.as_secs_f64() / samples as f64;
        eprintln!(
            "{support:?}: worst {worst:.2e} (derivative {worst_d:.2e}); {} intervals, {} \
             evaluations ({} uncertified) in {:.3} s, {:.1} ms per direct matrix+derivative",
            st.intervals,
            st.evaluations,
            st.uncertified,
            st.build_time.as_secs_f64(),
            1e3 * per_direct
        );
        assert!(
            worst <= TOLERANCE && worst_d <= DERIVATIVE_TOLERANCE,
            "{support:?}: {worst:.2e} {worst_d:.2e}"
        );
        assert_eq!(st.uncertified, 0, "{support:?}: {st:?}");
    }
}
