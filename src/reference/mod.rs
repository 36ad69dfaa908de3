//! Stage 8, time-domain references of the full model: every DOF of
//! `M ẍ + C ẋ + K x + Σ_l b_l f_l(b_lᵀx, b_lᵀẋ) = p(t)` integrated in time (x in m, t in s),
//! independent checks of the harmonic-balance orbits and of their Floquet multipliers.
//!
//! - [`timedomain`]: HHT-α integration to the steady state.
//! - [`radau`]: adaptive Radau IIA (order 5) integration in physical coordinates.
//! - [`variational`]: the variational equations about an orbit, the full-model monodromy.
//! - [`compare`]: the harmonics of a time-domain orbit against the harmonic-balance ones.
//! - [`shooting`]: the exact periodic orbit by Newton's method on the period map.

pub mod compare;
pub mod radau;
pub mod shooting;
pub mod timedomain;
pub mod variational;
