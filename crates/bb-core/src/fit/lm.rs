//! Bounded Levenberg-Marquardt on a residual vector with a finite-difference Jacobian.

use nalgebra::{DMatrix, DVector};

/// Options of [`levenberg_marquardt`].
#[derive(Debug, Clone, Copy)]
pub struct LmOptions {
    /// Largest number of iterations (default 50).
    pub max_iter: usize,
    /// Stop when an accepted step lowers the cost by less than this fraction, or when the
    /// linear model predicts less than this fraction for the next step (default 1e-10).
    pub ftol: f64,
    /// Stop when the scaled step is below this (default 1e-10).
    pub xtol: f64,
    /// Relative finite-difference step (default 1e-6).
    pub fd_rel: f64,
    /// Whether the result carries the Jacobian at the optimum (default true). Without it the
    /// `n` evaluations of the last finite-difference Jacobian are saved.
    pub final_jacobian: bool,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iter: 50,
            ftol: 1e-10,
            xtol: 1e-10,
            fd_rel: 1e-6,
            final_jacobian: true,
        }
    }
}

/// Result of a fit.
#[derive(Debug, Clone)]
pub struct LmResult {
    /// Parameters at the optimum.
    pub p: Vec<f64>,
    /// Residuals at the optimum.
    pub r: Vec<f64>,
    /// Sum of squared residuals.
    pub cost: f64,
    /// Jacobian of the residuals at the optimum (rows: residuals); `None` without
    /// parameters, or when [`LmOptions::final_jacobian`] is off.
    pub jacobian: Option<DMatrix<f64>>,
    /// Iterations used.
    pub iterations: usize,
    /// Whether a convergence test was met (rather than the iteration limit).
    pub converged: bool,
}

fn sumsq(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Forward-difference Jacobian, stepping inward at an upper bound.
pub fn jacobian<F: FnMut(&[f64]) -> Vec<f64>>(
    f: &mut F,
    p: &[f64],
    r0: &[f64],
    hi: &[f64],
    scale: &[f64],
    fd_rel: f64,
) -> DMatrix<f64> {
    let m = r0.len();
    let n = p.len();
    let mut j = DMatrix::zeros(m, n);
    let mut q = p.to_vec();
    for c in 0..n {
        let mut h = fd_rel * p[c].abs().max(scale[c]);
        if p[c] + h > hi[c] {
            h = -h;
        }
        q[c] = p[c] + h;
        let r1 = f(&q);
        q[c] = p[c];
        for i in 0..m.min(r1.len()) {
            j[(i, c)] = (r1[i] - r0[i]) / h;
        }
    }
    j
}

/// Minimise `|f(p)|^2` over the box `[lo, hi]`, starting at `p0`. `scale` gives each
/// parameter's typical magnitude (finite-difference steps and step scaling).
pub fn levenberg_marquardt<F: FnMut(&[f64]) -> Vec<f64>>(
    mut f: F,
    p0: &[f64],
    lo: &[f64],
    hi: &[f64],
    scale: &[f64],
    opts: LmOptions,
) -> LmResult {
    levenberg_marquardt_points(|q, _| f(q), p0, lo, hi, scale, opts)
}

/// What is already known at the start point of [`levenberg_marquardt_from`]: the residuals
/// there and, optionally, the Jacobian there as [`jacobian`] computes it with the run's
/// `fd_rel`.
#[derive(Debug, Clone)]
pub struct Known {
    /// Residuals at the start point.
    pub r: Vec<f64>,
    /// Forward-difference Jacobian at the start point.
    pub jac: Option<DMatrix<f64>>,
}

/// [`levenberg_marquardt`] from a start point at which the residuals (and the Jacobian)
/// are already known (ignored unless `p0` lies within the bounds), with residuals that may
/// be given up: `f(p, bound)` returns `None` only when the sum of the squares of `p`'s
/// residuals is at least `bound` (for trial steps, `bound` is the current cost: such a
/// step is rejected whatever its residuals; elsewhere it is infinite). The run is the same
/// to the bit as [`levenberg_marquardt`]'s from `p0`, with `1 + n` fewer evaluations when
/// the Jacobian is known and with the rejected trials' evaluations cut short.
pub fn levenberg_marquardt_from<F: FnMut(&[f64], f64) -> Option<Vec<f64>>>(
    mut f: F,
    p0: &[f64],
    known: Option<Known>,
    lo: &[f64],
    hi: &[f64],
    scale: &[f64],
    opts: LmOptions,
) -> LmResult {
    lm_core(
        |q, role, bound| match role {
            Point::Trial { .. } => f(q, bound),
            _ => Some(f(q, f64::INFINITY).expect("an evaluation without a bound")),
        },
        p0,
        known,
        lo,
        hi,
        scale,
        opts,
    )
}

/// What a point [`levenberg_marquardt_points`] evaluates is for.
#[derive(Debug, Clone, Copy)]
pub enum Point<'a> {
    /// The start.
    Start,
    /// A trial step from the current point `from`.
    Trial {
        /// The current point.
        from: &'a [f64],
    },
    /// A finite-difference point of the Jacobian at `base` (a point evaluated before as the
    /// start or a trial).
    Difference {
        /// Where the Jacobian is taken.
        base: &'a [f64],
    },
}

