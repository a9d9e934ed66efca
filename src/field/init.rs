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
use crate::linalg::cg::ConjugateGradients;
use crate::linalg::{multigrid::Multigrid, Csr};

/// The initialization's linear solve: a system ([`Form`]) under conjugate gradients while solving, then the
/// solution alone.
#[derive(Debug, Clone)]
pub struct LinearInit(Stage);

// One per solve: its size does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Stage {
    Solving { form: Form, cg: ConjugateGradients<9> },
    Solved(Solution),
}

/// Which system is solved, with what only its solve needs.
#[derive(Debug, Clone)]
enum Form {
    /// Per face node ([`LinearInit::new`]), preconditioned by a V-cycle. `align_scale` is `c = w_init / area(∂Ω)`
    /// (the solve's own alignment scale; the model's `align_scale` is not used).
    Faces { align_scale: f64, multigrid: Multigrid },
    /// Per vertex ([`LinearInit::new_on_vertices`]), preconditioned by a V-cycle.
    Vertices { system: VertexSystem, multigrid: Multigrid },
    /// Boundary nodes confined to their aligned subspace ([`LinearInit::new_aligned`]), Jacobi-preconditioned:
    /// `diag` is `s L_ii` per node, `work` an `[n_f]` scratch vector.
    Aligned { boundary: ConstrainedBoundary, diag: Vec<f64>, work: Vec<Sh9> },
}

