//! The rail on discrete supports: a finite model of a long rail on rail seats every `d`,
//! solved directly at each frequency.
//!
//! The rail is a row of beam elements (Euler–Bernoulli, or Timoshenko with the shear parameter
//! `φ = 12EI/(κGA L²)`: the stiffness that is exact in statics and the consistent mass and
//! rotary inertia of the same interdependent shape functions, Friedman & Kosmatka, *An
//! improved two-node Timoshenko beam finite element*, Computers & Structures 47 (1993)
//! 473–481; `φ = 0` gives the Hermite element). Every seat carries a pad (`k_pad + iωc_pad`)
//! to what is under it: the rigid base, a slab (Hermite beam elements on the mortar layer,
//! a consistent Winkler matrix), or half a sleeper (a mass on the ballast spring and damper).
//! The model spans the contacts and `margin` metres of track beyond each outer one, with free
//! ends; nodes sit at every seat and every contact, and each interval between them is split
//! into elements no longer than `d / elements_per_bay`.
//!
//! At frequency ω the dynamic stiffness `Z = K + iωC − ω²M` (complex symmetric, banded) is
//! factorised once (band LU with partial pivoting) and solved for a unit load at each contact,
//! `x_j = Z⁻¹ e_j`; the one-rail receptance is `α_ij = x_j[i]`, and its derivative follows from
//! the same solutions, `∂α_ij/∂ω = −x_iᵀ (iC − 2ωM) x_j` (Z is symmetric).
//!
//! The receptance depends on where the contacts stand in the bay: [`BayPosition`] puts the
//! leading contact above a seat or at mid-span, or averages over the bay (eight offsets), which
//! is what a vehicle rolling along the track meets on average and what the vehicle uses.

use super::wavenumber::RailBeam;
use super::TrackReceptance;
use faer::Mat;
use num_complex::Complex64;

/// What a rail seat stands on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SeatFoundation {
    /// The rigid base.
    Rigid,
    /// A slab beam under the rail: m_s (kg/m), EI_s (N·m²) on a layer k_m (N/m²), c_m
    /// (N·s/m²) per metre.
    Slab {
        /// m_s (kg/m).
        mass_per_length: f64,
        /// EI_s (N·m²).
        bending_stiffness: f64,
        /// k_m (N/m²).
        stiffness: f64,
        /// c_m (N·s/m²).
        damping: f64,
    },
    /// Half a sleeper of mass M_s (kg) on the ballast, k_b (N/m), c_b (N·s/m) per seat.
    Ballast {
        /// M_s (kg).
        sleeper_mass: f64,
        /// k_b (N/m).
        stiffness: f64,
        /// c_b (N·s/m).
        damping: f64,
    },
}

/// Where the leading contact stands in its bay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BayPosition {
    /// Above a rail seat.
    AboveSupport,
    /// Half-way between two seats.
    MidSpan,
    /// The mean over [`BAY_OFFSETS`] offsets spread evenly over the bay.
    Average,
}

/// Offsets of [`BayPosition::Average`]: the receptance is periodic in the offset, so the
/// evenly spaced mean converges spectrally.
pub const BAY_OFFSETS: usize = 8;

/// A rail on discrete supports, as a finite model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteTrack {
    /// The rail.
    pub rail: RailBeam,
    /// Pad stiffness per seat (N/m).
    pub pad_stiffness: f64,
    /// Pad damping per seat (N·s/m).
    pub pad_damping: f64,
    /// Seat spacing d (m).
    pub spacing: f64,
    /// What the seats stand on.
    pub foundation: SeatFoundation,
    /// Where the leading contact stands.
    pub position: BayPosition,
    /// Track modelled beyond each outer contact (m).
    pub margin: f64,
    /// Elements per bay (at least).
    pub elements_per_bay: usize,
}

/// Default margin (m): beyond 40 m of damped track the ends no longer change the receptances
/// of the default tracks (docs/track.md gives the convergence).
pub const MARGIN: f64 = 40.0;

