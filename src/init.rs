//! Initialization (Algorithm 1, first two lines): minimize E_f over free band-4 vectors, then project every node to
//! the nearest cross-frame.
//!
//! Minimizing `s·Σ_k f(k)ᵀ L f(k) + c·Σ_b area_b (a_b·f_b − √7)²` (`s = 1/V^⅓`, `c = w_init/A`) over `f ∈ R^{9 n_f}`
//! gives the sparse symmetric positive (semi-)definite system
//! `(s L ⊗ I₉ + Σ_b c·area_b a_b a_bᵀ) f = Σ_b c·area_b √7 a_b`, solved by conjugate gradients preconditioned by symmetric block Gauss–Seidel (the
//! 9×9 diagonal blocks `s L_ii I + c·area a aᵀ` inverted by Sherman–Morrison). The solve is
//! stepped one CG iteration at a time ([`LinearInit::iterate`]) so that a caller can bound the time of each call.
//! The paper notes that `w_init ≈ 1e−2` gives fewer interior singularities and `≈ 1e2` more.

use crate::energy::EnergyModel;
use crate::sh::{self, Sh9};

/// State of the preconditioned CG solve.
#[derive(Debug, Clone)]
pub struct LinearInit {
    x: Vec<Sh9>,
    r: Vec<Sh9>,
    z: Vec<Sh9>,
    p: Vec<Sh9>,
    q: Vec<Sh9>,
    rz: f64,
    rhs_norm: f64,
    residual_norm: f64,
    /// `c = w_init / area(∂Ω)` (the solve's own alignment scale; the model's `align_scale` is not used).
    align_scale: f64,
    /// `s L_ii` per node.
    diag: Vec<f64>,
    iterations: usize,
    tolerance: f64,
    max_iterations: usize,
}

impl LinearInit {
    /// Sets up the system on `model`'s geometry with the initialization weight `w_init`, and the start `x = 0`.
    pub fn new(model: &EnergyModel, w_init: f64, tolerance: f64, max_iterations: usize) -> LinearInit {
        let align_scale = model.align_scale / model.alignment_weight * w_init;
        let n = model.stiffness.rows();
        let mut b = vec![[0.0; 9]; n];
        for (k, &face) in model.boundary_faces.iter().enumerate() {
            let c = align_scale * model.boundary_areas[k] * sh::ALIGNED_COEFFICIENT;
            for m in 0..9 {
                b[face as usize][m] += c * model.boundary_rows[k][m];
            }
        }
        let rhs_norm = norm_all(&b);
        let diag: Vec<f64> = (0..n)
            .map(|i| {
                let d = model.smooth_scale * model.stiffness.diagonal(i);
                if d > 0.0 {
                    d
                } else {
                    1.0
                }
            })
            .collect();
        let mut z = vec![[0.0; 9]; n];
        precondition(model, align_scale, &diag, &b, &mut z);
        let rz = dot_all(&b, &z);
        LinearInit {
            x: vec![[0.0; 9]; n],
            p: z.clone(),
            r: b,
            z,
            q: vec![[0.0; 9]; n],
            rz,
            rhs_norm,
            residual_norm: rhs_norm,
            iterations: 0,
            tolerance,
            max_iterations,
            align_scale,
            diag,
        }
    }

    /// Whether the relative residual is below the tolerance, or the iteration cap is reached.
    pub fn is_done(&self) -> bool {
        self.rhs_norm == 0.0
            || self.residual_norm <= self.tolerance * self.rhs_norm
            || self.iterations >= self.max_iterations
            || !self.rz.is_finite()
            || self.rz <= 0.0
    }

    /// `‖r‖ / ‖b‖`.
    pub fn relative_residual(&self) -> f64 {
        if self.rhs_norm > 0.0 {
            self.residual_norm / self.rhs_norm
        } else {
            0.0
        }
    }

