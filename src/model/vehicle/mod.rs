//! The high-speed vehicle of the paper's §2 (docs/design.md §2): a flexible car body, two bogies
//! (bounce, pitch), four wheelsets (bounce) on the wheel–rail contact, secondary suspensions
//! (spring + damper) and primary springs that are either massless (`static`) or chains of `N`
//! rigid blocks (`dispersed`), with the cubic hardening as two nonlinear elements per spring.
//!
//! Coordinates: x runs along the car body from its front end (m); every displacement is
//! vertical, upwards (m); pitch angles are slopes `dz/dx` (rad). DOFs, in order: the car body
//! (beam nodes `(w, θ)`, or modal coordinates when it is given as modal data), bogie 1 `(z, φ)`,
//! bogie 2 `(z, φ)`, wheelsets 1–4, then the blocks of springs 1–4 from the wheelset up.
//! Bogie 1 and wheelsets 1, 2 are at the front; wheelset 1 is at `x_b1 − l_w`.
//!
//! The user gives the paper's dimensionless parameters: `omega_s` = ω̄/ω_c3 (the first surge
//! frequency of the fixed–fixed chain over the third vehicle bending frequency), `beta` =
//! K_p3 x0²/(8 K_pz) (Eq. 3), `alpha` = P/W and `xi0`. The builder derives
//! - ω_c3 from the static-spring vehicle (the mode with the most kinetic energy in the third
//!   free–free bending shape of the car body), so that it does not depend on the spring mass;
//! - `m_s = N (N+1) K_pz [2 sin(π/(2(N+1))) / ω̄]²`, from ω̄ = 2 √(K_pzn/m_sn) sin(π/(2(N+1)));
//! - `x0 = (M_c/4 + M_b/2 + m_s/2) g / K_pz`, the static compression of one primary spring;
//! - `W = (M_c/4 + M_b/2 + M_w + m_s) g`, the axle load, and `P = α W`;
//! - `K_p3 = 8 β K_pz / x0²`.
//!
//! The parameters and their validation (`params`), the assembly of the linear system
//! (`assembly`) and the labels of the modes (`labels`, energy shares and ω_c3) are private
//! submodules; their items are used through this module.

use super::beam::Beam;
use super::{Model, Output};
use crate::model::nonlinear::{NonlinearElement, NonlinearKind};
use crate::structure::system::SparseVector;
use faer::Mat;
use serde::Serialize;
use std::f64::consts::PI;

mod assembly;
mod error;
mod labels;
mod params;

pub use assembly::{chain_surge_frequency, spring_mass_for};
pub use error::*;
pub use labels::EnergyShares;
pub use params::*;

use assembly::{assemble, beam_modes, derived, stations};
use labels::static_omega_c3;

/// Quantities the builder derives from the dimensionless parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Derived {
    /// ω_c3, the third bending frequency of the (static-spring) vehicle system (rad/s).
    pub omega_c3: f64,
    /// ω̄ = ω_s ω_c3, the first surge frequency of the fixed–fixed chain (rad/s); zero for the
    /// static spring.
    pub omega_bar: f64,
    /// m_s, the mass of one primary spring (kg); zero for the static spring.
    pub spring_mass: f64,
    /// π √(K_pz/m_s), the continuous spring's first surge frequency (rad/s); zero for static.
    pub continuous_surge: f64,
    /// x0, the static compression of one primary spring (m).
    pub x0: f64,
    /// W, the axle load (N).
    pub axle_load: f64,
    /// P = α W, the excitation amplitude per wheelset (N).
    pub amplitude: f64,
    /// K_p3 = 8 β K_pz / x0² (N/m³).
    pub cubic: f64,
    /// The coils of one wheelset, when their geometry is given.
    pub coil: Option<super::coil::CoilSet>,
}

/// How the car body is represented.
#[derive(Debug, Clone)]
pub enum BodyModel {
    /// The beam's nodal DOFs.
    Beam(Beam),
    /// Modal coordinates `[bounce, pitch, B1, …]`; `shapes` holds the mass-normalised beam mode
    /// shapes that give the displacement at a point.
    Modal {
        /// The beam the mode shapes come from.
        beam: Beam,
        /// Mass-normalised beam mode shapes `[bounce, pitch, B1, …]`, beam DOFs × modes.
        shapes: Mat<f64>,
        /// Free–free bending frequencies ω of B1, B2, … (rad/s, from the Hz given).
        frequencies: Vec<f64>,
    },
    /// Modal coordinates `[bounce, pitch, elastic…]` of FE modal data, known at the pivots and
    /// the centre only.
    Fe(super::fe_body::FeBody),
}