/// A finished solve.
#[derive(Debug, Clone)]
struct Solution {
    /// One free nine-vector per face node.
    face_values: Vec<Sh9>,
    /// The vertex form's values per vertex (face node `f`'s value is the mean of its three vertices').
    vertex_values: Option<Vec<Sh9>>,
    iterations: usize,
    relative_residual: f64,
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
        let (multigrid, cg) = multigrid_cg(preconditioner_matrix(model, align_scale), b, tolerance, max_iterations);
        LinearInit::solving(model, Form::Faces { align_scale, multigrid }, cg)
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
        let (multigrid, cg) = multigrid_cg(precond, rhs, tolerance, max_iterations);
        let system = VertexSystem { stiffness, boundary, faces: mesh.faces.clone() };
        LinearInit::solving(model, Form::Vertices { system, multigrid }, cg)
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
        let mut b = vec![[0.0; 9]; n];
        apply_system(model, 0.0, &a, &mut b);
        restrict_in_place(model, &cb, &mut b);
        for v in b.iter_mut().flatten() {
            *v = -*v;
        }
        let diag = scaled_diagonal(model);
        let cg = ConjugateGradients::new(
            b,
            &mut |r: &[Sh9], z: &mut [Sh9]| precondition_reduced(model, &diag, r, z),
            tolerance,
            max_iterations,
        );
        // `a` becomes the work vector.
        LinearInit::solving(model, Form::Aligned { boundary: cb, diag, work: a }, cg)
    }

    /// The solve in progress, or already solved when the start meets the stop rule.
    fn solving(model: &EnergyModel, form: Form, cg: ConjugateGradients<9>) -> LinearInit {
        let mut init = LinearInit(Stage::Solving { form, cg });
        init.finish_when_done(model);
        init
    }

    /// Once the CG has stopped: the face-node values from the vertex form's, the aligned form's reduced unknowns
    /// turned into the field `f = E y + a`; the system and the CG vectors dropped.
    fn finish_when_done(&mut self, model: &EnergyModel) {
        let Stage::Solving { cg, .. } = &self.0 else { return };
        if !cg.is_done() {
            return;
        }
        let placeholder = Stage::Solved(Solution {
            face_values: Vec::new(),
            vertex_values: None,
            iterations: 0,
            relative_residual: 0.0,
        });
        let Stage::Solving { form, cg } = std::mem::replace(&mut self.0, placeholder) else { return };
        let (iterations, relative_residual) = (cg.iterations(), cg.relative_residual());
        let x = cg.into_solution();
        let (face_values, vertex_values) = match form {
            Form::Faces { .. } => (x, None),
            Form::Vertices { system, .. } => {
                let face_values = system
                    .faces
                    .iter()
                    .map(|f| {
                        let (a, b, c) = (&x[f[0] as usize], &x[f[1] as usize], &x[f[2] as usize]);
                        std::array::from_fn(|m| (a[m] + b[m] + c[m]) / 3.0)
                    })
                    .collect();
                (face_values, Some(x))
            }
            Form::Aligned { boundary: cb, .. } => {
                let mut x = x;
                for (k, &face) in model.boundary_faces.iter().enumerate() {
                    let y = x[face as usize];
                    x[face as usize] =
                        std::array::from_fn(|m| cb.constant[k][m] + y[0] * cb.sin[k][m] + y[1] * cb.cos[k][m]);
                }
                (x, None)
            }
        };
        self.0 = Stage::Solved(Solution { face_values, vertex_values, iterations, relative_residual });
    }

    /// Whether the relative residual is below the tolerance, or the iteration cap is reached.
    pub fn is_done(&self) -> bool {
        matches!(self.0, Stage::Solved(_))
    }

    /// `‖r‖ / ‖b‖`.
    pub fn relative_residual(&self) -> f64 {
        match &self.0 {
            Stage::Solving { cg, .. } => cg.relative_residual(),
            Stage::Solved(s) => s.relative_residual,
        }
    }

    /// CG iterations done.
    pub fn iterations(&self) -> usize {
        match &self.0 {
            Stage::Solving { cg, .. } => cg.iterations(),
            Stage::Solved(s) => s.iterations,
        }
    }

    /// One PCG iteration.
    pub fn iterate(&mut self, model: &EnergyModel) {
        let Stage::Solving { form, cg } = &mut self.0 else { return };
        match form {
            Form::Faces { align_scale, multigrid } => cg.iterate(
                &mut |p: &[Sh9], q: &mut [Sh9]| apply_system(model, *align_scale, p, q),
                &mut |r: &[Sh9], z: &mut [Sh9]| multigrid.apply(r, z),
            ),
            Form::Vertices { system, multigrid } => cg
                .iterate(&mut |p: &[Sh9], q: &mut [Sh9]| system.apply(p, q), &mut |r: &[Sh9], z: &mut [Sh9]| {
                    multigrid.apply(r, z)
                }),
            Form::Aligned { boundary, diag, work } => cg.iterate(
                &mut |p: &[Sh9], q: &mut [Sh9]| {
                    expand_reduced(model, boundary, p, work);
                    apply_system(model, 0.0, work, q);
                    restrict_in_place(model, boundary, q);
                },
                &mut |r: &[Sh9], z: &mut [Sh9]| precondition_reduced(model, diag, r, z),
            ),
        }
        self.finish_when_done(model);
    }

    /// The current solution (one free nine-vector per face node) once solved; empty while the vertex form is
    /// solving (its iterate lives on the vertices).
    pub fn solution(&self) -> &[Sh9] {
        match &self.0 {
            Stage::Solving { form: Form::Vertices { .. }, .. } => &[],
            Stage::Solving { cg, .. } => cg.solution(),
            Stage::Solved(s) => &s.face_values,
        }
    }

    /// The vertex form's solution, one free nine-vector per mesh vertex, once done (`None` for the face-node
    /// forms): face node `f`'s value in [`LinearInit::solution`] is the mean of its three vertices' values here.
    pub fn vertex_solution(&self) -> Option<&[Sh9]> {
        match &self.0 {
            Stage::Solved(s) => s.vertex_values.as_deref(),
            Stage::Solving { .. } => None,
        }
    }

    /// Takes the solution (as [`LinearInit::solution`]), dropping the solver's work vectors.
    pub fn into_solution(self) -> Vec<Sh9> {
        match self.0 {
            Stage::Solving { form: Form::Vertices { .. }, .. } => Vec::new(),
            Stage::Solving { cg, .. } => cg.into_solution(),
            Stage::Solved(s) => s.face_values,
        }
    }
}

/// The V-cycle hierarchy of `preconditioner` and the CG state for `rhs` it preconditions (the penalty forms).
fn multigrid_cg(
    preconditioner: Csr,
    rhs: Vec<Sh9>,
    tolerance: f64,
    max_iterations: usize,
) -> (Multigrid, ConjugateGradients<9>) {
    let multigrid = Multigrid::new(preconditioner);
    let cg =
        ConjugateGradients::new(rhs, &mut |r: &[Sh9], z: &mut [Sh9]| multigrid.apply(r, z), tolerance, max_iterations);
    (multigrid, cg)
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

/// `g ← Eᵀ g`: interior nodes as they are, boundary nodes `[S_b·g_b, C_b·g_b, 0, …]`.
fn restrict_in_place(model: &EnergyModel, cb: &ConstrainedBoundary, g: &mut [Sh9]) {
    for (k, &face) in model.boundary_faces.iter().enumerate() {
        let v = g[face as usize];
        let mut r = [0.0; 9];
        r[0] = sh::dot(&cb.sin[k], &v);
        r[1] = sh::dot(&cb.cos[k], &v);
        g[face as usize] = r;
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
