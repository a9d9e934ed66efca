//! The field energy of the paper, eq. 10–14, and its exact gradients.
//!
//! * Smoothness (eq. 10–12): with the Crouzeix–Raviart basis, `∇f̂(k) = Σ_i f̂_{p_i}(k) ∇w_i` in each tet, so
//!   `E_s = Σ_j V_j Σ_k ‖∇f̂(k)‖² = Σ_k f̂(k)ᵀ L f̂(k)` with the face-node stiffness matrix
//!   `L_il = Σ_{tets ∋ i, l} V ∇w_i·∇w_l` ([`Stiffness`], symmetric positive semi-definite, rows sum to 0).
//! * Alignment (eq. 13): `E_a = Σ_b area_b (a(n_b)·f̂_b − √7)²` with `a(n) = √(4π/9) Y_4(n)` (the addition-theorem
//!   form of eq. 8–9, see [`crate::sh::alignment_row`]).
//! * Total (eq. 14): `E_f = E_s / volume(Ω)^⅓ + w_a · E_a / area(∂Ω)`.
//!
//! [`Energy`] reports both the raw integrals (`raw_smooth = E_s`, `raw_align = E_a`) and the two terms of E_f
//! (`smooth = E_s/V^⅓`, `align = w_a E_a/A`, so `smooth + align = total`).

use crate::mesh::TetMesh;
use crate::sh::{self, Sh9};
use serde::{Deserialize, Serialize};

/// Default alignment weight `w_a` of eq. 14 (the paper's value).
pub const DEFAULT_ALIGNMENT_WEIGHT: f64 = 1e3;

/// The face-node stiffness matrix `L` in CSR form: row `i` holds columns `cols[row_offsets[i]..row_offsets[i+1]]`
/// (ascending) with values `vals[..]`; at most 7 entries a row (a face and the other faces of its one or two tets).
#[derive(Debug, Clone)]
pub struct Stiffness {
    pub row_offsets: Vec<u32>,
    pub cols: Vec<u32>,
    pub vals: Vec<f64>,
}

impl Stiffness {
    /// Assembles `L_il = Σ_tets 9V ∇λ_a·∇λ_b` (a, b the local vertices opposite faces i, l).
    pub fn from_mesh(mesh: &TetMesh) -> Stiffness {
        let nf = mesh.face_count();
        let mut row_offsets = Vec::with_capacity(nf + 1);
        let mut cols = Vec::with_capacity(nf * 7);
        let mut vals = Vec::with_capacity(nf * 7);
        row_offsets.push(0u32);
        let mut row: Vec<(u32, f64)> = Vec::with_capacity(8);
        for f in 0..nf {
            row.clear();
            for &t in mesh.face_tets[f].iter().filter(|&&t| t != crate::mesh::NO_TET) {
                let t = t as usize;
                let faces = mesh.tet_faces[t];
                let Some(a) = faces.iter().position(|&x| x as usize == f) else { continue };
                let g = &mesh.tet_gradients[t];
                let v = mesh.tet_volumes[t];
                for l in 0..4 {
                    row.push((faces[l], 9.0 * v * g[a].dot(g[l])));
                }
            }
            row.sort_by_key(|e| e.0);
            let mut k = 0;
            while k < row.len() {
                let c = row[k].0;
                let mut s = 0.0;
                while k < row.len() && row[k].0 == c {
                    s += row[k].1;
                    k += 1;
                }
                cols.push(c);
                vals.push(s);
            }
            row_offsets.push(cols.len() as u32);
        }
        Stiffness { row_offsets, cols, vals }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.row_offsets.len() - 1
    }

    /// `(L f)_i` for nine-vector fields.
    #[inline]
    pub fn apply_row(&self, i: usize, f: &[Sh9]) -> Sh9 {
        let mut out = [0.0; 9];
        let (s, e) = (self.row_offsets[i] as usize, self.row_offsets[i + 1] as usize);
        for k in s..e {
            let w = self.vals[k];
            let fc = &f[self.cols[k] as usize];
            for m in 0..9 {
                out[m] += w * fc[m];
            }
        }
        out
    }

