//! The assembly of the vehicle's linear system: the longitudinal stations, the free–free
//! modes of the car body's beam, the primary spring chain's surge frequency and mass, and the
//! mass, stiffness and damping matrices (kg, N/m, N·s/m) of every part.

use super::{
    BodyModel, BodyPoint, DampingModel, DofMap, PrimaryModel, VehicleError, VehicleParams,
    VehicleProblem,
};
use crate::model::beam::Beam;
use crate::modes::modal::{ModalBasis, ModeSelection};
use crate::structure::system::{Damping, LinearSystem, ModalDamping};
use faer::Mat;
use std::f64::consts::PI;

/// Longitudinal stations of the vehicle (m from the front end).
pub(super) struct Stations {
    pub(super) pivots: [f64; 2],
    pub(super) centroid: f64,
}

pub(super) fn stations(p: &VehicleParams) -> Stations {
    let c = p.body.length / 2.0;
    let a = p.body.pivot_half_distance;
    Stations {
        pivots: [c - a, c + a],
        centroid: c,
    }
}

/// Free–free beam modes over the beam DOFs: explicit rigid bounce and pitch about the centre,
/// then the bending modes, all mass-normalised. Returns (shapes, bending ω in rad/s).
pub(super) fn beam_modes(beam: &Beam) -> (Mat<f64>, Vec<f64>) {
    let (k, m) = beam.matrices();
    let n = beam.dofs();
    let sys = LinearSystem::new(m.clone(), k, Damping::None).expect("a beam's matrices are valid");
    let modes = ModalBasis::new(&sys, ModeSelection::All).expect("a beam's eigenproblem solves");
    let c = beam.length() / 2.0;
    let mut rigid = Mat::<f64>::zeros(n, 2);
    for (i, &x) in beam.nodes.iter().enumerate() {
        rigid[(2 * i, 0)] = 1.0;
        rigid[(2 * i, 1)] = x - c;
        rigid[(2 * i + 1, 1)] = 1.0;
    }
    for j in 0..2 {
        let col = rigid.col(j).to_owned();
        let mm = (col.transpose() * &m * &col).sqrt();
        for i in 0..n {
            rigid[(i, j)] /= mm;
        }
    }
    let mut shapes = Mat::<f64>::zeros(n, n);
    for i in 0..n {
        shapes[(i, 0)] = rigid[(i, 0)];
        shapes[(i, 1)] = rigid[(i, 1)];
    }
    let nb = n - modes.rigid;
    for j in 0..nb {
        // Fix the sign: positive deflection at the front end.
        let s = if modes.shapes[(0, modes.rigid + j)] < 0.0 {
            -1.0
        } else {
            1.0
        };
        for i in 0..n {
            shapes[(i, 2 + j)] = s * modes.shapes[(i, modes.rigid + j)];
        }
    }
    (shapes, modes.omega[modes.rigid..].to_vec())
}

/// The first surge frequency of the fixed–fixed chain: `2 √(K_pzn/m_sn) sin(π/(2(N+1)))`.
pub fn chain_surge_frequency(kpz: f64, spring_mass: f64, blocks: usize) -> f64 {
    let n = blocks as f64;
    2.0 * ((n + 1.0) * kpz / (spring_mass / n)).sqrt() * (PI / (2.0 * (n + 1.0))).sin()
}

/// The spring mass that puts the chain's first surge frequency at `omega_bar`.
pub fn spring_mass_for(kpz: f64, omega_bar: f64, blocks: usize) -> f64 {
    let n = blocks as f64;
    n * (n + 1.0) * kpz * (2.0 * (PI / (2.0 * (n + 1.0))).sin() / omega_bar).powi(2)
}

/// Linear-system assembly of the vehicle with a given spring mass (no nonlinear elements).
pub(super) struct Assembly {
    pub(super) mass: Mat<f64>,
    pub(super) stiffness: Mat<f64>,
    pub(super) damping: Mat<f64>,
    pub(super) dofs: DofMap,
    pub(super) body: BodyModel,
    pub(super) body_modes: Mat<f64>,
    pub(super) body_mass: Mat<f64>,
    /// Weights of the car-body deflection at the centroid.
    pub(super) centroid_w: Vec<(usize, f64)>,
}

fn add_spring(k: &mut Mat<f64>, b: &[(usize, f64)], stiffness: f64) {
    for &(i, wi) in b {
        for &(j, wj) in b {
            k[(i, j)] += stiffness * wi * wj;
        }
    }
}

