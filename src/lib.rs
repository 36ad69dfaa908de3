//! # railvib
//!
//! Nonlinear steady-state vibration of linear structures that carry a few local nonlinear
//! elements — above all high-speed railway vehicles with dispersed-mass, cubically hardening
//! primary springs — computed in the frequency domain by harmonic balance condensed onto the
//! nonlinear elements, and traced over frequency by pseudo-arclength continuation.
//!
//! ## Data flow (one module per stage)
//!
//! Dependencies point up this list: a stage uses the stages above it. [`config`], which turns
//! TOML into the settings of every stage, is the exception that reaches down to
//! [`continuation`].
//!
//! 1. **Structure.** [`structure::system`] (M, K, damping, sparse weight vectors) and [`structure::sparse`]
//!    (Matrix Market input, sparse storage, an FE generator).
//! 2. **Model.** [`model`] (beam, vehicle, excitation) builds a [`model::Model`]: the
//!    structure with its nonlinear elements, outputs and [`model::load`]s (the harmonic loads and the
//!    [`model::load::Attachments`] the receptance is evaluated against). [`config`] turns TOML into
//!    models and jobs.
//! 3. **Modes.** [`modes::modal`] (K φ = ω² M φ, dense or shift-invert Lanczos; damping; residual
//!    flexibility).
//! 4. **Receptance.** [`condense::receptance`] (Bᵀ H(nΩ) B, Bᵀ H(nΩ) P, the output rows, and H(nΩ)
//!    applied to a full load vector).
//! 5. **Harmonic balance.** [`harmonic::aft`] + [`model::nonlinear`] (element forces by the alternating
//!    frequency–time scheme) → [`harmonic::hb`] (condensed residual and analytic Jacobian; the
//!    full-order reference; every DOF's response through the receptance) → [`harmonic::newton`] (with
//!    [`linalg`]) → [`continuation`] (problem, method, state, driver) → [`harmonic::response`]
//!    (post-processing of any DOF).
//! 6. **Analysis.** [`analysis::stability`] (Floquet multipliers, symmetry split), [`analysis::branching`]
//!    (branch points and switching), [`analysis::peaks`]; the time-domain references [`reference::timedomain`],
//!    [`reference::radau`], [`reference::variational`], [`reference::shooting`]; the railway quantities [`analysis::engineering`],
//!    [`analysis::comfort`].
//! 7. **Jobs.** [`jobs::frc`] (every branch of a curve), [`jobs::parameter`] (`continue`), [`jobs::folds`],
//!    [`jobs::speed`], [`jobs::map`], [`jobs::sweep`], [`jobs::paper`], [`jobs::verify`]: each builds a problem, drives it
//!    and returns a typed result; [`limits`] bounds their work.
//! 8. **Output.** [`output`]: results in, CSV, JSON and plots out, written atomically.
//! 9. **Commands.** [`commands`]: one module per command of the `railvib` binary, from its
//!    arguments to an outcome (the typed result, the files, the tables, the summary). The
//!    binary (`src/bin/railvib/`) parses the command line, shows progress, writes the
//!    outcome and prints it, knowing only the commands, the output and the continuation
//!    observer it implements for its progress bar; the benchmarks
//!    (`railvib bench`, `src/bin/railvib/bench/`) belong to it too and use the library
//!    through its public interface.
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
#![warn(missing_docs)]

pub mod analysis;
pub mod commands;
pub mod condense;
pub mod config;
pub mod continuation;
pub mod harmonic;
pub mod jobs;
pub mod limits;
pub mod linalg;
pub mod model;
pub mod modes;
pub mod output;
pub mod reference;
pub mod structure;
pub mod test_models;
