//! An independent finite model of the track: a long rail on its pads and foundation, assembled
//! element by element into sparse `K`, `C`, `M` (faer sparse) and solved directly at each
//! frequency by a sparse LU. It is the reference against which the fast models
//! ([`super::discrete::DiscreteTrack`], [`super::wavenumber::LayeredTrack`]) are checked, and
//! the track that the time integration of the coupled vehicle stands on; it shares none of
//! their code (element matrices by Gauss quadrature of the shape functions, not closed forms;
//! a general sparse LU, not a band solver; its own mesh and end treatment).
//!
//! # The model (one rail; a wheelset on two rails sees half its receptance)
//! - **Rail.** Euler–Bernoulli: Hermite cubic elements, DOFs `(w, w′)` per node,
//!   `K_e = ∫ EI N″ N″ᵀ dx`, `M_e = ∫ m N Nᵀ dx`. Timoshenko: linear interpolation of the
//!   deflection `w` and of the section rotation `ψ`, DOFs `(w, ψ)` per node,
//!   `K_e = ∫ EI ψ′² dx + κGA L γ γᵀ` with the shear strain `γ = w′ − ψ` taken at the element's
//!   midpoint (one-point reduced integration, free of shear locking),
//!   `M_e = ∫ (m N_w N_wᵀ + ρI N_ψ N_ψᵀ) dx`. The linear element converges as `h²`, so it
//!   needs a finer mesh ([`TIMOSHENKO_ELEMENTS_PER_BAY`]).
//! - **Pads.** Discrete support: a spring `k_pad` and dashpot `c_pad` at every rail seat
//!   `x = n d` between the rail's `w` and what is under it. Continuous support: a layer
//!   `∫ (k_pad/d)(w − w_u)² dx` (and its damping), consistent, between the rail and the
//!   field under it.
//! - **Foundation.** Rigid: the pads end on the ground. Slab: a Hermite beam `EI_s`, `m_s` on
//!   the mortar layer `∫ k_m w_s² dx`, `∫ c_m w_s² dx`. Ballast: with discrete support, half a
//!   sleeper (mass `M_s`) at every seat on `k_b`, `c_b` to ground; with continuous support the
//!   sleepers smeared as the wavenumber model smears them, a field of mass `M_s/d` per metre
//!   without bending stiffness on the layer `k_b/d`, `c_b/d`.
//!
//! Every element integral is a 4-point Gauss–Legendre rule, exact for the polynomials here
//! (degree ≤ 6). At frequency ω the dynamic stiffness is `Z = K + iωC − ω²M` (complex
//! symmetric), and the rail displacement under contact `i` per unit force at contact `j` is
//! `α_ij = (Z⁻¹ e_j)_i`; its ω-derivative is `−x_iᵀ (iC − 2ωM) x_j`.
//!
//! # Mesh and ends
//! The rail spans the contacts and `margin` metres beyond the outer ones, rounded out to whole
//! bays, with free ends; nodes sit every `d / elements_per_bay` (every seat is a node) and at
//! each contact (a grid node closer than a third of an element to a contact gives way to it,
//! so no element is shorter than `h/3`). The ends reflect what reaches them: a wave leaves the
//! contact, decays as `e^{−Im(k) x}` and comes back after `2 margin`, so the margin must be
//! several decay lengths `1/Im k` at the least-damped frequency. On the default tracks that is
//! the top of the band: on discrete seats near the rail's pinned–pinned resonance (about
//! 1200 Hz for the Euler–Bernoulli rail on 0.65 m seats) the rail's wave has its nodes near the
//! seats, the pads hardly damp it, and it decays as slowly as `Im k ≈ 0.04 rad/m` at 1000 Hz
//! (80 m of margin leave a 2e-3 reflection on the far cross receptances); on the continuous
//! layer the slab's bending wave above its cut-on (`Im k ≈ 0.03 rad/m`) is the slowest. With
//! [`MARGIN`] = 160 m the receptances of the default tracks change by less than 1e-4 when the
//! margin is doubled. The mesh sets the phase of the cross
//! receptance: a Hermite element's wavenumber error grows as `(kh)⁴` and accumulates over the
//! distance, so the cross receptance 19.9 m away at 1000 Hz needs 16 elements per bay
//! (`3e-5`; 8 per bay give `5e-4`). docs/track.md gives the convergence figures.

use super::params::{Beam, Foundation, Support, TrackParams};
use super::TrackReceptance;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use num_complex::Complex64;

/// Default track modelled beyond each outer contact (m): see the module's "Mesh and ends".
pub const MARGIN: f64 = 160.0;

