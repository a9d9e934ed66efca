//! Smoothed-aggregation algebraic multigrid (Vaněk, Mandel, Brezina 1996) for a scalar sparse symmetric positive
//! definite matrix, whose V-cycle is applied to nine-vector fields (one per face node: the nine band-4 coefficients
//! are nine right-hand sides sharing one hierarchy) or to three-vector fields.
//!
//! The solver uses it as the preconditioner of the initialization's conjugate gradients ([`crate::field::init`]): the
//! face-node stiffness matrix (eq. 12) is a Crouzeix–Raviart Laplacian, whose condition number grows like `h⁻²`, so
//! Gauss–Seidel- or Jacobi-preconditioned CG needs many iterations, the more the finer and the more graded the
//! mesh; with one V-cycle per iteration it needs far fewer. On warped tets (many positive off-diagonal entries, as
//! in the test balls) the counts still grow with refinement: this hierarchy is not tuned for such matrices.
//!
//! * Aggregation: the three-phase greedy scheme of Vaněk et al. on the strong-coupling graph
//!   (`|a_ij| ≥ θ √(a_ii a_jj)`, θ = [`STRENGTH`]); the near-null space is the constant vector.
//! * Prolongation: the tentative piecewise-constant `P̃` smoothed by one damped Jacobi step,
//!   `P = (I − ω/ρ D⁻¹A) P̃` with `ω = 4/3` and `ρ` the spectral radius of `D⁻¹A` (power iteration).
//! * Coarse operators: Galerkin, `A_c = Pᵀ A P`; levels until at most [`COARSEST`] unknowns, solved there by a dense
//!   Cholesky factorization.
//! * Cycle: one forward Gauss–Seidel sweep before the coarse correction and one backward sweep after it, so the
//!   V-cycle is a symmetric positive definite operator (required by CG). The sweeps are hybrid — Gauss–Seidel
//!   within fixed row blocks, Jacobi across them, with the ℓ1 diagonal — so they run in parallel and give the same
//!   result whatever the thread count.

use super::csr::{append_merged_row, galerkin_product, spmv, Csr};

/// Levels with fewer rows are swept sequentially (one chunk).
const PARALLEL_SWEEP_ROWS: usize = 20_000;
/// Chunks of a parallel sweep (fixed, so results do not depend on the thread count; few, so that little coupling
/// crosses chunks: see [`gauss_seidel`]).
const SWEEP_CHUNKS: usize = 4;

/// Strong-coupling threshold θ of the aggregation.
pub(crate) const STRENGTH: f64 = 0.08;
/// Levels whose prolongation is smoothed (the finer ones); coarser levels use the tentative one, which keeps
/// their Galerkin operators sparse (smoothing every level makes the third level ~180 entries a row at 400k face
/// nodes) for a few more CG iterations.
pub(crate) const SMOOTHED_LEVELS: usize = 2;
/// Largest system solved directly.
pub(crate) const COARSEST: usize = 400;
/// Most levels (the coarsest included).
pub(crate) const MAX_LEVELS: usize = 12;

#[derive(Debug, Clone)]
struct Level {
    a: Csr,
    /// The sweeps' ℓ1 inverse diagonal ([`sweep_inverse_diagonal`]).
    sweep_inv_diag: Vec<f64>,
    /// Prolongation to this level from the next coarser one (`rows` = this level's size), and its transpose.
    p: Csr,
    r: Csr,
}

/// The hierarchy (see the module docs). Build once per matrix with [`Multigrid::new`]; apply with
/// [`Multigrid::apply`].
#[derive(Debug, Clone)]
pub struct Multigrid {
    levels: Vec<Level>,
    /// The coarsest level's solve.
    coarse_solve: CoarseSolve,
}

impl Multigrid {
    /// Builds the hierarchy of the SPD matrix `a`.
    pub fn new(a: Csr) -> Multigrid {
        Multigrid::with_smoothed_levels(a, SMOOTHED_LEVELS)
    }

    /// [`Multigrid::new`] with the prolongation smoothed on the `smoothed` finest levels only.
    pub fn with_smoothed_levels(a: Csr, smoothed: usize) -> Multigrid {
        let (levels, coarse_solve) =
            build_levels(a, smoothed, |a, sweep_inv_diag, p, r| Level { a, sweep_inv_diag, p, r });
        Multigrid { levels, coarse_solve }
    }

