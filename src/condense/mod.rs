//! Stage 4, the condensation onto the nonlinear elements: the receptance
//! `H(Ω) = (K − Ω²M + iΩC)⁻¹` (m/N) evaluated only where the harmonic balance needs it,
//! `Bᵀ H(kΩ) B` (element × element), `Bᵀ H(kΩ) P_k` (element × load, m) and the output rows,
//! for every harmonic `k = 0..H`, with their derivatives in Ω.
//!
//! - [`receptance`]: the modal form `Σ_j φ_j φ_jᵀ / (ω_j² − Ω² + 2iξ_j ω_j Ω)` with the
//!   residual flexibility of the truncated modes, or the full damping matrix, and H(nΩ)
//!   applied to a whole load vector.
//! - [`sparse_direct`]: the direct receptance of a sparse structure, one sparse complex LU of
//!   `K − (kΩ)²M + ikΩC` per harmonic.

pub mod receptance;
pub mod sparse_direct;
