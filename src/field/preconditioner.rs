//! The L-BFGS start matrix `H₀` of the rotation-increment optimizer: a Sobolev (Laplacian) preconditioner — a
//! deviation from the paper, whose L-BFGS starts from `γI` over ZYZ angles.
//!
//! For rotation increments `ω_i` about the world axes (`f̂_i ← R̂(exp ω_i) f̂_i`, see [`crate::field::optimize`]), the
//! Gauss–Newton part of the Hessian of `E_s = Σ_k f̂(k)ᵀ L f̂(k)` (eq. 12) is `2 Jᵀ (L ⊗ I₉) J` with the per-node
//! Jacobians `J_i = [G_x f̂_i, G_y f̂_i, G_z f̂_i]` (9×3). For a cross-frame the three columns are orthogonal with
//! equal norms (`JᵢᵀJᵢ = 80 I` for `|ĥ|² = 12`: a symmetric 3×3 tensor invariant under the cube group is
//! isotropic), and neighbouring frames are nearly equal where the field is smooth, so `Jᵢᵀ J_j ≈ 80 I` and the
//! Hessian is close to `160 (L ⊗ I₃)`: the face-node Crouzeix–Raviart Laplacian on each of the three components.
//! Its condition number grows like `h⁻²`, which is why L-BFGS with `H₀ = γI` needs hundreds of iterations on
//! fine meshes.
//!
//! Here `H₀ = γ B` with `B ≈ M⁻¹`, where `M` is
//! * on interior face nodes, `L_II ⊗ I₃`: the stiffness restricted to interior rows and columns, i.e. boundary nodes
//!   held fixed (Dirichlet) — which is what the exactly aligned boundary does to the two tangential rotation
//!   components; `L_II` is SPD;
//! * on boundary face nodes, the diagonal `L_bb` for each variable they use (the angle about the normal when held
//!   aligned; three rotation components under the penalty, whose own Hessian vanishes at exact alignment since
//!   `E_a` is quartic in the tilt).
//!
//! `B` is the additive multilevel operator of [`AdditiveMultilevel::apply`] (BPX-like: one scaling by the ℓ1
//! diagonal per level of an unsmoothed-aggregation hierarchy of `M`; the boundary rows have no off-diagonal entries,
//! stay out of the coarse levels and get `q_b / L_bb`) — a fixed SPD operator, as L-BFGS needs. It costs about two
//! products with `M`, a fraction of one energy evaluation (`cargo run --release --example pc_bench -- MESH`).
//! Stronger operators — a smoothed finest prolongation, a symmetric V-cycle — take fewer L-BFGS iterations but cost
//! more per application or setup than they save.
//!
//! `γ = sᵀy / yᵀBy` of the newest pair (Nocedal & Wright eq. 7.20 in the `B` metric; it varies between
//! iterations, so it is recomputed: [`LaplacianPreconditioner::quadratic_form`], one more application of `B`
//! without its finest output vector).
//!
//! Arrays are the optimizer's: `[3 n_f]`, three values per face node in face order.

use crate::field::energy::Stiffness;
use crate::linalg::multigrid::AdditiveMultilevel;

/// `B` (see the module docs).
#[derive(Debug, Clone)]
pub struct LaplacianPreconditioner {
    /// `B` on `[n_f]` rows (the hierarchy of `M`: `L_II` on interior rows, `L_bb` alone on boundary rows, which
    /// stay out of the coarse levels).
    operator: AdditiveMultilevel,
}

impl LaplacianPreconditioner {
    /// `B` for the face-node stiffness `L` with boundary face nodes `boundary_faces`.
    pub fn new(stiffness: &Stiffness, boundary_faces: &[u32]) -> LaplacianPreconditioner {
        let mut boundary = vec![false; stiffness.rows()];
        for &b in boundary_faces {
            boundary[b as usize] = true;
        }
        // Interior rows keep their diagonal (that of L) and interior columns; boundary rows the diagonal.
        let m = stiffness.to_csr_where(|i, j| !(boundary[i] || boundary[j]));
        LaplacianPreconditioner { operator: AdditiveMultilevel::new(m, 0) }
    }

    /// Rows of each level of the hierarchy, finest first.
    pub fn level_sizes(&self) -> Vec<usize> {
        self.operator.level_sizes()
    }

    /// `out = B q` (`[3 n_f]` each).
    pub fn apply(&self, q: &[f64], out: &mut [f64]) {
        let (q3, _) = q.as_chunks::<3>();
        let (out3, _) = out.as_chunks_mut::<3>();
        self.operator.apply(q3, out3);
    }

    /// `q ← B q` (`[3 n_f]`).
    pub fn apply_in_place(&self, q: &mut [f64]) {
        let (q3, _) = q.as_chunks_mut::<3>();
        self.operator.apply_in_place(q3);
    }

    /// `qᵀ B q` (`q: [3 n_f]`), without a second vector.
    pub fn quadratic_form(&self, q: &[f64]) -> f64 {
        let (q3, _) = q.as_chunks::<3>();
        self.operator.quadratic_form(q3)
    }
}
