//! The fastest modes of the stability model treated quasi-statically.
//!
//! A mode far above the orbit's harmonics responds to the slowly varying element forces
//! quasi-statically: its response to a perturbation with frequencies up to `HΩ` is its static
//! flexibility `φ_j φ_jᵀ / ω_j²` times `1 + (HΩ/ω_j)² + …`. Moving it into the residual
//! flexibility `G_res` (the mechanism that already carries the modes truncated by the harmonic
//! balance: `k̃ = k (I + G_res k)⁻¹`) drops the dynamic part, whose relative size at element
//! `l` is `(HΩ/ω_j)² s_jl` with `s_jl = (b_lᵀφ_j)² / ω_j² / F_l` the mode's share of the
//! element's total elastic flexibility `F_l`. The estimate of the multipliers' error is the
//! sum of `(HΩ/ω_j)² max_l s_jl` over the moved modes. Removing these modes removes their
//! frequencies from the step size: the step then resolves only the modes that respond
//! dynamically.

use super::{FloquetProblem, CLUSTER_GAP};
use faer::Mat;

impl FloquetProblem {
    /// Moves the fastest retained modes into the residual flexibility as long as the estimated
    /// error (module docs) at the highest frequency `omega_max` (rad/s) of the analysis stays
    /// within `tolerance`. Modes move in clusters of nearly equal frequency (a relative gap of
    /// at most `CLUSTER_GAP`), so that the symmetry split still sees whole clusters; at least
    /// the lowest cluster stays dynamic. Must be called before [`Self::with_symmetry`].
    pub fn with_quasi_static_above(mut self, omega_max: f64, tolerance: f64) -> Self {
        let h = self.modes();
        let ne = self.bphi.nrows();
        if h <= 1 || ne == 0 || !(omega_max.is_finite() && omega_max > 0.0) || tolerance <= 0.0 {
            return self;
        }
        let hw2 = (self.harmonics.max(1) as f64 * omega_max).powi(2);
        let omega = &self.omega;
        let flexibility: Vec<f64> = (0..ne)
            .map(|l| {
                (0..h)
                    .map(|j| (self.bphi[(l, j)] / omega[j]).powi(2))
                    .sum::<f64>()
                    + self.residual.as_ref().map_or(0.0, |g| g[(l, l)])
            })
            .collect();
        let share = |j: usize| {
            (0..ne)
                .filter(|&l| flexibility[l] > 0.0)
                .map(|l| (self.bphi[(l, j)] / omega[j]).powi(2) / flexibility[l])
                .fold(0.0f64, f64::max)
        };
        let mut keep = h;
        let mut weight = 0.0;
        while keep > 1 {
            let mut start = keep - 1;
            while start > 0 && (omega[start] - omega[start - 1]).abs() <= CLUSTER_GAP * omega[start]
            {
                start -= 1;
            }
            if start == 0 {
                break;
            }
            let w: f64 = (start..keep)
                .map(|j| share(j) / (omega[j] * omega[j]))
                .sum();
            if (weight + w) * hw2 > tolerance || w.is_nan() {
                break;
            }
            weight += w;
            keep = start;
        }
        if keep == h {
            return self;
        }
        let mut g = self
            .residual
            .take()
            .unwrap_or_else(|| Mat::<f64>::zeros(ne, ne));
        for j in keep..h {
            let w2 = self.omega[j] * self.omega[j];
            for m in 0..ne {
                for l in 0..ne {
                    g[(l, m)] += self.bphi[(l, j)] * self.bphi[(m, j)] / w2;
                }
            }
        }
        self.residual = Some(g);
        self.omega.truncate(keep);
        self.damping.truncate(keep);
        self.bphi = self.bphi.subcols(0, keep).to_owned();
        self.bphi_t = self.bphi.transpose().to_owned();
        self.gram = &self.bphi * self.bphi.transpose();
        self.damping_matrix = self
            .damping_matrix
            .as_ref()
            .map(|c| c.submatrix(0, 0, keep, keep).to_owned());
        self.cut_weight += weight;
        self.build_coupled();
        self
    }

    /// The number of modes moved to the residual flexibility would be `modes() before − after`;
    /// this is the truncation estimate's weight `Σ share_j / ω_j²` (s²).
    pub fn cut_weight(&self) -> f64 {
        self.cut_weight
    }
}