    /// CG iterations done.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// One PCG iteration.
    pub fn iterate(&mut self, model: &EnergyModel) {
        if self.is_done() {
            return;
        }
        apply_system(model, self.align_scale, &self.p, &mut self.q);
        let pq = dot_all(&self.p, &self.q);
        if !(pq > 0.0) {
            // Direction in the null space: the consistent system is solved as far as it can be.
            self.iterations = self.max_iterations;
            return;
        }
        let alpha = self.rz / pq;
        for i in 0..self.x.len() {
            for m in 0..9 {
                self.x[i][m] += alpha * self.p[i][m];
                self.r[i][m] -= alpha * self.q[i][m];
            }
        }
        precondition(model, self.align_scale, &self.diag, &self.r, &mut self.z);
        let rz_new = dot_all(&self.r, &self.z);
        let beta = rz_new / self.rz;
        self.rz = rz_new;
        for i in 0..self.p.len() {
            for m in 0..9 {
                self.p[i][m] = self.z[i][m] + beta * self.p[i][m];
            }
        }
        self.residual_norm = norm_all(&self.r);
        self.iterations += 1;
    }

    /// The current solution (one free nine-vector per face node).
    pub fn solution(&self) -> &[Sh9] {
        &self.x
    }

    /// Takes the solution, dropping the solver's work vectors.
    pub fn into_solution(self) -> Vec<Sh9> {
        self.x
    }
}

fn apply_system(model: &EnergyModel, align_scale: f64, x: &[Sh9], out: &mut [Sh9]) {
    let s = model.smooth_scale;
    for (i, o) in out.iter_mut().enumerate() {
        let lx = model.stiffness.apply_row(i, x);
        *o = std::array::from_fn(|m| s * lx[m]);
    }
    for (k, &face) in model.boundary_faces.iter().enumerate() {
        let f = face as usize;
        let row = &model.boundary_rows[k];
        let c = align_scale * model.boundary_areas[k] * sh::dot(row, &x[f]);
        for m in 0..9 {
            out[f][m] += c * row[m];
        }
    }
}

/// `D_i⁻¹ t` for the 9×9 diagonal block `D_i = d_i I + c a aᵀ` (Sherman–Morrison; `c = 0` off the boundary).
#[inline]
fn solve_block(model: &EnergyModel, align_scale: f64, diag: &[f64], i: usize, t: &Sh9) -> Sh9 {
    let d = diag[i];
    let mut z: Sh9 = std::array::from_fn(|m| t[m] / d);
    let slot = model.boundary_slot[i];
    if slot != u32::MAX {
        // (dI + c a aᵀ)⁻¹ t = (t − c a (a·t)/(d + c|a|²)) / d
        let b = slot as usize;
        let a = &model.boundary_rows[b];
        let c = align_scale * model.boundary_areas[b];
        let k = c * sh::dot(a, t) / (d * (d + c * sh::dot(a, a)));
        for m in 0..9 {
            z[m] -= k * a[m];
        }
    }
    z
}

/// Symmetric block Gauss–Seidel, `M = (D + L_<) D⁻¹ (D + L_>)` with the 9×9 diagonal blocks `D_i` and the
/// off-diagonal blocks `s L_ij I`: one forward and one backward sweep, each about the cost of a product with the
/// matrix, for several times fewer CG iterations than block Jacobi.
fn precondition(model: &EnergyModel, align_scale: f64, diag: &[f64], r: &[Sh9], z: &mut [Sh9]) {
    let l = &model.stiffness;
    let s = model.smooth_scale;
    for i in 0..r.len() {
        let mut t = r[i];
        for k in l.row_offsets[i] as usize..l.row_offsets[i + 1] as usize {
            let j = l.cols[k] as usize;
            if j < i {
                let w = s * l.vals[k];
                for m in 0..9 {
                    t[m] -= w * z[j][m];
                }
            }
        }
        z[i] = solve_block(model, align_scale, diag, i, &t);
    }
    for i in (0..r.len()).rev() {
        let mut t = [0.0; 9];
        let mut any = false;
        for k in l.row_offsets[i] as usize..l.row_offsets[i + 1] as usize {
            let j = l.cols[k] as usize;
            if j > i {
                let w = s * l.vals[k];
                any = true;
                for m in 0..9 {
                    t[m] += w * z[j][m];
                }
            }
        }
        if any {
            let u = solve_block(model, align_scale, diag, i, &t);
            for m in 0..9 {
                z[i][m] -= u[m];
            }
        }
    }
}

fn dot_all(a: &[Sh9], b: &[Sh9]) -> f64 {
    a.iter().zip(b).map(|(x, y)| sh::dot(x, y)).sum()
}

fn norm_all(a: &[Sh9]) -> f64 {
    dot_all(a, a).sqrt()
}
