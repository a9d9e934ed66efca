//! Limited-memory BFGS over flat `[n]` vectors, with the start matrix `H₀ = γI` (compact representation) or
//! `H₀ = γB` (a preconditioner, two-loop recursion).

use super::line_search;
use crate::field::energy::VariablePoint;
use crate::field::preconditioner::LaplacianPreconditioner;

/// L-BFGS's start matrix `H₀`.
pub(super) enum StartMatrix {
    /// `H₀ = γI` (`γ = sᵀy/yᵀy` of the newest pair): directions from the compact representation.
    ScaledIdentity,
    /// `H₀ = γB` (`γ = sᵀy/yᵀBy`): directions from the two-loop recursion, `B` applied twice per direction.
    Preconditioned(LaplacianPreconditioner),
}

/// The objective for [`Lbfgs`]: `f` and `g·d` at a point (its gradient into the first slice), with the scratch
/// [`Lbfgs::iterate`] was given (the second slice) for its own use.
pub(super) type Evaluation<'e> = dyn FnMut(&VariablePoint, &mut [f64], &mut [f64]) -> (f64, f64) + 'e;

pub(super) enum IterOutcome {
    Progress { previous: f64, current: f64 },
    ZeroGradient,
    Stalled,
}

/// Limited-memory BFGS with a strong-Wolfe line search (Alg. 3.5–3.6). With `H_0 = γI` (`γ = sᵀy/yᵀy` of the newest
/// pair) the direction comes from the compact representation of Byrd, Nocedal and Schnabel (1994) — the same `H_k`
/// as the two-loop recursion (Nocedal & Wright, Alg. 7.4–7.5, eq. 7.24); with a preconditioner `H_0 = γB` from the
/// two-loop recursion ([`Lbfgs::direction_preconditioned`]).
///
/// `H g = γ g + S q₁ + γ Y q₂` with `q₂ = −R⁻¹ Sᵀg`, `q₁ = R⁻ᵀ((D + γ YᵀY) R⁻¹ Sᵀg − γ Yᵀg)`, `R` the upper
/// triangle of `SᵀY` (pairs oldest first) and `D` its diagonal. The small matrices `SᵀY`, `YᵀY` and the products
/// `Sᵀg`, `Yᵀg` are kept up to date by one fused pass when a pair is added, and the direction is one more pass: two
/// passes over the history per iteration instead of the two-loop recursion's `2m + 2` (the vectors are large —
/// 3 values per face node — so the passes' memory traffic and, on small meshes, their fork–join cost dominate).
pub(super) struct Lbfgs {
    /// The current point; empty for rotation increments, which are zero at every iteration's start.
    pub(super) x: Vec<f64>,
    pub(super) g: Vec<f64>,
    /// `g·g`, kept up to date with `g`.
    pub(super) gg: f64,
    pub(super) f: f64,
    /// The step of the last evaluated trial point `x + step·d` (never stored as a vector). The direction `d` is in
    /// `s[head]` and the trial gradient goes to `y[head]`: the slot the next pair takes (free, or the oldest pair,
    /// which the direction no longer needs once formed), so that accepting the step turns `d` into `s` in place.
    pub(super) step: f64,
    /// The slot of the last accepted step `s` (valid after a step even when the pair was refused).
    pub(super) last_slot: usize,
    /// `H₀`, which also decides what the pair update keeps (`YᵀY` and `Yᵀg` only for the compact representation).
    pub(super) start: StartMatrix,
    /// History slots (a ring: the newest pair is in slot `head − 1`).
    pub(super) s: Vec<Vec<f64>>,
    pub(super) y: Vec<Vec<f64>>,
    /// `sy[a][b] = s_a·y_b`, `yy[a][b] = y_a·y_b` over slots.
    pub(super) sy: Vec<Vec<f64>>,
    pub(super) yy: Vec<Vec<f64>>,
    /// `s_a·g`, `y_a·g` for the current gradient.
    pub(super) sg: Vec<f64>,
    pub(super) yg: Vec<f64>,
    pub(super) head: usize,
    pub(super) len: usize,
}