/// Default elements per bay.
pub const ELEMENTS_PER_BAY: usize = 4;

/// One entry of the assembled matrices: row, column, and the K, C, M coefficients.
#[derive(Debug, Clone, Copy)]
struct Entry {
    r: usize,
    c: usize,
    k: f64,
    cd: f64,
    m: f64,
}

/// The finite model of one placement of the contacts.
struct Assembly {
    n: usize,
    entries: Vec<Entry>,
    /// The rail's vertical DOF at each contact.
    contacts: Vec<usize>,
}

fn add4(entries: &mut Vec<Entry>, dofs: [usize; 4], k: &[[f64; 4]; 4], m: &[[f64; 4]; 4]) {
    for a in 0..4 {
        for b in 0..4 {
            entries.push(Entry {
                r: dofs[a],
                c: dofs[b],
                k: k[a][b],
                cd: 0.0,
                m: m[a][b],
            });
        }
    }
}

/// The Timoshenko element (φ = 0: Hermite) of length `l`: stiffness and mass (translational
/// plus rotary), DOFs (w₁, ψ₁, w₂, ψ₂).
fn beam_element(
    ei: f64,
    m: f64,
    shear: Option<(f64, f64)>,
    l: f64,
) -> ([[f64; 4]; 4], [[f64; 4]; 4]) {
    let (phi, rho_i) = match shear {
        Some((kga, ri)) => (12.0 * ei / (kga * l * l), ri),
        None => (0.0, 0.0),
    };
    let s = ei / ((1.0 + phi) * l.powi(3));
    let l2 = l * l;
    let k = [
        [12.0 * s, 6.0 * l * s, -12.0 * s, 6.0 * l * s],
        [
            6.0 * l * s,
            (4.0 + phi) * l2 * s,
            -6.0 * l * s,
            (2.0 - phi) * l2 * s,
        ],
        [-12.0 * s, -6.0 * l * s, 12.0 * s, -6.0 * l * s],
        [
            6.0 * l * s,
            (2.0 - phi) * l2 * s,
            -6.0 * l * s,
            (4.0 + phi) * l2 * s,
        ],
    ];
    let p2 = phi * phi;
    let t = m * l / (210.0 * (1.0 + phi).powi(2));
    let m11 = (70.0 * p2 + 147.0 * phi + 78.0) * t;
    let m12 = (35.0 * p2 + 77.0 * phi + 44.0) * l / 4.0 * t;
    let m13 = (35.0 * p2 + 63.0 * phi + 27.0) * t;
    let m14 = -(35.0 * p2 + 63.0 * phi + 26.0) * l / 4.0 * t;
    let m22 = (7.0 * p2 + 14.0 * phi + 8.0) * l2 / 4.0 * t;
    let m24 = -(7.0 * p2 + 14.0 * phi + 6.0) * l2 / 4.0 * t;
    let r = rho_i / (30.0 * (1.0 + phi).powi(2) * l);
    let r12 = -(15.0 * phi - 3.0) * l * r;
    let r22 = (10.0 * p2 + 5.0 * phi + 4.0) * l2 * r;
    let r24 = (5.0 * p2 - 5.0 * phi - 1.0) * l2 * r;
    let mm = [
        [m11 + 36.0 * r, m12 + r12, m13 - 36.0 * r, m14 + r12],
        [m12 + r12, m22 + r22, -m14 - r12, m24 + r24],
        [m13 - 36.0 * r, -m14 - r12, m11 + 36.0 * r, -m12 - r12],
        [m14 + r12, m24 + r24, -m12 - r12, m22 + r22],
    ];
    (k, mm)
}