/// The points where the vehicle attaches to the car body or observes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BodyPoint {
    /// The front secondary-suspension point (pivot) of the car body.
    FrontPivot,
    /// The rear secondary-suspension point (pivot) of the car body.
    RearPivot,
    /// The car body's mid-length point.
    Centre,
}

impl BodyModel {
    /// Weights `(body DOF, w)` such that the car body's deflection at station `x` (m from the
    /// front end) is `Σ w·u_DOF`; `None` for FE modal data, which is known only at its points.
    pub fn point_weights(&self, x: f64) -> Option<Vec<(usize, f64)>> {
        match self {
            BodyModel::Beam(beam) => Some(beam.deflection_weights(x)),
            BodyModel::Modal { beam, shapes, .. } => {
                let w = beam.deflection_weights(x);
                Some(
                    (0..shapes.ncols())
                        .map(|j| (j, w.iter().map(|&(d, c)| c * shapes[(d, j)]).sum::<f64>()))
                        .collect(),
                )
            }
            BodyModel::Fe(_) => None,
        }
    }

    /// The weights of the deflection at `point`, which lies at station `x` (m).
    pub fn weights_at(&self, point: BodyPoint, x: f64) -> Vec<(usize, f64)> {
        match self {
            BodyModel::Fe(fe) => fe.point_weights(point as usize),
            _ => self
                .point_weights(x)
                .expect("a beam body is known everywhere"),
        }
    }
}

/// Where the parts of the vehicle sit in the DOF vector.
#[derive(Debug, Clone)]
pub struct DofMap {
    /// Number of car-body DOFs (first in the vector).
    pub body: usize,
    /// `[z, φ]` of bogies 1 and 2.
    pub bogie: [[usize; 2]; 2],
    /// Wheelsets 1–4.
    pub wheelset: [usize; 4],
    /// First block of each spring (none for the static spring).
    pub spring_start: [usize; 4],
    /// Blocks per spring (0 for the static spring).
    pub blocks: usize,
    /// Total DOFs.
    pub total: usize,
}

/// A built vehicle: the solver's model plus everything needed to interpret it.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// The parameters it was built from, as validated.
    pub params: VehicleParams,
    /// The solver's model: structure, nonlinear elements, loads and outputs.
    pub model: Model,
    /// Quantities derived from the parameters (x0, m_s, K_p3, ω_c3, …).
    pub derived: Derived,
    /// Where each part sits in the DOF vector.
    pub dofs: DofMap,
    /// How the car body is represented.
    pub body: BodyModel,
    /// Car-body free–free mode shapes over the body DOFs, mass-normalised:
    /// `[bounce, pitch, B1, B2, …]` (for the modal body these are unit vectors).
    pub body_modes: Mat<f64>,
    /// Mass matrix of the car body alone (for energy shares).
    pub body_mass: Mat<f64>,
}

