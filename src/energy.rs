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

use crate::math::PortableMath;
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
        // Each tet's gradients once (its four faces' rows need them), dropped after the assembly.
        let gradients: Vec<[glam::DVec3; 4]> = (0..mesh.tets.len()).map(|t| mesh.tet_gradients(t)).collect();
        for f in 0..nf {
            row.clear();
            for &t in mesh.face_tets[f].iter().filter(|&&t| t != crate::mesh::NO_TET) {
                let t = t as usize;
                let faces = mesh.tet_faces[t];
                let Some(a) = faces.iter().position(|&x| x as usize == f) else { continue };
                let g = &gradients[t];
                let v = mesh.tet_volumes[t];
                for l in 0..4 {
                    row.push((faces[l], 9.0 * v * g[a].dot(g[l])));
                }
            }
            let start = cols.len();
            crate::multigrid::append_merged_row(&mut row, &mut cols, &mut vals);
            // The diagonal is set to minus the sum of the row's other entries, so that constants are exactly in
            // the null space in floating point too (it is so in exact arithmetic: Σ_l ∇w_l = 0).
            let off: f64 = (start..cols.len()).filter(|&q| cols[q] as usize != f).map(|q| vals[q]).sum();
            if let Some(q) = (start..cols.len()).find(|&q| cols[q] as usize == f) {
                vals[q] = -off;
            }
            row_offsets.push(cols.len() as u32);
        }
        Stiffness { row_offsets, cols, vals }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.row_offsets.len() - 1
    }

    /// `(L f)_i = Σ_{j≠i} L_ij (f_j − f_i)` for nine-vector fields (the difference form: exact for constants).
    #[inline(always)]
    pub fn apply_row(&self, i: usize, f: &[Sh9]) -> Sh9 {
        let mut out = [0.0; 9];
        let fi = &f[i];
        let (s, e) = (self.row_offsets[i] as usize, self.row_offsets[i + 1] as usize);
        for (&j, &w) in self.cols[s..e].iter().zip(&self.vals[s..e]) {
            let fj = &f[j as usize];
            for m in 0..9 {
                // The diagonal term adds w·0.
                out[m] += w * (fj[m] - fi[m]);
            }
        }
        out
    }

    /// `(L f)_i` and the row's share of the quadratic form, `−½ Σ_{j≠i} L_ij ‖f_j − f_i‖² = f_i·(L f)_i` summed
    /// over `i` (the difference form, so a constant field has exactly zero energy).
    #[inline(always)]
    pub fn apply_row_with_energy(&self, i: usize, f: &[Sh9]) -> (Sh9, f64) {
        let out = self.apply_row(i, f);
        (out, sh::dot(&f[i], &out))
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
            smooth_scale: 1.0 / mesh.total_volume.pcbrt(),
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
        for i in 0..f.len() {
            raw_smooth += self.stiffness.apply_row_with_energy(i, f).1;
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
        let (lf, smooth_part) = self.stiffness.apply_row_with_energy(i, f);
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
        self.evaluate_along(&VariablePoint::at(angles), param, sh_scratch, None, grad).0
    }

    /// [`EnergyModel::evaluate_angles`] for rotation increments (`param.bases` set), also writing every node's
    /// rotation `exp(x_i)·bases[i]` to `rotations: [n_f]` (left untouched for aligned boundary nodes), so that an
    /// accepted step needs no recomputation.
    pub fn evaluate_increments(
        &self,
        x: &[f64],
        param: &Parameterization,
        sh_scratch: &mut [Sh9],
        rotations: &mut [glam::DQuat],
        grad: &mut [f64],
    ) -> Energy {
        self.evaluate_along(&VariablePoint::at(x), param, sh_scratch, Some(rotations), grad).0
    }

    /// E_f and its gradient (`grad: [3 n_f]`) at `point` (read per node, so a line search needs no trial vector),
    /// with the directional derivative `grad·point.direction` (0 without a direction) from the same pass. With
    /// `rotations` (rotation increments only, `param.bases` set) every node's rotation `exp(x_i)·bases[i]` is
    /// written there as well (left untouched for aligned boundary nodes).
    pub fn evaluate_along(
        &self,
        point: &VariablePoint,
        param: &Parameterization,
        sh_scratch: &mut [Sh9],
        rotations: Option<&mut [glam::DQuat]>,
        grad: &mut [f64],
    ) -> (Energy, f64) {
        match (rotations, param.bases) {
            (Some(rotations), Some(bases)) => {
                crate::parallel::for_each_chunk_pair(sh_scratch, rotations, 1, |first, shs, rots| {
                    for (k, (out, rot)) in shs.iter_mut().zip(rots.iter_mut()).enumerate() {
                        let i = first + k;
                        let x = point.node(i);
                        if let Some((a, b)) = param.aligned_slot(self, i) {
                            *out = a.sh(b, param.theta(b, &x));
                        } else {
                            *rot = increment_rotation(&x, bases[i]);
                            *out = sh::frame_sh_from_quaternion(*rot);
                        }
                    }
                });
            }
            _ => crate::parallel::for_each_chunk(sh_scratch, 1, |first, part| {
                for (k, out) in part.iter_mut().enumerate() {
                    let i = first + k;
                    *out = param.node_sh(self, i, &point.node(i));
                }
            }),
        }
        let f: &[Sh9] = sh_scratch;
        let generators = sh::sparse_generators();
        let partial = crate::parallel::map_chunks(grad, 3, |first, part| {
            let (mut rs, mut ra, mut gd) = (0.0, 0.0, 0.0);
            for (k, gi) in part.chunks_exact_mut(3).enumerate() {
                let i = first + k;
                let (g, s, a) = self.node_gradient(i, f);
                rs += s;
                ra += a;
                if param.bases.is_some() && param.aligned_slot(self, i).is_none() {
                    // d/dω_k (g·R̂(exp(ω) R) ĥ) = g·G_k f̂ (left-trivialized: exact along x + α d at every α).
                    gi.copy_from_slice(&generators.torque(&g, &f[i]));
                } else {
                    let (d, used) = param.node_sh_with_derivatives(self, i, &point.node(i), &f[i]);
                    for k in 0..3 {
                        gi[k] = if k < used { sh::dot(&g, &d[k]) } else { 0.0 };
                    }
                }
                if let Some(d) = point.direction {
                    gd += gi[0] * d[3 * i] + gi[1] * d[3 * i + 1] + gi[2] * d[3 * i + 2];
                }
            }
            (rs, ra, gd)
        });
        let (rs, ra, gd) = partial.iter().fold((0.0, 0.0, 0.0), |acc, p| (acc.0 + p.0, acc.1 + p.1, acc.2 + p.2));
        (self.finish(rs, ra), gd)
    }
}