impl DiscreteTrack {
    /// The finite model with the contacts at `x` (m, the model's coordinate; seats at n·d).
    fn assemble(&self, x: &[f64]) -> Assembly {
        let d = self.spacing;
        let lo = x.iter().fold(f64::INFINITY, |a, &b| a.min(b)) - self.margin;
        let hi = x.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b)) + self.margin;
        let (n_lo, n_hi) = ((lo / d).floor() as i64, (hi / d).ceil() as i64);
        // Mandatory points: seats and contacts (a contact within 1e-9 d of a seat is on it).
        let mut points: Vec<(f64, bool)> = (n_lo..=n_hi).map(|s| (s as f64 * d, true)).collect();
        for &c in x {
            if !points.iter().any(|p| (p.0 - c).abs() <= 1e-9 * d) {
                points.push((c, false));
            }
        }
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let h_max = d / self.elements_per_bay.max(1) as f64;
        let mut nodes: Vec<(f64, bool)> = Vec::new();
        for w in points.windows(2) {
            nodes.push(w[0]);
            let parts = ((w[1].0 - w[0].0) / h_max - 1e-9).ceil().max(1.0) as usize;
            for j in 1..parts {
                nodes.push((w[0].0 + (w[1].0 - w[0].0) * j as f64 / parts as f64, false));
            }
        }
        nodes.push(*points.last().expect("at least two seats"));
        // DOFs node by node: rail (w, ψ), slab (w, ψ), sleeper (w, at seats).
        let slab = matches!(self.foundation, SeatFoundation::Slab { .. });
        let ballast = matches!(self.foundation, SeatFoundation::Ballast { .. });
        let mut rail = Vec::with_capacity(nodes.len());
        let mut slab_dofs = Vec::new();
        let mut sleeper = Vec::new();
        let mut n = 0;
        for &(_, seat) in &nodes {
            rail.push(n);
            n += 2;
            if slab {
                slab_dofs.push(n);
                n += 2;
            }
            if ballast && seat {
                sleeper.push(Some(n));
                n += 1;
            } else {
                sleeper.push(None);
            }
        }
        let mut entries = Vec::new();
        let shear = match self.rail {
            RailBeam::Timoshenko {
                shear_stiffness,
                rotary_inertia,
                ..
            } => Some((shear_stiffness, rotary_inertia)),
            RailBeam::EulerBernoulli { .. } => None,
        };
        for e in 0..nodes.len() - 1 {
            let l = nodes[e + 1].0 - nodes[e].0;
            let (k, m) = beam_element(
                self.rail.bending_stiffness(),
                self.rail.mass_per_length(),
                shear,
                l,
            );
            let dofs = [rail[e], rail[e] + 1, rail[e + 1], rail[e + 1] + 1];
            add4(&mut entries, dofs, &k, &m);
            if let SeatFoundation::Slab {
                mass_per_length,
                bending_stiffness,
                stiffness,
                damping,
            } = self.foundation
            {
                let dofs = [
                    slab_dofs[e],
                    slab_dofs[e] + 1,
                    slab_dofs[e + 1],
                    slab_dofs[e + 1] + 1,
                ];
                let (k, m) = beam_element(bending_stiffness, mass_per_length, None, l);
                add4(&mut entries, dofs, &k, &m);
                // The layer: ∫ k_m w² dx with the Hermite shapes is k_m times the mass matrix
                // of unit mass per length.
                let (_, unit) = beam_element(bending_stiffness, 1.0, None, l);
                for a in 0..4 {
                    for b in 0..4 {
                        entries.push(Entry {
                            r: dofs[a],
                            c: dofs[b],
                            k: stiffness * unit[a][b],
                            cd: damping * unit[a][b],
                            m: 0.0,
                        });
                    }
                }
            }
        }
        let (kp, cp) = (self.pad_stiffness, self.pad_damping);
        let spring = |entries: &mut Vec<Entry>, a: usize, b: Option<usize>, k: f64, c: f64| {
            entries.push(Entry {
                r: a,
                c: a,
                k,
                cd: c,
                m: 0.0,
            });
            if let Some(b) = b {
                for (r, cc, s) in [(b, b, 1.0), (a, b, -1.0), (b, a, -1.0)] {
                    entries.push(Entry {
                        r,
                        c: cc,
                        k: s * k,
                        cd: s * c,
                        m: 0.0,
                    });
                }
            }
        };
        for (i, &(_, seat)) in nodes.iter().enumerate() {
            if !seat {
                continue;
            }
            match self.foundation {
                SeatFoundation::Rigid => spring(&mut entries, rail[i], None, kp, cp),
                SeatFoundation::Slab { .. } => {
                    spring(&mut entries, rail[i], Some(slab_dofs[i]), kp, cp)
                }
                SeatFoundation::Ballast {
                    sleeper_mass,
                    stiffness,
                    damping,
                } => {
                    let s = sleeper[i].expect("a sleeper at every seat");
                    spring(&mut entries, rail[i], Some(s), kp, cp);
                    spring(&mut entries, s, None, stiffness, damping);
                    entries.push(Entry {
                        r: s,
                        c: s,
                        k: 0.0,
                        cd: 0.0,
                        m: sleeper_mass,
                    });
                }
            }
        }
        let contacts = x
            .iter()
            .map(|&c| {
                let i = nodes
                    .iter()
                    .position(|p| (p.0 - c).abs() <= 1e-9 * d)
                    .expect("every contact is a node");
                rail[i]
            })
            .collect();
        Assembly {
            n,
            entries,
            contacts,
        }
    }

    /// The one-rail receptances between the contacts at `x` (m, model coordinate) and their
    /// ω-derivatives.
    fn solve(&self, omega: Complex64, x: &[f64]) -> (Mat<Complex64>, Mat<Complex64>) {
        let a = self.assemble(x);
        let i = Complex64::i();
        let z = |e: &Entry| e.k + i * omega * e.cd - omega * omega * e.m;
        let band = a
            .entries
            .iter()
            .map(|e| e.r.abs_diff(e.c))
            .max()
            .unwrap_or(0);
        let mut lu = BandLu::new(a.n, band);
        for e in &a.entries {
            lu.add(e.r, e.c, z(e));
        }
        lu.factor();
        let nc = a.contacts.len();
        let sols: Vec<Vec<Complex64>> = a
            .contacts
            .iter()
            .map(|&dof| {
                let mut b = vec![Complex64::new(0.0, 0.0); a.n];
                b[dof] = Complex64::new(1.0, 0.0);
                lu.solve(&mut b);
                b
            })
            .collect();
        let alpha = Mat::from_fn(nc, nc, |r, c| sols[c][a.contacts[r]]);
        let mut dalpha = Mat::<Complex64>::zeros(nc, nc);
        for e in &a.entries {
            let dz = i * e.cd - 2.0 * omega * e.m;
            if dz == Complex64::new(0.0, 0.0) {
                continue;
            }
            for r in 0..nc {
                for c in 0..nc {
                    dalpha[(r, c)] -= sols[r][e.r] * dz * sols[c][e.c];
                }
            }
        }
        (alpha, dalpha)
    }

    /// The per-wheelset matrices (half the one-rail receptances) with the leading contact at
    /// `offset` (m) past a seat, the others `positions[k] − positions[0]` behind it.
    pub fn matrices_at(
        &self,
        omega: Complex64,
        positions: &[f64],
        offset: f64,
    ) -> (Mat<Complex64>, Mat<Complex64>) {
        let p0 = positions.first().copied().unwrap_or(0.0);
        let x: Vec<f64> = positions.iter().map(|&p| offset + (p - p0)).collect();
        let (a, da) = self.solve(omega, &x);
        let n = x.len();
        (
            Mat::from_fn(n, n, |r, c| 0.5 * a[(r, c)]),
            Mat::from_fn(n, n, |r, c| 0.5 * da[(r, c)]),
        )
    }

    fn matrices(&self, omega: Complex64, positions: &[f64]) -> (Mat<Complex64>, Mat<Complex64>) {
        let d = self.spacing;
        match self.position {
            BayPosition::AboveSupport => self.matrices_at(omega, positions, 0.0),
            BayPosition::MidSpan => self.matrices_at(omega, positions, 0.5 * d),
            BayPosition::Average => {
                let n = positions.len();
                let mut a = Mat::<Complex64>::zeros(n, n);
                let mut da = Mat::<Complex64>::zeros(n, n);
                let w = 1.0 / BAY_OFFSETS as f64;
                for j in 0..BAY_OFFSETS {
                    let (x, dx) =
                        self.matrices_at(omega, positions, d * j as f64 / BAY_OFFSETS as f64);
                    for r in 0..n {
                        for c in 0..n {
                            a[(r, c)] += w * x[(r, c)];
                            da[(r, c)] += w * dx[(r, c)];
                        }
                    }
                }
                (a, da)
            }
        }
    }
}