impl Vehicle {
    /// Builds the vehicle: validates the parameters, finds ω_c3 on the static-spring variant,
    /// derives m_s, x0, W, P and K_p3, and assembles the model with its nonlinear elements,
    /// loads and outputs.
    pub fn build(params: &VehicleParams) -> Result<Self, VehicleError> {
        // The coil geometry, when given, sets K_pz here and m_s (so ω_s) below.
        let coil = super::coil::resolve_into(params)?;
        let resolved = coil.as_ref().map(|(p, _)| p);
        let params = resolved.unwrap_or(params);
        params.validate()?;
        let with_tangent;
        let params = if params.wheelset.contact == Contact::HertzNonlinear {
            with_tangent = hertz_tangent_into(params, coil.as_ref().map(|(_, c)| c.mass))?;
            &with_tangent
        } else {
            params
        };
        let omega_c3 = derived(
            "primary.stiffness",
            "ω_c3 (rad/s)",
            static_omega_c3(params)?,
            false,
        )?;
        let p = &params.primary;
        let (omega_bar, spring_mass) = match (p.model, &coil) {
            (PrimaryModel::Dispersed, Some((_, c))) => {
                (chain_surge_frequency(p.stiffness, c.mass, p.blocks), c.mass)
            }
            (PrimaryModel::Dispersed, None) => {
                let wb = derived("primary.omega_s", "ω̄ (rad/s)", p.omega_s * omega_c3, false)?;
                let ms = spring_mass_for(p.stiffness, wb, p.blocks);
                let ms = derived(
                    "primary.omega_s",
                    "spring mass m_s (kg, from primary.stiffness and primary.omega_s)",
                    ms,
                    false,
                )?;
                // Each block must carry a normal (not subnormal) mass, or the mass matrix
                // loses its positive definiteness in round-off.
                if !(ms / p.blocks as f64).is_normal() {
                    return Err(VehicleError::new(
                        "primary.omega_s",
                        VehicleProblem::BlockMassSubnormal {
                            block_mass: ms / p.blocks as f64,
                            blocks: p.blocks,
                        },
                    ));
                }
                (wb, ms)
            }
            (PrimaryModel::Static, _) => (0.0, 0.0),
        };
        let mut params = params.clone();
        if coil.is_some() && p.model == PrimaryModel::Dispersed {
            params.primary.omega_s = omega_bar / omega_c3;
        }
        let params = &params;
        let p = &params.primary;
        let g = params.gravity;
        let mc = params.body.mass;
        let mb = params.bogie.mass;
        let x0 = (mc / 4.0 + mb / 2.0 + spring_mass / 2.0) * g / p.stiffness;
        let x0 = derived("primary.stiffness", "static deflection x0 (m)", x0, false)?;
        if let (Some((_, c)), Some(cp)) = (&coil, &p.coil) {
            c.check_free_lengths(x0, cp.coils.is_empty())?;
        }
        let axle_load = (mc / 4.0 + mb / 2.0 + params.wheelset.mass + spring_mass) * g;
        let axle_load = derived("primary.omega_s", "axle load W (N)", axle_load, false)?;
        let amplitude = params.excitation.alpha * axle_load;
        let amplitude = derived("excitation.alpha", "amplitude P (N)", amplitude, true)?;
        let cubic = 8.0 * p.beta * p.stiffness / (x0 * x0);
        let cubic = derived("primary.beta", "cubic stiffness K_p3 (N/m³)", cubic, true)?;
        let asm = assemble(params, p.model, spring_mass);
        let system = asm.linear_system(params, "primary.omega_s")?;
        let n = asm.dofs.total;
        let d = &asm.dofs;
        let lw = params.bogie.half_wheelbase;
        let mut elements = Vec::new();
        let hertz = (params.wheelset.contact == Contact::HertzNonlinear).then(|| {
            (
                super::contact::wheelset_coefficient(params.wheelset.wheel_radius),
                params
                    .excitation
                    .irregularity(super::excitation::wheelset_positions(params)),
            )
        });
        for s in 0..4 {
            let gi = s / 2;
            let arm = if s % 2 == 0 { -lw } else { lw };
            let w = d.wheelset[s];
            let (zb, pb) = (d.bogie[gi][0], d.bogie[gi][1]);
            match p.model {
                PrimaryModel::Dispersed => {
                    let mid = d.spring_start[s] + middle_block(d.blocks);
                    elements.push(NonlinearElement {
                        name: format!("spring{}-lower", s + 1),
                        kind: NonlinearKind::Cubic { coefficient: cubic },
                        weights: SparseVector::new(n, [(w, 1.0), (mid, -1.0)]),
                    });
                    elements.push(NonlinearElement {
                        name: format!("spring{}-upper", s + 1),
                        kind: NonlinearKind::Cubic { coefficient: cubic },
                        weights: SparseVector::new(n, [(mid, 1.0), (zb, -1.0), (pb, -arm)]),
                    });
                }
                PrimaryModel::Static => elements.push(NonlinearElement {
                    name: format!("spring{}", s + 1),
                    kind: NonlinearKind::Cubic {
                        coefficient: cubic / 8.0,
                    },
                    weights: SparseVector::new(n, [(w, 1.0), (zb, -1.0), (pb, -arm)]),
                }),
            }
            // The Hertz contact of wheelset s, after its spring's elements (so the symmetry
            // blocks keep one group per wheelset), on q = −z_w (the rail is rigid here; a
            // flexible track adds u_s, `stand_on_track`).
            if let Some((coefficient, irregularity)) = &hertz {
                elements.push(NonlinearElement {
                    name: contact_element_name(s + 1),
                    kind: NonlinearKind::Hertz {
                        coefficient: *coefficient,
                        static_load: axle_load,
                        input: crate::model::nonlinear::KnownInput {
                            harmonics: irregularity.iter().map(|(k, a)| (*k, a[s])).collect(),
                        },
                    },
                    weights: SparseVector::new(n, [(w, -1.0)]),
                });
            }
        }
        let loads = params.excitation.loads(
            d.wheelset,
            super::excitation::wheelset_positions(params),
            params.wheelset.contact_stiffness,
            amplitude,
        );
        let mut outputs = vec![
            Output {
                name: "carbody".into(),
                weights: SparseVector::new(n, asm.centroid_w.iter().copied()),
            },
            Output {
                name: "bogie1".into(),
                weights: SparseVector::unit(n, d.bogie[0][0]),
            },
            Output {
                name: "wheelset1".into(),
                weights: SparseVector::unit(n, d.wheelset[0]),
            },
            Output {
                name: "spring1".into(),
                weights: SparseVector::new(
                    n,
                    [
                        (d.wheelset[0], 1.0),
                        (d.bogie[0][0], -1.0),
                        (d.bogie[0][1], lw),
                    ],
                ),
            },
        ];
        if p.model == PrimaryModel::Dispersed {
            outputs.push(Output {
                name: "spring1_mid".into(),
                weights: SparseVector::unit(n, d.spring_start[0] + middle_block(d.blocks)),
            });
        }
        let st = stations(params);
        outputs.extend(super::coil::engineering_outputs(
            &asm.dofs,
            [
                asm.body.weights_at(BodyPoint::FrontPivot, st.pivots[0]),
                asm.body.weights_at(BodyPoint::RearPivot, st.pivots[1]),
            ],
            lw,
        ));
        outputs.extend((0..4).map(|s| Output {
            name: wheelset_output_name(s + 1),
            weights: SparseVector::unit(n, d.wheelset[s]),
        }));
        let mut vehicle = Self {
            params: params.clone(),
            model: Model {
                track: None,
                system,
                elements,
                loads,
                outputs,
            },
            derived: Derived {
                omega_c3,
                omega_bar,
                spring_mass,
                continuous_surge: if spring_mass > 0.0 {
                    PI * (p.stiffness / spring_mass).sqrt()
                } else {
                    0.0
                },
                x0,
                axle_load,
                amplitude,
                cubic,
                coil: coil.map(|(_, c)| c),
            },
            dofs: asm.dofs,
            body: asm.body,
            body_modes: asm.body_modes,
            body_mass: asm.body_mass,
        };
        // On the flexible track of `[vehicle.track]`, the rail under each wheelset becomes a
        // condensed coordinate; disabled, nothing changes.
        if params.track.enabled {
            vehicle.stand_on_track(super::track::coupling::receptance_of(&params.track)?)?;
        }
        Ok(vehicle)
    }

