//! A certified interpolation table of a track's receptance over real frequency, built lazily
//! where it is asked for.
//!
//! The continuation asks for `A(kΩ)` and `A'(kΩ)` at every harmonic `k` of every corrector
//! iteration of every point; each direct evaluation is a wavenumber quadrature or a finite-model
//! solve. [`CachedTrack`] answers real frequencies `ω ≥ 0` from a piecewise cubic Hermite table:
//! on an interval `[a, b]` it interpolates the matrix from `A` and `A'` at both ends,
//!
//! ```text
//! A(a + th) ≈ h₀₀(t) A(a) + h h₁₀(t) A'(a) + h₀₁(t) A(b) + h h₁₁(t) A'(b),   h = b − a,
//! ```
//!
//! `h₀₀ = 2t³ − 3t² + 1`, `h₁₀ = t³ − 2t² + t`, `h₀₁ = −2t³ + 3t²`, `h₁₁ = t³ − t²`, and the
//! derivative from the same cubic, so `A'` is the interpolant's exact derivative.
//!
//! # Certification
//! The intervals lie on a dyadic grid: level 0 has width [`BASE_WIDTH`] (2π·10 rad/s), each
//! level halves it. An interval joins the table only after the interpolant was compared with a
//! direct evaluation at `t = 1/4` and `t = 3/4`; else it is halved, down to [`MAX_LEVEL`], below
//! which the interval is answered by direct evaluation. The Hermite error is
//! `e(t) = h⁴ A⁗(ξ) t²(1 − t)²/24`: at `t = 1/4` it is 9/16 of its largest value over the
//! interval and its derivative `e'` 0.97 of its largest (at `t = 1/2 ± 1/(2√3)`), so an
//! interval is accepted when, at both check points,
//!
//! ```text
//! (16/9) max_ij |ΔA_ij| ≤ τ max_i |A_ii|,     (1/0.97) max_ij |ΔA'_ij| ≤ τ' max_i |A'_ii|,
//! ```
//!
//! τ = [`TOLERANCE`], τ' = [`DERIVATIVE_TOLERANCE`]: the error bound holds over the whole
//! interval wherever the fourth derivative is nearly constant across it, which halving makes
//! so. The derivative's tolerance is looser because the direct derivative of the wavenumber
//! integral is itself only that accurate (its quadrature shares the value's absolute error
//! target, about 1e-10 |α(0)|, which is ~1e-7 of |α'| ω), and because the derivative only
//! steers the continuation (its predictor and the Ω column of the Jacobian): the converged
//! points depend on the values alone.
//!
//! Complex frequencies (the exponents of the stability analysis, `ω → ω − iλ`), negative ones
//! and other contact positions than a table's are evaluated directly: the table is only used
//! where it was certified.

use super::TrackReceptance;
use faer::Mat;
use num_complex::Complex64;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

/// Relative accuracy of the table's values against direct evaluation (of the largest point
/// receptance at that frequency).
pub const TOLERANCE: f64 = 1e-7;

/// Relative accuracy of the table's ω-derivative against direct evaluation.
pub const DERIVATIVE_TOLERANCE: f64 = 1e-5;

/// Width of a level-0 interval (rad/s): 10 Hz.
pub const BASE_WIDTH: f64 = 2.0 * std::f64::consts::PI * 10.0;

/// The finest level (intervals of `BASE_WIDTH / 2^MAX_LEVEL`, 0.04 Hz at 8); an interval not
/// certified by then is evaluated directly.
pub const MAX_LEVEL: u32 = 8;

/// What the table has cost so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CacheStats {
    /// Direct evaluations of the track (matrix and derivative together) spent building, at
    /// the nodes and the check points.
    pub evaluations: usize,
    /// Intervals in the tables.
    pub intervals: usize,
    /// Intervals left to direct evaluation (not certified at [`MAX_LEVEL`]).
    pub uncertified: usize,
    /// Queries answered from a table.
    pub hits: usize,
    /// Queries evaluated directly (complex or negative frequency, other positions,
    /// uncertified intervals).
    pub direct: usize,
    /// Wall time spent building.
    pub build_time: Duration,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cell {
    Leaf,
    Split,
    Direct,
}

/// One table: the positions it serves, the certified intervals and their end nodes.
#[derive(Debug)]
struct Table {
    positions: Vec<f64>,
    /// `(level, index)` → what the interval is.
    cells: HashMap<(u32, u64), Cell>,
    /// Node `index · BASE_WIDTH / 2^MAX_LEVEL` → `(A, A')`.
    nodes: HashMap<u64, (Mat<Complex64>, Mat<Complex64>)>,
}

#[derive(Debug, Default)]
struct State {
    tables: Vec<Table>,
    stats: CacheStats,
}

