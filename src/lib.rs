//! # railvib
//!
//! Nonlinear steady-state vibration of linear structures that carry a few local nonlinear
//! elements — above all high-speed railway vehicles with dispersed-mass, cubically hardening
//! primary springs — computed in the frequency domain by harmonic balance condensed onto the
//! nonlinear elements, and traced over frequency by pseudo-arclength continuation.
//!
//! ## Data flow (one module per stage)
//!
//! [`system`] (M, K, damping, weight vectors) → [`modal`] (K φ = ω² M φ) →
//! [`receptance`] (Bᵀ H(nΩ) B, Bᵀ H(nΩ) P) → [`aft`] + [`nonlinear`] (element forces by the
//! alternating frequency–time scheme) → [`hb`] (condensed residual and analytic Jacobian;
//! the full-order reference) → [`newton`] → [`continuation`] → [`response`]
//! (post-processing of any DOF). [`config`] turns TOML into these types and [`output`]
//! writes CSV, JSON and plots; the binary is a thin CLI over them.
//!
//! ## Conventions
//!
//! - **Units.** SI throughout: metres, kilograms, seconds, newtons; angular frequencies in
//!   rad/s. Nothing is normalised inside the library; dimensionless quantities (such as the
//!   vehicle's ω/ω_c3) are computed at the edges.
//! - **Equation of motion.** `M ẍ + C ẋ + K x = p(t) − Σ_l b_l f_l(b_lᵀx, b_lᵀẋ)`: each
//!   nonlinear element `l` acts on the relative coordinate `q_l = b_lᵀ x` through a sparse
//!   weight vector `b_l`, and its force `f_l` enters with a minus sign (a restoring force).
//! - **Fourier basis.** With `τ = Ω t`, every periodic signal is
//!   `q(τ) = q₀ + Σ_{k=1}^{H} [q_{c,k} cos(kτ) + q_{s,k} sin(kτ)]`.
//!   There is **no ½ on the 0th harmonic**: `q₀` is the mean. This is the ansatz of NLvib's
//!   `harmonics.csv`.
//! - **Coefficient order.** For one signal the `2H+1` real coefficients are stored as
//!   `[q₀, q_{c,1}, q_{s,1}, q_{c,2}, q_{s,2}, …, q_{c,H}, q_{s,H}]`. A vector of unknowns for
//!   several elements is element-major: element `l` occupies `l·(2H+1) .. (l+1)·(2H+1)`.
//! - **Complex amplitude.** Harmonic `k` has the complex amplitude `Q_k = q_{c,k} − i q_{s,k}`,
//!   so that `q_{c,k} cos kτ + q_{s,k} sin kτ = Re(Q_k e^{ikτ})`. A force
//!   `A cos(kΩt + φ)` has `P_k = A e^{iφ}`.
//! - **Receptance sign.** `H(Ω) = (K − Ω² M + iΩ C)⁻¹`, so `X_k = H(kΩ) P_k` and
//!   `H(0) = K⁻¹`. The modal form (paper Eq. 19) is
//!   `H(Ω) = Σ_j φ_j φ_jᵀ / (ω_j² − Ω² + 2iξ_j ω_j Ω)` with mass-normalised modes
//!   (`ΦᵀMΦ = I`).
//! - **Condensed residual.** `R_k(Q, Ω) = Q_k − Bᵀ H(kΩ) P_k + Bᵀ H(kΩ) B F_k(Q, Ω) = 0` for
//!   `k = 0..H`, in the real form above.
//!
//! ## References
//! - *Internal resonance vibration induced by nonlinearity of primary suspension system in
//!   high-speed vehicle system*, Department of Civil and Environmental Engineering, The Hong
//!   Kong Polytechnic University: the paper whose §2–§4 this crate implements and reproduces.
//! - T.M. Cameron, J.H. Griffin, *An alternating frequency/time domain method for calculating
//!   the steady-state response of nonlinear dynamic systems*, J. Appl. Mech. 56 (1989) 149–154.
//! - M. Krack, J. Gross, *Harmonic Balance for Nonlinear Vibration Problems*, Springer 2019
//!   (the formulation of NLvib, used here as the full-order reference).
//! - Y.K. Cheung, S.H. Chen, S.L. Lau, *Application of the incremental harmonic balance method
//!   to cubic non-linearity systems*, J. Sound Vib. 140 (1990) 273–286.

// Dense numerical kernels index several arrays with one loop variable; iterator chains would
// hide the algebra.
#![allow(clippy::needless_range_loop)]

pub mod aft;
pub mod bench;
pub mod branching;
pub mod comfort;
pub mod config;
pub mod continuation;
pub mod engineering;
pub mod folds;
pub mod frc;
pub mod hb;
pub mod limits;
pub mod linalg;
pub mod map;
pub mod modal;
pub mod model;
pub mod newton;
pub mod nonlinear;
pub mod output;
pub mod paper;
pub mod parameter;
pub mod peaks;
pub mod radau;
pub mod receptance;
pub mod response;
pub mod shooting;
pub mod sparse;
pub mod speed;
pub mod stability;
pub mod sweep;
pub mod system;
pub mod test_models;
pub mod timedomain;
pub mod variational;
pub mod verify;