/// A point of the optimizer's variables (`[3 n_f]`): `base + step·direction`, a missing `base` or `direction`
/// being zero. Read per node ([`VariablePoint::node`]), so trial points of a line search are never stored.
#[derive(Debug, Clone, Copy)]
pub struct VariablePoint<'a> {
    pub base: Option<&'a [f64]>,
    pub direction: Option<&'a [f64]>,
    pub step: f64,
}

impl<'a> VariablePoint<'a> {
    /// The point `x` itself.
    pub fn at(x: &'a [f64]) -> VariablePoint<'a> {
        VariablePoint { base: Some(x), direction: None, step: 0.0 }
    }

    /// Node `i`'s three variables.
    #[inline]
    pub fn node(&self, i: usize) -> [f64; 3] {
        let mut v = match self.base {
            Some(b) => [b[3 * i], b[3 * i + 1], b[3 * i + 2]],
            None => [0.0; 3],
        };
        if let Some(d) = self.direction {
            for k in 0..3 {
                v[k] += self.step * d[3 * i + k];
            }
        }
        v
    }
}

/// The rotation `exp(x)·base` (`x` a rotation vector about the world axes, radians), renormalized by one Newton
/// step for `1/‖q‖` (`q ← q (3 − ‖q‖²)/2`: no square root or division; the product of unit quaternions is unit to
/// a few ulps, and the step squares that error).
#[inline]
pub fn increment_rotation(x: &[f64], base: glam::DQuat) -> glam::DQuat {
    let q = crate::math::quaternion_from_rotation_vector([x[0], x[1], x[2]]) * base;
    q * (1.5 - 0.5 * q.length_squared())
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
        let (s, c) = (4.0 * theta).psin_cos();
        std::array::from_fn(|m| self.constant[b][m] + s * self.sin[b][m] + c * self.cos[b][m])
    }

    /// The θ whose aligned frame is nearest to the band-4 vector `t`: `argmax_θ t·f̂_b(θ) = atan2(t·S, t·C)/4`.
    pub fn nearest_angle(&self, b: usize, t: &Sh9) -> f64 {
        0.25 * sh::dot(t, &self.sin[b]).patan2(sh::dot(t, &self.cos[b]))
    }