    /// Rows of each level, finest first.
    pub fn level_sizes(&self) -> Vec<usize> {
        self.levels.iter().map(|l| l.a.rows).chain(std::iter::once(self.coarse_solve.rows())).collect()
    }

    /// `x = M⁻¹ b` for one symmetric V-cycle `M⁻¹` (component-wise on each block).
    pub fn apply<const N: usize>(&self, b: &[[f64; N]], x: &mut [[f64; N]]) {
        self.cycle(0, b, x);
    }

    fn cycle<const N: usize>(&self, l: usize, b: &[[f64; N]], x: &mut [[f64; N]]) {
        if l == self.levels.len() {
            self.coarse_solve.solve(b, x);
            return;
        }
        let level = &self.levels[l];
        x.fill([0.0; N]);
        gauss_seidel(&level.a, &level.sweep_inv_diag, b, x, false, true);
        // Residual, restricted.
        let mut res = vec![[0.0; N]; level.a.rows];
        crate::parallel::for_each_chunk(&mut res, 1, |first, part| {
            for (k, out) in part.iter_mut().enumerate() {
                let i = first + k;
                let mut s = b[i];
                for (j, v) in level.a.row(i) {
                    for c in 0..N {
                        s[c] -= v * x[j][c];
                    }
                }
                *out = s;
            }
        });
        let coarse_n = level.p.cols_count;
        let mut bc = vec![[0.0; N]; coarse_n];
        spmv(&level.r, &res, &mut bc);
        drop(res);
        let mut xc = vec![[0.0; N]; coarse_n];
        self.cycle(l + 1, &bc, &mut xc);
        crate::parallel::for_each_chunk(x, 1, |first, part| {
            for (k, out) in part.iter_mut().enumerate() {
                for (j, v) in level.p.row(first + k) {
                    for c in 0..N {
                        out[c] += v * xc[j][c];
                    }
                }
            }
        });
        gauss_seidel(&level.a, &level.sweep_inv_diag, b, x, true, false);
    }
}

/// The aggregation hierarchy of `a` (prolongations smoothed on the `smoothed` finest levels): per level,
/// `keep(a_l, sweep_inv_diag_l, p_l, r_l)` makes what is kept, called once the next coarser matrix is formed — so a
/// caller that drops `a_l` there ([`AdditiveMultilevel::new`]) never holds two fine matrices at once.
fn build_levels<L>(
    a: Csr,
    smoothed: usize,
    mut keep: impl FnMut(Csr, Vec<f64>, Csr, Csr) -> L,
) -> (Vec<L>, CoarseSolve) {
    let mut levels = Vec::new();
    let mut current = a;
    while current.rows > COARSEST && levels.len() + 1 < MAX_LEVELS {
        let inv_diag: Vec<f64> = current.diagonal().iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }).collect();
        let sweep_inv_diag = sweep_inverse_diagonal(&current);
        let (aggregate, count) = aggregate(&current);
        if count == 0 || count * 10 > current.rows * 9 {
            break; // Not coarsening any more.
        }
        let smooth = levels.len() < smoothed;
        let p = smoothed_prolongation(&current, &inv_diag, &aggregate, count, smooth);
        drop((inv_diag, aggregate));
        let r = p.transpose();
        // The fused product forms each row of `A P` once per row of `R` holding it: once for an unsmoothed `P` (one
        // entry a row), several times for a smoothed one, whose `A P` is formed whole instead (same bits either way).
        let coarse = if smooth { r.multiply(&current.multiply(&p)) } else { galerkin_product(&r, &current, &p) };
        levels.push(keep(current, sweep_inv_diag, p, r));
        current = coarse;
    }
    let coarse_solve = CoarseSolve::new(&current);
    (levels, coarse_solve)
}

/// Largest coarsest level factorized densely. Coarsening stops at [`COARSEST`] rows unless it
/// stalls — on matrices whose rows are mostly decoupled, e.g. the L-BFGS preconditioner of a mesh made of separate
/// tets, every face a boundary face — and a dense factorization of such a level would take O(n²) memory and O(n³)
/// time.
const MAX_DENSE_COARSEST: usize = 1000;

