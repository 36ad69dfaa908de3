//! Stage 2, the modes of a structure: the generalised symmetric eigenproblem
//! `K φ = ω² M φ` with mass-normalised shapes (`ΦᵀMΦ = I`, `ΦᵀKΦ = diag(ω²)`, ω in rad/s),
//! the modal damping `φ_jᵀ C φ_j = 2 ξ_j ω_j` (1/s) and the residual flexibility of the modes
//! that are not retained (m/N).
//!
//! - [`modal`]: [`modal::ModalBasis`], every mode by a dense solve or the lowest ones by the
//!   sparse path; damping; static solves of the elastic part.
//! - [`lanczos`]: the sparse path, shift-invert Lanczos on the sparse Cholesky factor of
//!   `K + sM`, and the sparse static solves of the residual flexibility.

pub mod lanczos;
pub mod modal;
