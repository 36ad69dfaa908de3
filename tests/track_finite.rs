//! The fast track receptances (the banded finite model of the discrete support, the
//! wavenumber integral of the continuous one) against an independent finite model: a long rail
//! on its pads and foundation assembled element by element by Gauss quadrature into sparse
//! K, C, M and solved by a sparse LU at each frequency
//! ([`railvib::model::track::finite::FiniteTrack`]), with its own mesh and a longer track.
//! The point and the cross receptances between the CRH3's wheelsets (0, 2.5, 17.375 and
//! 19.875 m: spacings 2.5 m to 19.875 m) at 1–1000 Hz.

use num_complex::Complex64;
use railvib::model::track::discrete::{BayPosition, DiscreteTrack, SeatFoundation, BAY_OFFSETS};
use railvib::model::track::finite::FiniteTrack;
use railvib::model::track::wavenumber::{Layer, LayeredTrack, RailBeam};
use railvib::model::track::{
    Beam, ContinuousRail, Foundation, Support, TrackParams, TrackReceptance,
};
use std::f64::consts::PI;

/// The CRH3's wheelset positions (m): 2 l_w = 2.5 m, 2a = 17.375 m.
const POSITIONS: [f64; 4] = [0.0, 2.5, 17.375, 19.875];

fn omega(f: f64) -> Complex64 {
    Complex64::new(2.0 * PI * f, 0.0)
}

/// `n` frequencies spaced logarithmically over 1–1000 Hz.
fn band(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 10f64.powf(3.0 * i as f64 / (n - 1) as f64))
        .collect()
}

/// The largest difference between `a` and `b` entry by entry, relative to the entry itself
/// and relative to the point receptance, with where it is.
#[derive(Debug, Default, Clone, Copy)]
struct Worst {
    /// max |a_ij − b_ij| / |b_ij| and its (f, i, j).
    entry: (f64, f64, usize, usize),
    /// max |a_ij − b_ij| / |b_00| and its (f, i, j).
    point: (f64, f64, usize, usize),
}

impl Worst {
    fn add(&mut self, f: f64, a: &faer::Mat<Complex64>, b: &faer::Mat<Complex64>) {
        let scale = b[(0, 0)].norm();
        for i in 0..b.nrows() {
            for j in 0..b.ncols() {
                let d = (a[(i, j)] - b[(i, j)]).norm();
                assert!(d.is_finite(), "{f} Hz ({i}, {j}): {} against {}", a[(i, j)], b[(i, j)]);
                let e = d / b[(i, j)].norm();
                if e > self.entry.0 {
                    self.entry = (e, f, i, j);
                }
                let e = d / scale;
                if e > self.point.0 {
                    self.point = (e, f, i, j);
                }
            }
        }
    }
}

/// The bay average of the finite model over the offsets DiscreteTrack averages over.
fn finite_average(t: &FiniteTrack, w: Complex64) -> faer::Mat<Complex64> {
    let d = t.params.pad.spacing;
    let n = POSITIONS.len();
    let mut sum = faer::Mat::<Complex64>::zeros(n, n);
    for j in 0..BAY_OFFSETS {
        let m = FiniteTrack {
            offset: d * j as f64 / BAY_OFFSETS as f64,
            ..t.clone()
        }
        .matrix(w, &POSITIONS);
        sum += &m;
    }
    sum * faer::Scale(Complex64::new(1.0 / BAY_OFFSETS as f64, 0.0))
}

fn rail_beam(p: &TrackParams) -> RailBeam {
    let r = &p.rail;
    match r.beam {
        Beam::EulerBernoulli => RailBeam::EulerBernoulli {
            bending_stiffness: r.bending_stiffness,
            mass_per_length: r.mass_per_length,
        },
        Beam::Timoshenko => RailBeam::Timoshenko {
            bending_stiffness: r.bending_stiffness,
            mass_per_length: r.mass_per_length,
            shear_stiffness: r.shear_stiffness,
            rotary_inertia: r.rotary_inertia,
        },
    }
}

/// DiscreteTrack with the data of `p`, written out field by field from the parameters.
fn discrete(p: &TrackParams, position: BayPosition) -> DiscreteTrack {
    let s = p.slab.clone().unwrap_or_default();
    let b = p.ballast.clone().unwrap_or_default();
    DiscreteTrack {
        rail: rail_beam(p),
        pad_stiffness: p.pad.stiffness,
        pad_damping: p.pad.damping,
        spacing: p.pad.spacing,
        foundation: match p.foundation {
            Foundation::Rigid => SeatFoundation::Rigid,
            Foundation::Slab => SeatFoundation::Slab {
                mass_per_length: s.mass_per_length,
                bending_stiffness: s.bending_stiffness,
                stiffness: s.stiffness,
                damping: s.damping,
            },
            Foundation::Ballast => SeatFoundation::Ballast {
                sleeper_mass: b.sleeper_mass,
                stiffness: b.stiffness,
                damping: b.damping,
            },
        },
        position,
        margin: railvib::model::track::discrete::MARGIN,
        elements_per_bay: railvib::model::track::discrete::ELEMENTS_PER_BAY,
    }
}

