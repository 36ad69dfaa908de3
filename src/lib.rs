//! # railvib
//!
//! Nonlinear steady-state vibration of linear structures that carry a few local nonlinear
//! elements — above all high-speed railway vehicles with dispersed-mass, cubically hardening
//! primary springs — computed in the frequency domain by harmonic balance condensed onto the
//! nonlinear elements, and traced over frequency by pseudo-arclength continuation.
//!
//! ## Data flow (one folder per stage)
//!
//! Dependencies point up this list, with no exception: the code of a stage uses only the
//! stages above it (comments and doc links may name any module). `tests/layering.rs` checks
//! it on the source files.
//!
//! 0. **Foundations.** [`linalg`] (dense kernels: the LU solve with a typed pivot error, the
//!    eigenvalues of a nonsymmetric matrix) and [`limits`] (bounds on work and memory, derived from the machine or the
//!    problem), used by every stage.
//! 1. **Structure.** [`structure`]: [`structure::system`] (M, K, damping, sparse weight
//!    vectors), [`structure::sparse`] (sparse storage), [`structure::mtx`] (Matrix Market
//!    files), [`structure::fe`] (an FE generator).
//! 2. **Modes.** [`modes`]: [`modes::modal`] (K φ = ω² M φ, dense, with damping and the
//!    residual flexibility) and [`modes::lanczos`] (the lowest modes by shift-invert Lanczos,
//!    sparse static solves).
//! 3. **Model.** [`model`] (beam, vehicle, excitation, coil, FE modal body) builds a
//!    [`model::Model`]: the structure with its [`model::nonlinear`] elements, outputs and
//!    [`model::load`]s (the harmonic loads and the [`model::load::Attachments`] the receptance
//!    is evaluated against). The vehicle builder uses the modes of its car body.
//! 4. **Condensation.** [`condense`]: [`condense::receptance`] (Bᵀ H(nΩ) B, Bᵀ H(nΩ) P, the
//!    output rows, and H(nΩ) applied to a full load vector) and [`condense::sparse_direct`]
//!    (one sparse complex LU per harmonic).
//! 5. **Harmonic balance.** [`harmonic`]: [`harmonic::aft`] (element forces by the
//!    alternating frequency–time scheme) → [`harmonic::hb`] (condensed residual and analytic
//!    Jacobian; the full-order reference; every DOF's response through the receptance) →
//!    [`harmonic::newton`]; [`harmonic::response`] (post-processing of any DOF).
//! 6. **Continuation.** [`continuation`] (problem, method, state, driver) over Ω or any
//!    parameter a problem exposes.
//! 7. **Analysis.** [`analysis`]: [`analysis::stability`] (Floquet multipliers, symmetry
//!    split), [`analysis::branching`] (branch points and switching), [`analysis::peaks`], and
//!    the railway quantities [`analysis::engineering`], [`analysis::comfort`].
//! 8. **References.** [`mod@reference`]: the time-domain references of the full model
//!    [`reference::timedomain`], [`reference::radau`], [`reference::variational`],
//!    [`reference::shooting`], and [`reference::compare`] (their harmonics against the
//!    harmonic balance).
//! 9. **Configuration.** [`config`] turns TOML into models and the settings of every stage
//!    above; the jobs take what it builds.
//! 10. **Jobs.** [`jobs`]: [`jobs::frc`] (every branch of a curve), [`jobs::parameter`]
//!     (`continue`), [`jobs::folds`], [`jobs::speed`], [`jobs::map`], [`jobs::paper`],
//!     [`jobs::verify`]: each builds a problem, drives it and returns a typed result;
//!     [`jobs::sweep`] holds the points of a parameter study.
//! 11. **Output.** [`output`]: results in, CSV, JSON and plots out, written atomically.
//! 12. **Commands.** [`commands`]: one module per command of the `railvib` binary, from its
//!     arguments to an outcome (the typed result, the files, the tables, the summary); the
//!     sweep's study ([`commands::sweep::study`]) runs the points of a grid and writes each
//!     result as it finishes, so that shards resume and merge. The binary
//!     (`src/bin/railvib/`) parses the command line, shows progress, writes the outcome and
//!     prints it, knowing only the commands, the output and the continuation observer it
//!     implements for its progress bar; the benchmarks (`railvib bench`,
//!     `src/bin/railvib/bench/`) belong to it too and use the library through its public
//!     interface.
//!
//! [`test_models`] holds the models the tests share; it is no stage.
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