/// A track whose receptance at real frequencies comes from a certified Hermite table over the
/// dyadic grid described in the module docs, built on first use; everything else goes to the
/// wrapped track.
#[derive(Debug)]
pub struct CachedTrack {
    inner: Arc<dyn TrackReceptance>,
    state: Mutex<State>,
}

/// The Hermite basis and its derivatives (per unit `t`) at `t`.
fn hermite(t: f64) -> ([f64; 4], [f64; 4]) {
    let (t2, t3) = (t * t, t * t * t);
    (
        [
            2.0 * t3 - 3.0 * t2 + 1.0,
            t3 - 2.0 * t2 + t,
            -2.0 * t3 + 3.0 * t2,
            t3 - t2,
        ],
        [
            6.0 * t2 - 6.0 * t,
            3.0 * t2 - 4.0 * t + 1.0,
            -6.0 * t2 + 6.0 * t,
            3.0 * t2 - 2.0 * t,
        ],
    )
}

type Pair = (Mat<Complex64>, Mat<Complex64>);

/// The interpolant and its derivative at `t` on an interval of width `h` between `lo` and `hi`.
fn interpolate(lo: &Pair, hi: &Pair, h: f64, t: f64) -> Pair {
    let (b, db) = hermite(t);
    let n = lo.0.nrows();
    let value = Mat::from_fn(n, n, |i, j| {
        b[0] * lo.0[(i, j)]
            + h * b[1] * lo.1[(i, j)]
            + b[2] * hi.0[(i, j)]
            + h * b[3] * hi.1[(i, j)]
    });
    let slope = Mat::from_fn(n, n, |i, j| {
        (db[0] * lo.0[(i, j)] + db[2] * hi.0[(i, j)]) / h
            + db[1] * lo.1[(i, j)]
            + db[3] * hi.1[(i, j)]
    });
    (value, slope)
}

fn max_diag(a: &Mat<Complex64>) -> f64 {
    (0..a.nrows()).fold(0.0, |m, i| m.max(a[(i, i)].norm()))
}

fn max_diff(a: &Mat<Complex64>, b: &Mat<Complex64>) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            m = m.max((a[(i, j)] - b[(i, j)]).norm());
        }
    }
    m
}

impl CachedTrack {
    /// The table over `inner`, empty until asked.
    pub fn new(inner: Arc<dyn TrackReceptance>) -> Self {
        Self {
            inner,
            state: Mutex::new(State::default()),
        }
    }

    /// What the tables have cost so far.
    pub fn stats(&self) -> CacheStats {
        self.state
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .stats
    }

    fn direct(&self, omega: Complex64, positions: &[f64]) -> Pair {
        self.inner.matrix_and_derivative(omega, positions)
    }

    fn node(&self, table: &mut Table, stats: &mut CacheStats, index: u64, positions: &[f64]) {
        if let std::collections::hash_map::Entry::Vacant(slot) = table.nodes.entry(index) {
            let w = index as f64 * BASE_WIDTH / (1u64 << MAX_LEVEL) as f64;
            slot.insert(self.direct(Complex64::new(w, 0.0), positions));
            stats.evaluations += 1;
        }
    }

    /// Certifies (or halves, or gives up on) the interval `(level, index)`.
    fn build(&self, table: &mut Table, stats: &mut CacheStats, level: u32, index: u64) {
        let positions = table.positions.clone();
        let span = 1u64 << (MAX_LEVEL - level);
        let (lo, hi) = (index * span, (index + 1) * span);
        self.node(table, stats, lo, &positions);
        self.node(table, stats, hi, &positions);
        let h = BASE_WIDTH / (1u64 << level) as f64;
        let a = index as f64 * h;
        let mut ok = true;
        for t in [0.25, 0.75] {
            let (v, d) = interpolate(&table.nodes[&lo], &table.nodes[&hi], h, t);
            let (ve, de) = self.direct(Complex64::new(a + t * h, 0.0), &positions);
            stats.evaluations += 1;
            let value_ok = 16.0 / 9.0 * max_diff(&v, &ve) <= TOLERANCE * max_diag(&ve);
            let slope_ok = max_diff(&d, &de) / 0.97 <= DERIVATIVE_TOLERANCE * max_diag(&de);
            ok &= value_ok && slope_ok;
        }
        let cell = if ok {
            stats.intervals += 1;
            Cell::Leaf
        } else if level == MAX_LEVEL {
            stats.uncertified += 1;
            Cell::Direct
        } else {
            Cell::Split
        };
        table.cells.insert((level, index), cell);
        if cell == Cell::Split {
            self.build(table, stats, level + 1, 2 * index);
            self.build(table, stats, level + 1, 2 * index + 1);
        }
    }

