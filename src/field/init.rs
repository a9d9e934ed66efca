//! Initialization (Algorithm 1, first two lines): minimize E_f over free band-4 vectors, then project every node to
//! the nearest cross-frame.
//!
//! Minimizing `s·Σ_k f(k)ᵀ L f(k) + c·Σ_b area_b (a_b·f_b − √7)²` (`s = 1/V^⅓`, `c = w_init/A`) over `f ∈ R^{9 n_f}`
//! gives the sparse symmetric positive (semi-)definite system
//! `(s L ⊗ I₉ + Σ_b c·area_b a_b a_bᵀ) f = Σ_b c·area_b √7 a_b` ([`LinearInit::new`], Algorithm 1 as printed).
//! [`LinearInit::new_on_vertices`] (the solver's default) poses the same minimization over piecewise-linear vector
//! fields on the tets' vertices, about eleven times fewer unknowns, and gives the face nodes the P1 field at their
//! centroids. Both are solved by conjugate gradients preconditioned by one V-cycle of [`crate::linalg::multigrid`] on the
//! scalar matrix `s L + (c/9)·(boundary areas)`, the boundary term averaged over the nine components; the aligned
//! form ([`LinearInit::new_aligned`]) by Jacobi-preconditioned CG. The solve is stepped one CG iteration at a time
//! ([`LinearInit::iterate`]) so that a caller can bound the time of each call. The paper notes that
//! `w_init ≈ 1e−2` gives fewer interior singularities and `≈ 1e2` more.

use crate::field::energy::EnergyModel;
use crate::field::sh::{self, Sh9};
use crate::linalg::{multigrid::Multigrid, Csr};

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
    /// `s L_ii` per node: the aligned form's Jacobi preconditioner (empty for the multigrid-preconditioned forms).
    diag: Vec<f64>,
    /// Boundary nodes held aligned (see [`LinearInit::new_aligned`]), with a work vector; `None` for the penalty form.
    aligned: Option<(ConstrainedBoundary, Vec<Sh9>)>,
    /// Whether `x` has been turned from the reduced unknowns into the field (aligned form, once done).
    expanded: bool,
    iterations: usize,
    tolerance: f64,
    max_iterations: usize,
    /// The V-cycle preconditioner of the penalty forms (see [`crate::linalg::multigrid`]).
    multigrid: Option<Multigrid>,
    /// The vertex form ([`LinearInit::new_on_vertices`]): its operator, and the map to face nodes.
    vertices: Option<VertexSystem>,
    /// The vertex form's solution per vertex, kept once `x` holds the face-node values ([`LinearInit::vertex_solution`]).
    vertex_values: Option<Vec<Sh9>>,
}

/// The initialization's system in the piecewise-linear (P1, per-vertex) space of the same tets:
/// `(s K + c B) x = c√7 Σ_faces (area/3) a_n` per vertex, with `K_pq = Σ_tets V ∇λ_p·∇λ_q` (so `xᵀKx = ∫|∇f|²`,
/// exact for P1 as eq. 10–12 is for Crouzeix–Raviart) and `B` the exact alignment term of eq. 13 integrated over
/// each boundary face: `∫_face (a_n·f)² = area/12 · Σ_pq (1 + δ_pq) (a_n·x_p)(a_n·x_q)`.
#[derive(Debug, Clone)]
struct VertexSystem {
    /// `s K` (CSR over vertices).
    stiffness: Csr,
    /// Per boundary face: its vertices, `a(n)` and `c · area`.
    boundary: Vec<([u32; 3], Sh9, f64)>,
    /// Vertices of every face (for the face-node values, the P1 field at the face centroids).
    faces: Vec<[u32; 3]>,
}