    /// The coupling of this vehicle to the track `receptance` (m/N per wheelset): the four
    /// wheelset DOFs at the positions `−s_k` along the track (wheelset 1 leading, s_k behind
    /// it), the contact stiffness and the irregularity of the excitation
    /// ([`super::excitation::ExcitationParams::irregularity`]), whose contact loads the model
    /// carries already.
    pub fn track_coupling(
        &self,
        receptance: std::sync::Arc<dyn super::track::TrackReceptance>,
    ) -> super::track::TrackCoupling {
        let s = super::excitation::wheelset_positions(&self.params);
        super::track::TrackCoupling {
            wheels: self.dofs.wheelset.to_vec(),
            positions: s.iter().map(|x| -x).collect(),
            contact_stiffness: self.params.wheelset.contact_stiffness,
            receptance,
            irregularity: self.params.excitation.irregularity(s),
        }
    }

    /// Stands the vehicle on the track `receptance` ([`Vehicle::track_coupling`],
    /// [`Model::couple_track`]): the model gains the outputs `rail_1 … rail_4`. Refused with
    /// `wheelset.contact = "none"`, which has no contact spring to couple through.
    pub fn stand_on_track(
        &mut self,
        receptance: std::sync::Arc<dyn super::track::TrackReceptance>,
    ) -> Result<(), VehicleError> {
        if !self.params.wheelset.contact.has_spring() {
            return Err(VehicleError::new(
                "wheelset.contact",
                VehicleProblem::TrackNeedsContact,
            ));
        }
        let coupling = self.track_coupling(receptance);
        if let Some(law) = self.contact_law().filter(|l| l.models_lift_off()) {
            // The track carries the static wheel load too: its static deflection W·A(0) must
            // stay within what a linear track model represents.
            let a0 = coupling.receptance.matrix(
                num_complex::Complex64::new(0.0, 0.0),
                &coupling.positions[..1],
            );
            let deflection = law.static_load() * a0[(0, 0)].re;
            if !(deflection.is_finite() && deflection <= MAX_TRACK_STATIC_DEFLECTION) {
                return Err(VehicleError::new(
                    "track",
                    VehicleProblem::Implausible {
                        value: deflection,
                        min: 0.0,
                        max: MAX_TRACK_STATIC_DEFLECTION,
                        unit: "m",
                        reason: "the static deflection W·A(0) of the rail under the axle load \
                                 with hertz_nonlinear; a stiffer pad or foundation lowers it",
                    },
                ));
            }
            // The contact compression includes the rail: q = u_s − z_w.
            let n = self.dofs.total;
            let nw = coupling.wheel_count();
            for e in self.model.elements.iter_mut() {
                if let Some(s) = contact_element_index(&e.name) {
                    e.weights =
                        SparseVector::new(n + nw, [(n + s, 1.0), (self.dofs.wheelset[s], -1.0)]);
                }
            }
        }
        self.model
            .couple_track(coupling)
            .expect("the vehicle's wheelsets, positions and k_H are validated");
        Ok(())
    }