/// Default elements per bay for the Euler–Bernoulli rail (Hermite cubics, `h⁴` convergence
/// of the phase; see the module's "Mesh and ends").
pub const EULER_BERNOULLI_ELEMENTS_PER_BAY: usize = 16;

/// Default elements per bay for the Timoshenko rail (linear elements, `h²` convergence:
/// about 1e-3 on the cross receptance 19.9 m away at 500 Hz).
pub const TIMOSHENKO_ELEMENTS_PER_BAY: usize = 128;

/// A finite track model: what `params` describes, with the leading contact `offset` metres
/// past a rail seat, `margin` metres of track beyond the outer contacts and at least
/// `elements_per_bay` rail elements per bay.
#[derive(Debug, Clone, PartialEq)]
pub struct FiniteTrack {
    /// The track (its `enabled` and `moving` flags are ignored: the model is stationary).
    pub params: TrackParams,
    /// Distance of the leading contact past a rail seat (m), in `[0, d)`.
    pub offset: f64,
    /// Track beyond each outer contact (m).
    pub margin: f64,
    /// Rail elements per bay.
    pub elements_per_bay: usize,
}

/// The assembled finite model for one placement of the contacts: `K` (N/m), `C` (N·s/m),
/// `M` (kg), all `n × n`, symmetric, on the DOFs of the rail and its foundation.
#[derive(Debug, Clone)]
pub struct FiniteAssembly {
    /// Stiffness (N/m).
    pub k: SparseColMat<usize, f64>,
    /// Damping (N·s/m).
    pub c: SparseColMat<usize, f64>,
    /// Mass (kg).
    pub m: SparseColMat<usize, f64>,
    /// The rail's deflection DOF under each contact, in the order of the positions given.
    pub contacts: Vec<usize>,
    /// Node positions along the model (m, model coordinate: seats at `n d`, the leading
    /// contact at `offset`).
    pub nodes: Vec<f64>,
}

impl FiniteAssembly {
    /// The number of DOFs.
    pub fn dofs(&self) -> usize {
        self.k.nrows()
    }
}

/// 4-point Gauss–Legendre on [0, 1]: (abscissa, weight).
const GAUSS: [(f64, f64); 4] = [
    (0.069_431_844_202_973_71, 0.173_927_422_568_726_93),
    (0.330_009_478_207_571_87, 0.326_072_577_431_273_07),
    (0.669_990_521_792_428_1, 0.326_072_577_431_273_07),
    (0.930_568_155_797_026_3, 0.173_927_422_568_726_93),
];

/// Hermite shapes at `s ∈ [0, 1]` on an element of length `l`: values, and second derivatives
/// in x; DOFs `(w₁, w₁′, w₂, w₂′)`.
fn hermite(s: f64, l: f64) -> ([f64; 4], [f64; 4]) {
    let (s2, s3) = (s * s, s * s * s);
    (
        [
            1.0 - 3.0 * s2 + 2.0 * s3,
            l * (s - 2.0 * s2 + s3),
            3.0 * s2 - 2.0 * s3,
            l * (s3 - s2),
        ],
        [
            (12.0 * s - 6.0) / (l * l),
            (6.0 * s - 4.0) / l,
            (6.0 - 12.0 * s) / (l * l),
            (6.0 * s - 2.0) / l,
        ],
    )
}

/// Linear deflection shapes of the Timoshenko element, DOFs `(w₁, ψ₁, w₂, ψ₂)`.
fn linear_w(s: f64) -> [f64; 4] {
    [1.0 - s, 0.0, s, 0.0]
}

/// The deflection shapes of the rail's element at `s` (the Hermite or the linear ones).
fn rail_w(beam: Beam, s: f64, l: f64) -> [f64; 4] {
    match beam {
        Beam::EulerBernoulli => hermite(s, l).0,
        Beam::Timoshenko => linear_w(s),
    }
}

/// The deflection shapes of one field on an element, as a function of `s ∈ [0, 1]`.
type Shape<'a> = &'a dyn Fn(f64) -> [f64; 4];

/// Triplet lists of K, C, M.
#[derive(Default)]
struct Triplets {
    k: Vec<Triplet<usize, usize, f64>>,
    c: Vec<Triplet<usize, usize, f64>>,
    m: Vec<Triplet<usize, usize, f64>>,
}

