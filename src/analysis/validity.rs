//! Whether a vehicle's steady state is still physical, point by point: the wheel–rail forces
//! (the smallest and largest over the period and the wheelsets, static load included), the
//! dynamic wheel-load ratio ΔQ/Q, the rail displacement, and the flags of what fails.
//!
//! With `δ_k(t) = u_k + r_k − z_w,k` the dynamic contact compression of wheelset k
//! ([`crate::model::contact`]: u the rail displacement under it, zero on the rigid rail; r the
//! irregularity met there; z_w its bounce) and F the contact law, the force of wheelset k is
//! `F(δ_k(t))`. Every law is non-decreasing in δ, so over a period
//! `F_min,k = F(min_t δ_k)` and `F_max,k = F(max_t δ_k)`, with the extremes of δ_k found from
//! its Fourier coefficients ([`PeriodicResponse::min_max`]: 16H + 64 samples refined by Newton,
//! accurate to round-off), not from the amplitudes alone. Then, over the four wheelsets,
//! - `contact_force_min = min_k F_min,k`, `contact_force_max = max_k F_max,k` (N);
//! - `dq_over_q = max_k max(F_max,k − W, W − F_min,k) / W`, the largest dynamic wheel-load
//!   ratio ΔQ/Q (EN 14363 judges it; 1 where the wheel lifts off);
//! - `rail_displacement_max = max_k max_t |u_k(t)|` (m; 0 on the rigid rail).
//!
//! The flags (a point is valid when it has none):
//! - [`Flag::ContactLoss`]: `contact_force_min ≤ 0`. With the linear `hertz` contact the answer
//!   is then an extrapolation (the spring pulls the wheel down onto the rail). With
//!   `hertz_nonlinear` the law itself lifts the wheel off (`F = 0`, never negative), so the
//!   flag still says that the wheel leaves the rail (what EN 14363 judges) but the point stays
//!   a valid answer of the model ([`PointValidity::lift_off_modelled`]).
//! - [`Flag::SpringUnloaded`]: a primary spring's dynamic deflection exceeds its static one in
//!   extension, `max_t (−Δ_s(t)) ≥ x0`, with `Δ_s = Σ_j Δ_j` the spring's dynamic compression
//!   (wheelset minus bogie point, the sum over the links of the dispersed chain) and x0 its
//!   static compression: the spring would have to grow past its free length.
//! - [`Flag::CoilSolid`]: with the coils' free lengths given, `x0 + max_t Δ_s(t)` reaches the
//!   travel from the free length to the solid length of the shortest coil
//!   ([`crate::model::coil::CoilSet::solid_travel`]).
//! - [`Flag::Truncation`]: the H+2 check of the harmonic balance
//!   ([`crate::harmonic::hb::HbProblem::truncation`]) exceeds `validity.truncation_tolerance`.
//!
//! Without a contact (`wheelset.contact = "none"`) there are no contact quantities and no
//! `contact_loss` flag.

use crate::harmonic::response::PeriodicResponse;
use crate::model::coil::link_output_name;
use crate::model::contact::{compression, ContactLaw};
use crate::model::vehicle::{rail_output_name, wheelset_output_name, Vehicle};

/// What fails at a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Flag {
    /// A contact force reaches zero over the period.
    ContactLoss,
    /// A primary spring's dynamic extension reaches its static compression.
    SpringUnloaded,
    /// A coil reaches its solid length.
    CoilSolid,
    /// The harmonics above H carry more than the tolerance.
    Truncation,
}

impl Flag {
    /// Every flag, in the order they are listed.
    pub const ALL: [Flag; 4] = [
        Flag::ContactLoss,
        Flag::SpringUnloaded,
        Flag::CoilSolid,
        Flag::Truncation,
    ];

    /// The flag's name in the files (`contact_loss`, …).
    pub fn name(self) -> &'static str {
        match self {
            Flag::ContactLoss => "contact_loss",
            Flag::SpringUnloaded => "spring_unloaded",
            Flag::CoilSolid => "coil_solid",
            Flag::Truncation => "truncation",
        }
    }
}

/// The contact quantities of one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForces {
    /// Smallest wheel–rail force over the period and the wheelsets, static load included (N).
    pub min: f64,
    /// Largest wheel–rail force over the period and the wheelsets (N).
    pub max: f64,
    /// Largest dynamic wheel-load ratio ΔQ/Q over the wheelsets.
    pub dq_over_q: f64,
}

/// The validity quantities and flags of one point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointValidity {
    /// The contact forces; `None` without a contact.
    pub contact: Option<ContactForces>,
    /// Largest |u_k(t)| of the rail under the wheelsets (m); 0 on the rigid rail.
    pub rail_displacement_max: f64,
    /// Largest dynamic extension `max_t (−Δ_s(t))` over the primary springs (m).
    pub spring_extension_max: f64,
    /// Largest dynamic compression `max_t Δ_s(t)` over the primary springs (m).
    pub spring_compression_max: f64,
    /// The H+2 truncation estimate, when the point has one.
    pub truncation: Option<f64>,
    /// What fails, in the order of [`Flag::ALL`].
    pub flags: Vec<Flag>,
    /// True when the contact law models the lift-off (`hertz_nonlinear`): a
    /// [`Flag::ContactLoss`] then reports the event without making the point invalid.
    pub lift_off_modelled: bool,
}

