//! The resolution of the monodromy: the step counts of a point, their Richardson–Romberg
//! extrapolation and error estimate, and the eigenvalues that give the multipliers.

use super::problem::free_multipliers;
use super::symmetry::SymmetryReduction;
use super::{Floquet, FloquetFailure, FloquetProblem, Integrator, StabilitySettings};
use faer::Mat;
use num_complex::Complex64;
use std::f64::consts::PI;

impl FloquetProblem {
    /// The monodromy of the orbit at `steps` steps: the whole matrix, or, when the orbit keeps
    /// some of the symmetry of a model split by [`Self::with_symmetry`], one matrix per
    /// invariant subsystem of the reduction it allows (then that reduction).
    ///
    /// # Errors
    /// [`FloquetFailure`] when an element law is singular along the orbit or the monodromy is
    /// not finite.
    fn monodromy_at(
        &self,
        unknowns: &[f64],
        omega: f64,
        steps: usize,
        scheme: Integrator,
    ) -> Result<(Monodromy, Layout<'_>), FloquetFailure> {
        let rates = self.element_rates(unknowns, omega, steps, scheme);
        let split = match &self.reduction {
            Some(r) => r.split(&rates, self)?,
            None => None,
        };
        let out = match split {
            Some((r, part_laws)) => (
                r.parts
                    .iter()
                    .zip(&part_laws)
                    .map(|(part, laws)| part.problem.monodromy_along(laws, omega, scheme))
                    .collect::<Result<_, _>>()?,
                Layout(Some(r)),
            ),
            None => (
                vec![self.monodromy_along(&self.kick_laws(&rates)?, omega, scheme)?],
                Layout(None),
            ),
        };
        finite(out.0, omega).map(|z| (z, out.1))
    }

    /// The whole monodromy at `steps` steps, never split.
    fn monodromy_whole(
        &self,
        unknowns: &[f64],
        omega: f64,
        steps: usize,
        scheme: Integrator,
    ) -> Result<Monodromy, FloquetFailure> {
        let laws = self.kick_laws(&self.element_rates(unknowns, omega, steps, scheme))?;
        finite(vec![self.monodromy_along(&laws, omega, scheme)?], omega)
    }

    /// The multipliers of a monodromy from [`Self::monodromy_at`]: with a split, those of each
    /// subsystem and the uncoupled modes' `exp(λT)` in closed form.
    fn eigen_of(
        &self,
        z: &Monodromy,
        layout: Layout<'_>,
        omega: f64,
    ) -> Result<Vec<Complex64>, FloquetFailure> {
        let out = match layout.0 {
            Some(r) => {
                let mut out = Vec::with_capacity(2 * self.modes());
                for (part, m) in r.parts.iter().zip(z) {
                    out.extend(part.problem.multipliers(m)?);
                }
                let period = 2.0 * PI / omega;
                for &(w, c) in &r.uncoupled {
                    out.extend(free_multipliers(w, c, period));
                }
                out
            }
            None => self.multipliers(&z[0])?,
        };
        // A finite matrix may still overflow to an infinite eigenvalue.
        if out.iter().all(|m| m.re.is_finite() && m.im.is_finite()) {
            Ok(out)
        } else {
            Err(FloquetFailure::NonFinite { omega })
        }
    }