/// How the coarsest level is solved: exactly (dense Cholesky) up to [`MAX_DENSE_COARSEST`] rows, else by its ℓ1
/// diagonal (still symmetric positive definite, so the V-cycle and the additive operator stay SPD).
#[derive(Debug, Clone)]
enum CoarseSolve {
    /// Lower-triangular `L`, row-major `n × n`, with `A = L Lᵀ`.
    Cholesky {
        factor: Vec<f64>,
        n: usize,
    },
    Diagonal {
        inverse: Vec<f64>,
    },
}

impl CoarseSolve {
    fn new(a: &Csr) -> CoarseSolve {
        if a.rows <= MAX_DENSE_COARSEST {
            CoarseSolve::Cholesky { factor: cholesky(a), n: a.rows }
        } else {
            let inverse = (0..a.rows)
                .map(|i| {
                    let l1: f64 = a.row(i).map(|(_, v)| v.abs()).sum();
                    if l1 > 0.0 {
                        1.0 / l1
                    } else {
                        0.0
                    }
                })
                .collect();
            CoarseSolve::Diagonal { inverse }
        }
    }

    fn rows(&self) -> usize {
        match self {
            CoarseSolve::Cholesky { n, .. } => *n,
            CoarseSolve::Diagonal { inverse } => inverse.len(),
        }
    }

    fn solve<const N: usize>(&self, b: &[[f64; N]], x: &mut [[f64; N]]) {
        match self {
            CoarseSolve::Cholesky { factor, n } => cholesky_solve(factor, *n, b, x),
            CoarseSolve::Diagonal { inverse } => {
                for ((xi, bi), d) in x.iter_mut().zip(b).zip(inverse) {
                    for c in 0..N {
                        xi[c] = d * bi[c];
                    }
                }
            }
        }
    }
}

/// `x = A⁻¹ b` per component for `A = L Lᵀ` (`factor`: `L` row-major, `n × n`, from [`cholesky`]).
fn cholesky_solve<const N: usize>(factor: &[f64], n: usize, b: &[[f64; N]], x: &mut [[f64; N]]) {
    let l = factor;
    // L y = b by rows, all components at once.
    let mut y = b[..n].to_vec();
    for i in 0..n {
        let mut s = y[i];
        for (j, &lij) in l[i * n..i * n + i].iter().enumerate() {
            for c in 0..N {
                s[c] -= lij * y[j][c];
            }
        }
        y[i] = if l[i * n + i] > 0.0 { s.map(|v| v / l[i * n + i]) } else { [0.0; N] };
    }
    // Lᵀ x = y by columns of Lᵀ (rows of L, contiguous): x_i = y_i / L_ii, then y_j −= L_ij x_i for j < i.
    for i in (0..n).rev() {
        let xi = if l[i * n + i] > 0.0 { y[i].map(|v| v / l[i * n + i]) } else { [0.0; N] };
        x[i] = xi;
        for (j, &lij) in l[i * n..i * n + i].iter().enumerate() {
            for c in 0..N {
                y[j][c] -= lij * xi[c];
            }
        }
    }
}

/// The additive multilevel operator of a hierarchy ([`Multigrid::into_additive`]), keeping only what it needs:
/// per level the ℓ1 diagonal and the transfer operators, not the level matrices (a quarter of the memory).
#[derive(Debug, Clone)]
pub struct AdditiveMultilevel {
    levels: Vec<AdditiveLevel>,
    coarse_solve: CoarseSolve,
    /// The coarse corrections' work vectors, reused (see [`WorkVectors`]).
    work: WorkVectors,
}

/// Free work vectors, reused from one application to the next: allocating the coarse corrections' `R b` and
/// `B R b` anew each time would have the allocator map and fault in fresh pages every
/// iteration once large blocks are returned to the system (`crossframe`'s `main`). A clone starts empty.
#[derive(Debug, Default)]
struct WorkVectors(std::sync::Mutex<Vec<Vec<f64>>>);

impl Clone for WorkVectors {
    fn clone(&self) -> WorkVectors {
        WorkVectors::default()
    }
}

impl WorkVectors {
    /// A vector of `len` values (contents unspecified: callers overwrite every entry).
    fn take(&self, len: usize) -> Vec<f64> {
        let mut v = self.0.lock().ok().and_then(|mut free| free.pop()).unwrap_or_default();
        v.resize(len, 0.0);
        v
    }

