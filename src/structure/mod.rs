//! Stage 1, the structure: the linear system `M ẍ + C ẋ + K x = p(t)` of `n` DOFs (M in kg,
//! K in N/m, C in N·s/m, or the generalised units of rotational DOFs), dense or sparse, and the
//! sparse weight vectors through which loads, nonlinear elements and outputs attach to it.
//!
//! - [`system`]: [`system::LinearSystem`] (M, K, damping: none, modal ratios ξ_j or a matrix
//!   C) and [`system::SparseVector`].
//! - [`sparse`]: sparse storage in full (both triangles), symmetric part and products.
//! - [`mtx`]: Matrix Market coordinate files in and out.
//! - [`fe`]: an FE generator, a 3-D beam-frame car body of any size as sparse M and K.

pub mod fe;
pub mod mtx;
pub mod sparse;
pub mod system;
