//! A line search for the strong Wolfe conditions (Nocedal & Wright, Alg. 3.5–3.6) with cubic interpolation.

/// Sufficient decrease `c₁` and curvature `c₂` of the strong Wolfe conditions.
const C1: f64 = 1e-4;
const C2: f64 = 0.9;
/// Most evaluations of one search.
const MAX_EVALUATIONS: usize = 30;

/// Searches `φ(α) = f(x + α d)` for a step meeting the strong Wolfe conditions, starting at `alpha0`; `phi(α)`
/// returns `(φ(α), φ'(α))`, and `f0`, `dg0 < 0` are `φ(0)`, `φ'(0)`. On success returns `φ` at the accepted step,
/// and the last call of `phi` was at that step (the caller keeps what that evaluation left, e.g. its gradient).
pub(super) fn strong_wolfe(phi: &mut dyn FnMut(f64) -> (f64, f64), f0: f64, dg0: f64, alpha0: f64) -> Option<f64> {
    let mut evals = 0;
    let (mut a_prev, mut f_prev, mut d_prev) = (0.0, f0, dg0);
    let mut a = alpha0;
    let mut first = true;
    loop {
        let (f, d) = phi(a);
        evals += 1;
        if !f.is_finite() {
            // Too far: shrink.
            a = 0.5 * (a_prev + a);
            if evals >= MAX_EVALUATIONS {
                return None;
            }
            continue;
        }
        if f > f0 + C1 * a * dg0 || (!first && f >= f_prev) {
            return zoom(phi, (a_prev, f_prev, d_prev), (a, f, d), f0, dg0, evals);
        }
        if d.abs() <= -C2 * dg0 {
            return Some(f);
        }
        if d >= 0.0 {
            return zoom(phi, (a, f, d), (a_prev, f_prev, d_prev), f0, dg0, evals);
        }
        if evals >= MAX_EVALUATIONS {
            // Armijo holds here: accept.
            return Some(f);
        }
        first = false;
        (a_prev, f_prev, d_prev) = (a, f, d);
        a *= 2.0;
    }
}

/// Narrows the bracket `(lo, hi)` (each `(α, φ, φ')`, `lo` the lower value) to a strong Wolfe step.
fn zoom(
    phi: &mut dyn FnMut(f64) -> (f64, f64),
    mut lo: (f64, f64, f64),
    mut hi: (f64, f64, f64),
    f0: f64,
    dg0: f64,
    mut evals: usize,
) -> Option<f64> {
    loop {
        if evals >= MAX_EVALUATIONS {
            // Fall back to the best Armijo point seen, if it moved at all.
            if lo.0 > 0.0 && lo.1 < f0 {
                let (f, _) = phi(lo.0);
                return Some(f);
            }
            return None;
        }
        let a = cubic_minimizer(lo, hi);
        let (f, d) = phi(a);
        evals += 1;
        if !f.is_finite() || f > f0 + C1 * a * dg0 || f >= lo.1 {
            hi = (a, f, d);
        } else {
            if d.abs() <= -C2 * dg0 {
                return Some(f);
            }
            if d * (hi.0 - lo.0) >= 0.0 {
                hi = lo;
            }
            lo = (a, f, d);
        }
        if (hi.0 - lo.0).abs() < 1e-16 * lo.0.abs().max(1e-300) {
            if lo.0 > 0.0 && lo.1 < f0 {
                let (f, _) = phi(lo.0);
                return Some(f);
            }
            return None;
        }
    }
}

/// Minimizer of the cubic through two points with slopes, safeguarded to the middle 80% of the bracket.
fn cubic_minimizer(lo: (f64, f64, f64), hi: (f64, f64, f64)) -> f64 {
    let (a0, f0, d0) = lo;
    let (a1, f1, d1) = hi;
    let (left, right) = (a0.min(a1), a0.max(a1));
    let width = right - left;
    let fallback = 0.5 * (a0 + a1);
    if !(f1.is_finite() && d1.is_finite()) || width <= 0.0 {
        return fallback;
    }
    let d1_ = d0 + d1 - 3.0 * (f0 - f1) / (a0 - a1);
    let disc = d1_ * d1_ - d0 * d1;
    if disc < 0.0 {
        return fallback;
    }
    let d2 = (a1 - a0).signum() * disc.sqrt();
    let a = a1 - (a1 - a0) * (d1 + d2 - d1_) / (d1 - d0 + 2.0 * d2);
    if !a.is_finite() {
        return fallback;
    }
    a.clamp(left + 0.1 * width, right - 0.1 * width)
}

#[cfg(test)]
mod tests {
    use super::strong_wolfe;

    /// On a convex quadratic the accepted step meets both strong Wolfe conditions, and the last evaluation is at it.
    #[test]
    fn accepted_steps_meet_the_strong_wolfe_conditions() {
        for (curvature, alpha0) in [(1.0, 1.0), (50.0, 1.0), (0.01, 0.1), (3.0, 1e-6)] {
            // φ(α) = ½ c (α − 1)²: φ'(0) = −c.
            let phi_of = |a: f64| (0.5 * curvature * (a - 1.0) * (a - 1.0), curvature * (a - 1.0));
            let (f0, dg0) = phi_of(0.0);
            let mut last = f64::NAN;
            let f = strong_wolfe(
                &mut |a| {
                    last = a;
                    phi_of(a)
                },
                f0,
                dg0,
                alpha0,
            )
            .expect("a step");
            let (f_last, d_last) = phi_of(last);
            assert_eq!(f, f_last);
            assert!(f <= f0 + super::C1 * last * dg0, "c {curvature}: sufficient decrease");
            assert!(d_last.abs() <= -super::C2 * dg0, "c {curvature}: curvature");
        }
    }

    /// Where `φ` only increases (a direction that is not one of descent, whatever `dg0` claims) no step is accepted.
    #[test]
    fn no_step_where_phi_only_increases() {
        assert_eq!(strong_wolfe(&mut |a| (a, 1.0), 0.0, -1.0, 1.0), None);
    }
}
