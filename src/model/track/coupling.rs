//! How a model stands on a flexible track: the wheel DOFs, their positions along the track, the
//! contact stiffness and the track's receptance, with the irregularity that excites them.
//!
//! # Formulation
//!
//! The structure of the [`Model`](crate::model::Model) already carries a linear contact spring
//! `k_H` from each wheel DOF to ground (the rigid rail), and the irregularity `r_j` under wheel
//! `j` acts on it as the load `k_H r_j` (the grounded model, whose receptance is `H_g`). The
//! coupling replaces the ground under wheel `j` by the rail displacement `u_j` (upward, m), one
//! extra coordinate per wheel, numbered `N + j` after the `N` DOFs of the structure. With `E`
//! the `N × n_w` columns that select the wheel DOFs, the contact compression is
//! `δ = u + r − Eᵀx`, the contact force (up on the wheel, down on the rail) `F = k_H δ`, and the
//! rail obeys `u = −A F` ([`TrackReceptance`]), that is `A⁻¹ u = −F`. At one frequency
//! (`e^{iωt}`) the extended dynamic stiffness and load are
//!
//! ```text
//! [ Z_g       −k_H E      ] [x]   [ P + k_H E r − B f ]
//! [ −k_H Eᵀ   A⁻¹ + k_H I ] [u] = [ −k_H r            ]
//! ```
//!
//! with `Z_g = H_g⁻¹` the grounded vehicle (contact springs included) and `P` the loads that do
//! not pass through the contact. The load `k_H E r` is the one the grounded model already
//! carries; the coupling adds only the rail side `−k_H r`, from [`TrackCoupling::irregularity`].
//! The receptance of the extended system follows from the Schur complement
//! `S = A⁻¹ + k_H I − k_H² Eᵀ H_g E`, written without `A⁻¹` as
//! `S⁻¹ = A (I + k_H (I − k_H Eᵀ H_g E) A)⁻¹` (so that `A → 0` gives back `H_g` exactly); see
//! [`crate::condense::receptance`] for how the condensed blocks use it and docs/track.md,
//! "Coupling to the vehicle".

use super::TrackReceptance;
use num_complex::Complex64;
use std::sync::Arc;
use thiserror::Error;

/// The coupling of a model to a flexible track under `n_w` wheels.
#[derive(Debug, Clone)]
pub struct TrackCoupling {
    /// The DOF of each wheel (the wheelset bounce `z_w`), `n_w ≥ 1` of them, distinct.
    pub wheels: Vec<usize>,
    /// The position of each wheel along the track (m; any origin), as
    /// [`TrackReceptance::matrix`] takes them.
    pub positions: Vec<f64>,
    /// The linear contact stiffness `k_H` of every wheel (N/m), the spring to ground that the
    /// structure already carries at each wheel DOF.
    pub contact_stiffness: f64,
    /// The track's receptance `A(ω)` between the wheels (m/N, per wheelset on two rails).
    pub receptance: Arc<dyn TrackReceptance>,
    /// The relative wheel–rail irregularity `r` per harmonic: `(k, [r_{k,j}])`, complex
    /// amplitudes (m) of harmonic `k` under each wheel `j`, at most one entry per `k`. The
    /// structure's loads already carry `k_H r` on the wheel DOFs; the rail side gets `−k_H r`.
    pub irregularity: Vec<(usize, Vec<Complex64>)>,
}

/// A track coupling that does not fit its model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CouplingError {
    /// No wheel, or the positions and the wheels differ in number.
    #[error(
        "a track coupling needs at least one wheel and one position per wheel \
         ({wheels} wheels, {positions} positions)"
    )]
    Shape {
        /// Wheels given.
        wheels: usize,
        /// Positions given.
        positions: usize,
    },
    /// A wheel DOF outside the structure, or listed twice.
    #[error("wheel DOF {dof} is outside the structure's {dofs} DOFs or listed twice")]
    WheelDof {
        /// The DOF.
        dof: usize,
        /// DOFs of the structure.
        dofs: usize,
    },
    /// A position or the contact stiffness is not finite, or `k_H ≤ 0`.
    #[error("the contact stiffness must be finite and positive (N/m) and every position finite (m); \
         got k_H = {contact_stiffness}", contact_stiffness = crate::limits::Sig(*contact_stiffness))]
    Value {
        /// The contact stiffness given (N/m).
        contact_stiffness: f64,
    },
    /// An irregularity with the wrong number of wheels, a non-finite amplitude, or two
    /// entries for one harmonic.
    #[error(
        "the irregularity at harmonic {harmonic} must give one finite amplitude (m) per wheel \
         and appear once"
    )]
    Irregularity {
        /// The harmonic.
        harmonic: usize,
    },
}

