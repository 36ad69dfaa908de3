//! Stage 5, harmonic balance: the periodic response `q(τ) = q₀ + Σ_k [q_{c,k} cos kτ +
//! q_{s,k} sin kτ]`, `τ = Ωt`, of the element coordinates (m) solves the condensed residual
//! `R_k(Q, Ω) = Q_k − Bᵀ H(kΩ) P_k + Bᵀ H(kΩ) B F_k(Q, Ω) = 0`, `k = 0..H`.
//!
//! - [`aft`]: the element forces `F_k` (N) and their Jacobian by the alternating
//!   frequency–time scheme.
//! - [`hb`]: the condensed residual and its analytic Jacobian, the full-order reference, and
//!   every DOF's response through the receptance.
//! - [`newton`]: a Newton solver for `f(y) = 0`.
//! - [`response`]: post-processing of a periodic response (harmonic amplitudes, peak of
//!   |x(t)|, time signal).

pub mod aft;
pub mod full_order;
pub mod hb;
pub mod hysteretic;
pub mod maxwell;
pub mod newton;
pub mod response;
