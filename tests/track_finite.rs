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

/// Entry-wise agreement floor: an entry smaller than this fraction of the point receptance
/// (the far cross receptances at low frequency, e^{-βx} with βx ≈ 25 at 19.9 m) is compared
/// relative to the point receptance, as its own size is below what either model resolves.
const FLOOR: f64 = 1e-4;

fn rel(a: Complex64, b: Complex64, point: Complex64) -> f64 {
    (a - b).norm() / b.norm().max(FLOOR * point.norm())
}

/// The worst of `rel` over every entry and frequency, with where.
fn worst(
    freqs: &[f64],
    a: &dyn Fn(Complex64) -> faer::Mat<Complex64>,
    b: &dyn Fn(Complex64) -> faer::Mat<Complex64>,
) -> (f64, f64, usize, usize) {
    let mut out = (0.0, 0.0, 0, 0);
    for &f in freqs {
        let (ma, mb) = (a(omega(f)), b(omega(f)));
        for i in 0..mb.nrows() {
            for j in 0..mb.ncols() {
                let e = rel(ma[(i, j)], mb[(i, j)], mb[(0, 0)]);
                assert!(
                    e.is_finite(),
                    "{f} Hz ({i}, {j}): {} against {}",
                    ma[(i, j)],
                    mb[(i, j)]
                );
                if e > out.0 {
                    out = (e, f, i, j);
                }
            }
        }
    }
    out
}

/// The frequencies of the comparisons (Hz): the bottom of the band, the vehicle's modes, P2,
/// the slab's cut-on on the mortar, and the top of the band, where the cross receptances are
/// hardest (least damping, most accumulated phase).
const FREQS: [f64; 7] = [1.0, 10.0, 55.0, 150.0, 250.0, 500.0, 1000.0];

/// The finite model on a continuous layer over a rigid base against the closed form of the
/// Euler–Bernoulli rail on a Winkler layer (Thompson, *Railway Noise and Vibration*, 2009,
/// §3.3; [`ContinuousRail`]), which shares nothing with it, for the point and the cross
/// receptances of the CRH3's wheelsets. With 16 Hermite elements per bay the phase error
/// accumulated over 19.9 m at 1000 Hz is a few 1e-5 (8 per bay give 16 times more, the h⁴ of
/// the element).
#[test]
fn finite_model_is_the_closed_form_on_a_continuous_layer() {
    let p = tracks(Support::Continuous, Beam::EulerBernoulli)[2]
        .1
        .clone();
    let closed = ContinuousRail {
        bending_stiffness: p.rail.bending_stiffness,
        mass_per_length: p.rail.mass_per_length,
        foundation_stiffness: p.pad.stiffness / p.pad.spacing,
        foundation_damping: p.pad.damping / p.pad.spacing,
    };
    let fin = FiniteTrack::new(p);
    let w = worst(&FREQS, &|w| fin.matrix(w, &POSITIONS), &|w| {
        closed.matrix(w, &POSITIONS)
    });
    println!("finite against the closed form: {w:?}");
    assert!(w.0 < 1e-4, "{w:?}");
}

/// The finite model converges in its margin and its mesh on the default slab track, discrete
/// seats: doubling the margin (160 → 320 m) or the elements per bay (16 → 32) changes no entry
/// by more than 1e-4 (of itself, or of the point receptance for the entries below 1e-4 of it).
#[test]
fn finite_model_converges_in_margin_and_mesh() {
    let p = tracks(Support::Discrete, Beam::EulerBernoulli)[0].1.clone();
    let base = FiniteTrack::new(p);
    let longer = FiniteTrack {
        margin: 2.0 * base.margin,
        ..base.clone()
    };
    let finer = FiniteTrack {
        elements_per_bay: 2 * base.elements_per_bay,
        ..base.clone()
    };
    let freqs = [55.0, 500.0, 1000.0];
    let wl = worst(&freqs, &|w| base.matrix(w, &POSITIONS), &|w| {
        longer.matrix(w, &POSITIONS)
    });
    let wf = worst(&freqs, &|w| base.matrix(w, &POSITIONS), &|w| {
        finer.matrix(w, &POSITIONS)
    });
    println!("margin ×2: {wl:?}; mesh ×2: {wf:?}");
    assert!(wl.0 < 1e-4, "margin: {wl:?}");
    assert!(wf.0 < 1e-4, "mesh: {wf:?}");
}