/// [`levenberg_marquardt`] with each evaluation told what its point is for: a residual
/// function with state (warm starts of inner solves) can then evaluate a Jacobian's points
/// as it evaluated their base, so that the differences are consistent.
pub fn levenberg_marquardt_points<F: FnMut(&[f64], Point) -> Vec<f64>>(
    f: F,
    p0: &[f64],
    lo: &[f64],
    hi: &[f64],
    scale: &[f64],
    opts: LmOptions,
) -> LmResult {
    let mut f = f;
    lm_core(|q, role, _| Some(f(q, role)), p0, None, lo, hi, scale, opts)
}

/// The solver: `f(p, role, bound)` gives `p`'s residuals, or `None` for a trial step whose
/// cost is at least `bound` (see [`levenberg_marquardt_from`]).
#[allow(clippy::too_many_arguments)]
fn lm_core<F: FnMut(&[f64], Point, f64) -> Option<Vec<f64>>>(
    mut f: F,
    p0: &[f64],
    known: Option<Known>,
    lo: &[f64],
    hi: &[f64],
    scale: &[f64],
    opts: LmOptions,
) -> LmResult {
    let n = p0.len();
    let clamp = |p: &mut [f64]| {
        for i in 0..n {
            p[i] = p[i].clamp(lo[i], hi[i]);
        }
    };
    let mut p = p0.to_vec();
    clamp(&mut p);
    let known = known.filter(|k| p == p0 && k.jac.as_ref().is_none_or(|j| j.ncols() == n));
    // The Jacobian at `p`, computed when an iteration needs it (or at the end, if asked).
    // Only trial steps are given a finite bound: every other point's residuals are used.
    const ALL: &str = "residuals evaluated without a bound";
    let (mut r, mut jac) = match known {
        Some(k) => (k.r, k.jac),
        None => (f(&p, Point::Start, f64::INFINITY).expect(ALL), None),
    };
    let mut cost = sumsq(&r);
    if n == 0 {
        return LmResult {
            p,
            r,
            cost,
            jacobian: None,
            iterations: 0,
            converged: true,
        };
    }
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut iterations = 0;
    'outer: for it in 0..opts.max_iter {
        iterations = it + 1;
        let j = jac.get_or_insert_with(|| {
            let mut fd =
                |x: &[f64]| f(x, Point::Difference { base: &p }, f64::INFINITY).expect(ALL);
            jacobian(&mut fd, &p, &r, hi, scale, opts.fd_rel)
        });
        let jtj = j.transpose() * &*j;
        let g = j.transpose() * DVector::from_column_slice(&r);
        // Marquardt scaling by the diagonal, floored so a flat direction stays damped.
        let dmax = (0..n).map(|i| jtj[(i, i)]).fold(0.0, f64::max);
        let mut accepted = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for i in 0..n {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12 * dmax).max(1e-300);
            }
            let Some(step) = a.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let mut q: Vec<f64> = (0..n).map(|i| p[i] + step[i]).collect();
            clamp(&mut q);
            // The decrease the linear model predicts for the (clamped) step,
            // -(2 g.s + s' J'J s): below `ftol` of the cost, even an accepted step would
            // stop the solver as converged, so the point reached is taken without trying it
            // (MINPACK's test on the predicted reduction). On a cost with kinks the step
            // shrinks by ten at each rejection, and trials that could gain nothing
            // measurable were most of a search's rejected steps.
            let s = DVector::from_iterator(n, (0..n).map(|i| q[i] - p[i]));
            let predicted = -(2.0 * g.dot(&s) + s.dot(&(&jtj * &s)));
            if !(predicted > opts.ftol * cost) {
                converged = true;
                break 'outer;
            }
            // Given up: its cost is at least the current one, and it is rejected.
            let Some(rq) = f(&q, Point::Trial { from: &p }, cost) else {
                lambda *= 10.0;
                continue;
            };
            let cq = sumsq(&rq);
            if cq.is_finite() && cq < cost {
                let rel_drop = (cost - cq) / cost.max(1e-300);
                let small_step =
                    (0..n).all(|i| (q[i] - p[i]).abs() <= opts.xtol * p[i].abs().max(scale[i]));
                p = q;
                r = rq;
                cost = cq;
                lambda = (lambda * 0.3).max(1e-12);
                accepted = true;
                jac = None;
                if rel_drop < opts.ftol || small_step {
                    converged = true;
                    break 'outer;
                }
                break;
            }
            lambda *= 10.0;
        }
        if !accepted {
            // No descent from here: a (possibly constrained) minimum.
            converged = true;
            break;
        }
    }
    if opts.final_jacobian && jac.is_none() {
        let mut fd = |x: &[f64]| f(x, Point::Difference { base: &p }, f64::INFINITY).expect(ALL);
        jac = Some(jacobian(&mut fd, &p, &r, hi, scale, opts.fd_rel));
    }
    LmResult {
        p,
        r,
        cost,
        jacobian: jac,
        iterations,
        converged,
    }
}