impl TrackReceptance for DiscreteTrack {
    fn matrix(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        self.matrices(omega, positions).0
    }

    fn derivative(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        self.matrices(omega, positions).1
    }

    fn matrix_and_derivative(
        &self,
        omega: Complex64,
        positions: &[f64],
    ) -> (Mat<Complex64>, Mat<Complex64>) {
        self.matrices(omega, positions)
    }
}

/// A complex band matrix and its LU factorisation with partial pivoting (the scheme of
/// LAPACK's `gbtf2`: the row exchanges widen the upper band by the lower one).
struct BandLu {
    n: usize,
    kl: usize,
    ku: usize,
    width: usize,
    a: Vec<Complex64>,
    pivots: Vec<usize>,
}

impl BandLu {
    fn new(n: usize, band: usize) -> Self {
        let (kl, ku) = (band, 2 * band);
        let width = kl + ku + 1;
        Self {
            n,
            kl,
            ku,
            width,
            a: vec![Complex64::new(0.0, 0.0); n * width],
            pivots: vec![0; n],
        }
    }

    fn at(&self, i: usize, j: usize) -> usize {
        debug_assert!(j + self.kl >= i && j <= i + self.ku);
        i * self.width + (j + self.kl - i)
    }

    fn add(&mut self, i: usize, j: usize, v: Complex64) {
        let p = self.at(i, j);
        self.a[p] += v;
    }