impl VertexSystem {
    fn apply(&self, x: &[Sh9], out: &mut [Sh9]) {
        crate::linalg::csr::spmv(&self.stiffness, x, out);
        for (verts, a, weight) in &self.boundary {
            let t = verts.map(|v| sh::dot(a, &x[v as usize]));
            let sum = t[0] + t[1] + t[2];
            for (k, &v) in verts.iter().enumerate() {
                let u = weight / 12.0 * (sum + t[k]);
                for m in 0..9 {
                    out[v as usize][m] += u * a[m];
                }
            }
        }
    }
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
        let mut z = vec![[0.0; 9]; n];
        let multigrid = Multigrid::new(preconditioner_matrix(model, align_scale));
        multigrid.apply(&b, &mut z);
        let mut init = LinearInit::start(b, z, Vec::new(), align_scale, None, tolerance, max_iterations);
        init.multigrid = Some(multigrid);
        init
    }

    /// The same initialization solved in the P1 space of the mesh's vertices (see `VertexSystem`): about eleven
    /// times fewer unknowns than face nodes, so a fraction of the time and memory of [`LinearInit::new`]; the face
    /// nodes then take the P1 field at their centroids, the average of the face's three vertex vectors. (A
    /// deviation from Algorithm 1, which solves over face nodes; the projection and optimization that follow are
    /// the same.)
    pub fn new_on_vertices(
        model: &EnergyModel,
        mesh: &crate::geometry::mesh::TetMesh,
        w_init: f64,
        tolerance: f64,
        max_iterations: usize,
    ) -> LinearInit {
        let align_scale = model.align_scale / model.alignment_weight * w_init;
        let nv = mesh.vertices.len();
        let s = model.smooth_scale;
        let mut boundary = Vec::with_capacity(model.boundary_faces.len());
        let mut lumped = vec![0.0; nv];
        let mut rhs = vec![[0.0; 9]; nv];
        for (k, &face) in model.boundary_faces.iter().enumerate() {
            let verts = mesh.faces[face as usize];
            let weight = align_scale * model.boundary_areas[k];
            let a = model.boundary_rows[k];
            for &v in &verts {
                lumped[v as usize] += weight / 3.0;
                for m in 0..9 {
                    rhs[v as usize][m] += weight / 3.0 * sh::ALIGNED_COEFFICIENT * a[m];
                }
            }
            boundary.push((verts, a, weight));
        }
        let stiffness = vertex_stiffness(mesh, s);
        // Preconditioner: s K + (c/9)·(lumped boundary mass), the boundary term averaged over the nine components.
        let mut precond = stiffness.clone();
        for (i, &m) in lumped.iter().enumerate() {
            precond.add_to_diagonal(i, m / 9.0);
        }
        let multigrid = Multigrid::new(precond);
        let mut z = vec![[0.0; 9]; nv];
        multigrid.apply(&rhs, &mut z);
        let mut init = LinearInit::start(rhs, z, Vec::new(), align_scale, None, tolerance, max_iterations);
        init.multigrid = Some(multigrid);
        init.vertices = Some(VertexSystem { stiffness, boundary, faces: mesh.faces.clone() });
        init
    }

    /// The CG state at `x = 0` for the right-hand side `b`, with `z` its preconditioned residual.
    fn start(
        b: Vec<Sh9>,
        z: Vec<Sh9>,
        diag: Vec<f64>,
        align_scale: f64,
        aligned: Option<(ConstrainedBoundary, Vec<Sh9>)>,
        tolerance: f64,
        max_iterations: usize,
    ) -> LinearInit {
        let n = b.len();
        let rhs_norm = norm_all(&b);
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
            aligned,
            expanded: false,
            multigrid: None,
            vertices: None,
            vertex_values: None,
        }
    }

    /// The initialization with boundary nodes held exactly aligned, as Ray, Sokolov and Lévy (2016) do: each
    /// boundary node's vector is confined to `f_b = A_b + c_s S_b + c_c C_b` (the aligned subspace of
    /// [`crate::field::energy::AlignedBoundary`]; its two coefficients are the unknowns there), and `s·Σ_k f(k)ᵀ L f(k)`
    /// is minimized over the interior vectors and those coefficients. The reduced system is SPD; CG with a Jacobi
    /// preconditioner. [`LinearInit::solution`] then holds the field (with `A_b` added back).
    pub fn new_aligned(
        model: &EnergyModel,
        boundary: &crate::field::energy::AlignedBoundary,
        tolerance: f64,
        max_iterations: usize,
    ) -> LinearInit {
        let n = model.stiffness.rows();
        let cb = ConstrainedBoundary {
            constant: boundary.constant.clone(),
            sin: boundary.sin.clone(),
            cos: boundary.cos.clone(),
        };
        // b = −Eᵀ s L a, with a = A_b on the boundary.
        let mut a = vec![[0.0; 9]; n];
        for (k, &face) in model.boundary_faces.iter().enumerate() {
            a[face as usize] = cb.constant[k];
        }
        let mut la = vec![[0.0; 9]; n];
        apply_system(model, 0.0, &a, &mut la);
        drop(a);
        let mut b = vec![[0.0; 9]; n];
        restrict(model, &cb, &la, &mut b);
        for v in b.iter_mut().flatten() {
            *v = -*v;
        }
        let diag = scaled_diagonal(model);
        let mut z = vec![[0.0; 9]; n];
        precondition_reduced(model, &diag, &b, &mut z);
        let mut init = LinearInit::start(b, z, diag, 0.0, Some((cb, la)), tolerance, max_iterations);
        init.expand_when_done(model);
        init
    }

    /// Aligned form: once done, turns the reduced unknowns into the field `f = E y + a`.
    fn expand_when_done(&mut self, model: &EnergyModel) {
        if self.expanded || !self.is_done() {
            return;
        }
        if let Some(vs) = self.vertices.take() {
            let x = &self.x;
            let face_values = vs
                .faces
                .iter()
                .map(|f| {
                    let (a, b, c) = (&x[f[0] as usize], &x[f[1] as usize], &x[f[2] as usize]);
                    std::array::from_fn(|m| (a[m] + b[m] + c[m]) / 3.0)
                })
                .collect();
            self.vertex_values = Some(std::mem::replace(&mut self.x, face_values));
            self.multigrid = None;
            self.release_work_vectors();
        }
        if let Some((cb, _)) = &self.aligned {
            for (k, &face) in model.boundary_faces.iter().enumerate() {
                let y = self.x[face as usize];
                self.x[face as usize] =
                    std::array::from_fn(|m| cb.constant[k][m] + y[0] * cb.sin[k][m] + y[1] * cb.cos[k][m]);
            }
            self.aligned = None;
            self.release_work_vectors();
        }
        self.expanded = true;
    }

    /// Drops the CG vectors once the solution is final.
    fn release_work_vectors(&mut self) {
        self.r = Vec::new();
        self.z = Vec::new();
        self.p = Vec::new();
        self.q = Vec::new();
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
        match &mut self.aligned {
            Some((cb, work)) => {
                expand_reduced(model, cb, &self.p, work);
                apply_system(model, 0.0, work, &mut self.q);
                let lf = std::mem::take(&mut self.q);
                let mut out = std::mem::take(work);
                restrict(model, cb, &lf, &mut out);
                self.q = out;
                *work = lf;
            }
            None => match &self.vertices {
                Some(vs) => vs.apply(&self.p, &mut self.q),
                None => apply_system(model, self.align_scale, &self.p, &mut self.q),
            },
        }
        let pq = dot_all(&self.p, &self.q);
        if !(pq > 0.0) {
            // Direction in the null space: the consistent system is solved as far as it can be.
            self.iterations = self.max_iterations;
            self.expand_when_done(model);
            return;
        }
        let alpha = self.rz / pq;
        axpy(&mut self.x, alpha, &self.p);
        axpy(&mut self.r, -alpha, &self.q);
        match &self.multigrid {
            Some(mg) => mg.apply(&self.r, &mut self.z),
            None => precondition_reduced(model, &self.diag, &self.r, &mut self.z),
        }
        let rz_new = dot_all(&self.r, &self.z);
        let beta = rz_new / self.rz;
        self.rz = rz_new;
        let z = &self.z;
        crate::parallel::for_each_chunk(&mut self.p, 1, |first, part| {
            for (k, p) in part.iter_mut().enumerate() {
                let zi = &z[first + k];
                for m in 0..9 {
                    p[m] = zi[m] + beta * p[m];
                }
            }
        });
        self.residual_norm = norm_all(&self.r);
        self.iterations += 1;
        self.expand_when_done(model);
    }

    /// The current solution (one free nine-vector per face node).
    pub fn solution(&self) -> &[Sh9] {
        &self.x
    }

    /// The vertex form's solution, one free nine-vector per mesh vertex, once done (`None` for the face-node
    /// forms): face node `f`'s value in [`LinearInit::solution`] is the mean of its three vertices' values here.
    pub fn vertex_solution(&self) -> Option<&[Sh9]> {
        self.vertex_values.as_deref()
    }

    /// Takes the solution, dropping the solver's work vectors.
    pub fn into_solution(self) -> Vec<Sh9> {
        self.x
    }
}