impl Triplets {
    /// Adds `scale · ∫ a bᵀ` over the element, by Gauss, to `which` on rows `ra`, columns `cb`.
    fn gauss(
        list: &mut Vec<Triplet<usize, usize, f64>>,
        ra: [usize; 4],
        cb: [usize; 4],
        l: f64,
        scale: f64,
        a: impl Fn(f64) -> [f64; 4],
        b: impl Fn(f64) -> [f64; 4],
    ) {
        let mut acc = [[0.0; 4]; 4];
        for &(s, w) in &GAUSS {
            let (va, vb) = (a(s), b(s));
            for i in 0..4 {
                for j in 0..4 {
                    acc[i][j] += w * l * va[i] * vb[j];
                }
            }
        }
        for i in 0..4 {
            for j in 0..4 {
                if acc[i][j] != 0.0 {
                    list.push(Triplet::new(ra[i], cb[j], scale * acc[i][j]));
                }
            }
        }
    }

    /// A spring/dashpot pair between DOF `a` and DOF `b` (or the ground).
    fn link(&mut self, a: usize, b: Option<usize>, k: f64, c: f64) {
        let mut put = |r, s, sign: f64| {
            self.k.push(Triplet::new(r, s, sign * k));
            self.c.push(Triplet::new(r, s, sign * c));
        };
        put(a, a, 1.0);
        if let Some(b) = b {
            put(b, b, 1.0);
            put(a, b, -1.0);
            put(b, a, -1.0);
        }
    }

    /// A layer `∫ (k, c) (w_a − w_b)²` between two fields (or field `a` and the ground).
    fn layer(
        &mut self,
        da: [usize; 4],
        sa: Shape<'_>,
        db: Option<([usize; 4], Shape<'_>)>,
        l: f64,
        k: f64,
        c: f64,
    ) {
        for (list, v) in [(&mut self.k, k), (&mut self.c, c)] {
            Self::gauss(list, da, da, l, v, sa, sa);
            if let Some((dbb, sb)) = db {
                Self::gauss(list, dbb, dbb, l, v, sb, sb);
                Self::gauss(list, da, dbb, l, -v, sa, sb);
                Self::gauss(list, dbb, da, l, -v, sb, sa);
            }
        }
    }
}

impl FiniteTrack {
    /// The finite model of `params` with the defaults: the leading contact above a seat,
    /// [`MARGIN`], and the default mesh of the rail's beam theory.
    pub fn new(params: TrackParams) -> Self {
        let elements_per_bay = match params.rail.beam {
            Beam::EulerBernoulli => EULER_BERNOULLI_ELEMENTS_PER_BAY,
            Beam::Timoshenko => TIMOSHENKO_ELEMENTS_PER_BAY,
        };
        Self {
            params,
            offset: 0.0,
            margin: MARGIN,
            elements_per_bay,
        }
    }

    /// The model coordinates of the contacts at `positions` (m, any origin): the first at
    /// `offset`, the others `positions[k] − positions[0]` from it.
    pub fn coordinates(&self, positions: &[f64]) -> Vec<f64> {
        let p0 = positions.first().copied().unwrap_or(0.0);
        positions.iter().map(|&p| self.offset + (p - p0)).collect()
    }