    fn give(&self, v: Vec<f64>) {
        if let Ok(mut free) = self.0.lock() {
            free.push(v);
        }
    }
}

#[derive(Debug, Clone)]
struct AdditiveLevel {
    sweep_inv_diag: Vec<f64>,
    transfer: Transfer,
}

/// A level's prolongation `P` and restriction `R = Pᵀ`.
#[derive(Debug, Clone)]
enum Transfer {
    /// An unsmoothed aggregation's (one entry a row of `P`, equal within an aggregate): `P_ij = scale[j]` for
    /// `j = aggregate[i]` (`u32::MAX`: row `i` is in no aggregate, an empty row), and `R`'s rows as each aggregate's
    /// members, ascending — the same products, term for term, as the two CSR matrices, in a third of their memory
    /// (about 9 instead of 28 bytes a fine row).
    Aggregates { aggregate: Vec<u32>, scale: Vec<f64>, member_offsets: Vec<u32>, members: Vec<u32> },
    /// Any other (a smoothed prolongation's).
    Matrices { p: Csr, r: Csr },
}

impl Transfer {
    /// `P` and `R = Pᵀ` in the leanest form that keeps their products.
    fn new(p: Csr, r: Csr) -> Transfer {
        let mut scale = vec![f64::NAN; p.cols_count];
        let mut aggregate = vec![u32::MAX; p.rows];
        for i in 0..p.rows {
            let (s, e) = (p.offsets[i] as usize, p.offsets[i + 1] as usize);
            if e > s + 1 {
                return Transfer::Matrices { p, r };
            }
            if e == s + 1 {
                let (j, v) = (p.cols[s], p.vals[s]);
                let known = scale[j as usize];
                if !known.is_nan() && known.to_bits() != v.to_bits() {
                    return Transfer::Matrices { p, r };
                }
                scale[j as usize] = v;
                aggregate[i] = j;
            }
        }
        if scale.iter().any(|v| v.is_nan()) {
            return Transfer::Matrices { p, r };
        }
        Transfer::Aggregates { aggregate, scale, member_offsets: r.offsets, members: r.cols }
    }

    fn fine_rows(&self) -> usize {
        match self {
            Transfer::Aggregates { aggregate, .. } => aggregate.len(),
            Transfer::Matrices { p, .. } => p.rows,
        }
    }

    fn coarse_rows(&self) -> usize {
        match self {
            Transfer::Aggregates { scale, .. } => scale.len(),
            Transfer::Matrices { p, .. } => p.cols_count,
        }
    }

    /// `bc = R b`.
    fn restrict<const N: usize>(&self, b: &[[f64; N]], bc: &mut [[f64; N]]) {
        match self {
            Transfer::Aggregates { scale, member_offsets, members, .. } => {
                crate::parallel::for_each_chunk(bc, 1, |first, part| {
                    for (k, out) in part.iter_mut().enumerate() {
                        let j = first + k;
                        let mut s = [0.0; N];
                        for &i in &members[member_offsets[j] as usize..member_offsets[j + 1] as usize] {
                            for c in 0..N {
                                s[c] += scale[j] * b[i as usize][c];
                            }
                        }
                        *out = s;
                    }
                });
            }
            Transfer::Matrices { r, .. } => spmv(r, b, bc),
        }
    }

    /// `s += (P x_c)_i`.
    #[inline(always)]
    fn add_prolonged_row<const N: usize>(&self, i: usize, xc: &[[f64; N]], s: &mut [f64; N]) {
        match self {
            Transfer::Aggregates { aggregate, scale, .. } => {
                let j = aggregate[i];
                if j != u32::MAX {
                    let v = scale[j as usize];
                    for c in 0..N {
                        s[c] += v * xc[j as usize][c];
                    }
                }
            }
            Transfer::Matrices { p, .. } => {
                for (j, v) in p.row(i) {
                    for c in 0..N {
                        s[c] += v * xc[j][c];
                    }
                }
            }
        }
    }
}

