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

    /// E_f of the frames `R(Φ_i) · R0_i` and its gradient with respect to the ZYZ angles
    /// (`angles, grad: [3 n_f]`, `[α_i, β_i, γ_i]` per node). `offsets` holds `R̂0_i ĥ` per node, or `None` for the
    /// paper's parameterization `f̂_i = R̂(Φ_i) ĥ`. `sh_scratch: [n_f] Sh9` receives the field's SH.
    pub fn evaluate_angles(
        &self,
        angles: &[f64],
        offsets: Option<&[Sh9]>,
        sh_scratch: &mut [Sh9],
        grad: &mut [f64],
    ) -> Energy {
        let n = sh_scratch.len();
        for i in 0..n {
            let phi = [angles[3 * i], angles[3 * i + 1], angles[3 * i + 2]];
            sh_scratch[i] = match offsets {
                None => sh::frame_sh(phi),
                Some(h) => sh::rotate_euler(phi, &h[i]),
            };
        }
        let f: &[Sh9] = sh_scratch;
        let (mut rs, mut ra) = (0.0, 0.0);
        for i in 0..n {
            let (g, s, a) = self.node_gradient(i, f);
            rs += s;
            ra += a;
            let phi = [angles[3 * i], angles[3 * i + 1], angles[3 * i + 2]];
            let (_, d) = match offsets {
                None => sh::frame_sh_with_derivatives(phi),
                Some(h) => sh::rotate_euler_with_derivatives(phi, &h[i]),
            };
            for k in 0..3 {
                grad[3 * i + k] = sh::dot(&g, &d[k]);
            }
        }
        self.finish(rs, ra)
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