    /// The car body's free–free modes as FE modal data: the modes and shapes CSV files that
    /// `[vehicle.body.modal_data]` reads (docs/fe-modal-body.md), with mass-normalised shapes at
    /// the pivots, the centre and (for a beam) every beam node. Reading them back gives the same
    /// vehicle: the beam's full modal set is an exact change of coordinates.
    pub fn body_modal_data(&self) -> (Vec<u8>, Vec<u8>) {
        let st = stations(&self.params);
        let mut points: Vec<super::fe_body::ExportPoint> = [
            (BodyPoint::FrontPivot, st.pivots[0]),
            (BodyPoint::RearPivot, st.pivots[1]),
            (BodyPoint::Centre, st.centroid),
        ]
        .iter()
        .map(|&(p, x)| {
            (
                super::fe_body::POINTS[p as usize].to_string(),
                x,
                self.body.weights_at(p, x),
            )
        })
        .collect();
        let omega = match &self.body {
            BodyModel::Beam(beam) => {
                for (i, &x) in beam.nodes.iter().enumerate() {
                    points.push((format!("node_{i}"), x, vec![(2 * i, 1.0)]));
                }
                beam_modes(beam).1
            }
            BodyModel::Modal { frequencies, .. } => frequencies.clone(),
            BodyModel::Fe(fe) => fe.omega[2..].to_vec(),
        };
        super::fe_body::export_csv(&self.body_modes, &omega, &points)
    }

