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
        let (laws, layout) =
            self.laws_along(&self.element_rates(unknowns, omega, steps, scheme))?;
        Ok((self.monodromy_of(&laws, layout, 1, omega, scheme)?, layout))
    }

    /// [`Self::monodromy_at`] at each step count of `ladder` (each twice the one before it).
    /// The exponential rule's nodes `nΔt` of a coarser level are every other node of the next,
    /// so its laws are evaluated, split and inverted once, at the finest level, and taken
    /// node by node for the coarser ones, which then share the finest level's reduction.
    ///
    /// # Errors
    /// As [`Self::monodromy_at`].
    fn ladder_at(
        &self,
        unknowns: &[f64],
        omega: f64,
        ladder: &[usize],
        scheme: Integrator,
    ) -> Result<Vec<(Monodromy, Layout<'_>)>, FloquetFailure> {
        let finest = ladder.last().copied().unwrap_or(0);
        let nested = ladder.iter().all(|&m| m > 0 && finest % m == 0);
        if scheme != Integrator::Exponential || !nested {
            return ladder
                .iter()
                .map(|&m| self.monodromy_at(unknowns, omega, m, scheme))
                .collect();
        }
        let (laws, layout) =
            self.laws_along(&self.element_rates(unknowns, omega, finest, scheme))?;
        ladder
            .iter()
            .map(|&m| {
                Ok((
                    self.monodromy_of(&laws, layout, finest / m, omega, scheme)?,
                    layout,
                ))
            })
            .collect()
    }

    /// The laws of the whole problem, or of each part of the reduction that the orbit allows,
    /// along the element `rates`, with that layout.
    fn laws_along(
        &self,
        rates: &super::ElementRates,
    ) -> Result<(Vec<super::OrbitLaws>, Layout<'_>), FloquetFailure> {
        let split = match &self.reduction {
            Some(r) => r.split(rates, self)?,
            None => None,
        };
        Ok(match split {
            Some((r, part_laws)) => (part_laws, Layout(Some(r))),
            None => (vec![self.kick_laws(rates)?], Layout(None)),
        })
    }

    /// The monodromy along `laws` (one per part of `layout`, or the whole problem's) taken at
    /// every `stride`-th node.
    fn monodromy_of(
        &self,
        laws: &[super::OrbitLaws],
        layout: Layout<'_>,
        stride: usize,
        omega: f64,
        scheme: Integrator,
    ) -> Result<Monodromy, FloquetFailure> {
        fn strided(l: &super::OrbitLaws, stride: usize) -> std::borrow::Cow<'_, super::OrbitLaws> {
            if stride == 1 {
                std::borrow::Cow::Borrowed(l)
            } else {
                std::borrow::Cow::Owned(l.every(stride))
            }
        }
        let z = match layout.0 {
            Some(r) => r
                .parts
                .iter()
                .zip(laws)
                .map(|(part, l)| {
                    part.problem
                        .monodromy_along(&strided(l, stride), omega, scheme)
                })
                .collect::<Result<_, _>>()?,
            None => vec![self.monodromy_along(&strided(&laws[0], stride), omega, scheme)?],
        };
        finite(z, omega)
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
    /// [`StabilitySettings::max_steps`], and twice the steps as long as the estimates ask.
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
        self.floquet_after(unknowns, omega, s, None)
    }

    /// [`Self::floquet`] at a point that follows, along a branch, one whose finest integration
    /// took `previous_steps` steps per period. Neighbouring orbits need nearly the same
    /// resolution, so the table is built at once up to the doublings of `N` that bring it
    /// nearest to `previous_steps`, and its deepest extrapolation is tried first: a point that
    /// would have climbed the same ladder reaches the same table with two eigenvalue solves
    /// instead of one or two per level. When the deepest extrapolation does not settle the
    /// point, the table is climbed and doubled as [`Self::floquet`] does, so the result meets
    /// the same rules either way. The hint never lowers the resolution below `N`.
    ///
    /// # Errors
    /// As [`Self::floquet`].
    pub fn floquet_after(
        &self,
        unknowns: &[f64],
        omega: f64,
        s: &StabilitySettings,
        previous_steps: Option<usize>,
    ) -> Result<Floquet, FloquetFailure> {
        if self.residual_missing {
            return Err(FloquetFailure::ResidualMissing);
        }
        crate::model::nonlinear::refuse_hysteresis(&self.elements, "the Floquet analysis")
            .map_err(FloquetFailure::Hysteretic)?;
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
                let first = n;
                for _ in 0..hinted_doublings(previous_steps, n) {
                    if 2 * n > cap {
                        break;
                    }
                    n *= 2;
                }
                let ladder: Vec<usize> =
                    std::iter::successors(Some(first / 4), |&m| (m < n).then_some(2 * m)).collect();
                let (levels, layouts): (Vec<_>, Vec<_>) = self
                    .ladder_at(unknowns, omega, &ladder, scheme)?
                    .into_iter()
                    .unzip();
                let consistent = layouts.iter().all(|l| *l == layouts[0]);
                let mut split = if consistent { layouts[0] } else { Layout(None) };
                let whole = |m: usize| self.monodromy_whole(unknowns, omega, m, scheme);
                // When the symmetry test differs between the resolutions (an orbit at the edge of
                // its tolerance), every resolution takes the whole monodromy.
                let mut table = if consistent {
                    Romberg::new(levels)
                } else {
                    Romberg::new(ladder.iter().map(|&m| whole(m)).collect::<Result<_, _>>()?)
                };
                let accept = |e: &Estimate| settled(e, truncation, s);
                let mut best =
                    table.best(s.tolerance, accept, |z| self.eigen_of(z, split, omega))?;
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
                    best = table.best(s.tolerance, accept, |z| self.eigen_of(z, split, omega))?;
                }
                let capped = need > cap;
                let Estimate {
                    multipliers: fine,
                    moduli,
                    error,
                    moduli_errors,
                    ..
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
            audit: None,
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

/// The doublings of `n` steps that bring them nearest to `previous` (none without a hint, or
/// when `previous` is not above `n`).
fn hinted_doublings(previous: Option<usize>, n: usize) -> u32 {
    match previous {
        Some(p) if n > 0 && p > n => (p as f64 / n as f64).log2().round() as u32,
        _ => 0,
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
/// - with [`StabilitySettings::every_tolerance`], every |μ| within it;
/// - with [`StabilitySettings::label_only`], only the largest |μ|: within
///   [`StabilitySettings::tolerance`], or farther from `1 + margin` than three times its
///   change between the two resolutions compared ([`Estimate::change`], not divided by
///   `4^{k+1} − 1`) and the truncation estimate, whatever their size, and never on an
///   extrapolation whose deeper one had a larger estimate ([`Estimate::deeper_larger`]).
///   Neither trusts the table to be in its asymptotic range: on the delayed track curve,
///   tables of 320–352 steps gave |μ| = 1.11–1.30 with estimates of 0.01–0.08 where the
///   converged |μ| is 0.9997, and the divided estimate called those points unstable.
fn settled(e: &Estimate, truncation: f64, s: &StabilitySettings) -> bool {
    let lim = 1.0 + s.margin;
    if s.label_only {
        let max = e.moduli.first().copied().unwrap_or(0.0);
        return e.error <= s.tolerance
            || (!e.deeper_larger && side_decided(max, e.change, truncation, lim));
    }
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
    /// The multipliers of `row[k]` and their |μ| in descending order, once computed.
    row_eigen: Vec<Option<(Vec<Complex64>, Vec<f64>)>>,
    /// The |μ| of `prev[k]` in descending order, once computed (the coarser level's
    /// `row_eigen`).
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
    /// The change of the largest |μ| between the two resolutions compared, before the
    /// division by `4^{k+1} − 1` that makes it `error`: that division assumes the error
    /// series' asymptotic range, the change itself does not (infinite when no estimate
    /// exists).
    change: f64,
    /// A deeper extrapolation of the same table had a larger estimate (or none that is a
    /// number), which stopped the climb at this one: the table is not in the asymptotic range
    /// of its error series, so its estimates are not to be trusted for their size.
    deeper_larger: bool,
}

impl Romberg {
    /// The table of the monodromies at successive doublings of the steps, coarsest first.
    fn new(levels: Vec<Monodromy>) -> Self {
        let mut t = Self {
            row: Vec::new(),
            prev: Vec::new(),
            row_eigen: Vec::new(),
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
        let row_eigen = std::mem::replace(&mut self.row_eigen, vec![None; depth + 1]);
        self.prev_moduli = row_eigen.into_iter().map(|e| e.map(|(_, m)| m)).collect();
        self.levels += 1;
    }

    /// The extrapolation to report. A table of four or more levels first tries its deepest
    /// extrapolation and reports it when `accept` takes it. Otherwise the climb: the deepest k
    /// (from 1) along which the error estimates decrease, stopping at the first whose
    /// estimate is within `target`. The estimate of a deeper extrapolation is trusted only
    /// while it is smaller than the shallower one's (an extrapolation beyond the asymptotic
    /// range of the error series makes it larger). Eigenvalues computed once serve both.
    ///
    /// # Errors
    /// The first error of `eig`.
    fn best(
        &mut self,
        target: f64,
        accept: impl Fn(&Estimate) -> bool,
        mut eig: impl FnMut(&Monodromy) -> Result<Vec<Complex64>, FloquetFailure>,
    ) -> Result<Estimate, FloquetFailure> {
        let deepest = self.row.len().min(self.prev.len()).saturating_sub(1);
        if deepest >= 2 {
            let e = self.estimate(deepest, &mut eig)?;
            if !e.error.is_nan() && accept(&e) {
                return Ok(e);
            }
        }
        let mut best: Option<Estimate> = None;
        for k in 1..=deepest {
            let e = self.estimate(k, &mut eig)?;
            if let Some(b) = &mut best {
                // A larger estimate, or one that is not a number, stops the climb.
                if e.error.is_nan() || e.error > b.error {
                    b.deeper_larger = true;
                    break;
                }
            }
            let within = e.error <= target;
            best = Some(e);
            if within {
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
                    change: f64::INFINITY,
                    deeper_larger: false,
                })
            }
        }
    }

    /// The k-fold extrapolation at the finest level with its error estimates against the same
    /// one level coarser (k ≥ 1, both levels present); eigenvalues are cached per level.
    ///
    /// # Errors
    /// The first error of `eig`.
    fn estimate(
        &mut self,
        k: usize,
        eig: &mut impl FnMut(&Monodromy) -> Result<Vec<Complex64>, FloquetFailure>,
    ) -> Result<Estimate, FloquetFailure> {
        if self.row_eigen[k].is_none() {
            let fine = eig(&self.row[k])?;
            let moduli = sorted_moduli(&fine);
            self.row_eigen[k] = Some((fine, moduli));
        }
        if self.prev_moduli[k].is_none() {
            self.prev_moduli[k] = Some(sorted_moduli(&eig(&self.prev[k])?));
        }
        let (multipliers, fine_moduli) = self.row_eigen[k].clone().unwrap_or_default();
        let coarse_moduli = self.prev_moduli[k].as_deref().unwrap_or_default();
        let scale = 4f64.powi(k as i32 + 1) - 1.0;
        let moduli_errors = rank_changes(&fine_moduli, coarse_moduli, scale);
        Ok(Estimate {
            multipliers,
            moduli: fine_moduli,
            error: moduli_errors.first().copied().unwrap_or(f64::INFINITY),
            change: moduli_errors.first().map_or(f64::INFINITY, |e| e * scale),
            moduli_errors,
            deeper_larger: false,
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
        let n = z.nrows();
        let h = self.modes();
        // The coupled coordinates are already balanced (unit eigenvector columns): the scale
        // of state entry i is 1, or ω_j on the velocity of mode j.
        let scale = |i: usize| match &self.coupled {
            None if i >= h => self.omega[i - h],
            _ => 1.0,
        };
        let mut m = Vec::with_capacity(n * n);
        for r in 0..n {
            let sr = scale(r);
            m.extend((0..n).map(|c| z[(r, c)] * scale(c) / sr));
        }
        // Balanced, so the norm-wise deflation applies: the multipliers far below 1e-15, the
        // fast modes' of a damped structure, deflate at once.
        crate::linalg::eigenvalues_row_major(m, n, crate::linalg::Deflation::NormWise)
            .map_err(FloquetFailure::Eigenvalues)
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
            change: 1.5e-8,
            deeper_larger: false,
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

    /// `label_only` looks at the largest |μ| alone: settled when it is within the tolerance or
    /// on a decided side of the unit circle, whatever the other multipliers' estimates.
    #[test]
    fn label_only_settles_on_the_largest_side_alone() {
        let s = StabilitySettings {
            label_only: true,
            ..Default::default()
        };
        let estimate = |largest: f64, error: f64| Estimate {
            multipliers: vec![Complex64::new(largest, 0.0), Complex64::new(0.99999, 0.0)],
            moduli: vec![largest, 0.99999],
            error,
            moduli_errors: vec![error, 1e-3],
            change: error * 15.0,
            deeper_larger: false,
        };
        // Decided outside (1.2 − 1 > 3 × 15 × 1e-3, the change undivided) or inside, with an
        // undecided lesser |μ|.
        assert!(settled(&estimate(1.2, 1e-3), 0.0, &s));
        assert!(settled(&estimate(0.9, 1e-3), 0.0, &s));
        // Not decided by the divided estimate alone: the track curve's table at 352 steps,
        // Ω = 107.33 rad/s (|μ| 1.1478 against 1.3627 one level coarser, k = 1, estimate
        // 1.43e-2), whose converged |μ| is 0.99969.
        let mut garbage = estimate(1.147834, 1.43e-2);
        garbage.change = 1.362723 - 1.147834;
        assert!(!settled(&garbage, 0.0, &s));
        // Nor by the undivided change when the deeper extrapolation's estimate was larger:
        // the same curve at Ω = 112.17 rad/s, 336 steps (|μ| 1.1876 against 1.2439, k = 1,
        // estimate 3.75e-3; k = 2 gave 7.8e-2), whose converged |μ| is 0.99970.
        let mut garbage = estimate(1.187559, 3.75e-3);
        garbage.change = 1.243872 - 1.187559;
        assert!(settled(&garbage, 0.0, &s), "decided by the change alone");
        garbage.deeper_larger = true;
        assert!(!settled(&garbage, 0.0, &s));
        assert!(!settled(
            &estimate(1.2, 1e-3),
            0.0,
            &StabilitySettings::default()
        ));
        // Undecided: within three times the change (the truncation's included).
        assert!(!settled(&estimate(1.04, 1e-3), 0.0, &s));
        assert!(!settled(&estimate(1.2, 1e-3), 0.1, &s));
        // Within the tolerance it is settled wherever it lies.
        assert!(settled(&estimate(1.0, 1e-9), 0.0, &s));
    }

    /// The doublings a hint asks for: none without one or below the start, else the nearest.
    #[test]
    fn hinted_doublings_round_to_the_nearest_doubling() {
        assert_eq!(hinted_doublings(None, 80), 0);
        assert_eq!(hinted_doublings(Some(40), 80), 0);
        assert_eq!(hinted_doublings(Some(80), 80), 0);
        assert_eq!(hinted_doublings(Some(160), 80), 1);
        assert_eq!(hinted_doublings(Some(300), 80), 2);
        assert_eq!(hinted_doublings(Some(1280), 76), 4);
    }

    /// A table of four levels tries its deepest extrapolation first: when it is accepted, two
    /// eigenvalue solves give the point; otherwise the climb runs as before, from k = 1, and
    /// stops at the first estimate within the target, reusing what the first try computed.
    /// The levels are `Z_N = μ + a/N² + b/N⁴ + c/N⁶` (1 × 1), whose k = 2 extrapolation
    /// removes the first two terms.
    #[test]
    fn a_deep_table_tries_its_deepest_extrapolation_first() {
        let level = |n: f64| {
            vec![Mat::from_fn(1, 1, |_, _| {
                0.9 + 0.3 / n.powi(2) + 2.0 / n.powi(4) + 5.0 / n.powi(6)
            })]
        };
        let table = || Romberg::new([20.0, 40.0, 80.0, 160.0].map(level).to_vec());
        let mut calls = 0;
        let mut eig = |z: &Monodromy| {
            calls += 1;
            Ok(vec![Complex64::new(z[0][(0, 0)], 0.0)])
        };
        let deep = table().best(1e-12, |_| true, &mut eig).expect("estimate");
        assert_eq!(calls, 2);
        // The k = 2 extrapolation leaves 64 c/N⁶ of the last term (the factors −20 and then
        // −48/15 · −20 of the two Richardson steps), and its estimate against the level
        // before, 64 c (1/80⁶ − 1/160⁶)/63, is the same.
        let left = 64.0 * 5.0 / 160f64.powi(6);
        assert!(
            ((deep.moduli[0] - 0.9) / left - 1.0).abs() < 1e-3,
            "{}",
            deep.moduli[0]
        );
        assert!((deep.error / left - 1.0).abs() < 1e-3, "{}", deep.error);
        calls = 0;
        let mut eig = |z: &Monodromy| {
            calls += 1;
            Ok(vec![Complex64::new(z[0][(0, 0)], 0.0)])
        };
        let climbed = table().best(1.0, |_| false, &mut eig).expect("estimate");
        // Deepest (two solves), then k = 1 (two more), within the loose target.
        assert_eq!(calls, 4);
        let k1 = 0.9 + 0.3 / 160f64.powi(2);
        assert!(
            (climbed.moduli[0] - 0.9).abs() < (k1 - 0.9).abs(),
            "{}",
            climbed.moduli[0]
        );
        assert!(climbed.error > deep.error);
    }

    /// The laws at every other node are those of the nodes `2nΔt`: each 2 × 2 stiffness and
    /// each step's damping of the even nodes, in order.
    #[test]
    fn every_other_node_keeps_the_even_nodes_laws() {
        let steps = 6;
        let laws = super::super::OrbitLaws {
            dim: 2,
            stiffness: (0..steps * 4).map(|i| i as f64).collect(),
            damping: (0..steps * 2).map(|i| -(i as f64)).collect(),
            has_damper: true,
        };
        let half = laws.every(2);
        assert_eq!(half.steps(), 3);
        for n in 0..3 {
            assert_eq!(
                half.stiffness[4 * n..4 * n + 4],
                laws.stiffness[8 * n..8 * n + 4]
            );
            assert_eq!(
                half.damping[2 * n..2 * n + 2],
                laws.damping[4 * n..4 * n + 2]
            );
        }
        assert_eq!(
            laws.every(3).stiffness,
            [0.0, 1.0, 2.0, 3.0, 12.0, 13.0, 14.0, 15.0]
        );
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
            exponential: std::sync::OnceLock::new(),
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