/// The scalar matrix whose V-cycle preconditions the penalty form: `s L + (c/9) diag(area_b)` — the system's
/// boundary term `c·area_b a_b a_bᵀ` replaced by its average over the nine components (`‖a_b‖ = 1`), so that one
/// hierarchy serves all nine.
fn preconditioner_matrix(model: &EnergyModel, align_scale: f64) -> Csr {
    let mut a = model.stiffness.to_csr();
    for v in &mut a.vals {
        *v *= model.smooth_scale;
    }
    for (b, &face) in model.boundary_faces.iter().enumerate() {
        a.add_to_diagonal(face as usize, align_scale * model.boundary_areas[b] / 9.0);
    }
    a
}

/// Index of the local vertex pair `(a, b)` among a tet's ten distinct P1 stiffness entries (symmetric).
const VERTEX_PAIR: [[usize; 4]; 4] = [[0, 1, 2, 3], [1, 4, 5, 6], [2, 5, 7, 8], [3, 6, 8, 9]];

/// `s K` over the mesh's vertices, `K_pq = Σ_tets V ∇λ_p·∇λ_q` (CSR, columns ascending), assembled row by row from
/// each vertex's tets: a row's entries are summed in tet order (`0 + v₁ + v₂ + …`), the sums an assembly by
/// triplets in tet order forms, without the triplets (16 a tet, held twice while sorted by row); what is held
/// meanwhile is each tet's ten entries and the vertices' tets.
fn vertex_stiffness(mesh: &crate::geometry::mesh::TetMesh, s: f64) -> Csr {
    let nv = mesh.vertices.len();
    let entries: Vec<[f64; 10]> = (0..mesh.tets.len())
        .map(|t| {
            let g = mesh.tet_gradients(t);
            let v = mesh.tet_volumes[t];
            let mut e = [0.0; 10];
            for a in 0..4 {
                for b in a..4 {
                    e[VERTEX_PAIR[a][b]] = s * v * g[a].dot(g[b]);
                }
            }
            e
        })
        .collect();
    // Each vertex's tets, ascending.
    let mut starts = vec![0usize; nv + 1];
    for tet in &mesh.tets {
        for &p in tet {
            starts[p as usize + 1] += 1;
        }
    }
    for p in 0..nv {
        starts[p + 1] += starts[p];
    }
    let mut next = starts.clone();
    let mut vertex_tets = vec![0u32; starts[nv]];
    for (t, tet) in mesh.tets.iter().enumerate() {
        for &p in tet {
            vertex_tets[next[p as usize]] = t as u32;
            next[p as usize] += 1;
        }
    }
    drop(next);
    // Duplicates summed into a dense accumulator, then the row's distinct columns sorted.
    let mut offsets = vec![0u32; nv + 1];
    let (mut cols, mut vals) = (Vec::new(), Vec::new());
    let (mut sum, mut last_row) = (vec![0.0f64; nv], vec![u32::MAX; nv]);
    let mut touched: Vec<u32> = Vec::new();
    for p in 0..nv {
        touched.clear();
        for &t in &vertex_tets[starts[p]..starts[p + 1]] {
            let tet = &mesh.tets[t as usize];
            let Some(a) = tet.iter().position(|&q| q as usize == p) else { continue };
            for (b, &q) in tet.iter().enumerate() {
                let qi = q as usize;
                if last_row[qi] != p as u32 {
                    last_row[qi] = p as u32;
                    sum[qi] = 0.0;
                    touched.push(q);
                }
                sum[qi] += entries[t as usize][VERTEX_PAIR[a][b]];
            }
        }
        touched.sort_unstable();
        for &q in &touched {
            cols.push(q);
            vals.push(sum[q as usize]);
        }
        offsets[p + 1] = cols.len() as u32;
    }
    Csr { rows: nv, cols_count: nv, offsets, cols, vals }
}