impl Multigrid {
    /// The additive operator of this hierarchy (see [`AdditiveMultilevel::apply`]); the level matrices are dropped.
    pub fn into_additive(self) -> AdditiveMultilevel {
        AdditiveMultilevel {
            levels: self
                .levels
                .into_iter()
                .map(|l| AdditiveLevel { sweep_inv_diag: l.sweep_inv_diag, transfer: Transfer::new(l.p, l.r) })
                .collect(),
            coarse_solve: self.coarse_solve,
            work: WorkVectors::default(),
        }
    }
}

impl AdditiveMultilevel {
    /// The additive operator of `a`'s hierarchy, the same as `Multigrid::with_smoothed_levels(a, smoothed)
    /// .into_additive()` but built without keeping the level matrices: each is dropped once the next coarser one is
    /// formed, which lowers the setup's peak memory.
    pub fn new(a: Csr, smoothed: usize) -> AdditiveMultilevel {
        let (levels, coarse_solve) = build_levels(a, smoothed, |_, sweep_inv_diag, p, r| AdditiveLevel {
            sweep_inv_diag,
            transfer: Transfer::new(p, r),
        });
        AdditiveMultilevel { levels, coarse_solve, work: WorkVectors::default() }
    }

    /// Rows of each level, finest first.
    pub fn level_sizes(&self) -> Vec<usize> {
        self.levels.iter().map(|l| l.transfer.fine_rows()).chain(std::iter::once(self.coarse_solve.rows())).collect()
    }

    /// `x = B b` for `B_l = D_l⁻¹ + P_l B_{l+1} P_lᵀ` (`B_0 = B`, `B = A_c⁻¹` on the coarsest level, `D_l` the ℓ1
    /// diagonal of the sweeps): BPX-like, symmetric positive definite, no sweeps — one scaling and one
    /// restriction/prolongation per level. On an unsmoothed hierarchy ([`Multigrid::with_smoothed_levels`] with 0)
    /// it costs about two products with `A`. Rows left out of the aggregation (no off-diagonal entries) get
    /// `b_i / a_ii`.
    pub fn apply<const N: usize>(&self, b: &[[f64; N]], x: &mut [[f64; N]]) {
        self.level(0, b, x);
    }

    /// `x ← B x` (the same operator as [`AdditiveMultilevel::apply`], without a second full-size vector: the
    /// finest scaling reads only its own row).
    pub fn apply_in_place<const N: usize>(&self, x: &mut [[f64; N]]) {
        let Some(level) = self.levels.first() else {
            let b = x.to_vec();
            self.coarse_solve.solve(&b, x);
            return;
        };
        let (bc, xc) = self.coarse_correction(0, x);
        crate::parallel::for_each_chunk(x, 1, |first, part| {
            for (k, out) in part.iter_mut().enumerate() {
                *out = level.scale_and_prolong(first + k, *out, xc.as_chunks::<N>().0);
            }
        });
        self.work.give(bc);
        self.work.give(xc);
    }

    /// `bᵀ B b` summed over the `N` components, without forming `B b`: `Σ_i d_i |b_i|² + (Rb)ᵀ B₁ (Rb)` per level.
    pub fn quadratic_form<const N: usize>(&self, b: &[[f64; N]]) -> f64 {
        let Some(level) = self.levels.first() else {
            let mut x = vec![[0.0; N]; b.len()];
            self.coarse_solve.solve(b, &mut x);
            return b.iter().zip(&x).map(|(u, v)| (0..N).map(|c| u[c] * v[c]).sum::<f64>()).sum();
        };
        let (bc, xc) = self.coarse_correction(0, b);
        let (bc3, xc3) = (bc.as_chunks::<N>().0, xc.as_chunks::<N>().0);
        let coarse: f64 = bc3.iter().zip(xc3).map(|(u, v)| (0..N).map(|c| u[c] * v[c]).sum::<f64>()).sum();
        self.work.give(bc);
        self.work.give(xc);
        let d = &level.sweep_inv_diag;
        let fine = crate::parallel::sum_range(b.len(), |i| d[i] * (0..N).map(|c| b[i][c] * b[i][c]).sum::<f64>());
        fine + coarse
    }