    /// The diagonal entry `L_ii`.
    pub fn diagonal(&self, i: usize) -> f64 {
        let (s, e) = (self.row_offsets[i] as usize, self.row_offsets[i + 1] as usize);
        (s..e).find(|&k| self.cols[k] as usize == i).map_or(0.0, |k| self.vals[k])
    }
}

/// The energy's two terms and total (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Energy {
    /// `E_s / volume(Ω)^⅓`, the smoothness term of E_f.
    pub smooth: f64,
    /// `w_a E_a / area(∂Ω)`, the alignment term of E_f.
    pub align: f64,
    /// `E_f` (eq. 14).
    pub total: f64,
    /// `E_s` (eq. 12).
    pub raw_smooth: f64,
    /// `E_a` (eq. 13).
    pub raw_align: f64,
}

/// Everything needed to evaluate E_f on one mesh with one `w_a`.
#[derive(Debug, Clone)]
pub struct EnergyModel {
    pub stiffness: Stiffness,
    /// Face index of each boundary face node.
    pub boundary_faces: Vec<u32>,
    /// `a(n_b)` per boundary face node.
    pub boundary_rows: Vec<Sh9>,
    /// `area_b` per boundary face node.
    pub boundary_areas: Vec<f64>,
    /// For every face: its position in `boundary_faces`, or `u32::MAX` for interior faces.
    pub boundary_slot: Vec<u32>,
    /// `1 / volume(Ω)^⅓`.
    pub smooth_scale: f64,
    /// `w_a / area(∂Ω)`.
    pub align_scale: f64,
    pub alignment_weight: f64,
}

impl EnergyModel {
    /// The model of eq. 14 with weight `w_a` on `mesh`.
    pub fn new(mesh: &TetMesh, alignment_weight: f64) -> EnergyModel {
        let mut boundary_slot = vec![u32::MAX; mesh.face_count()];
        for (b, &f) in mesh.boundary_faces.iter().enumerate() {
            boundary_slot[f as usize] = b as u32;
        }
        EnergyModel {
            stiffness: Stiffness::from_mesh(mesh),
            boundary_faces: mesh.boundary_faces.clone(),
            boundary_rows: mesh.boundary_normals.iter().map(|n| sh::alignment_row(n.to_array())).collect(),
            boundary_areas: mesh.boundary_areas.clone(),
            boundary_slot,
            smooth_scale: 1.0 / mesh.total_volume.cbrt(),
            align_scale: if mesh.boundary_area > 0.0 { alignment_weight / mesh.boundary_area } else { 0.0 },
            alignment_weight,
        }
    }

    fn finish(&self, raw_smooth: f64, raw_align: f64) -> Energy {
        let smooth = raw_smooth * self.smooth_scale;
        let align = raw_align * self.align_scale;
        Energy { smooth, align, total: smooth + align, raw_smooth, raw_align }
    }

    /// E_f of a field given by its SH coefficients (`f: [n_f] Sh9`).
    pub fn evaluate(&self, f: &[Sh9]) -> Energy {
        let mut raw_smooth = 0.0;
        for (i, fi) in f.iter().enumerate() {
            raw_smooth += sh::dot(fi, &self.stiffness.apply_row(i, f));
        }
        let mut raw_align = 0.0;
        for (b, &face) in self.boundary_faces.iter().enumerate() {
            let r = sh::dot(&self.boundary_rows[b], &f[face as usize]) - sh::ALIGNED_COEFFICIENT;
            raw_align += self.boundary_areas[b] * r * r;
        }
        self.finish(raw_smooth, raw_align)
    }