/// LayeredTrack (the wavenumber integral) against the finite model on continuous support,
/// for the slab, the ballast (sleepers smeared) and the rigid base, Euler–Bernoulli rail; then
/// the Timoshenko rail on the slab, where the finite model's linear elements (128 per bay,
/// h² convergence, about 1e-3 at the top of the band) set the agreement.
#[test]
fn layered_track_against_finite_model() {
    for (name, p) in tracks(Support::Continuous, Beam::EulerBernoulli) {
        let (fast, fin) = (layered(&p), FiniteTrack::new(p));
        let w = worst(&FREQS, &|w| fin.matrix(w, &POSITIONS), &|w| {
            fast.matrix(w, &POSITIONS)
        });
        println!("layered EB {name}: {w:?}");
        assert!(w.0 < 1e-4, "{name}: {w:?}");
    }
    // 80 m of margin: the continuous slab track's ends are converged there (its slowest wave,
    // the slab's, decays by e^{-0.03·160} and the layer damps the rail's), and the 128 linear
    // elements per bay make this the costliest model of the file.
    let p = tracks(Support::Continuous, Beam::Timoshenko)[0].1.clone();
    let fast = layered(&p);
    let fin = FiniteTrack {
        margin: 80.0,
        ..FiniteTrack::new(p)
    };
    let freqs = [10.0, 500.0, 1000.0];
    let w = worst(&freqs, &|w| fin.matrix(w, &POSITIONS), &|w| {
        fast.matrix(w, &POSITIONS)
    });
    println!("layered Timoshenko slab: {w:?}");
    assert!(w.0 < 3e-3, "Timoshenko: {w:?}");
}

/// DiscreteTrack against the finite model, the leading wheel above a seat and at mid-span
/// (both models with the contacts at the same places in their bays), every foundation.
/// (1) DiscreteTrack as the vehicle uses it (40 m margin, 4 elements per bay): within 10 %,
/// its error being that of its margin and mesh at 1000 Hz on the far cross receptances (the
/// figures are in docs/track.md); (2) DiscreteTrack with the finite model's margin and mesh
/// (160 m, 16 per bay): two independent assemblies and solvers of the same discretised
/// physics agree to 1e-5.
#[test]
fn discrete_track_against_finite_model() {
    for (name, p) in tracks(Support::Discrete, Beam::EulerBernoulli) {
        for (pos, off) in [
            (BayPosition::AboveSupport, 0.0),
            (BayPosition::MidSpan, 0.5),
        ] {
            let fast = discrete(&p, pos);
            let fin = FiniteTrack {
                offset: off * p.pad.spacing,
                ..FiniteTrack::new(p.clone())
            };
            let w = worst(&FREQS, &|w| fin.matrix(w, &POSITIONS), &|w| {
                fast.matrix(w, &POSITIONS)
            });
            println!("discrete EB {name} {pos:?}, DiscreteTrack's settings: {w:?}");
            assert!(w.0 < 0.1, "{name} {pos:?}: {w:?}");
            let fast = DiscreteTrack {
                margin: fin.margin,
                elements_per_bay: fin.elements_per_bay,
                ..fast
            };
            let w = worst(&FREQS, &|w| fin.matrix(w, &POSITIONS), &|w| {
                fast.matrix(w, &POSITIONS)
            });
            println!("discrete EB {name} {pos:?}, same margin and mesh: {w:?}");
            assert!(w.0 < 1e-5, "{name} {pos:?}: {w:?}");
        }
    }
}

/// The bay average DiscreteTrack gives the vehicle against the mean of the finite model over
/// the same eight offsets, on the default slab track, with the same margin and mesh.
#[test]
fn bay_average_against_finite_model() {
    let p = tracks(Support::Discrete, Beam::EulerBernoulli)[0].1.clone();
    let fin = FiniteTrack::new(p.clone());
    let fast = DiscreteTrack {
        margin: fin.margin,
        elements_per_bay: fin.elements_per_bay,
        ..discrete(&p, BayPosition::Average)
    };
    let freqs = [10.0, 55.0, 1000.0];
    let w = worst(&freqs, &|w| finite_average(&fin, w), &|w| {
        fast.matrix(w, &POSITIONS)
    });
    println!("bay average: {w:?}");
    assert!(w.0 < 1e-5, "{w:?}");
}

/// The Timoshenko rail on discrete seats over the rigid base, mid-span: DiscreteTrack's
/// element (exact in statics, cubic) with 16 elements per bay against the finite model's
/// linear elements (128 per bay), up to 500 Hz, within 1e-2 (the linear element's h² error,
/// 3e-3 between 64 and 128 per bay). Above, towards the pinned–pinned resonance of the rail
/// between seats (near 1000 Hz), the receptance peaks sharply and the small shift of that
/// mode between the two discretisations makes the relative difference grow (28 % at 850 Hz
/// with 64 per bay).
#[test]
fn timoshenko_discrete_against_finite_model() {
    let p = tracks(Support::Discrete, Beam::Timoshenko)[2].1.clone();
    let fast = DiscreteTrack {
        margin: 80.0,
        elements_per_bay: 16,
        ..discrete(&p, BayPosition::MidSpan)
    };
    let fin = FiniteTrack {
        offset: 0.5 * p.pad.spacing,
        margin: 80.0,
        ..FiniteTrack::new(p.clone())
    };
    let freqs = [10.0, 100.0, 300.0, 500.0];
    let w = worst(&freqs, &|w| fin.matrix(w, &POSITIONS), &|w| {
        fast.matrix(w, &POSITIONS)
    });
    println!("Timoshenko discrete, rigid base: {w:?}");
    assert!(w.0 < 1e-2, "{w:?}");
}