pub(super) fn assemble(p: &VehicleParams, model: PrimaryModel, spring_mass: f64) -> Assembly {
    let st = stations(p);
    let b = &p.body;
    let beam = Beam::with_stations(
        b.length,
        b.elements,
        &st.pivots,
        b.bending_stiffness,
        b.mass / b.length,
    );
    let (beam_k, beam_m) = beam.matrices();
    let (beam_shapes, _) = beam_modes(&beam);
    let fe = b.modal_data.as_ref().and_then(|md| md.loaded.clone());
    // The car body's own DOFs and matrices.
    let (body, body_k, body_m, body_modes) = match (&b.bending_frequencies, fe) {
        (_, Some(fe)) => {
            let nm = fe.modes();
            let k = Mat::from_fn(
                nm,
                nm,
                |i, j| if i == j { fe.omega[i].powi(2) } else { 0.0 },
            );
            (
                BodyModel::Fe(fe),
                k,
                Mat::<f64>::identity(nm, nm),
                Mat::<f64>::identity(nm, nm),
            )
        }
        (None, None) => (BodyModel::Beam(beam.clone()), beam_k, beam_m, beam_shapes),
        (Some(freqs), None) => {
            let nm = 2 + freqs.len();
            let shapes = beam_shapes.subcols(0, nm).to_owned();
            let omegas: Vec<f64> = freqs.iter().map(|f| 2.0 * PI * f).collect();
            let k = Mat::from_fn(nm, nm, |i, j| {
                if i == j && i >= 2 {
                    omegas[i - 2].powi(2)
                } else {
                    0.0
                }
            });
            let body = BodyModel::Modal {
                beam: beam.clone(),
                shapes,
                frequencies: omegas,
            };
            (
                body,
                k,
                Mat::<f64>::identity(nm, nm),
                Mat::<f64>::identity(nm, nm),
            )
        }
    };
    let nbody = body_k.nrows();
    let blocks = if model == PrimaryModel::Dispersed {
        p.primary.blocks
    } else {
        0
    };
    let bogie = [[nbody, nbody + 1], [nbody + 2, nbody + 3]];
    let wheelset = [nbody + 4, nbody + 5, nbody + 6, nbody + 7];
    let first_block = nbody + 8;
    let spring_start = [0, 1, 2, 3].map(|s| first_block + s * blocks);
    let total = first_block + 4 * blocks;
    let dofs = DofMap {
        body: nbody,
        bogie,
        wheelset,
        spring_start,
        blocks,
        total,
    };
    let mut m = Mat::<f64>::zeros(total, total);
    let mut k = Mat::<f64>::zeros(total, total);
    let mut c = Mat::<f64>::zeros(total, total);
    for i in 0..nbody {
        for j in 0..nbody {
            m[(i, j)] = body_m[(i, j)];
            k[(i, j)] = body_k[(i, j)];
        }
    }
    for g in 0..2 {
        m[(bogie[g][0], bogie[g][0])] = p.bogie.mass;
        m[(bogie[g][1], bogie[g][1])] = p.bogie.pitch_inertia;
    }
    let pivot_w = [
        body.weights_at(BodyPoint::FrontPivot, st.pivots[0]),
        body.weights_at(BodyPoint::RearPivot, st.pivots[1]),
    ];
    let centroid_w = body.weights_at(BodyPoint::Centre, st.centroid);
    // Secondary suspension: bogie centre ↔ car-body pivot.
    for g in 0..2 {
        let mut bvec = vec![(bogie[g][0], 1.0)];
        bvec.extend(pivot_w[g].iter().map(|&(d, w)| (d, -w)));
        add_spring(&mut k, &bvec, p.secondary.stiffness);
        add_spring(&mut c, &bvec, p.secondary.damping);
    }
    let lw = p.bogie.half_wheelbase;
    for s in 0..4 {
        let w = wheelset[s];
        m[(w, w)] = p.wheelset.mass;
        if p.wheelset.contact.has_spring() {
            k[(w, w)] += p.wheelset.contact_stiffness;
        }
        let g = s / 2;
        let arm = if s % 2 == 0 { -lw } else { lw };
        let bogie_point = [(bogie[g][0], 1.0), (bogie[g][1], arm)];
        // Chain nodes from the wheelset up: wheelset, blocks…, bogie point.
        let mut chain: Vec<Vec<(usize, f64)>> = vec![vec![(w, 1.0)]];
        for j in 0..blocks {
            let d = spring_start[s] + j;
            m[(d, d)] = spring_mass / blocks as f64;
            chain.push(vec![(d, 1.0)]);
        }
        chain.push(bogie_point.to_vec());
        let kn = (blocks + 1) as f64 * p.primary.stiffness;
        for pair in chain.windows(2) {
            let mut bvec = pair[0].clone();
            bvec.extend(pair[1].iter().map(|&(d, v)| (d, -v)));
            add_spring(&mut k, &bvec, kn);
        }
        let mut across = vec![(w, 1.0)];
        across.extend(bogie_point.iter().map(|&(d, v)| (d, -v)));
        add_spring(&mut c, &across, p.primary.damping);
    }
    Assembly {
        mass: m,
        stiffness: k,
        damping: c,
        dofs,
        body,
        body_modes,
        body_mass: body_m,
        centroid_w,
    }
}

impl Assembly {
    /// The linear system of the assembly. Its matrices are built from finite, validated
    /// parameters, but derived entries (the block masses m_s/N, the chain stiffnesses
    /// (N+1)·K_pz) can still overflow or underflow at extreme values; `key` names the
    /// parameter blamed in that case.
    pub(super) fn linear_system(
        &self,
        p: &VehicleParams,
        key: &str,
    ) -> Result<LinearSystem, VehicleError> {
        let damping = match p.damping.model {
            DampingModel::Modal => Damping::Modal(ModalDamping::Uniform(p.damping.xi0)),
            DampingModel::Physical => Damping::Matrix(self.damping.clone()),
        };
        LinearSystem::new(self.mass.clone(), self.stiffness.clone(), damping)
            .map_err(|source| VehicleError::new(key, VehicleProblem::UnusableMatrices { source }))
    }
}

/// Checks that a quantity derived from the parameters is finite and positive (or ≥ 0 when
/// `zero_ok`), naming the parameter `key` that drives it.
pub(super) fn derived(
    key: &str,
    what: &'static str,
    v: f64,
    zero_ok: bool,
) -> Result<f64, VehicleError> {
    if v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0)) {
        Ok(v)
    } else {
        Err(VehicleError::new(
            key,
            VehicleProblem::Derived {
                quantity: what,
                value: v,
                zero_allowed: zero_ok,
            },
        ))
    }
}