    /// `∂E_f/∂f̂_i` and the node's contribution to the raw smoothness integral, `f̂_i·(L f̂)_i`.
    #[inline]
    fn node_gradient(&self, i: usize, f: &[Sh9]) -> (Sh9, f64, f64) {
        let lf = self.stiffness.apply_row(i, f);
        let smooth_part = sh::dot(&f[i], &lf);
        let mut g: Sh9 = std::array::from_fn(|m| 2.0 * self.smooth_scale * lf[m]);
        let mut align_part = 0.0;
        let slot = self.boundary_slot[i];
        if slot != u32::MAX {
            let b = slot as usize;
            let row = &self.boundary_rows[b];
            let r = sh::dot(row, &f[i]) - sh::ALIGNED_COEFFICIENT;
            align_part = self.boundary_areas[b] * r * r;
            let c = 2.0 * self.align_scale * self.boundary_areas[b] * r;
            for m in 0..9 {
                g[m] += c * row[m];
            }
        }
        (g, smooth_part, align_part)
    }

    /// E_f and its gradient with respect to the SH coefficients (`grad: [n_f] Sh9`).
    pub fn evaluate_with_sh_gradient(&self, f: &[Sh9], grad: &mut [Sh9]) -> Energy {
        let (mut rs, mut ra) = (0.0, 0.0);
        for i in 0..f.len() {
            let (g, s, a) = self.node_gradient(i, f);
            grad[i] = g;
            rs += s;
            ra += a;
        }
        self.finish(rs, ra)
    }

    /// E_f of the frames given by `angles` (`[3 n_f]`, three per node) under `param`, and its gradient with respect
    /// to them (`grad: [3 n_f]`; zero in the slots a node does not use). `sh_scratch: [n_f] Sh9` receives the field.
    pub fn evaluate_angles(
        &self,
        angles: &[f64],
        param: &Parameterization,
        sh_scratch: &mut [Sh9],
        grad: &mut [f64],
    ) -> Energy {
        let n = sh_scratch.len();
        for i in 0..n {
            sh_scratch[i] = param.node_sh(self, i, &angles[3 * i..3 * i + 3]);
        }
        let f: &[Sh9] = sh_scratch;
        let (mut rs, mut ra) = (0.0, 0.0);
        for i in 0..n {
            let (g, s, a) = self.node_gradient(i, f);
            rs += s;
            ra += a;
            let (_, d, used) = param.node_sh_with_derivatives(self, i, &angles[3 * i..3 * i + 3]);
            for k in 0..3 {
                grad[3 * i + k] = if k < used { sh::dot(&g, &d[k]) } else { 0.0 };
            }
        }
        self.finish(rs, ra)
    }
}

/// Boundary face nodes held exactly aligned with their normal: `R_b(θ) = B_b R_Z(θ)` with `B_b e_z = n_b`, so one
/// angle per node, and `f̂_b(θ) = A_b + sin 4θ·S_b + cos 4θ·C_b` with `A_b = R̂(B_b) √7 e₄`, `S_b = R̂(B_b) √5 e₀`,
/// `C_b = R̂(B_b) √5 e₈` (the two columns of `R̂_Z(θ) ĥ`). Then `E_a = 0` by construction. Arrays are per boundary
/// slot (`mesh.boundary_faces` order).
#[derive(Debug, Clone)]
pub struct AlignedBoundary {
    pub bases: Vec<glam::DMat3>,
    pub constant: Vec<Sh9>,
    pub sin: Vec<Sh9>,
    pub cos: Vec<Sh9>,
}

impl AlignedBoundary {
    pub fn new(mesh: &TetMesh) -> AlignedBoundary {
        let mut out = AlignedBoundary { bases: Vec::new(), constant: Vec::new(), sin: Vec::new(), cos: Vec::new() };
        for n in &mesh.boundary_normals {
            let b = basis_with_z(*n);
            let euler = crate::frame::euler_from_rotation(&b);
            let e = |k: usize, v: f64| {
                let mut x = [0.0; 9];
                x[k] = v;
                sh::rotate_euler(euler, &x)
            };
            out.constant.push(e(4, 7f64.sqrt()));
            out.sin.push(e(0, 5f64.sqrt()));
            out.cos.push(e(8, 5f64.sqrt()));
            out.bases.push(b);
        }
        out
    }

    /// `f̂_b(θ)` for boundary slot `b`.
    pub fn sh(&self, b: usize, theta: f64) -> Sh9 {
        let (s, c) = (4.0 * theta).sin_cos();
        std::array::from_fn(|m| self.constant[b][m] + s * self.sin[b][m] + c * self.cos[b][m])
    }