/// Brent's minimisation on `[a, b]` (argmin's `BrentOpt`: golden section with parabolic
/// steps), to an absolute tolerance `t` on the minimiser and at most `max_evals` evaluations
/// of `f`; returns the best point evaluated and its value (NaN and infinity if none).
pub fn brent<F: FnMut(f64) -> f64>(f: F, a: f64, b: f64, t: f64, max_evals: u64) -> (f64, f64) {
    use argmin::core::{CostFunction, Error, Executor, State};
    use argmin::solver::brent::BrentOpt;
    struct Cost<F>(std::cell::RefCell<F>);
    impl<F: FnMut(f64) -> f64> CostFunction for Cost<F> {
        type Param = f64;
        type Output = f64;
        fn cost(&self, x: &f64) -> Result<f64, Error> {
            Ok((self.0.borrow_mut())(*x))
        }
    }
    let solver = BrentOpt::new(a, b).set_tolerance(0.0, t);
    // The cost never fails (a failed evaluation is infinite), so neither does the run;
    // should argmin report an error all the same, no point is returned (NaN).
    match Executor::new(Cost(std::cell::RefCell::new(f)), solver)
        .configure(|s| s.max_iters(max_evals.saturating_sub(1)))
        .timer(false)
        .run()
    {
        Ok(res) => {
            let st = res.state();
            (
                st.get_best_param().copied().unwrap_or(f64::NAN),
                st.get_best_cost(),
            )
        }
        Err(_) => (f64::NAN, f64::INFINITY),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn test_lm_rosenbrock_residuals() {
        let f = |p: &[f64]| vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]];
        let r = levenberg_marquardt(
            f,
            &[-1.2, 1.0],
            &[-5.0, -5.0],
            &[5.0, 5.0],
            &[1.0, 1.0],
            LmOptions::default(),
        );
        assert!(
            (r.p[0] - 1.0).abs() < 1e-6 && (r.p[1] - 1.0).abs() < 1e-6,
            "{:?}",
            r.p
        );
        assert!(r.converged);
    }

    #[test]
    fn test_a_step_predicted_to_gain_below_ftol_is_not_tried() {
        // At the minimum (a residual the parameter cannot change beside one it zeroes) the
        // step is zero and so is the decrease predicted: converged without a trial step
        // (before the test, twelve trials at the same point, each rejected).
        let mut trials = 0;
        let r = levenberg_marquardt_points(
            |p, role| {
                if matches!(role, Point::Trial { .. }) {
                    trials += 1;
                }
                vec![p[0] - 1.0, 2.0]
            },
            &[1.0],
            &[-5.0],
            &[5.0],
            &[1.0],
            LmOptions::default(),
        );
        assert_eq!(trials, 0);
        assert!(r.converged);
        assert_eq!(r.p, vec![1.0]);
        assert_eq!(r.cost, 4.0);
        // Away from it the minimum is reached to `ftol` of the cost (the last step, once
        // predicted to gain less than that, is not taken).
        let r = levenberg_marquardt_points(
            |p, _| vec![p[0] - 1.0, 2.0],
            &[3.0],
            &[-5.0],
            &[5.0],
            &[1.0],
            LmOptions::default(),
        );
        assert!(r.converged);
        assert!(r.cost - 4.0 <= 1e-10 * 4.0, "{} at {:?}", r.cost, r.p);
        assert!((r.p[0] - 1.0).abs() < 1e-5, "{:?}", r.p);
    }

    #[test]
    fn test_lm_respects_bounds() {
        let f = |p: &[f64]| vec![p[0] - 3.0];
        let r = levenberg_marquardt(f, &[0.0], &[-1.0], &[2.0], &[1.0], LmOptions::default());
        assert!((r.p[0] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn test_difference_points_are_taken_at_an_evaluated_base_and_the_final_jacobian_is_optional() {
        // Rosenbrock, recording every evaluation with its role.
        let run = |final_jacobian: bool| {
            let mut log: Vec<(Vec<f64>, &'static str, Option<Vec<f64>>)> = Vec::new();
            let r = levenberg_marquardt_points(
                |p, role| {
                    let (what, at) = match role {
                        Point::Start => ("start", None),
                        Point::Trial { from } => ("trial", Some(from.to_vec())),
                        Point::Difference { base } => ("difference", Some(base.to_vec())),
                    };
                    log.push((p.to_vec(), what, at));
                    vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]]
                },
                &[-1.2, 1.0],
                &[-5.0, -5.0],
                &[5.0, 5.0],
                &[1.0, 1.0],
                LmOptions {
                    final_jacobian,
                    ..LmOptions::default()
                },
            );
            (r, log)
        };
        let (with, log) = run(true);
        assert_eq!(log[0].1, "start");
        for (k, (p, what, at)) in log.iter().enumerate() {
            let at = at.as_ref();
            match *what {
                // A trial steps from the start or an earlier trial; a difference point is a
                // step of one coordinate from such a point.
                "trial" | "difference" => {
                    let base = at.expect("a base");
                    assert!(
                        log[..k]
                            .iter()
                            .any(|(q, w, _)| q == base && (*w == "start" || *w == "trial")),
                        "{what} {p:?} from {base:?}, not evaluated before"
                    );
                    if *what == "difference" {
                        let moved = p.iter().zip(base).filter(|(a, b)| a != b).count();
                        assert_eq!(moved, 1, "{p:?} against {base:?}");
                    }
                }
                _ => assert_eq!(k, 0),
            }
        }
        let (without, log_without) = run(false);
        assert_eq!(with.p, without.p);
        assert!(with.jacobian.is_some() && without.jacobian.is_none());
        // The last Jacobian's two difference points are not evaluated.
        assert_eq!(log_without.len() + 2, log.len());
    }

    #[test]
    fn test_a_start_with_known_residuals_and_jacobian_is_the_same_run_with_fewer_evaluations() {
        let rosen = |p: &[f64]| vec![10.0 * (p[1] - p[0] * p[0]), 1.0 - p[0]];
        let (lo, hi, scale) = ([-5.0, -5.0], [5.0, 5.0], [1.0, 1.0]);
        let opts = LmOptions::default();
        let p0 = [-1.2, 1.0];
        let run = |known: Option<Known>, p0: &[f64]| {
            let mut n = 0;
            let res = levenberg_marquardt_from(
                |p, _| {
                    n += 1;
                    Some(rosen(p))
                },
                p0,
                known,
                &lo,
                &hi,
                &scale,
                opts,
            );
            (res, n)
        };
        let (plain, n_plain) = run(None, &p0);
        let r0 = rosen(&p0);
        let mut f = rosen;
        let j0 = jacobian(&mut f, &p0, &r0, &hi, &scale, opts.fd_rel);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // Residuals known: one evaluation fewer; the Jacobian too: 1 + n fewer.
        for (jac, saved) in [(None, 1), (Some(j0.clone()), 3)] {
            let (res, n) = run(Some(Known { r: r0.clone(), jac }), &p0);
            assert_eq!(bits(&res.p), bits(&plain.p));
            assert_eq!(res.cost.to_bits(), plain.cost.to_bits());
            assert_eq!(res.iterations, plain.iterations);
            assert_eq!(n + saved, n_plain);
        }
        // A start outside the bounds is clamped: what was known there does not hold, and is
        // not used (a wrong residual vector would otherwise steer the run).
        let outside = [-6.0, 1.0];
        let (want, n_want) = run(None, &outside);
        let wrong = Known {
            r: vec![0.0, 0.0],
            jac: Some(j0),
        };
        let (got, n_got) = run(Some(wrong), &outside);
        assert_eq!(bits(&got.p), bits(&want.p));
        assert_eq!(n_got, n_want);
        // The same run as the plain entry point.
        let direct = levenberg_marquardt(rosen, &p0, &lo, &hi, &scale, opts);
        assert_eq!(bits(&direct.p), bits(&plain.p));
        // Trials given up at their bound (every rejected one): the same run again; only
        // trial steps get a finite bound, and the rejected ones are told apart.
        let (mut given_up, mut bounded) = (0, 0);
        let cut = levenberg_marquardt_from(
            |p, bound| {
                let r = rosen(p);
                if bound.is_finite() {
                    bounded += 1;
                }
                if sumsq(&r) >= bound {
                    given_up += 1;
                    return None;
                }
                Some(r)
            },
            &p0,
            None,
            &lo,
            &hi,
            &scale,
            opts,
        );
        assert_eq!(bits(&cut.p), bits(&plain.p));
        assert_eq!(cut.cost.to_bits(), plain.cost.to_bits());
        assert!(
            given_up > 0 && bounded > given_up,
            "{given_up} of {bounded}"
        );
    }

    #[test]
    fn test_brent_smooth_and_non_smooth() {
        // A smooth minimum: the parabolic steps reach the tolerance in fewer evaluations
        // than a golden section needs (14 for a bracket of 0.3 %).
        let mut n = 0;
        let (x, fx) = brent(
            |x| {
                n += 1;
                (x - 0.3).powi(2) + 1.0
            },
            0.0,
            1.0,
            8e-4,
            14,
        );
        assert!(
            (x - 0.3).abs() < 3e-3 && (fx - 1.0).abs() < 1e-5,
            "{x} {fx}"
        );
        assert!(n < 10, "{n} evaluations");
        // A kink (the golden steps take over), and the cap on evaluations.
        let (x, _) = brent(|x| (x - 0.3).abs(), 0.0, 1.0, 1e-9, 60);
        assert!((x - 0.3).abs() < 1e-6, "{x}");
        let mut n = 0;
        let (x, _) = brent(
            |x| {
                n += 1;
                (x - 0.3).abs()
            },
            0.0,
            1.0,
            1e-12,
            14,
        );
        assert!(n <= 14, "{n} evaluations");
        assert!((x - 0.3).abs() < 0.02, "{x}");
        // A minimum at the end of the bracket.
        let (x, _) = brent(|x| x, 0.0, 1.0, 1e-4, 40);
        assert!(x < 1e-3, "{x}");
    }
}