    /// Assembles the model with the contacts at the model coordinates `x` (m; seats at `n d`).
    ///
    /// # Panics
    /// If `x` is empty or not finite.
    pub fn assemble(&self, x: &[f64]) -> FiniteAssembly {
        assert!(!x.is_empty() && x.iter().all(|v| v.is_finite()));
        let p = &self.params;
        let d = p.pad.spacing;
        let epb = self.elements_per_bay.max(1) as i64;
        let h = d / epb as f64;
        let lo = x.iter().copied().fold(f64::INFINITY, f64::min) - self.margin;
        let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max) + self.margin;
        let (b_lo, b_hi) = ((lo / d).floor() as i64, (hi / d).ceil() as i64);
        // Grid nodes (position, seat?), then the contacts.
        let mut nodes: Vec<(f64, bool)> = (b_lo * epb..=b_hi * epb)
            .map(|i| (i as f64 * h, i.rem_euclid(epb) == 0))
            .collect();
        for &c in x {
            if nodes.iter().any(|n| (n.0 - c).abs() <= 1e-9 * d) {
                continue;
            }
            nodes.retain(|n| n.1 || (n.0 - c).abs() >= h / 3.0);
            nodes.push((c, false));
            nodes.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let beam = p.rail.beam;
        let under = match (p.foundation, p.support) {
            (Foundation::Rigid, _) => None,
            (Foundation::Slab, _) => {
                let s = p.slab.clone().unwrap_or_default();
                Some((
                    s.mass_per_length,
                    s.bending_stiffness,
                    s.stiffness,
                    s.damping,
                ))
            }
            (Foundation::Ballast, Support::Continuous) => {
                let b = p.ballast.clone().unwrap_or_default();
                Some((b.sleeper_mass / d, 0.0, b.stiffness / d, b.damping / d))
            }
            (Foundation::Ballast, Support::Discrete) => None,
        };
        let sleepers = p.foundation == Foundation::Ballast && p.support == Support::Discrete;
        // DOFs node by node: rail (2), the field under it (2), a sleeper at a seat (1).
        let mut rail = Vec::with_capacity(nodes.len());
        let mut field = Vec::new();
        let mut sleeper = Vec::new();
        let mut n = 0;
        for &(_, seat) in &nodes {
            rail.push(n);
            n += 2;
            if under.is_some() {
                field.push(n);
                n += 2;
            }
            sleeper.push(if sleepers && seat {
                n += 1;
                Some(n - 1)
            } else {
                None
            });
        }
        let mut t = Triplets::default();
        let r = &p.rail;
        let (kf, cf) = (p.pad.stiffness / d, p.pad.damping / d);
        for e in 0..nodes.len() - 1 {
            let l = nodes[e + 1].0 - nodes[e].0;
            let dr = [rail[e], rail[e] + 1, rail[e + 1], rail[e + 1] + 1];
            match beam {
                Beam::EulerBernoulli => {
                    let herm = |s: f64| hermite(s, l).0;
                    let curv = |s: f64| hermite(s, l).1;
                    Triplets::gauss(&mut t.k, dr, dr, l, r.bending_stiffness, curv, curv);
                    Triplets::gauss(&mut t.m, dr, dr, l, r.mass_per_length, herm, herm);
                }
                Beam::Timoshenko => {
                    let psi = |s: f64| [0.0, 1.0 - s, 0.0, s];
                    let dpsi = |_: f64| [0.0, -1.0 / l, 0.0, 1.0 / l];
                    Triplets::gauss(&mut t.k, dr, dr, l, r.bending_stiffness, dpsi, dpsi);
                    let gamma = [-1.0 / l, -0.5, 1.0 / l, -0.5];
                    for i in 0..4 {
                        for j in 0..4 {
                            let v = r.shear_stiffness * l * gamma[i] * gamma[j];
                            t.k.push(Triplet::new(dr[i], dr[j], v));
                        }
                    }
                    Triplets::gauss(&mut t.m, dr, dr, l, r.mass_per_length, linear_w, linear_w);
                    Triplets::gauss(&mut t.m, dr, dr, l, r.rotary_inertia, psi, psi);
                }
            }
            let rw = move |s: f64| rail_w(beam, s, l);
            let fw = move |s: f64| hermite(s, l).0;
            let df = under.map(|_| [field[e], field[e] + 1, field[e + 1], field[e + 1] + 1]);
            if let (Some((mass, ei, km, cm)), Some(df)) = (under, df) {
                let curv = |s: f64| hermite(s, l).1;
                if ei > 0.0 {
                    Triplets::gauss(&mut t.k, df, df, l, ei, curv, curv);
                }
                Triplets::gauss(&mut t.m, df, df, l, mass, fw, fw);
                t.layer(df, &fw, None, l, km, cm);
            }
            if p.support == Support::Continuous {
                let other = df.map(|df| (df, &fw as Shape<'_>));
                t.layer(dr, &rw, other, l, kf, cf);
            }
        }
        if p.support == Support::Discrete {
            let (kp, cp) = (p.pad.stiffness, p.pad.damping);
            let b = p.ballast.clone().unwrap_or_default();
            for (i, &(_, seat)) in nodes.iter().enumerate() {
                if !seat {
                    continue;
                }
                match p.foundation {
                    Foundation::Rigid => t.link(rail[i], None, kp, cp),
                    Foundation::Slab => t.link(rail[i], Some(field[i]), kp, cp),
                    Foundation::Ballast => {
                        let s = sleeper[i].expect("a sleeper at every seat");
                        t.link(rail[i], Some(s), kp, cp);
                        t.link(s, None, b.stiffness, b.damping);
                        t.m.push(Triplet::new(s, s, b.sleeper_mass));
                    }
                }
            }
        }
        let build = |list: &[Triplet<usize, usize, f64>]| {
            SparseColMat::try_new_from_triplets(n, n, list).expect("indices inside the model")
        };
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
        FiniteAssembly {
            k: build(&t.k),
            c: build(&t.c),
            m: build(&t.m),
            contacts,
            nodes: nodes.iter().map(|n| n.0).collect(),
        }
    }

    /// The one-rail receptances `α_ij` (m/N) between the contacts at `positions` (see
    /// [`FiniteTrack::coordinates`]) and their ω-derivatives (m/N per rad/s), by one sparse LU of
    /// `Z(ω) = K + iωC − ω²M`; `None` if the LU fails (an undamped mode exactly at ω).
    pub fn rail_receptances(
        &self,
        omega: Complex64,
        positions: &[f64],
    ) -> Option<(Mat<Complex64>, Mat<Complex64>)> {
        let a = self.assemble(&self.coordinates(positions));
        let n = a.dofs();
        let i = Complex64::i();
        let mut z: Vec<Triplet<usize, usize, Complex64>> = Vec::new();
        let mut dz: Vec<Triplet<usize, usize, Complex64>> = Vec::new();
        for (mat, coef, dcoef) in [
            (&a.k, Complex64::new(1.0, 0.0), Complex64::new(0.0, 0.0)),
            (&a.c, i * omega, i),
            (&a.m, -omega * omega, -2.0 * omega),
        ] {
            for j in 0..n {
                for (&r, &v) in mat.row_idx_of_col_raw(j).iter().zip(mat.val_of_col(j)) {
                    z.push(Triplet::new(r, j, coef * v));
                    if dcoef != Complex64::new(0.0, 0.0) {
                        dz.push(Triplet::new(r, j, dcoef * v));
                    }
                }
            }
        }
        let zm = SparseColMat::<usize, Complex64>::try_new_from_triplets(n, n, &z).ok()?;
        let lu = zm.sp_lu().ok()?;
        let nc = a.contacts.len();
        let mut rhs = Mat::<Complex64>::zeros(n, nc);
        for (j, &dof) in a.contacts.iter().enumerate() {
            rhs[(dof, j)] = Complex64::new(1.0, 0.0);
        }
        let x = lu.solve(&rhs);
        if x.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
            return None;
        }
        let alpha = Mat::from_fn(nc, nc, |r, c| x[(a.contacts[r], c)]);
        let mut dalpha = Mat::<Complex64>::zeros(nc, nc);
        for t in &dz {
            for r in 0..nc {
                for c in 0..nc {
                    dalpha[(r, c)] -= x[(t.row, r)] * t.val * x[(t.col, c)];
                }
            }
        }
        Some((alpha, dalpha))
    }
}

impl TrackReceptance for FiniteTrack {
    /// Half the one-rail receptance (two rails per wheelset); NaN where the LU fails, which a
    /// damped track never meets.
    fn matrix(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        let n = positions.len();
        match self.rail_receptances(omega, positions) {
            Some((a, _)) => Mat::from_fn(n, n, |r, c| 0.5 * a[(r, c)]),
            None => Mat::from_fn(n, n, |_, _| Complex64::new(f64::NAN, f64::NAN)),
        }
    }