    /// The θ whose aligned frame is nearest to the band-4 vector `t`: `argmax_θ t·f̂_b(θ) = atan2(t·S, t·C)/4`.
    pub fn nearest_angle(&self, b: usize, t: &Sh9) -> f64 {
        0.25 * sh::dot(t, &self.sin[b]).atan2(sh::dot(t, &self.cos[b]))
    }

    /// The frame `B_b R_Z(θ)`.
    pub fn rotation(&self, b: usize, theta: f64) -> glam::DMat3 {
        self.bases[b] * glam::DMat3::from_rotation_z(theta)
    }
}

/// A rotation whose third column is the unit vector `n`.
pub fn basis_with_z(n: glam::DVec3) -> glam::DMat3 {
    let helper = if n.x.abs() < 0.6 { glam::DVec3::X } else { glam::DVec3::Y };
    let x = (helper - n * n.dot(helper)).normalize();
    glam::DMat3::from_cols(x, n.cross(x), n)
}

/// How the optimizer's angles map to SH per node (see [`crate::optimize`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct Parameterization<'a> {
    /// Per node `R̂0_i ĥ` (ZYZ angles about a reference rotation), or `None` for `f̂ = R̂(Φ) ĥ`.
    pub offsets: Option<&'a [Sh9]>,
    /// Boundary nodes held aligned (one angle), or `None` for the penalty of eq. 13 only.
    pub aligned: Option<&'a AlignedBoundary>,
}

impl Parameterization<'_> {
    #[inline]
    fn aligned_slot(&self, model: &EnergyModel, i: usize) -> Option<(&AlignedBoundary, usize)> {
        let a = self.aligned?;
        let slot = model.boundary_slot[i];
        (slot != u32::MAX).then_some((a, slot as usize))
    }

    /// `f̂_i` for the node's angles (`phi: [3]`).
    #[inline]
    pub fn node_sh(&self, model: &EnergyModel, i: usize, phi: &[f64]) -> Sh9 {
        if let Some((a, b)) = self.aligned_slot(model, i) {
            return a.sh(b, phi[0]);
        }
        let phi = [phi[0], phi[1], phi[2]];
        match self.offsets {
            None => sh::frame_sh(phi),
            Some(h) => sh::rotate_euler(phi, &h[i]),
        }
    }

    /// `f̂_i`, its derivatives, and how many of the three angles the node uses.
    #[inline]
    pub fn node_sh_with_derivatives(&self, model: &EnergyModel, i: usize, phi: &[f64]) -> (Sh9, [Sh9; 3], usize) {
        if let Some((a, b)) = self.aligned_slot(model, i) {
            let (s, c) = (4.0 * phi[0]).sin_cos();
            let f = a.sh(b, phi[0]);
            let d: Sh9 = std::array::from_fn(|m| 4.0 * (c * a.sin[b][m] - s * a.cos[b][m]));
            return (f, [d, [0.0; 9], [0.0; 9]], 1);
        }
        let phi = [phi[0], phi[1], phi[2]];
        let (f, d) = match self.offsets {
            None => sh::frame_sh_with_derivatives(phi),
            Some(h) => sh::rotate_euler_with_derivatives(phi, &h[i]),
        };
        (f, d, 3)
    }
}

/// `E_s(TET_j)` of eq. 11 for every tet (`[n_t]`): `Σ_k ‖Σ_i f̂_{p_i}(k) ∇w_i‖²`, the local residual of Fig. 6.
pub fn tet_smoothness_residuals(mesh: &TetMesh, f: &[Sh9]) -> Vec<f64> {
    mesh.tet_faces
        .iter()
        .zip(&mesh.tet_gradients)
        .map(|(faces, grads)| {
            let mut total = 0.0;
            for k in 0..9 {
                let mut g = glam::DVec3::ZERO;
                for i in 0..4 {
                    g += -3.0 * grads[i] * f[faces[i] as usize][k];
                }
                total += g.length_squared();
            }
            total
        })
        .collect()
}