    /// The frame `B_b R_Z(θ)`.
    pub fn rotation(&self, b: usize, theta: f64) -> glam::DMat3 {
        self.bases[b] * glam::DMat3::from_rotation_z(theta)
    }
}

/// A rotation whose third column is the unit vector `n`.
pub fn basis_with_z(n: glam::DVec3) -> glam::DMat3 {
    let helper = if n.x.abs() < 0.6 { glam::DVec3::X } else { glam::DVec3::Y };
    let x = crate::math::normalized(helper - n * n.dot(helper));
    glam::DMat3::from_cols(x, n.cross(x), n)
}

/// How the optimizer's variables map to SH per node (see [`crate::optimize`]). Three variables per node
/// (`x[3i..3i+3]`); a node uses one or three of them.
#[derive(Debug, Clone, Copy, Default)]
pub struct Parameterization<'a> {
    /// ZYZ angles about a reference: per node `R̂0_i ĥ`, with `f̂ = R̂(Φ) R̂0 ĥ`; `None` (and no `bases`) for the
    /// paper's `f̂ = R̂(Φ) ĥ`.
    pub offsets: Option<&'a [Sh9]>,
    /// Rotation increments: the node's frame is `exp(x_i)·bases[i]` (`x_i` a rotation vector about world axes,
    /// `bases` unit quaternions).
    pub bases: Option<&'a [glam::DQuat]>,
    /// Boundary nodes held aligned (one angle `θ = base_angles[b] + x[3i]` for the node `i` of boundary slot `b`),
    /// or `None` for the penalty only.
    pub aligned: Option<&'a AlignedBoundary>,
    /// The angle each aligned boundary node's variable is added to (`[n_b]`, per boundary slot); `None` means 0.
    pub base_angles: Option<&'a [f64]>,
}

impl Parameterization<'_> {
    #[inline]
    fn aligned_slot(&self, model: &EnergyModel, i: usize) -> Option<(&AlignedBoundary, usize)> {
        let a = self.aligned?;
        let slot = model.boundary_slot[i];
        (slot != u32::MAX).then_some((a, slot as usize))
    }

    #[inline]
    fn theta(&self, slot: usize, x: &[f64]) -> f64 {
        self.base_angles.map_or(0.0, |b| b[slot]) + x[0]
    }

    /// `f̂_i` for the node's variables (`x: [3]`).
    #[inline]
    pub fn node_sh(&self, model: &EnergyModel, i: usize, x: &[f64]) -> Sh9 {
        if let Some((a, b)) = self.aligned_slot(model, i) {
            return a.sh(b, self.theta(b, x));
        }
        if let Some(bases) = self.bases {
            return sh::frame_sh_from_quaternion(increment_rotation(x, bases[i]));
        }
        let phi = [x[0], x[1], x[2]];
        match self.offsets {
            None => sh::frame_sh(phi),
            Some(h) => sh::rotate_euler(phi, &h[i]),
        }
    }

    /// `f̂_i` (recomputed, or passed in as `f` where the derivatives only need it), its derivatives with respect to
    /// the node's variables, and how many of the three the node uses.
    #[inline]
    pub fn node_sh_with_derivatives(&self, model: &EnergyModel, i: usize, x: &[f64], f: &Sh9) -> ([Sh9; 3], usize) {
        if let Some((a, b)) = self.aligned_slot(model, i) {
            let (s, c) = (4.0 * self.theta(b, x)).psin_cos();
            let d: Sh9 = std::array::from_fn(|m| 4.0 * (c * a.sin[b][m] - s * a.cos[b][m]));
            return ([d, [0.0; 9], [0.0; 9]], 1);
        }
        if self.bases.is_some() {
            // d/dω_k R̂(exp(ω) R) ĥ = G_k f̂ (left-trivialized: exact along the path x + α d at every α).
            return (sh::generator_products(f), 3);
        }
        let phi = [x[0], x[1], x[2]];
        let (_, d) = match self.offsets {
            None => sh::frame_sh_with_derivatives(phi),
            Some(h) => sh::rotate_euler_with_derivatives(phi, &h[i]),
        };
        (d, 3)
    }
}

/// `E_s(TET_j)` of eq. 11 for every tet (`[n_t]`): `Σ_k ‖Σ_i f̂_{p_i}(k) ∇w_i‖²`, the local residual of Fig. 6.
pub fn tet_smoothness_residuals(mesh: &TetMesh, f: &[Sh9]) -> Vec<f64> {
    mesh.tet_faces
        .iter()
        .enumerate()
        .map(|(t, faces)| {
            let grads = mesh.tet_gradients(t);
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