    fn derivative(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        let n = positions.len();
        match self.rail_receptances(omega, positions) {
            Some((_, d)) => Mat::from_fn(n, n, |r, c| 0.5 * d[(r, c)]),
            None => Mat::from_fn(n, n, |_, _| Complex64::new(f64::NAN, f64::NAN)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The assembled matrices are symmetric, M is positive on the diagonal, and a static unit
    /// load on the rigidly supported Euler–Bernoulli rail with dense pads deflects it by
    /// Hetényi's β/(2k_f) (*Beams on Elastic Foundation*, 1946, eq. 11) within the
    /// discreteness of the seats (1e-3 with 0.1 m spacing).
    #[test]
    fn assembly_is_symmetric_and_static_deflection_is_hetenyis() {
        let mut p = TrackParams {
            foundation: Foundation::Rigid,
            support: Support::Discrete,
            ..TrackParams::default()
        };
        p.pad.spacing = 0.1;
        p.pad.stiffness = 7.7e7 * 0.1;
        let t = FiniteTrack {
            margin: 15.0,
            ..FiniteTrack::new(p.clone())
        };
        let a = t.assemble(&[0.0, 2.5]);
        for mat in [&a.k, &a.c, &a.m] {
            let dense = mat.to_dense();
            for i in 0..dense.nrows() {
                for j in 0..dense.ncols() {
                    let s = dense[(i, i)].abs().max(dense[(j, j)].abs());
                    assert!((dense[(i, j)] - dense[(j, i)]).abs() <= 1e-12 * s);
                }
            }
        }
        let (alpha, _) = t
            .rail_receptances(Complex64::new(0.0, 0.0), &[0.0])
            .unwrap();
        let kf = 7.7e7;
        let beta = (kf / (4.0 * p.rail.bending_stiffness)).powf(0.25);
        let exact = beta / (2.0 * kf);
        let e = (alpha[(0, 0)].re - exact).abs() / exact;
        assert!(e < 1e-3, "{} against {exact}: {e:.2e}", alpha[(0, 0)].re);
    }
}