/// LayeredTrack (stationary) with the data of `p`.
fn layered(p: &TrackParams) -> LayeredTrack {
    let d = p.pad.spacing;
    let s = p.slab.clone().unwrap_or_default();
    let b = p.ballast.clone().unwrap_or_default();
    LayeredTrack {
        rail: rail_beam(p),
        pad_stiffness: p.pad.stiffness / d,
        pad_damping: p.pad.damping / d,
        layer: match p.foundation {
            Foundation::Rigid => Layer::Rigid,
            Foundation::Slab => Layer::Slab {
                mass_per_length: s.mass_per_length,
                bending_stiffness: s.bending_stiffness,
                stiffness: s.stiffness,
                damping: s.damping,
            },
            Foundation::Ballast => Layer::Ballast {
                mass_per_length: b.sleeper_mass / d,
                stiffness: b.stiffness / d,
                damping: b.damping / d,
            },
        },
        speed: 0.0,
    }
}

/// The three foundations of the defaults: the slab track, the ballasted track, and the slab
/// track's rail on a rigid base.
fn tracks(support: Support, beam: Beam) -> Vec<(&'static str, TrackParams)> {
    let mut slab = TrackParams {
        support,
        ..TrackParams::default()
    };
    slab.rail.beam = beam;
    let mut ballast = TrackParams {
        support,
        ..TrackParams::ballasted()
    };
    ballast.rail.beam = beam;
    let rigid = TrackParams {
        foundation: Foundation::Rigid,
        slab: None,
        ..slab.clone()
    };
    vec![("slab", slab), ("ballast", ballast), ("rigid", rigid)]
}

/// Exploration: prints the agreement of every pairing.
#[test]
fn explore() {
    let freqs = band(13);
    for beam in [Beam::EulerBernoulli, Beam::Timoshenko] {
        for (name, p) in tracks(Support::Discrete, beam) {
            for (pos, off) in [
                (BayPosition::AboveSupport, 0.0),
                (BayPosition::MidSpan, 0.5),
            ] {
                let fast = discrete(&p, pos);
                let fin = FiniteTrack {
                    offset: off * p.pad.spacing,
                    ..FiniteTrack::new(p.clone())
                };
                let mut w = Worst::default();
                for &f in &freqs {
                    w.add(f, &fin.matrix(omega(f), &POSITIONS), &fast.matrix(omega(f), &POSITIONS));
                }
                println!("discrete {beam:?} {name} {pos:?}: {w:?}");
            }
        }
        for (name, p) in tracks(Support::Continuous, beam) {
            let fast = layered(&p);
            let fin = FiniteTrack::new(p.clone());
            let mut w = Worst::default();
            for &f in &freqs {
                w.add(f, &fin.matrix(omega(f), &POSITIONS), &fast.matrix(omega(f), &POSITIONS));
            }
            println!("continuous {beam:?} {name}: {w:?}");
        }
    }
    // Convergence of the finite model itself.
    for (name, p) in tracks(Support::Discrete, Beam::EulerBernoulli) {
        let a = FiniteTrack::new(p.clone());
        let b = FiniteTrack {
            margin: 120.0,
            elements_per_bay: 16,
            ..a.clone()
        };
        let c = FiniteTrack {
            margin: 40.0,
            ..a.clone()
        };
        let e4 = FiniteTrack {
            elements_per_bay: 4,
            ..a.clone()
        };
        let (mut wb, mut wc, mut we) = (Worst::default(), Worst::default(), Worst::default());
        for &f in &freqs {
            let ma = a.matrix(omega(f), &POSITIONS);
            wb.add(f, &ma, &b.matrix(omega(f), &POSITIONS));
            wc.add(f, &c.matrix(omega(f), &POSITIONS), &ma);
            we.add(f, &e4.matrix(omega(f), &POSITIONS), &ma);
        }
        println!("conv {name}: default vs 120m/16: {wb:?}\n   40 m vs default {wc:?}\n   4 epb vs default {we:?}");
    }
    let p = tracks(Support::Discrete, Beam::Timoshenko)[0].1.clone();
    let a = FiniteTrack::new(p.clone());
    for epb in [16, 32, 128] {
        let b = FiniteTrack {
            elements_per_bay: epb,
            ..a.clone()
        };
        let mut w = Worst::default();
        for &f in &freqs {
            w.add(f, &b.matrix(omega(f), &POSITIONS), &a.matrix(omega(f), &POSITIONS));
        }
        println!("timo epb {epb} vs 64: {w:?}");
    }
    let _ = ContinuousRail {
        bending_stiffness: 1.0,
        mass_per_length: 1.0,
        foundation_stiffness: 1.0,
        foundation_damping: 1.0,
    };
    let _ = finite_average;
}
