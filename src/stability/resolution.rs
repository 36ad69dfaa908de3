//! The resolution of the monodromy: the step counts of a point, their Richardson–Romberg
//! extrapolation and error estimate, and the eigenvalues that give the multipliers.

use super::problem::free_multipliers;
use super::{Floquet, FloquetProblem, Integrator, StabilitySettings};
use faer::Mat;
use num_complex::Complex64;
use std::f64::consts::PI;

impl FloquetProblem {
    /// The monodromy of the orbit at `steps` steps: the whole matrix, or, when the orbit is
    /// symmetric and the model has been split by [`Self::with_symmetry`], one matrix per
    /// invariant subsystem (then `true`).
    fn monodromy_at(
        &self,
        unknowns: &[f64],
        omega: f64,
        steps: usize,
        scheme: Integrator,
    ) -> (Monodromy, bool) {
        let rates = self.element_rates(unknowns, omega, steps, scheme);
        match self
            .reduction
            .as_ref()
            .and_then(|r| Some((r, r.split(&rates, self)?)))
        {
            Some((r, part_laws)) => (
                r.parts
                    .iter()
                    .zip(&part_laws)
                    .map(|(part, laws)| part.problem.monodromy_along(laws, omega, scheme))
                    .collect(),
                true,
            ),
            None => (
                vec![self.monodromy_along(&self.kick_laws(&rates), omega, scheme)],
                false,
            ),
        }
    }

    /// The whole monodromy at `steps` steps, never split.
    fn monodromy_whole(
        &self,
        unknowns: &[f64],
        omega: f64,
        steps: usize,
        scheme: Integrator,
    ) -> Monodromy {
        let laws = self.kick_laws(&self.element_rates(unknowns, omega, steps, scheme));
        vec![self.monodromy_along(&laws, omega, scheme)]
    }

    /// The multipliers of a monodromy from [`Self::monodromy_at`]: with the split, those of each
    /// subsystem and the uncoupled modes' `exp(λT)` in closed form.
    fn eigen_of(&self, z: &Monodromy, split: bool, omega: f64) -> Vec<Complex64> {
        match (split, self.reduction.as_ref()) {
            (true, Some(r)) => {
                let mut out = Vec::with_capacity(2 * self.modes());
                for (part, m) in r.parts.iter().zip(z) {
                    out.extend(part.problem.multipliers(m));
                }
                let period = 2.0 * PI / omega;
                for &(w, c) in &r.uncoupled {
                    out.extend(free_multipliers(w, c, period));
                }
                out
            }
            _ => self.multipliers(&z[0]),
        }
    }