    /// The Floquet multipliers at an orbit (see [`Floquet`] for the extrapolation and the
    /// error estimates). Needs `N`, `N/2` and `N/4` steps, `N` from [`Self::steps`] capped at
    /// [`StabilitySettings::max_steps`].
    ///
    /// # Errors
    /// [`FloquetFailure`] when the multipliers cannot be computed: an orbit that is not
    /// finite, a singular element law along the orbit, a monodromy or a multiplier that is not finite (a vanishing Ω, an
    /// overflowing state), or a QR iteration that does not converge. Such a point is
    /// labelled [`super::StabilityLabel::NotComputed`], never stable.
    pub fn floquet(
        &self,
        unknowns: &[f64],
        omega: f64,
        s: &StabilitySettings,
    ) -> Result<Floquet, FloquetFailure> {
        if self.residual_missing {
            return Err(FloquetFailure::ResidualMissing);
        }
        if !unknowns.iter().all(|v| v.is_finite()) {
            return Err(FloquetFailure::NonFiniteOrbit { omega });
        }
        let lim = 1.0 + s.margin;
        let truncation = (self.harmonics as f64 * omega).powi(2) * self.cut_weight;
        let (multipliers, moduli, error, moduli_error, steps, capped, split) =
            if self.elements.is_empty() {
                // No element: the monodromy is exp(A T), in closed form.
                let z = finite(vec![self.linear_monodromy(2.0 * PI / omega)], omega)?;
                let multipliers = self.eigen_of(&z, Layout(None), omega)?;
                let moduli = sorted_moduli(&multipliers);
                (multipliers, moduli, 0.0, Vec::new(), 0, false, false)
            } else {
                let scheme = self.scheme(omega, s);
                let need = self.steps_with(omega, s, scheme);
                let cap = s.max_steps.max(4) / 4 * 4;
                let mut n = need.min(cap);
                let (z4, s4) = self.monodromy_at(unknowns, omega, n / 4, scheme)?;
                let (z2, s2) = self.monodromy_at(unknowns, omega, n / 2, scheme)?;
                let (z1, s1) = self.monodromy_at(unknowns, omega, n, scheme)?;
                let consistent = s4 == s1 && s2 == s1;
                let mut split = if consistent { s1 } else { Layout(None) };
                let whole = |m: usize| self.monodromy_whole(unknowns, omega, m, scheme);
                // When the symmetry test differs between the resolutions (an orbit at the edge of
                // its tolerance), every resolution takes the whole monodromy.
                let mut table = if consistent {
                    Romberg::new(vec![z4, z2, z1])
                } else {
                    Romberg::new(vec![whole(n / 4)?, whole(n / 2)?, whole(n)?])
                };
                let mut best = table.best(s.tolerance, |z| self.eigen_of(z, split, omega))?;
                while !settled(&best, truncation, s) && 2 * n <= cap {
                    n *= 2;
                    let (z, sp) = self.monodromy_at(unknowns, omega, n, scheme)?;
                    if sp != split {
                        split = Layout(None);
                        let levels = (0..=table.levels().min(2))
                            .rev()
                            .map(|i| whole(n >> i))
                            .collect::<Result<_, _>>()?;
                        table = Romberg::new(levels);
                    } else {
                        table.push(z);
                    }
                    best = table.best(s.tolerance, |z| self.eigen_of(z, split, omega))?;
                }
                let capped = need > cap;
                let Estimate {
                    multipliers: fine,
                    moduli,
                    error,
                    moduli_errors,
                } = best;
                (
                    fine,
                    moduli,
                    error,
                    moduli_errors,
                    n,
                    capped,
                    split.0.is_some(),
                )
            };
        // Every multiplier is finite (`eigen_of`), so each counts as inside or outside.
        let max_abs = moduli.first().copied().unwrap_or(0.0);
        let counts_decided = !capped
            && moduli.iter().enumerate().all(|(i, &m)| {
                let e = moduli_error.get(i).copied().unwrap_or(0.0);
                side_decided(m, e, truncation, lim)
            });
        let real = |m: &Complex64| m.im == 0.0;
        Ok(Floquet {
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
            moduli_error: if capped {
                f64::INFINITY
            } else {
                moduli_error.iter().copied().fold(0.0, f64::max)
            },
            counts_decided,
            truncation,
            steps,
            capped,
            by_symmetry: split,
        })
    }
}

/// The monodromy `z` when every entry of every matrix is finite.
///
/// # Errors
/// [`FloquetFailure::NonFinite`] otherwise (a vanishing Ω, an overflowing state).
fn finite(z: Monodromy, omega: f64) -> Result<Monodromy, FloquetFailure> {
    if z.iter()
        .all(|m| m.col_iter().all(|c| c.iter().all(|v| v.is_finite())))
    {
        Ok(z)
    } else {
        Err(FloquetFailure::NonFinite { omega })
    }
}

