//! Preconditioned conjugate gradients on block vectors (`[n][N]`: `N` right-hand sides that share one operator, or
//! one vector of `N`-blocks), stepped one iteration at a time so that a caller can bound the time of each call.
//!
//! The operator and the preconditioner are closures passed to every call, so one implementation serves every
//! system (the initialization's face-node, vertex and boundary-constrained forms in [`crate::field::init`]). Both
//! must be symmetric; the operator positive definite on the Krylov space (a direction with `pᵀAp ≤ 0` ends the
//! solve: the consistent part is solved as far as it can be). Reductions run in fixed chunks
//! ([`crate::parallel::sum_range`]), so the iterates have the same bits on any thread count.

/// `(x, out) ↦ out = M x` for a symmetric `M`.
pub trait BlockOperator<const N: usize> {
    fn apply(&mut self, x: &[[f64; N]], out: &mut [[f64; N]]);
}

impl<const N: usize, F: FnMut(&[[f64; N]], &mut [[f64; N]])> BlockOperator<N> for F {
    fn apply(&mut self, x: &[[f64; N]], out: &mut [[f64; N]]) {
        self(x, out)
    }
}

/// The state of a PCG solve of `A x = b` from `x = 0`.
#[derive(Debug, Clone)]
pub struct ConjugateGradients<const N: usize> {
    x: Vec<[f64; N]>,
    r: Vec<[f64; N]>,
    z: Vec<[f64; N]>,
    p: Vec<[f64; N]>,
    q: Vec<[f64; N]>,
    rz: f64,
    rhs_norm: f64,
    residual_norm: f64,
    iterations: usize,
    tolerance: f64,
    max_iterations: usize,
}

impl<const N: usize> ConjugateGradients<N> {
    /// The start `x = 0` for the right-hand side `b`; stops at `‖r‖ ≤ tolerance·‖b‖` or after `max_iterations`.
    pub fn new(
        b: Vec<[f64; N]>,
        precondition: &mut impl BlockOperator<N>,
        tolerance: f64,
        max_iterations: usize,
    ) -> ConjugateGradients<N> {
        let n = b.len();
        let mut z = vec![[0.0; N]; n];
        precondition.apply(&b, &mut z);
        let rhs_norm = norm(&b);
        let rz = dot(&b, &z);
        ConjugateGradients {
            x: vec![[0.0; N]; n],
            p: z.clone(),
            r: b,
            z,
            q: vec![[0.0; N]; n],
            rz,
            rhs_norm,
            residual_norm: rhs_norm,
            iterations: 0,
            tolerance,
            max_iterations,
        }
    }

    /// Whether the relative residual is below the tolerance, the iteration cap is reached, or the solve broke down
    /// (`rᵀz` not positive and finite).
    pub fn is_done(&self) -> bool {
        self.rhs_norm == 0.0
            || self.residual_norm <= self.tolerance * self.rhs_norm
            || self.iterations >= self.max_iterations
            || !self.rz.is_finite()
            || self.rz <= 0.0
    }

    /// `‖r‖ / ‖b‖` (0 for `b = 0`).
    pub fn relative_residual(&self) -> f64 {
        if self.rhs_norm > 0.0 {
            self.residual_norm / self.rhs_norm
        } else {
            0.0
        }
    }

    /// Iterations done.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The current iterate.
    pub fn solution(&self) -> &[[f64; N]] {
        &self.x
    }

    /// The current iterate, dropping the work vectors.
    pub fn into_solution(self) -> Vec<[f64; N]> {
        self.x
    }