    fn factor(&mut self) {
        let n = self.n;
        let scale = self.a.iter().fold(0.0f64, |m, v| m.max(v.norm()));
        for k in 0..n {
            let last = (k + self.kl).min(n - 1);
            let mut p = k;
            let mut best = self.a[self.at(k, k)].norm();
            for i in k + 1..=last {
                let v = self.a[self.at(i, k)].norm();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            self.pivots[k] = p;
            let right = (k + self.ku).min(n - 1);
            if p != k {
                for j in k..=right {
                    let (x, y) = (self.at(k, j), self.at(p, j));
                    self.a.swap(x, y);
                }
            }
            let kk = self.at(k, k);
            if self.a[kk].norm() == 0.0 {
                // Exactly singular only at an undamped mode; a pivot of the matrix's rounding
                // size keeps the solution finite there.
                self.a[kk] = Complex64::new(f64::EPSILON * scale, 0.0);
            }
            let pivot = self.a[kk];
            for i in k + 1..=last {
                let ik = self.at(i, k);
                let l = self.a[ik] / pivot;
                self.a[ik] = l;
                if l == Complex64::new(0.0, 0.0) {
                    continue;
                }
                for j in k + 1..=right {
                    let (x, y) = (self.at(i, j), self.at(k, j));
                    let v = self.a[y];
                    self.a[x] -= l * v;
                }
            }
        }
    }

    fn solve(&self, b: &mut [Complex64]) {
        let n = self.n;
        for k in 0..n {
            b.swap(k, self.pivots[k]);
            let bk = b[k];
            for i in k + 1..=(k + self.kl).min(n - 1) {
                b[i] -= self.a[self.at(i, k)] * bk;
            }
        }
        for k in (0..n).rev() {
            let mut s = b[k];
            for j in k + 1..=(k + self.ku).min(n - 1) {
                s -= self.a[self.at(k, j)] * b[j];
            }
            b[k] = s / self.a[self.at(k, k)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The band LU against a dense solve of the same matrix (a random band matrix, with row
    /// exchanges forced by a small diagonal).
    #[test]
    fn band_lu_solves() {
        let n = 40;
        let band = 3;
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut dense = Mat::<Complex64>::zeros(n, n);
        let mut lu = BandLu::new(n, band);
        for i in 0..n {
            for j in i.saturating_sub(band)..=(i + band).min(n - 1) {
                let v = Complex64::new(rnd(), rnd()) * if i == j { 1e-3 } else { 1.0 };
                dense[(i, j)] = v;
                lu.add(i, j, v);
            }
        }
        lu.factor();
        let x: Vec<Complex64> = (0..n).map(|_| Complex64::new(rnd(), rnd())).collect();
        let mut b: Vec<Complex64> = (0..n)
            .map(|i| (0..n).map(|j| dense[(i, j)] * x[j]).sum())
            .collect();
        lu.solve(&mut b);
        for i in 0..n {
            assert!(
                (b[i] - x[i]).norm() < 1e-10,
                "{i}: {} against {}",
                b[i],
                x[i]
            );
        }
    }

    /// ∂α/∂ω of the finite model against a fourth-order central difference with h = 1e-4 ω,
    /// for every foundation, Timoshenko rail on the slab. The model is a rational function of
    /// ω whose end reflections put resonances about 1 % of ω apart at 700 Hz, so α varies on
    /// the scale ω/100 and the truncation is about (100 h/ω)⁴/30 ≈ 3e-10; the rounding of the
    /// solves, ε κ(Z) |α| ω/h with κ(Z) ≲ 1e6, stays below 1e-6 of |α'|.
    #[test]
    fn derivative_is_the_difference_quotient() {
        let eb = RailBeam::EulerBernoulli {
            bending_stiffness: 6.627e6,
            mass_per_length: 60.64,
        };
        let base = DiscreteTrack {
            rail: eb,
            pad_stiffness: 5e7,
            pad_damping: 3.6e4,
            spacing: 0.65,
            foundation: SeatFoundation::Rigid,
            position: BayPosition::MidSpan,
            margin: 10.0,
            elements_per_bay: 2,
        };
        let models = [
            base,
            DiscreteTrack {
                rail: RailBeam::Timoshenko {
                    bending_stiffness: 6.627e6,
                    mass_per_length: 60.64,
                    shear_stiffness: 3.3e8,
                    rotary_inertia: 0.25,
                },
                foundation: SeatFoundation::Slab {
                    mass_per_length: 600.0,
                    bending_stiffness: 2.88e7,
                    stiffness: 1.5e9,
                    damping: 8.3e4,
                },
                ..base
            },
            DiscreteTrack {
                foundation: SeatFoundation::Ballast {
                    sleeper_mass: 118.5,
                    stiffness: 1.8e8,
                    damping: 5.88e4,
                },
                position: BayPosition::AboveSupport,
                ..base
            },
        ];
        let positions = [0.0, 2.5, 7.0];
        for t in models {
            for f in [10.0, 120.0, 700.0] {
                let w = Complex64::new(2.0 * std::f64::consts::PI * f, 0.0);
                let h = 1e-4 * w.re;
                let d = t.derivative(w, &positions);
                let at = |s: f64| t.matrix(w + s * h, &positions);
                let (p, m, p2, m2) = (at(1.0), at(-1.0), at(2.0), at(-2.0));
                for r in 0..3 {
                    for c in 0..3 {
                        let fd = (8.0 * (p[(r, c)] - m[(r, c)]) - (p2[(r, c)] - m2[(r, c)]))
                            / (12.0 * h);
                        assert!(
                            (fd - d[(r, c)]).norm() < 1e-6 * d[(0, 0)].norm(),
                            "{f} Hz ({r}, {c}): {} against {fd}",
                            d[(r, c)]
                        );
                    }
                }
            }
        }
    }
}