fn apply_system(model: &EnergyModel, align_scale: f64, x: &[Sh9], out: &mut [Sh9]) {
    let s = model.smooth_scale;
    crate::parallel::for_each_chunk(out, 1, |first, part| {
        for (k, o) in part.iter_mut().enumerate() {
            let lx = model.stiffness.apply_row(first + k, x);
            *o = std::array::from_fn(|m| s * lx[m]);
        }
    });
    for (k, &face) in model.boundary_faces.iter().enumerate() {
        let f = face as usize;
        let row = &model.boundary_rows[k];
        let c = align_scale * model.boundary_areas[k] * sh::dot(row, &x[f]);
        for m in 0..9 {
            out[f][m] += c * row[m];
        }
    }
}

/// `s L_ii` per node (1 where a node has no stiffness, which only a degenerate mesh could give).
fn scaled_diagonal(model: &EnergyModel) -> Vec<f64> {
    (0..model.stiffness.rows())
        .map(|i| {
            let d = model.smooth_scale * model.stiffness.diagonal(i);
            if d > 0.0 {
                d
            } else {
                1.0
            }
        })
        .collect()
}

/// The aligned subspace of each boundary slot: `f_b = constant + c_s·sin + c_c·cos`.
#[derive(Debug, Clone)]
struct ConstrainedBoundary {
    constant: Vec<Sh9>,
    sin: Vec<Sh9>,
    cos: Vec<Sh9>,
}

