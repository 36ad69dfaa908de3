//! The one bracketing root finder of the continuation: regula falsi with the Illinois
//! modification, for a scalar test function `g(s)` along a stretch of branch (the tangent's
//! parameter part at a fold, a determinant at a branch point).

/// One end of a bracket: the abscissa `s`, the value `g(s)` and whatever the evaluation
/// produced there (a corrected point).
#[derive(Debug, Clone)]
pub struct Bracketed<T> {
    /// The abscissa `s` along the stretch of branch.
    pub s: f64,
    /// The test function's value `g(s)`.
    pub g: f64,
    /// What the evaluation produced at `s` (a corrected point).
    pub state: T,
}

/// Finds the root of `g` between `a` and `b` (`g` of opposite signs) by the Illinois variant
/// of regula falsi: the trial abscissa is `s = (s₀g₁ − s₁g₀)/(g₁ − g₀)`, and when the same end
/// is kept twice its value is halved, which restores superlinear convergence.
///
/// `eval(s, a, b)` returns `g(s)` and the state there (or `None`, which ends the search with
/// `None`), given the current bracket `a`, `b`. `done(g, a, b)` is asked after each trial, on
/// the bracket the trial was made from. Returns the last trial's state after `done` or after
/// `max_iterations` trials.
pub fn illinois<T: Clone>(
    a: Bracketed<T>,
    b: Bracketed<T>,
    max_iterations: usize,
    mut eval: impl FnMut(f64, &Bracketed<T>, &Bracketed<T>) -> Option<(f64, T)>,
    done: impl Fn(f64, &Bracketed<T>, &Bracketed<T>) -> bool,
) -> Option<T> {
    let (mut lo, mut hi) = (a, b);
    let mut best: Option<T> = None;
    let mut side = 0i32;
    for _ in 0..max_iterations {
        let s = (lo.s * hi.g - hi.s * lo.g) / (hi.g - lo.g);
        let (g, state) = eval(s, &lo, &hi)?;
        let finished = done(g, &lo, &hi);
        if g * lo.g > 0.0 {
            lo = Bracketed {
                s,
                g,
                state: state.clone(),
            };
            if side == -1 {
                hi.g *= 0.5;
            }
            side = -1;
        } else {
            hi = Bracketed {
                s,
                g,
                state: state.clone(),
            };
            if side == 1 {
                lo.g *= 0.5;
            }
            side = 1;
        }
        best = Some(state);
        if finished {
            break;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_cube_root_of_two() {
        // g(s) = s³ − 2 on [0, 2]: the root is 2^(1/3) (closed form).
        let end = |s: f64| Bracketed {
            s,
            g: s * s * s - 2.0,
            state: s,
        };
        let root = illinois(
            end(0.0),
            end(2.0),
            100,
            |s, _, _| Some((s * s * s - 2.0, s)),
            |g, _, _| g.abs() < 1e-14,
        )
        .unwrap();
        assert!((root - 2f64.cbrt()).abs() < 1e-14, "{root}");
    }
}