    /// The coarse part of level `l`'s application: the restriction `R_l b` and `B_{l+1} R_l b` (`[coarse rows] ×
    /// N` each, flat; work vectors to be given back).
    fn coarse_correction<const N: usize>(&self, l: usize, b: &[[f64; N]]) -> (Vec<f64>, Vec<f64>) {
        let level = &self.levels[l];
        let coarse_n = level.transfer.coarse_rows();
        let mut bc = self.work.take(N * coarse_n);
        level.transfer.restrict(b, bc.as_chunks_mut::<N>().0);
        let mut xc = self.work.take(N * coarse_n);
        self.level(l + 1, bc.as_chunks::<N>().0, xc.as_chunks_mut::<N>().0);
        (bc, xc)
    }

    fn level<const N: usize>(&self, l: usize, b: &[[f64; N]], x: &mut [[f64; N]]) {
        if l == self.levels.len() {
            self.coarse_solve.solve(b, x);
            return;
        }
        let level = &self.levels[l];
        let (bc, xc) = self.coarse_correction(l, b);
        crate::parallel::for_each_chunk(x, 1, |first, part| {
            for (k, out) in part.iter_mut().enumerate() {
                let i = first + k;
                *out = level.scale_and_prolong(i, b[i], xc.as_chunks::<N>().0);
            }
        });
        self.work.give(bc);
        self.work.give(xc);
    }
}

impl AdditiveLevel {
    /// Row `i` of `D⁻¹ b + P x_c`, given `b_i` and the coarse correction `x_c`.
    #[inline]
    fn scale_and_prolong<const N: usize>(&self, i: usize, b_i: [f64; N], xc: &[[f64; N]]) -> [f64; N] {
        let mut s = b_i;
        for c in 0..N {
            s[c] *= self.sweep_inv_diag[i];
        }
        self.transfer.add_prolonged_row(i, xc, &mut s);
        s
    }
}

/// Rows per chunk of a sweep on a level of `rows` rows.
fn sweep_chunk(rows: usize) -> usize {
    if rows < PARALLEL_SWEEP_ROWS {
        rows.max(1)
    } else {
        rows.div_ceil(SWEEP_CHUNKS)
    }
}

/// `1 / (a_ii + Σ_{j in another chunk} |a_ij|)`: the ℓ1 diagonal that makes hybrid Gauss–Seidel convergent for
/// every SPD matrix (Baker, Falgout, Kolev, Yang 2011; plain hybrid sweeps can diverge where rows couple strongly
/// across chunks, as CR stiffness rows with positive off-diagonal entries do).
fn sweep_inverse_diagonal(a: &Csr) -> Vec<f64> {
    let chunk = sweep_chunk(a.rows);
    (0..a.rows)
        .map(|i| {
            let c = i / chunk;
            let mut d = 0.0;
            for (j, v) in a.row(i) {
                if j == i {
                    d += v;
                } else if j / chunk != c {
                    d += v.abs();
                }
            }
            if d > 0.0 {
                1.0 / d
            } else {
                0.0
            }
        })
        .collect()
}

/// One hybrid Gauss–Seidel sweep on `A x = b`, forward or backward: Gauss–Seidel within each of [`SWEEP_CHUNKS`]
/// row blocks (one block below [`PARALLEL_SWEEP_ROWS`] rows), Jacobi across blocks (their rows read the other
/// blocks' values from before the sweep), with the ℓ1 diagonal `inv_diag`. The chunks are fixed, so the result does not depend on the number of threads; a backward sweep after a
/// forward one over the same chunks keeps the V-cycle symmetric. `x_is_zero`: `x` is known to be 0 (skips the
/// snapshot).
fn gauss_seidel<const N: usize>(
    a: &Csr,
    inv_diag: &[f64],
    b: &[[f64; N]],
    x: &mut [[f64; N]],
    backward: bool,
    x_is_zero: bool,
) {
    let chunk = sweep_chunk(a.rows);
    let old: Vec<[f64; N]> = if x_is_zero || chunk >= a.rows { Vec::new() } else { x.to_vec() };
    crate::parallel::for_each_block(x, chunk, |first, part| {
        let n = part.len();
        for step in 0..n {
            let local = if backward { n - 1 - step } else { step };
            let i = first + local;
            // x_i += (b − A x)_i / d̃_i, with x_j from this sweep inside the chunk and from before it outside.
            let mut s = b[i];
            for (j, v) in a.row(i) {
                let xj = if j >= first && j < first + n {
                    part[j - first]
                } else if x_is_zero {
                    continue;
                } else {
                    old[j]
                };
                for c in 0..N {
                    s[c] -= v * xj[c];
                }
            }
            let xi = &mut part[local];
            for c in 0..N {
                xi[c] += s[c] * inv_diag[i];
            }
        }
    });
}