/// `E y`: interior nodes as they are, boundary nodes `c_s S_b + c_c C_b` from `y_b = [c_s, c_c, 0, …]`.
fn expand_reduced(model: &EnergyModel, cb: &ConstrainedBoundary, y: &[Sh9], out: &mut [Sh9]) {
    out.copy_from_slice(y);
    for (k, &face) in model.boundary_faces.iter().enumerate() {
        let v = y[face as usize];
        out[face as usize] = std::array::from_fn(|m| v[0] * cb.sin[k][m] + v[1] * cb.cos[k][m]);
    }
}

/// `Eᵀ g`: interior nodes as they are, boundary nodes `[S_b·g_b, C_b·g_b, 0, …]`.
fn restrict(model: &EnergyModel, cb: &ConstrainedBoundary, g: &[Sh9], out: &mut [Sh9]) {
    out.copy_from_slice(g);
    for (k, &face) in model.boundary_faces.iter().enumerate() {
        let v = g[face as usize];
        let mut r = [0.0; 9];
        r[0] = sh::dot(&cb.sin[k], &v);
        r[1] = sh::dot(&cb.cos[k], &v);
        out[face as usize] = r;
    }
}

/// Jacobi on the reduced system: `s L_ii` per interior component, `5 s L_bb` for the two boundary coefficients
/// (`|S_b|² = |C_b|² = 5`).
fn precondition_reduced(model: &EnergyModel, diag: &[f64], r: &[Sh9], z: &mut [Sh9]) {
    for i in 0..r.len() {
        z[i] = std::array::from_fn(|m| r[i][m] / diag[i]);
    }
    for &face in &model.boundary_faces {
        let i = face as usize;
        let d = 5.0 * diag[i];
        let mut v = [0.0; 9];
        v[0] = r[i][0] / d;
        v[1] = r[i][1] / d;
        z[i] = v;
    }
}

fn dot_all(a: &[Sh9], b: &[Sh9]) -> f64 {
    crate::parallel::sum_range(a.len(), |i| sh::dot(&a[i], &b[i]))
}

/// `y ← y + α x`.
fn axpy(y: &mut [Sh9], alpha: f64, x: &[Sh9]) {
    crate::parallel::for_each_chunk(y, 1, |first, part| {
        for (k, v) in part.iter_mut().enumerate() {
            let xi = &x[first + k];
            for m in 0..9 {
                v[m] += alpha * xi[m];
            }
        }
    });
}

fn norm_all(a: &[Sh9]) -> f64 {
    dot_all(a, a).sqrt()
}