/// True when an estimate needs no more steps:
/// - the largest |μ|: its error is within [`StabilitySettings::tolerance`], or within
///   [`StabilitySettings::decided_tolerance`] while it lies farther from `1 + margin` than
///   three times the error estimates (`truncation` the quasi-static cut's), so that no error
///   within the estimates changes the label;
/// - every other |μ| (ranked by modulus, with the error of its rank): within
///   [`StabilitySettings::tolerance`], or farther from `1 + margin` than three times its
///   estimates, so that the counts outside the unit circle, which classify a fold or a
///   Neimark–Sacker point, are decided too;
/// - with [`StabilitySettings::every_tolerance`], every |μ| within it.
fn settled(e: &Estimate, truncation: f64, s: &StabilitySettings) -> bool {
    let lim = 1.0 + s.margin;
    let largest = e.error <= s.tolerance || {
        let max = e.moduli.first().copied().unwrap_or(0.0);
        e.error <= s.decided_tolerance && side_decided(max, e.error, truncation, lim)
    };
    if !largest {
        return false;
    }
    let sides = e
        .moduli
        .iter()
        .zip(&e.moduli_errors)
        .skip(1)
        .all(|(&m, &d)| d <= s.tolerance || side_decided(m, d, truncation, lim));
    let every = s
        .every_tolerance
        .is_none_or(|t| e.moduli_errors.iter().all(|&d| d <= t));
    sides && every
}