    /// `(A, A')` at real `w ≥ 0` from the table for `positions`, building what is missing;
    /// `None` where the table answers by direct evaluation.
    fn lookup(&self, w: f64, positions: &[f64]) -> Option<Pair> {
        let mut guard = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let state = &mut *guard;
        let which = match state.tables.iter().position(|t| t.positions == positions) {
            Some(p) => p,
            None => {
                state.tables.push(Table {
                    positions: positions.to_vec(),
                    cells: HashMap::new(),
                    nodes: HashMap::new(),
                });
                state.tables.len() - 1
            }
        };
        let table = &mut state.tables[which];
        let top = (w / BASE_WIDTH).floor() as u64;
        if !table.cells.contains_key(&(0, top)) {
            let start = Instant::now();
            self.build(table, &mut state.stats, 0, top);
            state.stats.build_time += start.elapsed();
        }
        let mut level = 0;
        loop {
            let h = BASE_WIDTH / (1u64 << level) as f64;
            let index = ((w / h).floor() as u64).max(top << level);
            let index = index.min(((top + 1) << level) - 1);
            match table.cells[&(level, index)] {
                Cell::Split => level += 1,
                Cell::Direct => {
                    state.stats.direct += 1;
                    return None;
                }
                Cell::Leaf => {
                    let span = 1u64 << (MAX_LEVEL - level);
                    let t = (w - index as f64 * h) / h;
                    let pair = interpolate(
                        &table.nodes[&(index * span)],
                        &table.nodes[&((index + 1) * span)],
                        h,
                        t,
                    );
                    state.stats.hits += 1;
                    return Some(pair);
                }
            }
        }
    }

    fn answer(&self, omega: Complex64, positions: &[f64]) -> Option<Pair> {
        let usable = omega.im == 0.0
            && omega.re >= 0.0
            && omega.re.is_finite()
            && omega.re < BASE_WIDTH * 1e6
            && positions.iter().all(|p| p.is_finite());
        if usable {
            self.lookup(omega.re, positions)
        } else {
            self.state
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .stats
                .direct += 1;
            None
        }
    }
}

impl TrackReceptance for CachedTrack {
    fn matrix_and_derivative(
        &self,
        omega: Complex64,
        positions: &[f64],
    ) -> (Mat<Complex64>, Mat<Complex64>) {
        match self.answer(omega, positions) {
            Some(pair) => pair,
            None => self.inner.matrix_and_derivative(omega, positions),
        }
    }

    fn matrix(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        match self.answer(omega, positions) {
            Some((a, _)) => a,
            None => self.inner.matrix(omega, positions),
        }
    }

    fn derivative(&self, omega: Complex64, positions: &[f64]) -> Mat<Complex64> {
        match self.answer(omega, positions) {
            Some((_, d)) => d,
            None => self.inner.derivative(omega, positions),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::ContinuousRail;
    use super::*;

    /// The table of the closed-form rail against the closed form itself at frequencies that are
    /// neither nodes nor check points (an irrational step), 0–300 Hz, for the point and the
    /// transfer receptances of four contacts: value and derivative within the tolerance, and
    /// complex frequencies answered directly (exactly the closed form).
    #[test]
    fn table_is_within_its_tolerance() {
        let rail = Arc::new(ContinuousRail {
            bending_stiffness: 6.4e6,
            mass_per_length: 60.0,
            foundation_stiffness: 60e6 / 0.65,
            foundation_damping: 30e3 / 0.65,
        });
        let cached = CachedTrack::new(rail.clone());
        let positions = [0.0, 2.5, 17.375, 19.875];
        let mut worst: (f64, f64) = (0.0, 0.0);
        let step = 2.0 * std::f64::consts::PI * 300.0 / 997.0 * std::f64::consts::SQRT_2 / 1.5;
        let mut w = 0.0;
        while w < 2.0 * std::f64::consts::PI * 300.0 {
            let om = Complex64::new(w, 0.0);
            let (a, d) = (rail.matrix(om, &positions), rail.derivative(om, &positions));
            let (ac, dc) = (
                cached.matrix(om, &positions),
                cached.derivative(om, &positions),
            );
            worst.0 = worst.0.max(max_diff(&a, &ac) / max_diag(&a));
            worst.1 = worst.1.max(max_diff(&d, &dc) / max_diag(&d));
            w += step;
        }
        assert!(
            worst.0 <= TOLERANCE && worst.1 <= DERIVATIVE_TOLERANCE,
            "{worst:?}"
        );
        let s = cached.stats();
        assert!(s.hits > 0 && s.uncertified == 0, "{s:?}");
        let om = Complex64::new(300.0, -20.0);
        // Direct evaluation: the same closed form, so no difference beyond rounding at all.
        let scale = max_diag(&rail.matrix(om, &positions));
        assert!(
            max_diff(&cached.matrix(om, &positions), &rail.matrix(om, &positions))
                <= f64::EPSILON * scale
        );
    }
}