    /// The invariant subspaces of the element coordinates under the vehicle's symmetry, when
    /// every load acts alike on the four wheelsets (otherwise none: axle delays, unequal phases
    /// or a defect on some wheels break the symmetry). Elements are ordered spring by
    /// spring (lower, upper for the dispersed spring). The group is generated by the flip of
    /// each bogie about its centre (springs 1↔2, 3↔4, bogie pitch reversed) and the fore–aft
    /// mirror (1↔4, 2↔3); its subspaces over the four springs are: symmetric (1, 1, 1, 1)/2,
    /// bogie-antisymmetric (1, 1, −1, −1)/2, and the pitch of each bogie (1, −1, 0, 0)/√2 and
    /// (0, 0, 1, −1)/√2; each is taken for every element of a spring.
    ///
    /// On a flexible track the cross receptance between the wheelsets depends on their
    /// distances, which the flip of a bogie does not keep (wheelset 1 is 2a from wheelset 3,
    /// wheelset 2 only 2a − 2l_w); the fore–aft mirror keeps them, so only its two subspaces
    /// remain: mirror-symmetric (springs 1 + 4 and 2 + 3, over √2) and mirror-antisymmetric
    /// (1 − 4 and 2 − 3).
    pub fn symmetry_blocks(&self) -> Vec<super::SymmetryBlock> {
        if !super::excitation::in_phase(&self.model.loads, self.dofs.wheelset) {
            return Vec::new();
        }
        if self.model.track.is_some() {
            let per = self.model.elements.len() / 4;
            let ne = self.model.elements.len();
            let r2 = std::f64::consts::FRAC_1_SQRT_2;
            // Column c < per: the outer pair (1, 4); per ≤ c: the inner pair (2, 3).
            let block = |name: &str, sign: f64| super::SymmetryBlock {
                name: name.to_string(),
                basis: Mat::from_fn(ne, 2 * per, |l, c| {
                    let (spring, k) = (l / per, l % per);
                    let (pair, kc) = (c / per, c % per);
                    if k != kc {
                        return 0.0;
                    }
                    match (pair, spring) {
                        (0, 0) | (1, 1) => r2,
                        (0, 3) | (1, 2) => sign * r2,
                        _ => 0.0,
                    }
                }),
            };
            return vec![block("symmetric", 1.0), block("mirror_antisymmetric", -1.0)];
        }
        let per = self.model.elements.len() / 4;
        let ne = self.model.elements.len();
        let r2 = std::f64::consts::FRAC_1_SQRT_2;
        let patterns: [(&str, [f64; 4]); 4] = [
            ("symmetric", [0.5, 0.5, 0.5, 0.5]),
            ("bogie_antisymmetric", [0.5, 0.5, -0.5, -0.5]),
            ("bogie1_pitch", [r2, -r2, 0.0, 0.0]),
            ("bogie2_pitch", [0.0, 0.0, r2, -r2]),
        ];
        patterns
            .iter()
            .map(|(name, w)| super::SymmetryBlock {
                name: name.to_string(),
                basis: Mat::from_fn(ne, per, |l, k| if l % per == k { w[l / per] } else { 0.0 }),
            })
            .collect()
    }

    /// The wheel–rail contact law of every wheelset ([`super::contact`]), with the axle load W
    /// as the static wheel load; `None` without a contact (`wheelset.contact = "none"`).
    pub fn contact_law(&self) -> Option<super::contact::ContactLaw> {
        match self.params.wheelset.contact {
            Contact::Hertz => Some(super::contact::ContactLaw::Linear {
                stiffness: self.params.wheelset.contact_stiffness,
                static_load: self.derived.axle_load,
            }),
            Contact::HertzNonlinear => Some(super::contact::ContactLaw::Hertz {
                coefficient: super::contact::wheelset_coefficient(
                    self.params.wheelset.wheel_radius,
                ),
                static_load: self.derived.axle_load,
            }),
            Contact::None => None,
        }
    }

    /// The irregularity under each wheelset as Fourier coefficients over `harmonics` harmonics
    /// (crate-doc order, m, upward positive; see
    /// [`super::excitation::ExcitationParams::irregularity`]): what the contact compression
    /// `δ_k = u_k + r_k − z_w,k` takes as `r_k`. Harmonics above `harmonics` are left out, as
    /// the harmonic balance leaves out their loads; all zero for the force excitation.
    pub fn irregularity(&self, harmonics: usize) -> [Vec<f64>; 4] {
        let nc = 2 * harmonics + 1;
        let mut out: [Vec<f64>; 4] = Default::default();
        for r in out.iter_mut() {
            *r = vec![0.0; nc];
        }
        let positions = super::excitation::wheelset_positions(&self.params);
        for (h, amps) in self.params.excitation.irregularity(positions) {
            if h == 0 || h > harmonics {
                continue;
            }
            for (r, a) in out.iter_mut().zip(amps) {
                r[2 * h - 1] += a.re;
                r[2 * h] -= a.im;
            }
        }
        out
    }