/// True when a modulus `m` with the error estimates `error` and `truncation` lies on a decided
/// side of `lim`: farther from it than three times the estimates.
fn side_decided(m: f64, error: f64, truncation: f64, lim: f64) -> bool {
    (m - lim).abs() > 3.0 * (error + truncation)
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
/// which has 4^{k+1} times its error: `|max|μ|(T_{i,k}) − max|μ|(T_{i−1,k})| / (4^{k+1} − 1)`
/// for the largest |μ|, and rank by rank, `||μ|_r(T_{i,k}) − |μ|_r(T_{i−1,k})| / (4^{k+1} − 1)`
/// over the moduli of both sorted in descending order, for every |μ| (ranking needs no
/// matching of the multipliers, and the count of moduli above a bound is a matter of rank).
struct Romberg {
    /// `T_{i,k}`, k = 0..=min(i, [`MAX_EXTRAPOLATIONS`]), at the finest level i.
    row: Vec<Monodromy>,
    /// The same one level coarser.
    prev: Vec<Monodromy>,
    /// The |μ| of `row[k]` in descending order, once computed.
    row_moduli: Vec<Option<Vec<f64>>>,
    /// The same of `prev[k]`.
    prev_moduli: Vec<Option<Vec<f64>>>,
    levels: usize,
}

/// The multipliers of one extrapolation in a [`Romberg`] table with their error estimate.
struct Estimate {
    multipliers: Vec<Complex64>,
    /// Their |μ| in descending order.
    moduli: Vec<f64>,
    /// Estimated error of the largest |μ| (infinite when no estimate exists: a table of one
    /// level).
    error: f64,
    /// Estimated error of the r-th largest |μ|, r = 0, 1, … (empty when no estimate exists).
    moduli_errors: Vec<f64>,
}

impl Romberg {
    /// The table of the monodromies at successive doublings of the steps, coarsest first.
    fn new(levels: Vec<Monodromy>) -> Self {
        let mut t = Self {
            row: Vec::new(),
            prev: Vec::new(),
            row_moduli: Vec::new(),
            prev_moduli: Vec::new(),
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
        self.prev_moduli = std::mem::replace(&mut self.row_moduli, vec![None; depth + 1]);
        self.levels += 1;
    }

    /// The extrapolation to report: the deepest k (from 1) along which the error estimates
    /// decrease, stopping at the first whose estimate is within `target`. The estimate of a
    /// deeper extrapolation is trusted only while it is smaller than the shallower one's (an
    /// extrapolation beyond the asymptotic range of the error series makes it larger).
    ///
    /// # Errors
    /// The first error of `eig`.
    fn best(
        &mut self,
        target: f64,
        mut eig: impl FnMut(&Monodromy) -> Result<Vec<Complex64>, FloquetFailure>,
    ) -> Result<Estimate, FloquetFailure> {
        let deepest = self.row.len().min(self.prev.len()).saturating_sub(1);
        let mut best: Option<Estimate> = None;
        for k in 1..=deepest {
            let fine = eig(&self.row[k])?;
            let fine_moduli = sorted_moduli(&fine);
            if self.prev_moduli[k].is_none() {
                self.prev_moduli[k] = Some(sorted_moduli(&eig(&self.prev[k])?));
            }
            let coarse_moduli = self.prev_moduli[k].as_deref().unwrap_or_default();
            let scale = 4f64.powi(k as i32 + 1) - 1.0;
            let moduli_errors = rank_changes(&fine_moduli, coarse_moduli, scale);
            let error = moduli_errors.first().copied().unwrap_or(f64::INFINITY);
            self.row_moduli[k] = Some(fine_moduli.clone());
            if let Some(b) = &best {
                // A larger estimate, or one that is not a number, stops the climb.
                if error.is_nan() || error > b.error {
                    break;
                }
            }
            best = Some(Estimate {
                multipliers: fine,
                moduli: fine_moduli,
                error,
                moduli_errors,
            });
            if error <= target {
                break;
            }
        }
        match best {
            Some(b) => Ok(b),
            None => {
                let multipliers = eig(&self.row[0])?;
                Ok(Estimate {
                    moduli: sorted_moduli(&multipliers),
                    multipliers,
                    error: f64::INFINITY,
                    moduli_errors: Vec::new(),
                })
            }
        }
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

/// The |μ| in descending order.
fn sorted_moduli(v: &[Complex64]) -> Vec<f64> {
    let mut m: Vec<f64> = v.iter().map(|m| m.norm()).collect();
    m.sort_by(|a, b| b.total_cmp(a));
    m
}

/// `|a_r − b_r| / scale` rank by rank of two moduli lists sorted alike: the change of the r-th
/// largest |μ| between two resolutions, scaled to the error of the finer. Infinite at every
/// rank for lists of different lengths, and NaN propagates (a NaN change is no estimate).
fn rank_changes(a: &[f64], b: &[f64], scale: f64) -> Vec<f64> {
    if a.len() != b.len() {
        return vec![f64::INFINITY; a.len()];
    }
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / scale)
        .collect()
}

/// A monodromy: the whole matrix, or one matrix per invariant subsystem.
type Monodromy = Vec<Mat<f64>>;

/// How a [`Monodromy`] was integrated: whole (`None`), or over the parts of a symmetry
/// reduction. Two layouts are equal when they are the same reduction.
#[derive(Clone, Copy)]
struct Layout<'a>(Option<&'a SymmetryReduction>);

impl PartialEq for Layout<'_> {
    fn eq(&self, other: &Self) -> bool {
        match (self.0, other.0) {
            (None, None) => true,
            (Some(a), Some(b)) => std::ptr::eq(a, b),
            _ => false,
        }
    }
}

impl FloquetProblem {
    /// Eigenvalues of a monodromy matrix, after the similarity `(η, η̇) → (η, η̇/ω_j)` that
    /// brings both halves of the state to one scale.
    ///
    /// # Errors
    /// [`FloquetFailure::Eigenvalues`] when the QR iteration does not converge.
    fn multipliers(&self, z: &Mat<f64>) -> Result<Vec<Complex64>, FloquetFailure> {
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
        crate::linalg::eigenvalues(&m).map_err(FloquetFailure::Eigenvalues)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::stability::{Stability, StabilityLabel};
    use crate::linalg::EigenError;

    /// Moduli ranked in descending order and their rank-by-rank changes: a swap of order
    /// between two resolutions is no change, and lists of different lengths give no estimate.
    #[test]
    fn rank_changes_compare_sorted_moduli() {
        let a = sorted_moduli(&[
            Complex64::new(0.0, 0.5),
            Complex64::new(0.9, 0.0),
            Complex64::new(-0.2, 0.0),
        ]);
        assert_eq!(a, vec![0.9, 0.5, 0.2]);
        let b = sorted_moduli(&[
            Complex64::new(0.3, 0.4),
            Complex64::new(0.21, 0.0),
            Complex64::new(0.0, -0.9),
        ]);
        let d = rank_changes(&a, &b, 2.0);
        assert!(
            d[0] == 0.0 && d[1] == 0.0 && (d[2] - 0.005).abs() < 1e-15,
            "{d:?}"
        );
        assert!(rank_changes(&a, &b[..2], 2.0)
            .iter()
            .all(|x| x.is_infinite()));
    }

    /// When a point needs no more steps: the largest |μ| by its own rule, and a lesser |μ| only
    /// while its side of the unit circle is undecided (or, with `every_tolerance`, while its
    /// estimate exceeds that).
    #[test]
    fn settled_needs_every_side_of_the_circle_decided() {
        let s = StabilitySettings::default();
        let estimate = |lesser: f64, lesser_error: f64| Estimate {
            multipliers: vec![Complex64::new(1.2, 0.0), Complex64::new(0.0, lesser)],
            moduli: vec![1.2, lesser],
            error: 1e-9,
            moduli_errors: vec![1e-9, lesser_error],
        };
        // A lesser |μ| far inside the circle: its 1e-5 does not matter.
        assert!(settled(&estimate(0.9, 1e-5), 0.0, &s));
        // Within three times its estimate of 1 + margin: its side is undecided.
        assert!(!settled(&estimate(1.0 + 1e-6 + 2e-5, 1e-5), 0.0, &s));
        assert!(!settled(&estimate(0.99998, 1e-5), 0.0, &s));
        // ... unless the estimate is within the tolerance, as for the largest.
        assert!(settled(&estimate(1.0 + 1e-6 + 2e-8, 1e-8), 0.0, &s));
        // The truncation estimate counts towards the distance too.
        assert!(!settled(&estimate(0.9, 1e-5), 0.04, &s));
        // With every_tolerance, every |μ| is held to it.
        let strict = StabilitySettings {
            every_tolerance: Some(3e-7),
            ..Default::default()
        };
        assert!(!settled(&estimate(0.9, 1e-5), 0.0, &strict));
        assert!(settled(&estimate(0.9, 2e-7), 0.0, &strict));
        // The largest |μ| keeps its own rule: within decided_tolerance only when decided.
        let mut e = estimate(0.5, 0.0);
        e.error = 5e-8;
        assert!(settled(&e, 0.0, &s));
        e.multipliers[0] = Complex64::new(1.0 + 1e-6 + 1e-7, 0.0);
        e.moduli[0] = 1.0 + 1e-6 + 1e-7;
        assert!(!settled(&e, 0.0, &s));
        e.error = 5e-9;
        assert!(settled(&e, 0.0, &s));
    }

    /// Two free modes (ω = 2 and 3 rad/s, c = 0.1 1/s) and no element.
    fn two_modes() -> FloquetProblem {
        FloquetProblem {
            omega: vec![2.0, 3.0],
            damping: vec![0.1, 0.1],
            bphi: Mat::zeros(0, 2),
            bphi_t: Mat::zeros(2, 0),
            gram: Mat::zeros(0, 0),
            residual: None,
            residual_missing: false,
            elements: Vec::new(),
            harmonics: 1,
            reduction: None,
            damping_matrix: None,
            coupled: None,
            cut_weight: 0.0,
            integrator: Integrator::Auto,
        }
    }

    /// A QR iteration that does not converge is a typed failure, not NaN multipliers (issue
    /// 13): a matrix with a NaN below the diagonal never deflates, so its eigenvalues reach the iteration
    /// limit (30 per eigenvalue); a monodromy that is not finite is reported before any
    /// eigenvalue is sought, and the multipliers of the free modes are their `exp(λT)`.
    #[test]
    fn failures_are_typed_and_never_stable() {
        let fp = two_modes();
        let mut z = Mat::<f64>::identity(4, 4);
        z[(2, 1)] = f64::NAN;
        assert_eq!(
            fp.multipliers(&z),
            Err(FloquetFailure::Eigenvalues(EigenError { iterations: 120 }))
        );
        assert_eq!(
            finite(vec![z], 2.5).err(),
            Some(FloquetFailure::NonFinite { omega: 2.5 })
        );
        let f = fp
            .floquet(&[], 2.5, &StabilitySettings::default())
            .expect("free modes");
        let period = 2.0 * PI / 2.5;
        for (w, c) in [(2.0, 0.1), (3.0, 0.1)] {
            for m in free_multipliers(w, c, period) {
                let nearest = f
                    .multipliers
                    .iter()
                    .map(|x| (x - m).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(nearest < 1e-12, "{m} not among {:?}", f.multipliers);
            }
        }
        let bad = Stability::from(fp.floquet(&[f64::NAN], 2.5, &StabilitySettings::default()));
        assert_eq!(bad.label(), StabilityLabel::NotComputed);
        assert_eq!(bad.stable(), None);
        assert!(!bad.is_confident());
    }
}