    /// The Floquet multipliers at an orbit (see [`Floquet`] for the extrapolation and the
    /// error estimates). Needs `N`, `N/2` and `N/4` steps, `N` from [`Self::steps`] capped at
    /// [`StabilitySettings::max_steps`].
    pub fn floquet(&self, unknowns: &[f64], omega: f64, s: &StabilitySettings) -> Floquet {
        let lim = 1.0 + s.margin;
        let truncation = (self.harmonics as f64 * omega).powi(2) * self.cut_weight;
        let (multipliers, error, steps, capped, split) = if self.elements.is_empty() {
            // No element: the monodromy is exp(A T), in closed form.
            let z = self.linear_monodromy(2.0 * PI / omega);
            (self.multipliers(&z), 0.0, 0, false, false)
        } else {
            let scheme = self.scheme(omega, s);
            let need = self.steps_with(omega, s, scheme);
            let cap = s.max_steps.max(4) / 4 * 4;
            let mut n = need.min(cap);
            let (z4, s4) = self.monodromy_at(unknowns, omega, n / 4, scheme);
            let (z2, s2) = self.monodromy_at(unknowns, omega, n / 2, scheme);
            let (z1, s1) = self.monodromy_at(unknowns, omega, n, scheme);
            let consistent = s4 == s1 && s2 == s1;
            let mut split = consistent && s1;
            let whole = |m: usize| self.monodromy_whole(unknowns, omega, m, scheme);
            // When the symmetry test differs between the resolutions (an orbit at the edge of
            // its tolerance), every resolution takes the whole monodromy.
            let mut table = if consistent {
                Romberg::new(vec![z4, z2, z1])
            } else {
                Romberg::new(vec![whole(n / 4), whole(n / 2), whole(n)])
            };
            let mut best = table.best(s.tolerance, |z| self.eigen_of(z, split, omega));
            while !settled(&best, truncation, s) && 2 * n <= cap {
                n *= 2;
                let (z, sp) = self.monodromy_at(unknowns, omega, n, scheme);
                if sp != split {
                    split = false;
                    let levels = (0..=table.levels().min(2))
                        .rev()
                        .map(|i| whole(n >> i))
                        .collect();
                    table = Romberg::new(levels);
                } else {
                    table.push(z);
                }
                best = table.best(s.tolerance, |z| self.eigen_of(z, split, omega));
            }
            let Estimate {
                multipliers: fine,
                error,
                ..
            } = best;
            let capped = need > cap;
            (fine, error, n, capped, split)
        };
        let max_abs = max_modulus(&multipliers);
        // A multiplier that is not finite (a vanishing Ω, an overflowing state) leaves the
        // label untrustworthy, whatever the extrapolations agreed on.
        let finite = multipliers
            .iter()
            .all(|m| m.re.is_finite() && m.im.is_finite());
        let error = if finite { error } else { f64::INFINITY };
        let real = |m: &Complex64| m.im == 0.0;
        Floquet {
            real_above_one: multipliers.iter().filter(|m| real(m) && m.re > lim).count(),
            real_below_minus_one: multipliers
                .iter()
                .filter(|m| real(m) && m.re < -lim)
                .count(),
            complex_outside: multipliers
                .iter()
                .filter(|m| !real(m) && m.norm() > lim)
                .count(),
            multipliers,
            max_abs,
            error: if capped { f64::INFINITY } else { error },
            truncation,
            steps,
            capped,
            by_symmetry: split,
        }
    }
}

/// True when an estimate needs no more steps: its error is within
/// [`StabilitySettings::tolerance`], or within [`StabilitySettings::decided_tolerance`] while
/// the largest |μ| lies farther from `1 + margin` than three times the error estimates
/// (`truncation` the quasi-static cut's), so that no error within the estimates changes the label.
fn settled(e: &Estimate, truncation: f64, s: &StabilitySettings) -> bool {
    if e.error <= s.tolerance {
        return true;
    }
    let distance = (max_modulus(&e.multipliers) - (1.0 + s.margin)).abs();
    e.error <= s.decided_tolerance && distance > 3.0 * (e.error + truncation)
}

/// Deepest extrapolation of [`Romberg`]: eighth order from a second-order scheme.
const MAX_EXTRAPOLATIONS: usize = 3;

/// The Richardson–Romberg table of the monodromy over step counts that double from one level
/// to the next. Both integrators are symmetric, so their error is a series in even powers of
/// Δt, `Z_N = Z + c₁Δt² + c₂Δt⁴ + …`, and the k-fold extrapolation
///
/// `T_{i,k} = T_{i,k−1} + (T_{i,k−1} − T_{i−1,k−1}) / (4^k − 1)`, `T_{i,0} = Z_{N_i}`,
///
/// is of order 2k + 2. Its error is estimated from the same extrapolation one level coarser,
/// which has 4^{k+1} times its error: `|max|μ|(T_{i,k}) − max|μ|(T_{i−1,k})| / (4^{k+1} − 1)`.
struct Romberg {
    /// `T_{i,k}`, k = 0..=min(i, [`MAX_EXTRAPOLATIONS`]), at the finest level i.
    row: Vec<Monodromy>,
    /// The same one level coarser.
    prev: Vec<Monodromy>,
    /// Largest |μ| of `row[k]`, once computed.
    row_max: Vec<Option<f64>>,
    /// Largest |μ| of `prev[k]`, once computed.
    prev_max: Vec<Option<f64>>,
    levels: usize,
}

/// The multipliers of one extrapolation in a [`Romberg`] table with their error estimate.
struct Estimate {
    multipliers: Vec<Complex64>,
    /// Estimated error of the largest |μ| (NaN when no estimate exists).
    error: f64,
}

impl Romberg {
    /// The table of the monodromies at successive doublings of the steps, coarsest first.
    fn new(levels: Vec<Monodromy>) -> Self {
        let mut t = Self {
            row: Vec::new(),
            prev: Vec::new(),
            row_max: Vec::new(),
            prev_max: Vec::new(),
            levels: 0,
        };
        for z in levels {
            t.push(z);
        }
        t
    }