    /// One iteration (nothing once [`ConjugateGradients::is_done`]).
    pub fn iterate(&mut self, operator: &mut impl BlockOperator<N>, precondition: &mut impl BlockOperator<N>) {
        if self.is_done() {
            return;
        }
        operator.apply(&self.p, &mut self.q);
        let pq = dot(&self.p, &self.q);
        if !(pq > 0.0) {
            // A direction in the null space: the consistent system is solved as far as it can be.
            self.iterations = self.max_iterations;
            return;
        }
        let alpha = self.rz / pq;
        axpy(&mut self.x, alpha, &self.p);
        axpy(&mut self.r, -alpha, &self.q);
        precondition.apply(&self.r, &mut self.z);
        let rz_new = dot(&self.r, &self.z);
        let beta = rz_new / self.rz;
        self.rz = rz_new;
        let z = &self.z;
        crate::parallel::for_each_chunk(&mut self.p, 1, |first, part| {
            for (k, p) in part.iter_mut().enumerate() {
                let zi = &z[first + k];
                for m in 0..N {
                    p[m] = zi[m] + beta * p[m];
                }
            }
        });
        self.residual_norm = norm(&self.r);
        self.iterations += 1;
    }
}

/// `Σ_i a_i·b_i`, the blocks summed in order and the rows in fixed chunks.
pub fn dot<const N: usize>(a: &[[f64; N]], b: &[[f64; N]]) -> f64 {
    crate::parallel::sum_range(a.len(), |i| {
        let mut s = 0.0;
        for m in 0..N {
            s += a[i][m] * b[i][m];
        }
        s
    })
}

/// `‖a‖₂`.
pub fn norm<const N: usize>(a: &[[f64; N]]) -> f64 {
    dot(a, a).sqrt()
}

/// `y ← y + α x`.
pub(crate) fn axpy<const N: usize>(y: &mut [[f64; N]], alpha: f64, x: &[[f64; N]]) {
    crate::parallel::for_each_chunk(y, 1, |first, part| {
        for (k, v) in part.iter_mut().enumerate() {
            let xi = &x[first + k];
            for m in 0..N {
                v[m] += alpha * xi[m];
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1D Laplacian with a positive shift, `N = 2` columns: CG reaches the exact solution.
    #[test]
    fn solves_a_shifted_laplacian_to_tolerance() {
        let n = 50;
        let apply = |x: &[[f64; 2]], out: &mut [[f64; 2]]| {
            for i in 0..n {
                for m in 0..2 {
                    let left = if i > 0 { x[i - 1][m] } else { 0.0 };
                    let right = if i + 1 < n { x[i + 1][m] } else { 0.0 };
                    out[i][m] = 2.1 * x[i][m] - left - right;
                }
            }
        };
        let b: Vec<[f64; 2]> = (0..n).map(|i| [1.0, (i as f64 * 0.3).fract() - 0.5]).collect();
        let mut jacobi = |r: &[[f64; 2]], z: &mut [[f64; 2]]| {
            for (zi, ri) in z.iter_mut().zip(r) {
                *zi = [ri[0] / 2.1, ri[1] / 2.1];
            }
        };
        let mut op = apply;
        let mut cg = ConjugateGradients::new(b.clone(), &mut jacobi, 1e-12, 500);
        while !cg.is_done() {
            cg.iterate(&mut op, &mut jacobi);
        }
        assert!(cg.iterations() <= n + 1, "{} iterations", cg.iterations());
        let mut ax = vec![[0.0; 2]; n];
        op(cg.solution(), &mut ax);
        let err: f64 = ax.iter().zip(&b).map(|(a, b)| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sum();
        assert!(err.sqrt() <= 1e-10 * norm(&b), "residual {}", err.sqrt());
        assert!(cg.relative_residual() <= 1e-12);
    }

    #[test]
    fn zero_rhs_is_done_at_once_and_a_null_direction_stops() {
        let mut identity = |r: &[[f64; 1]], z: &mut [[f64; 1]]| z.copy_from_slice(r);
        let cg = ConjugateGradients::new(vec![[0.0]; 4], &mut identity, 1e-8, 10);
        assert!(cg.is_done());
        assert_eq!(cg.relative_residual(), 0.0);
        let mut zero = |_: &[[f64; 1]], out: &mut [[f64; 1]]| out.fill([0.0]);
        let mut cg = ConjugateGradients::new(vec![[1.0]; 4], &mut identity, 1e-8, 10);
        cg.iterate(&mut zero, &mut identity);
        assert!(cg.is_done());
        assert_eq!(cg.solution(), &[[0.0]; 4]);
    }
}