/// Largest angle change (radians) of the first, unscaled step.
const FIRST_STEP: f64 = 0.1;
/// Elements per block of the fused inner products (`2m + 3` slices of 2 kB stay in L1).
const DOT_BLOCK: usize = 256;

impl Lbfgs {
    /// The optimizer over `n` variables starting at `x` (`None`: at zero, rotation increments), with start matrix
    /// `start`.
    pub(super) fn new(n: usize, x: Option<Vec<f64>>, memory: usize, start: StartMatrix) -> Lbfgs {
        let x = x.unwrap_or_default();
        debug_assert!(x.is_empty() || x.len() == n);
        Lbfgs {
            g: vec![0.0; n],
            gg: 0.0,
            f: 0.0,
            step: 0.0,
            last_slot: 0,
            start,
            s: vec![vec![0.0; n]; memory],
            y: vec![vec![0.0; n]; memory],
            sy: vec![vec![0.0; memory]; memory],
            yy: vec![vec![0.0; memory]; memory],
            sg: vec![0.0; memory],
            yg: vec![0.0; memory],
            head: 0,
            len: 0,
            x,
        }
    }

    /// The current point `x` as the evaluation reads it (empty: zero).
    pub(super) fn point(x: &[f64]) -> VariablePoint<'_> {
        VariablePoint { base: (!x.is_empty()).then_some(x), direction: None, step: 0.0 }
    }

    /// The last trial point `x + step·d`.
    fn trial_point(&self) -> VariablePoint<'_> {
        VariablePoint { direction: Some(self.direction_vector()), step: self.step, ..Lbfgs::point(&self.x) }
    }

    /// Refreshes `gg` after `g` was set from outside.
    pub(super) fn gradient_changed(&mut self) {
        self.gg = crate::parallel::dot(&self.g, &self.g);
    }

    /// The valid slots, oldest first.
    fn slots(&self) -> Vec<usize> {
        let m = self.s.len();
        (0..self.len).map(|k| (self.head + m - self.len + k) % m).collect()
    }

    /// The direction `d` (`s[head]`, see [`Lbfgs::step`]).
    fn direction_vector(&self) -> &[f64] {
        &self.s[self.head]
    }

    /// `d = −H g` (one pass, into `s[head]`), returning `d·g`.
    fn direction(&mut self) -> f64 {
        let slots = self.slots();
        let k = slots.len();
        let mut coef_s = vec![0.0; k];
        let mut coef_y = vec![0.0; k];
        let mut gamma = 1.0;
        if k > 0 {
            let newest = slots[k - 1];
            gamma = self.sy[newest][newest] / self.yy[newest][newest];
            let p1: Vec<f64> = slots.iter().map(|&a| self.sg[a]).collect();
            let p2: Vec<f64> = slots.iter().map(|&a| gamma * self.yg[a]).collect();
            let r = |i: usize, j: usize| self.sy[slots[i]][slots[j]];
            // u = R⁻¹ p₁ (R upper triangular, R_ij = s_i·y_j for i ≤ j).
            let mut u = vec![0.0; k];
            for i in (0..k).rev() {
                let mut t = p1[i];
                for j in i + 1..k {
                    t -= r(i, j) * u[j];
                }
                u[i] = t / r(i, i);
            }
            // w = (D + γ YᵀY) u − p₂, then q₁ = R⁻ᵀ w.
            let mut w = vec![0.0; k];
            for i in 0..k {
                let mut t = r(i, i) * u[i];
                for j in 0..k {
                    t += gamma * self.yy[slots[i]][slots[j]] * u[j];
                }
                w[i] = t - p2[i];
            }
            let mut q1 = vec![0.0; k];
            for i in 0..k {
                let mut t = w[i];
                for j in 0..i {
                    t -= r(j, i) * q1[j];
                }
                q1[i] = t / r(i, i);
            }
            // d = −H g: the coefficients negated (exact, so the same bits as negating the sum).
            for i in 0..k {
                coef_s[i] = -q1[i];
                coef_y[i] = gamma * u[i];
            }
        }
        let head = self.head;
        let mut d = std::mem::take(&mut self.s[head]);
        let (g, s, y) = (&self.g, &self.s, &self.y);
        let parts = crate::parallel::map_chunks(&mut d, 3, |first, part| {
            let off = 3 * first;
            // In blocks, `s[head]`'s old values (the oldest pair's, when the ring is full) read from a copy before
            // the block is overwritten; each element's operations in the same order.
            let mut own = [0.0; DOT_BLOCK];
            for (b, block) in part.chunks_mut(DOT_BLOCK).enumerate() {
                let start = off + b * DOT_BLOCK;
                let range = start..start + block.len();
                let own = &mut own[..block.len()];
                own.copy_from_slice(block);
                for (v, gv) in block.iter_mut().zip(&g[range.clone()]) {
                    *v = -gamma * gv;
                }
                for (i, &a) in slots.iter().enumerate() {
                    let (cs, cy) = (coef_s[i], coef_y[i]);
                    let sa = if a == head { &own[..] } else { &s[a][range.clone()] };
                    for ((v, sv), yv) in block.iter_mut().zip(sa).zip(&y[a][range.clone()]) {
                        *v += cs * sv + cy * yv;
                    }
                }
            }
            crate::parallel::dot_serial(part, &g[off..off + part.len()])
        });
        self.s[head] = d;
        parts.iter().sum()
    }

    /// `d = −H g` with `H₀ = γ B` ([`LaplacianPreconditioner`]; `γ = sᵀy/yᵀBy` of the newest pair, 1 without
    /// pairs), returning `d·g`. The two-loop recursion (Nocedal & Wright, Alg. 7.4) with its inner products taken
    /// from the small matrices: `α_i = ρ_i (s_i·g − Σ_{j newer} α_j s_i·y_j)`, `q = g − Σ α_j y_j`, `r₀ = γ B q`,
    /// `β_i = ρ_i (y_i·r₀ + Σ_{j older} (α_j − β_j) s_j·y_i)`, `d = −(r₀ + Σ (α_j − β_j) s_j)` — three passes over
    /// the vectors and two applications of `B`; `q` and `B q` in `scratch` (`[≥ n]`, overwritten), `d` into
    /// `s[head]`.
    fn direction_preconditioned(&mut self, scratch: &mut [f64]) -> f64 {
        let StartMatrix::Preconditioned(m) = &self.start else {
            return self.direction();
        };
        let n = self.g.len();
        let work = &mut scratch[..n];
        let slots = self.slots();
        let k = slots.len();
        let rho: Vec<f64> = slots.iter().map(|&a| 1.0 / self.sy[a][a]).collect();
        let mut alpha = vec![0.0; k];
        for i in (0..k).rev() {
            let mut t = self.sg[slots[i]];
            for j in i + 1..k {
                t -= alpha[j] * self.sy[slots[i]][slots[j]];
            }
            alpha[i] = rho[i] * t;
        }
        // γ = sᵀy / yᵀBy of the newest pair.
        let gamma = match slots.last() {
            Some(&newest) => {
                let yby = m.quadratic_form(&self.y[newest]);
                if yby > 0.0 {
                    self.sy[newest][newest] / yby
                } else {
                    1.0
                }
            }
            None => 1.0,
        };
        // q (in the scratch).
        let (g, y) = (&self.g, &self.y);
        crate::parallel::for_each_chunk(work, 3, |first, part| {
            // In L1-sized blocks, each element's operations in the same order.
            for (b, block) in part.chunks_mut(DOT_BLOCK).enumerate() {
                let start = 3 * first + b * DOT_BLOCK;
                let range = start..start + block.len();
                block.copy_from_slice(&g[range.clone()]);
                for (i, &a) in slots.iter().enumerate() {
                    for (v, yv) in block.iter_mut().zip(&y[a][range.clone()]) {
                        *v -= alpha[i] * yv;
                    }
                }
            }
        });
        // z = B q in place; r₀ = γ z is folded into the next two passes.
        m.apply_in_place(work);
        let parts = crate::parallel::map_chunks(work, 3, |first, part| {
            let range = 3 * first..3 * first + part.len();
            slots.iter().map(|&a| crate::parallel::dot_serial(&y[a][range.clone()], part)).collect::<Vec<_>>()
        });
        let mut coef = vec![0.0; k];
        for i in 0..k {
            let mut t: f64 = gamma * parts.iter().map(|p| p[i]).sum::<f64>();
            for j in 0..i {
                t += coef[j] * self.sy[slots[j]][slots[i]];
            }
            coef[i] = alpha[i] - rho[i] * t;
        }
        let head = self.head;
        let mut d = std::mem::take(&mut self.s[head]);
        let s = &self.s;
        let parts = crate::parallel::map_chunks_pair(work, &mut d, 3, |first, part, out| {
            let range = 3 * first..3 * first + part.len();
            for (b, (block, out)) in part.chunks_mut(DOT_BLOCK).zip(out.chunks_mut(DOT_BLOCK)).enumerate() {
                let at = range.start + b * DOT_BLOCK..range.start + b * DOT_BLOCK + block.len();
                for v in block.iter_mut() {
                    *v *= gamma;
                }
                for (i, &a) in slots.iter().enumerate() {
                    // `s[head]`'s own (old) values are still in `out` until the block is written below.
                    let sa = if a == head { &out[..] } else { &s[a][at.clone()] };
                    for (v, sv) in block.iter_mut().zip(sa) {
                        *v += coef[i] * sv;
                    }
                }
                for v in block.iter_mut() {
                    *v = -*v;
                }
                out.copy_from_slice(block);
            }
            crate::parallel::dot_serial(part, &g[range])
        });
        self.s[head] = d;
        parts.iter().sum()
    }

    /// Moves to the accepted trial point `x + step·d`: stores the pair `(s, g_trial − g)` in slot `head` (where the
    /// direction and the trial gradient already are; `d` becomes `s` in place) and, in the same pass, every product
    /// the small matrices and the next direction need, updates `x` (if stored) and `g`. A pair without positive
    /// curvature (`sᵀy ≤ 0`, which the strong-Wolfe conditions rule out) clears the memory instead.
    fn accept_trial(&mut self) {
        let m = self.s.len();
        let new = self.head;
        self.last_slot = new;
        let others: Vec<usize> = self.slots().into_iter().filter(|&a| a != new).collect();
        let mut s_new = std::mem::take(&mut self.s[new]);
        let mut y_new = std::mem::take(&mut self.y[new]);
        let step = self.step;
        let stored_x = !self.x.is_empty();
        if stored_x {
            // x ← x + step·d and s = (x + step·d) − x: the bits of the evaluated trial point.
            crate::parallel::for_each_chunk_pair(&mut self.x, &mut s_new, 1, |_, xp, sp| {
                for (xv, sv) in xp.iter_mut().zip(sp.iter_mut()) {
                    let t = *xv + step * *sv;
                    *sv = t - *xv;
                    *xv = t;
                }
            });
        }
        let (s, y, compact) = (&self.s, &self.y, matches!(self.start, StartMatrix::ScaledIdentity));
        let width = 5 * others.len() + 5;
        let parts = crate::parallel::map_chunks_triple(&mut s_new, &mut y_new, &mut self.g, 3, |first, sp, yp, gp| {
            let range = 3 * first..3 * first + sp.len();
            for ((sv, yv), gv) in sp.iter_mut().zip(yp.iter_mut()).zip(gp.iter_mut()) {
                if !stored_x {
                    // Rotation increments: s is the trial point itself, 0 + step·d.
                    *sv = 0.0 + step * *sv;
                }
                let gt = *yv;
                *yv = gt - *gv;
                *gv = gt;
            }
            let (sp, yp, gt) = (&*sp, &*yp, &*gp);
            let mut out = vec![0.0; width];
            // Blocks small enough that the 2m + 1 vectors' slices stay in L1 across the products.
            for start in (0..sp.len()).step_by(DOT_BLOCK) {
                let block = start..(start + DOT_BLOCK).min(sp.len());
                let at = range.start + block.start..range.start + block.end;
                let (sp, yp, gt) = (&sp[block.clone()], &yp[block.clone()], &gt[block]);
                let dot = crate::parallel::dot_serial;
                for (i, &b) in others.iter().enumerate() {
                    let (sb, yb) = (&s[b][at.clone()], &y[b][at.clone()]);
                    let o = &mut out[5 * i..5 * i + 5];
                    o[0] += dot(sp, yb);
                    o[1] += dot(sb, yp);
                    o[3] += dot(sb, gt);
                    if compact {
                        // YᵀY and Yᵀg only for the compact representation (zero otherwise, never read).
                        o[2] += dot(yp, yb);
                        o[4] += dot(yb, gt);
                    }
                }
                let o = &mut out[5 * others.len()..];
                o[0] += dot(sp, yp);
                o[2] += dot(sp, gt);
                o[4] += dot(gt, gt);
                if compact {
                    o[1] += dot(yp, yp);
                    o[3] += dot(yp, gt);
                }
            }
            out
        });
        self.s[new] = s_new;
        self.y[new] = y_new;
        let mut sum = vec![0.0; width];
        for p in &parts {
            for (t, v) in sum.iter_mut().zip(p) {
                *t += v;
            }
        }
        let base = 5 * others.len();
        self.gg = sum[base + 4];
        if !(sum[base] > 1e-300) {
            self.len = 0;
            return;
        }
        for (i, &b) in others.iter().enumerate() {
            let v = &sum[5 * i..5 * i + 5];
            self.sy[new][b] = v[0];
            self.sy[b][new] = v[1];
            self.yy[new][b] = v[2];
            self.yy[b][new] = v[2];
            self.sg[b] = v[3];
            self.yg[b] = v[4];
        }
        self.sy[new][new] = sum[base];
        self.yy[new][new] = sum[base + 1];
        self.sg[new] = sum[base + 2];
        self.yg[new] = sum[base + 3];
        self.head = (self.head + 1) % m;
        self.len = (self.len + 1).min(m);
    }

    /// The last accepted step `s` (`[n]`).
    pub(super) fn last_step(&self) -> &[f64] {
        &self.s[self.last_slot]
    }

    /// One iteration. `scratch` (`[≥ n]`, the field's SH buffer in the solver) is the preconditioned direction's
    /// work space, handed on to `eval` for its own use (which need not keep it: the direction overwrites it).
    pub(super) fn iterate(&mut self, eval: &mut Evaluation, scratch: &mut [f64]) -> IterOutcome {
        let gnorm = self.gg.sqrt();
        if gnorm == 0.0 || !gnorm.is_finite() {
            return IterOutcome::ZeroGradient;
        }
        for attempt in 0..2 {
            if attempt == 1 {
                if self.len == 0 {
                    return IterOutcome::Stalled;
                }
                self.len = 0;
            }
            let direction = |l: &mut Lbfgs, scratch: &mut [f64]| match l.start {
                StartMatrix::Preconditioned(_) => l.direction_preconditioned(scratch),
                StartMatrix::ScaledIdentity => l.direction(),
            };
            let mut dg = direction(self, scratch);
            if !(dg < 0.0) {
                self.len = 0;
                dg = direction(self, scratch);
            }
            let alpha0 = if self.len == 0 {
                let dmax = self.direction_vector().iter().fold(0.0f64, |m, v| m.max(v.abs()));
                (FIRST_STEP / dmax).min(1.0)
            } else {
                1.0
            };
            let f0 = self.f;
            let accepted = line_search::strong_wolfe(&mut |alpha| self.eval_at(eval, scratch, alpha), f0, dg, alpha0);
            if let Some(f_new) = accepted {
                // step and y[head] hold the accepted point.
                self.accept_trial();
                let previous = self.f;
                self.f = f_new;
                return IterOutcome::Progress { previous, current: f_new };
            }
        }
        IterOutcome::Stalled
    }

    /// `f` and `g·d` at `x + alpha·d` (the gradient in `y[head]`).
    fn eval_at(&mut self, eval: &mut Evaluation, scratch: &mut [f64], alpha: f64) -> (f64, f64) {
        self.step = alpha;
        let mut g_trial = std::mem::take(&mut self.y[self.head]);
        let out = eval(&self.trial_point(), &mut g_trial, scratch);
        self.y[self.head] = g_trial;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::{Lbfgs, StartMatrix};
    use crate::field::preconditioner::LaplacianPreconditioner;
    use crate::geometry::TetMesh;
    use glam::DVec3;

    type Operator<'a> = &'a dyn Fn(&[f64]) -> Vec<f64>;

    /// The two-loop recursion (Nocedal & Wright, Alg. 7.4), pairs oldest first, with `H₀ = γI` (`h0 = None`) or
    /// `H₀ = γB` (`γ = sᵀy/yᵀBy` of the newest pair): the reference.
    fn two_loop(s: &[Vec<f64>], y: &[Vec<f64>], g: &[f64], h0: Option<Operator>) -> Vec<f64> {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let k = s.len();
        let mut q: Vec<f64> = g.iter().map(|v| -v).collect();
        let mut alpha = vec![0.0; k];
        for i in (0..k).rev() {
            alpha[i] = dot(&s[i], &q) / dot(&s[i], &y[i]);
            for (qv, yv) in q.iter_mut().zip(&y[i]) {
                *qv -= alpha[i] * yv;
            }
        }
        let apply = |v: &[f64]| h0.map_or_else(|| v.to_vec(), |b| b(v));
        let gamma = dot(&s[k - 1], &y[k - 1]) / dot(&y[k - 1], &apply(&y[k - 1]));
        let mut q: Vec<f64> = apply(&q).iter().map(|v| gamma * v).collect();
        for i in 0..k {
            let beta = dot(&y[i], &q) / dot(&s[i], &y[i]);
            for (qv, sv) in q.iter_mut().zip(&s[i]) {
                *qv += (alpha[i] - beta) * sv;
            }
        }
        q
    }

    /// A cube of `n³` cells, six tets each (around the main diagonal), with the vertices jittered (seeded) so that
    /// the stiffness has no symmetry to hide behind.
    fn grid_mesh(n: usize) -> TetMesh {
        let index = |i: usize, j: usize, k: usize| (i + (n + 1) * (j + (n + 1) * k)) as u32;
        let mut seed = 3u64;
        let mut jitter = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            0.2 * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        };
        let mut vertices = Vec::new();
        for k in 0..=n {
            for j in 0..=n {
                for i in 0..=n {
                    let interior = |c: usize| c > 0 && c < n;
                    let d = if interior(i) && interior(j) && interior(k) {
                        DVec3::new(jitter(), jitter(), jitter())
                    } else {
                        DVec3::ZERO
                    };
                    vertices.push(DVec3::new(i as f64, j as f64, k as f64) + d);
                }
            }
        }
        // The six paths from corner 000 to 111 through the cube's edges.
        const PATHS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        let mut tets = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    for path in PATHS {
                        let mut c = [i, j, k];
                        let mut tet = [index(c[0], c[1], c[2]); 4];
                        for (step, &axis) in path.iter().enumerate() {
                            c[axis] += 1;
                            tet[step + 1] = index(c[0], c[1], c[2]);
                        }
                        tets.push(tet);
                    }
                }
            }
        }
        TetMesh::new(vertices, tets).expect("grid mesh").0
    }

    /// The compact representation (`H₀ = γI`) and the preconditioned recursion (`H₀ = γB`, inner products from the
    /// small matrices) give the two-loop directions, also once the ring has wrapped around.
    #[test]
    fn the_directions_equal_the_two_loop_recursion() {
        let mesh = grid_mesh(9);
        let model = crate::field::energy::EnergyModel::new(&mesh, 1e3);
        let new_pc = || LaplacianPreconditioner::new(&model.stiffness, &model.boundary_faces);
        let pc = new_pc();
        let n = 3 * mesh.face_count(); // more than one parallel chunk
        assert!(n > 3 * crate::parallel::CHUNK, "{n}");
        let b = |v: &[f64]| {
            let mut out = vec![0.0; v.len()];
            pc.apply(v, &mut out);
            out
        };
        let memory = 4;
        for preconditioned in [false, true] {
            let mut seed = 7u64;
            let mut rnd = move || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            // A convex quadratic's gradient, g = A x with A diagonal and positive: every pair has sᵀy > 0.
            let a: Vec<f64> = (0..n).map(|i| 1.0 + (i % 17) as f64).collect();
            let grad = |x: &[f64]| x.iter().zip(&a).map(|(v, d)| v * d).collect::<Vec<f64>>();
            let start =
                if preconditioned { StartMatrix::Preconditioned(new_pc()) } else { StartMatrix::ScaledIdentity };
            let mut lbfgs = Lbfgs::new(n, Some((0..n).map(|_| rnd()).collect()), memory, start);
            lbfgs.g = grad(&lbfgs.x);
            lbfgs.gradient_changed();
            let (mut ss, mut ys) = (Vec::new(), Vec::new());
            let mut scratch = vec![f64::NAN; n];
            for step in 0..7 {
                let head = lbfgs.head;
                lbfgs.s[head] = (0..n).map(|_| rnd()).collect();
                lbfgs.step = 0.3;
                let x_trial: Vec<f64> = lbfgs.x.iter().zip(&lbfgs.s[head]).map(|(x, d)| x + 0.3 * d).collect();
                let g_trial = grad(&x_trial);
                ss.push(x_trial.iter().zip(&lbfgs.x).map(|(a, b)| a - b).collect::<Vec<f64>>());
                ys.push(g_trial.iter().zip(&lbfgs.g).map(|(a, b)| a - b).collect::<Vec<f64>>());
                // Where the line search leaves the trial gradient.
                lbfgs.y[lbfgs.head] = g_trial.clone();
                lbfgs.accept_trial();
                assert_eq!(lbfgs.g, g_trial);
                assert_eq!(lbfgs.last_step(), &ss[ss.len() - 1][..]);
                assert_eq!(lbfgs.x, x_trial);
                let gg: f64 = lbfgs.g.iter().map(|v| v * v).sum();
                assert!((lbfgs.gg - gg).abs() <= 1e-12 * gg);
                assert_eq!(lbfgs.len, (step + 1).min(memory));
                let dg = if preconditioned { lbfgs.direction_preconditioned(&mut scratch) } else { lbfgs.direction() };
                let first = ss.len().saturating_sub(memory);
                let h0: Option<Operator> = if preconditioned { Some(&b) } else { None };
                let reference = two_loop(&ss[first..], &ys[first..], &lbfgs.g, h0);
                let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (d, r) in lbfgs.direction_vector().iter().zip(&reference) {
                    assert!((d - r).abs() <= 1e-10 * scale, "preconditioned {preconditioned}, step {step}: {d} vs {r}");
                }
                let dg_ref: f64 = reference.iter().zip(&lbfgs.g).map(|(a, b)| a * b).sum();
                assert!((dg - dg_ref).abs() <= 1e-10 * dg_ref.abs() && dg < 0.0);
            }
        }
    }
}