impl PointValidity {
    /// True when no flag is raised, a modelled contact loss aside.
    pub fn valid(&self) -> bool {
        self.flags
            .iter()
            .all(|&f| f == Flag::ContactLoss && self.lift_off_modelled)
    }

    /// The flags as the files write them: names joined by `;` (empty when valid).
    pub fn flag_list(&self) -> String {
        self.flags
            .iter()
            .map(|f| f.name())
            .collect::<Vec<_>>()
            .join(";")
    }
}

/// Where the validity quantities find their inputs among a result's outputs, and the
/// vehicle's limits.
#[derive(Debug, Clone)]
pub struct ValidityLayout {
    wheelsets: [usize; 4],
    rails: Option<[usize; 4]>,
    links: [Vec<usize>; 4],
    irregularity: [Vec<f64>; 4],
    contact: Option<ContactLaw>,
    x0: f64,
    solid_travel: Option<f64>,
    tolerance: f64,
}

impl ValidityLayout {
    /// The layout for a vehicle's outputs (`names`) with `harmonics` harmonics, or `None` when
    /// the result lacks the wheelset or spring outputs (a result not made from this vehicle).
    /// The rail displacements are read from the outputs named
    /// [`rail_output_name`] when all four are there, and are zero otherwise (rigid rail).
    pub fn new(vehicle: &Vehicle, names: &[String], harmonics: usize) -> Option<Self> {
        let find = |n: &str| names.iter().position(|x| x == n);
        let mut wheelsets = [0; 4];
        for (s, w) in wheelsets.iter_mut().enumerate() {
            *w = find(&wheelset_output_name(s + 1))?;
        }
        let rails = (0..4)
            .map(|s| find(&rail_output_name(s + 1)))
            .collect::<Option<Vec<_>>>()
            .map(|v| [v[0], v[1], v[2], v[3]]);
        let mut links: [Vec<usize>; 4] = Default::default();
        for (s, l) in links.iter_mut().enumerate() {
            for j in 0..=vehicle.dofs.blocks {
                l.push(find(&link_output_name(s + 1, j))?);
            }
        }
        Some(Self {
            wheelsets,
            rails,
            links,
            irregularity: vehicle.irregularity(harmonics),
            contact: vehicle.contact_law(),
            x0: vehicle.derived.x0,
            solid_travel: vehicle.derived.coil.as_ref().and_then(|c| c.solid_travel()),
            tolerance: vehicle.params.validity.truncation_tolerance,
        })
    }

    /// The contact law, when the vehicle has a contact.
    pub fn contact_law(&self) -> Option<ContactLaw> {
        self.contact
    }

    /// The contact compression `δ_k` of wheelset `s` (0-based) at one point, as a periodic
    /// response (m), from the outputs there.
    pub fn compression(&self, outputs: &[PeriodicResponse], s: usize) -> PeriodicResponse {
        let z = &outputs[self.wheelsets[s]];
        let zero;
        let u = match self.rails {
            Some(r) => &outputs[r[s]].coefficients,
            None => {
                zero = vec![0.0; z.coefficients.len()];
                &zero
            }
        };
        PeriodicResponse {
            coefficients: compression(u, &self.irregularity[s], &z.coefficients),
            omega: z.omega,
        }
    }

    /// The quantities and flags at one point, from its outputs and its truncation estimate.
    pub fn point(&self, outputs: &[PeriodicResponse], truncation: Option<f64>) -> PointValidity {
        let mut flags = Vec::new();
        let contact = self.contact.map(|law| {
            let w = law.static_load();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            let mut dq = 0.0f64;
            for s in 0..4 {
                let (dmin, dmax) = self.compression(outputs, s).min_max();
                let (fmin, fmax) = (law.force(dmin), law.force(dmax));
                lo = lo.min(fmin);
                hi = hi.max(fmax);
                dq = dq.max((fmax - w).max(w - fmin) / w);
            }
            ContactForces {
                min: lo,
                max: hi,
                dq_over_q: dq,
            }
        });
        if contact.is_some_and(|c| c.min <= 0.0 || c.min.is_nan()) {
            flags.push(Flag::ContactLoss);
        }
        let rail_displacement_max = match self.rails {
            Some(r) => r
                .iter()
                .map(|&o| outputs[o].max_abs())
                .fold(0.0f64, f64::max),
            None => 0.0,
        };
        let (mut ext, mut comp) = (0.0f64, 0.0f64);
        for links in &self.links {
            let first = &outputs[links[0]];
            let mut c = vec![0.0; first.coefficients.len()];
            for &o in links {
                for (ci, v) in c.iter_mut().zip(&outputs[o].coefficients) {
                    *ci += v;
                }
            }
            let (lo, hi) = PeriodicResponse {
                coefficients: c,
                omega: first.omega,
            }
            .min_max();
            ext = ext.max(-lo);
            comp = comp.max(hi);
        }
        if ext >= self.x0 || ext.is_nan() {
            flags.push(Flag::SpringUnloaded);
        }
        if self
            .solid_travel
            .is_some_and(|t| self.x0 + comp >= t || comp.is_nan())
        {
            flags.push(Flag::CoilSolid);
        }
        if truncation.is_some_and(|t| t > self.tolerance || t.is_nan()) {
            flags.push(Flag::Truncation);
        }
        PointValidity {
            contact,
            rail_displacement_max,
            spring_extension_max: ext,
            spring_compression_max: comp,
            truncation,
            flags,
            lift_off_modelled: self.contact.is_some_and(|l| l.models_lift_off()),
        }
    }
}