    /// DOF of the middle block of spring `s` (0-based), or `None` for the static spring.
    pub fn middle_block_dof(&self, s: usize) -> Option<usize> {
        (self.dofs.blocks > 0).then(|| self.dofs.spring_start[s] + middle_block(self.dofs.blocks))
    }
}

/// Largest static deflection of the track under the axle load (m) that `hertz_nonlinear` on a
/// flexible track accepts: 10 mm, five times a soft ballasted track's (about 2 mm; a slab
/// track deflects about 1 mm, docs/track.md).
pub const MAX_TRACK_STATIC_DEFLECTION: f64 = 0.01;

/// Name of the Hertz contact element of wheelset `s` (1-based) under `hertz_nonlinear`.
pub fn contact_element_name(s: usize) -> String {
    format!("contact{s}")
}

/// The wheelset (0-based) whose Hertz contact element has the name `name`, if it is one.
fn contact_element_index(name: &str) -> Option<usize> {
    let s: usize = name.strip_prefix("contact")?.parse().ok()?;
    (1..=4).contains(&s).then(|| s - 1)
}

/// The parameters with `wheelset.contact_stiffness` set to the tangent of Hertz's law at the
/// axle load, `k_H = 1.5 C_H^{2/3} W^{1/3}` ([`super::contact`]). W depends on k_H only
/// through ω_c3 (which sets the spring mass m_s from ω_s, when no coil gives it), a dependence
/// of order k_wheelset/k_H ≈ 1e-3 per step, so the fixed point is reached to 1e-13 in a few
/// steps. `coil_mass` is the spring mass that a coil geometry gives.
fn hertz_tangent_into(
    params: &VehicleParams,
    coil_mass: Option<f64>,
) -> Result<VehicleParams, VehicleError> {
    let mut p = params.clone();
    let c = super::contact::wheelset_coefficient(p.wheelset.wheel_radius);
    let g = p.gravity;
    for _ in 0..8 {
        let pr = &p.primary;
        let ms = match (pr.model, coil_mass) {
            (PrimaryModel::Static, _) => 0.0,
            (PrimaryModel::Dispersed, Some(m)) => m,
            (PrimaryModel::Dispersed, None) => {
                let wc3 = static_omega_c3(&p)?;
                spring_mass_for(pr.stiffness, pr.omega_s * wc3, pr.blocks)
            }
        };
        let w = (p.body.mass / 4.0 + p.bogie.mass / 2.0 + p.wheelset.mass + ms) * g;
        let k = crate::model::nonlinear::hertz_tangent(c, w);
        let k = derived("wheelset.wheel_radius", "Hertz tangent k_H (N/m)", k, false)?;
        let done = (k - p.wheelset.contact_stiffness).abs() <= 1e-13 * k;
        p.wheelset.contact_stiffness = k;
        if done || coil_mass.is_some() || pr.model == PrimaryModel::Static {
            break;
        }
    }
    Ok(p)
}

/// Name of the internal output that is the bounce `z_w` of wheelset `s` (1-based), for the
/// contact compression of the validity flags ([`crate::analysis::validity`]).
pub fn wheelset_output_name(s: usize) -> String {
    format!("{}wheelset{s}", super::INTERNAL_PREFIX)
}

/// Name of the output that is the rail displacement `u` under wheelset `s` (1-based), upward
/// positive (m): [`crate::model::track::rail_output_name`]. A rigid rail has none (u = 0); a
/// model on a flexible track provides it ([`Model::couple_track`]), and the validity flags
/// take it into the contact compression.
pub fn rail_output_name(s: usize) -> String {
    super::track::rail_output_name(s)
}

/// The block where the two cubic elements meet: block N/2 (1-based) for even N, as the paper's
/// `x_{s n/2}`, and the exact middle (N+1)/2 for odd N; returned 0-based.
pub fn middle_block(blocks: usize) -> usize {
    if blocks % 2 == 0 {
        blocks / 2 - 1
    } else {
        blocks / 2
    }
}