impl TrackCoupling {
    /// Number of wheels `n_w`.
    pub fn wheel_count(&self) -> usize {
        self.wheels.len()
    }

    /// The rail-side load `−k_H r_k` (N) at harmonic `k`, when an irregularity acts there.
    pub fn rail_load(&self, k: usize) -> Option<Vec<Complex64>> {
        self.irregularity
            .iter()
            .find(|(h, _)| *h == k)
            .map(|(_, r)| r.iter().map(|v| -self.contact_stiffness * v).collect())
    }

    /// Checks the coupling against a structure of `dofs` DOFs.
    pub fn validate(&self, dofs: usize) -> Result<(), CouplingError> {
        let nw = self.wheels.len();
        if nw == 0 || self.positions.len() != nw {
            return Err(CouplingError::Shape {
                wheels: nw,
                positions: self.positions.len(),
            });
        }
        for (i, &d) in self.wheels.iter().enumerate() {
            if d >= dofs || self.wheels[..i].contains(&d) {
                return Err(CouplingError::WheelDof { dof: d, dofs });
            }
        }
        let k = self.contact_stiffness;
        if !(k.is_finite() && k > 0.0) || self.positions.iter().any(|x| !x.is_finite()) {
            return Err(CouplingError::Value {
                contact_stiffness: k,
            });
        }
        for (i, (h, r)) in self.irregularity.iter().enumerate() {
            if r.len() != nw
                || r.iter().any(|v| !(v.re.is_finite() && v.im.is_finite()))
                || self.irregularity[..i].iter().any(|(o, _)| o == h)
            {
                return Err(CouplingError::Irregularity { harmonic: *h });
            }
        }
        Ok(())
    }

    /// The output weights of the rail displacement under wheel `j` (m, upward): the unit vector
    /// of the extended coordinate `N + j`, for a structure of `dofs` = N DOFs.
    pub fn rail_output(&self, dofs: usize, j: usize) -> crate::structure::system::SparseVector {
        crate::structure::system::SparseVector::unit(dofs + self.wheels.len(), dofs + j)
    }
}

/// The receptance of the track that `[vehicle.track]` describes, per wheelset on two rails:
/// the layered continuous track ([`super::wavenumber::LayeredTrack`], the pads smeared into
/// `k_pad/d`, `c_pad/d` per metre, sleepers into `M_s/d` on `(k_b, c_b)/d`) or the rail on
/// discrete seats ([`super::discrete::DiscreteTrack`], averaged over the bay, what a rolling
/// vehicle meets), stationary, behind the certified frequency table of
/// [`super::cache::CachedTrack`] (direct evaluation at complex frequencies).
///
/// # Errors
/// `moving = true` ([`crate::model::vehicle::VehicleProblem::MovingNotCoupled`]). A foundation
/// without its table is reported by the validation of [`super::TrackParams`], before this.
pub fn receptance_of(
    params: &super::TrackParams,
) -> Result<Arc<dyn TrackReceptance>, crate::model::vehicle::VehicleError> {
    use crate::model::vehicle::{VehicleError, VehicleProblem};
    if params.moving {
        return Err(VehicleError::new(
            "track.moving",
            VehicleProblem::MovingNotCoupled,
        ));
    }
    Ok(Arc::new(super::cache::CachedTrack::new(Arc::from(
        super::build(params, 0.0),
    ))))
}

/// A stage that cannot honour a flexible track yet, asked to run on a model coupled to one: it
/// refuses rather than solve the rigid-rail model in its place.
#[derive(Debug, Error, Clone, Copy, PartialEq, Eq)]
#[error(
    "{stage} does not yet include the flexible track (it would solve the vehicle on a rigid \
     rail instead); {remedy}, or set vehicle.track.enabled = false"
)]
pub struct FlexibleTrackUnsupported {
    /// What refused (`the Floquet stability`, `the time integration of verify`, …).
    pub stage: &'static str,
    /// What to do instead, besides dropping the track (`run without stability (--no-stability)`).
    pub remedy: &'static str,
}
