//! The loads and attachment points of a structure: what the receptance is evaluated against.
//!
//! A [`HarmonicLoad`] is one harmonic of the external force, `p(t) = Re(P e^{ikΩt})`; the
//! [`Attachments`] collect the element weight vectors `b_l` (the columns of B), the loads
//! (at most one per harmonic) and the output weight vectors `o` (the columns of O). The
//! [`model`](crate::model) builds them; the [`receptance`](crate::condense::receptance), the
//! [`hb`](crate::harmonic::hb) residual and the [`stability`](crate::analysis::stability) analysis read them.

use crate::structure::system::SparseVector;
use num_complex::Complex64;

/// A harmonic load: `p(t) = Re(P e^{ikΩt})` with the complex amplitude vector `P` (N),
/// stored sparsely.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicLoad {
    /// Harmonic index `k` of the load (0 for a constant force).
    pub harmonic: usize,
    /// `(DOF, complex amplitude)` pairs.
    pub vector: Vec<(usize, Complex64)>,
    /// Label used in messages.
    pub name: String,
}

/// Where the condensed receptance attaches to the structure.
#[derive(Debug, Clone, PartialEq)]
pub struct Attachments {
    /// Element weight vectors `b_l` (the columns of B).
    pub elements: Vec<SparseVector>,
    /// Element names, for messages.
    pub element_names: Vec<String>,
    /// Loads, at most one per harmonic (see [`Attachments::merge_loads`]).
    pub loads: Vec<HarmonicLoad>,
    /// Output weight vectors `o` (the columns of O).
    pub outputs: Vec<SparseVector>,
}

impl Attachments {
    /// Sums loads that share a harmonic, so that each harmonic has at most one load vector.
    pub fn merge_loads(loads: Vec<HarmonicLoad>) -> Vec<HarmonicLoad> {
        let mut merged: Vec<HarmonicLoad> = Vec::new();
        for load in loads {
            match merged.iter_mut().find(|m| m.harmonic == load.harmonic) {
                Some(m) => {
                    for (i, v) in load.vector {
                        match m.vector.iter_mut().find(|e| e.0 == i) {
                            Some(e) => e.1 += v,
                            None => m.vector.push((i, v)),
                        }
                    }
                    m.name = format!("{} + {}", m.name, load.name);
                }
                None => merged.push(load),
            }
        }
        merged.sort_by_key(|l| l.harmonic);
        merged
    }
}