/// Greedy aggregation (Vaněk et al., three phases) on the strong graph; returns each row's aggregate and the count.
fn aggregate(a: &Csr) -> (Vec<u32>, usize) {
    const NONE: u32 = u32::MAX;
    let n = a.rows;
    let diag_values = a.diagonal();
    let diag = &diag_values[..];
    let strong = move |i: usize| {
        a.row(i).filter(move |&(j, v)| j != i && v.abs() >= STRENGTH * (diag[i] * diag[j]).abs().sqrt()).map(|(j, _)| j)
    };
    let mut agg = vec![NONE; n];
    let mut count = 0u32;
    // Phase 1: a node whose strong neighbours are all free starts an aggregate with them.
    for i in 0..n {
        if agg[i] != NONE {
            continue;
        }
        let mut has_neighbour = false;
        let mut free = true;
        for j in strong(i) {
            has_neighbour = true;
            if agg[j] != NONE {
                free = false;
                break;
            }
        }
        if !has_neighbour || !free {
            continue;
        }
        agg[i] = count;
        for j in strong(i) {
            agg[j] = count;
        }
        count += 1;
    }
    // Phase 2: the rest join the aggregate they are most strongly coupled to (decided on phase-1 aggregates only).
    let phase1 = agg.clone();
    for i in 0..n {
        if agg[i] != NONE {
            continue;
        }
        let mut best = (0.0, NONE);
        for (j, v) in a.row(i) {
            if j != i && phase1[j] != NONE && v.abs() > best.0 {
                best = (v.abs(), phase1[j]);
            }
        }
        if best.1 != NONE {
            agg[i] = best.1;
        }
    }
    // Phase 3: what is left forms aggregates with its free neighbours; rows without off-diagonal entries (decoupled
    // unknowns, e.g. the boundary rows of the L-BFGS preconditioner) stay out of the coarse levels: the sweeps
    // solve them exactly.
    for i in 0..n {
        if agg[i] != NONE || a.row(i).all(|(j, v)| j == i || v == 0.0) {
            continue;
        }
        agg[i] = count;
        for (j, _) in a.row(i) {
            if agg[j] == NONE {
                agg[j] = count;
            }
        }
        count += 1;
    }
    (agg, count as usize)
}

/// `P = (I − ω/ρ D⁻¹A) P̃` with `P̃` the normalized piecewise-constant aggregate indicator.
fn smoothed_prolongation(a: &Csr, inv_diag: &[f64], agg: &[u32], count: usize, smooth: bool) -> Csr {
    let n = a.rows;
    let mut sizes = vec![0usize; count];
    for &g in agg.iter().filter(|&&g| g != u32::MAX) {
        sizes[g as usize] += 1;
    }
    let tentative: Vec<f64> =
        agg.iter().map(|&g| if g == u32::MAX { 0.0 } else { 1.0 / (sizes[g as usize] as f64).sqrt() }).collect();
    let rho = if smooth { spectral_radius(a, inv_diag) } else { 0.0 };
    let omega = if rho > 0.0 { 4.0 / 3.0 / rho } else { 0.0 };
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0u32);
    let mut cols = Vec::new();
    let mut vals = Vec::new();
    let mut row: Vec<(u32, f64)> = Vec::new();
    for i in 0..n {
        row.clear();
        if agg[i] == u32::MAX {
            offsets.push(cols.len() as u32);
            continue;
        }
        row.push((agg[i], tentative[i]));
        if omega != 0.0 {
            for (j, v) in a.row(i).filter(|&(j, _)| agg[j] != u32::MAX) {
                row.push((agg[j], -omega * inv_diag[i] * v * tentative[j]));
            }
        }
        append_merged_row(&mut row, &mut cols, &mut vals);
        offsets.push(cols.len() as u32);
    }
    Csr { rows: n, cols_count: count, offsets, cols, vals }
}