    fn levels(&self) -> usize {
        self.levels
    }

    /// Adds the monodromy at twice the steps of the finest level so far.
    fn push(&mut self, z: Monodromy) {
        let depth = self.levels.min(MAX_EXTRAPOLATIONS);
        let mut row = Vec::with_capacity(depth + 1);
        row.push(z);
        for k in 1..=depth {
            let next = extrapolate(&row[k - 1], &self.row[k - 1], 4f64.powi(k as i32));
            row.push(next);
        }
        self.prev = std::mem::replace(&mut self.row, row);
        self.prev_max = std::mem::replace(&mut self.row_max, vec![None; depth + 1]);
        self.levels += 1;
    }

    /// The extrapolation to report: the deepest k (from 1) along which the error estimates
    /// decrease, stopping at the first whose estimate is within `target`. The estimate of a
    /// deeper extrapolation is trusted only while it is smaller than the shallower one's (an
    /// extrapolation beyond the asymptotic range of the error series makes it larger).
    fn best(&mut self, target: f64, mut eig: impl FnMut(&Monodromy) -> Vec<Complex64>) -> Estimate {
        let deepest = self.row.len().min(self.prev.len()) - 1;
        let mut best: Option<Estimate> = None;
        for k in 1..=deepest {
            let fine = eig(&self.row[k]);
            let fine_max = max_modulus(&fine);
            self.row_max[k] = Some(fine_max);
            let coarse_max = match self.prev_max[k] {
                Some(m) => m,
                None => {
                    let m = max_modulus(&eig(&self.prev[k]));
                    self.prev_max[k] = Some(m);
                    m
                }
            };
            let error = (fine_max - coarse_max).abs() / (4f64.powi(k as i32 + 1) - 1.0);
            if let Some(b) = &best {
                // A larger estimate, or one that is not a number, stops the climb.
                if error.is_nan() || error > b.error {
                    break;
                }
            }
            best = Some(Estimate {
                multipliers: fine,
                error,
            });
            if error <= target {
                break;
            }
        }
        best.unwrap_or_else(|| Estimate {
            multipliers: eig(&self.row[0]),
            error: f64::NAN,
        })
    }
}

/// `(r Z_fine − Z_coarse) / (r − 1)` for each matrix of the pair (one Richardson step that
/// removes the error term growing as `r` per doubling); the parts of a split monodromy are
/// extrapolated part by part.
fn extrapolate(fine: &Monodromy, coarse: &Monodromy, r: f64) -> Monodromy {
    fine.iter()
        .zip(coarse)
        .map(|(f, c)| {
            let mut out = f.clone();
            for j in 0..out.ncols() {
                for i in 0..out.nrows() {
                    out[(i, j)] = (r * f[(i, j)] - c[(i, j)]) / (r - 1.0);
                }
            }
            out
        })
        .collect()
}

/// The largest |μ|.
fn max_modulus(v: &[Complex64]) -> f64 {
    v.iter().map(|m| m.norm()).fold(0.0, f64::max)
}

/// A monodromy: the whole matrix, or one matrix per invariant subsystem.
type Monodromy = Vec<Mat<f64>>;

impl FloquetProblem {
    /// Eigenvalues of a monodromy matrix, after the similarity `(η, η̇) → (η, η̇/ω_j)` that
    /// brings both halves of the state to one scale. A QR iteration that does not converge
    /// yields NaN multipliers, which count as neither stable nor unstable.
    fn multipliers(&self, z: &Mat<f64>) -> Vec<Complex64> {
        let h = self.modes();
        let mut m = z.clone();
        // The coupled coordinates are already balanced (unit eigenvector columns).
        for j in (0..h).filter(|_| self.coupled.is_none()) {
            let w = self.omega[j];
            for c in 0..2 * h {
                m[(h + j, c)] /= w;
            }
            for r in 0..2 * h {
                m[(r, h + j)] *= w;
            }
        }
        crate::linalg::eigenvalues(&m)
            .unwrap_or_else(|_| vec![Complex64::new(f64::NAN, 0.0); 2 * h])
    }
}