/// Spectral radius of `D⁻¹A` by power iteration from a fixed start (deterministic).
fn spectral_radius(a: &Csr, inv_diag: &[f64]) -> f64 {
    let n = a.rows;
    let mut v: Vec<f64> = (0..n).map(|i| 1.0 + ((i * 7919) % 31) as f64 / 31.0).collect();
    let mut w = vec![0.0; n];
    let mut lambda = 0.0;
    for _ in 0..40 {
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm == 0.0 {
            return 0.0;
        }
        for x in &mut v {
            *x /= norm;
        }
        let vr = &v;
        crate::parallel::for_each_chunk(&mut w, 1, |first, part| {
            for (k, out) in part.iter_mut().enumerate() {
                let i = first + k;
                *out = inv_diag[i] * a.row(i).map(|(j, val)| val * vr[j]).sum::<f64>();
            }
        });
        lambda = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        std::mem::swap(&mut v, &mut w);
    }
    lambda
}

/// Dense Cholesky factor of the (small) matrix; a non-positive pivot (singular direction) gives a zero row.
fn cholesky(a: &Csr) -> Vec<f64> {
    let n = a.rows;
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        for (j, v) in a.row(i) {
            m[i * n + j] = v;
        }
    }
    let scale = (0..n).map(|i| m[i * n + i].abs()).fold(0.0, f64::max);
    for j in 0..n {
        // The inner products with four partial sums (they vectorize; a fixed order, so deterministic).
        let row_j = j * n..j * n + j;
        let d = m[j * n + j] - crate::parallel::dot_serial(&m[row_j.clone()], &m[row_j.clone()]);
        if !(d > 1e-14 * scale) {
            for k in 0..n {
                m[j * n + k] = 0.0;
                m[k * n + j] = if k > j { 0.0 } else { m[k * n + j] };
            }
            m[j * n + j] = 0.0;
            continue;
        }
        let d = d.sqrt();
        m[j * n + j] = d;
        for i in j + 1..n {
            let s = m[i * n + j] - crate::parallel::dot_serial(&m[i * n..i * n + j], &m[row_j.clone()]);
            m[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            m[i * n + j] = 0.0;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1D Laplacian with a small shift (SPD), `n` rows.
    fn chain(n: usize) -> Csr {
        let (mut offsets, mut cols, mut vals) = (vec![0u32], Vec::new(), Vec::new());
        for i in 0..n {
            for j in i.saturating_sub(1)..(i + 2).min(n) {
                cols.push(j as u32);
                vals.push(if i == j { 2.01 } else { -1.0 });
            }
            offsets.push(cols.len() as u32);
        }
        Csr { rows: n, cols_count: n, offsets, cols, vals }
    }

    /// An unsmoothed aggregation's transfer is stored as aggregates and applies with the same bits as its two CSR
    /// matrices; a smoothed one stays as matrices.
    #[test]
    fn aggregate_transfers_apply_as_their_matrices() {
        let a = chain(500);
        let (agg, count) = aggregate(&a);
        let inv_diag: Vec<f64> = a.diagonal().iter().map(|d| 1.0 / d).collect();
        for smooth in [false, true] {
            let p = smoothed_prolongation(&a, &inv_diag, &agg, count, smooth);
            let r = p.transpose();
            let lean = Transfer::new(p.clone(), r.clone());
            assert_eq!(matches!(lean, Transfer::Aggregates { .. }), !smooth);
            let plain = Transfer::Matrices { p, r };
            assert_eq!((lean.fine_rows(), lean.coarse_rows()), (plain.fine_rows(), plain.coarse_rows()));
            let b: Vec<[f64; 3]> =
                (0..500).map(|i| std::array::from_fn(|c| ((i * 13 + c * 7) % 17) as f64 - 8.3)).collect();
            let (mut r1, mut r2) = (vec![[0.0; 3]; count], vec![[0.0; 3]; count]);
            lean.restrict(&b, &mut r1);
            plain.restrict(&b, &mut r2);
            assert_eq!(format!("{r1:?}"), format!("{r2:?}"));
            for i in 0..500 {
                let (mut s1, mut s2) = ([0.5; 3], [0.5; 3]);
                lean.add_prolonged_row(i, &r1, &mut s1);
                plain.add_prolonged_row(i, &r1, &mut s2);
                assert_eq!(s1.map(f64::to_bits), s2.map(f64::to_bits), "row {i}");
            }
        }
    }
}
