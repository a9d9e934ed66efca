//! The field energy of the paper, eq. 10–14, and its exact gradients.
//!
//! * Smoothness (eq. 10–12): with the Crouzeix–Raviart basis, `∇f̂(k) = Σ_i f̂_{p_i}(k) ∇w_i` in each tet, so
//!   `E_s = Σ_j V_j Σ_k ‖∇f̂(k)‖² = Σ_k f̂(k)ᵀ L f̂(k)` with the face-node stiffness matrix
//!   `L_il = Σ_{tets ∋ i, l} V ∇w_i·∇w_l` ([`Stiffness`], symmetric positive semi-definite, rows sum to 0).
//! * Alignment (eq. 13): `E_a = Σ_b area_b (a(n_b)·f̂_b − √7)²` with `a(n) = √(4π/9) Y_4(n)` (the addition-theorem
//!   form of eq. 8–9, see [`crate::field::sh::alignment_row`]).
//! * Total (eq. 14): `E_f = E_s / volume(Ω)^⅓ + w_a · E_a / area(∂Ω)`.
//!
//! [`Energy`] reports both the raw integrals (`raw_smooth = E_s`, `raw_align = E_a`) and the two terms of E_f
//! (`smooth = E_s/V^⅓`, `align = w_a E_a/A`, so `smooth + align = total`).

use crate::field::sh::{self, Sh9};
use crate::geometry::math::PortableMath;
use crate::geometry::mesh::TetMesh;
use crate::linalg::Csr;
use glam::DMat3;
use serde::{Deserialize, Serialize};

/// Default alignment weight `w_a` of eq. 14 (the paper's value).
pub const DEFAULT_ALIGNMENT_WEIGHT: f64 = 1e3;

/// The face-node stiffness matrix `L`, stored per tet (matrix-free): each tet's six off-diagonal entries
/// `L_il = 9V ∇λ_a·∇λ_b` (a face pair shares exactly one tet, so each entry is one tet's term), the diagonal being
/// minus the sum of its row's other entries. Rows are formed on the fly in ascending column order — the same
/// entries, in the same order, as the CSR matrix [`Stiffness::to_csr`] assembles (so products are bit-identical to
/// a CSR product), in 64 bytes a tet and 10 a face node instead of the CSR's ~88 a face node (at most 7 entries a
/// row), in about the same time per product (`cargo run --release --example stiffness_bench -- MESH` compares them).
#[derive(Debug, Clone)]
pub struct Stiffness {
    /// `[n_f]`: the one or two tets of each face node ([`crate::geometry::mesh::NO_TET`] in the second slot on the boundary),
    /// in this structure's own tet numbering (the mesh's tets in order of first appearance along the faces).
    face_tets: Vec<[u32; 2]>,
    /// `[n_t]`: each tet's four face nodes, ascending.
    tet_faces: Vec<[u32; 4]>,
    /// `[n_t] [6]`: the entries of each tet's face pairs `(0,1), (0,2), (0,3), (1,2), (1,3), (2,3)` (positions in
    /// `tet_faces`).
    tet_weights: Vec<[f64; 6]>,
    /// `[n_f]`: how interior row `i`'s entries sit in its two tets: `a₀ | a₁ << 2 | mask << 4` with `a₀, a₁` the
    /// row's positions in `face_tets[i]`'s tets and bit `k` of `mask` set when the row's `k`-th entry (ascending
    /// column) comes from the second; [`ROW_LAYOUTS`] turns it into positions. Unused (0) on the boundary.
    row_codes: Vec<u16>,
}

/// Index in a tet's six weights of the pair of local positions `(a, b)`, `a ≠ b` (the diagonal slot unused).
const PAIR: [[usize; 4]; 4] = [[6, 0, 1, 2], [0, 6, 3, 4], [1, 3, 6, 5], [2, 4, 5, 6]];

/// The position of face `i` among a tet's four faces (ascending).
#[inline(always)]
fn position_in(faces: &[u32; 4], i: u32) -> usize {
    (faces[1] <= i) as usize + (faces[2] <= i) as usize + (faces[3] <= i) as usize
}

/// The other three local positions of each position, ascending.
const OTHERS: [[usize; 3]; 4] = [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]];

/// For each row code (see `Stiffness::row_codes`), byte `k` locates the row's `k`-th entry: its column's position in
/// the two tets' `tet_faces` concatenated (bits 0–2), its weight's in their `tet_weights` concatenated (bits 3–6).
const ROW_LAYOUTS: [u64; 1024] = {
    let mut table = [0u64; 1024];
    let mut code = 0;
    while code < 1024 {
        let (a, mask) = ([code & 3, (code >> 2) & 3], code >> 4);
        let (mut taken, mut k, mut layout) = ([0usize; 2], 0, 0u64);
        while k < 6 {
            let tet = (mask >> k) & 1;
            if taken[tet] < 3 {
                let l = OTHERS[a[tet]][taken[tet]];
                layout |= ((4 * tet + l) as u64 | ((6 * tet + PAIR[a[tet]][l]) as u64) << 3) << (8 * k);
                taken[tet] += 1;
            }
            k += 1;
        }
        table[code] = layout;
        code += 1;
    }
    table
};

impl Stiffness {
    /// Assembles `L_il = Σ_tets 9V ∇λ_a·∇λ_b` (a, b the local vertices opposite faces i, l).
    pub fn from_mesh(mesh: &TetMesh) -> Stiffness {
        use crate::geometry::mesh::NO_TET;
        // Tets renumbered in order of first appearance along the faces (which follow a Morton curve), so that a
        // row's tets are near the previous row's in memory (in the input's order they are scattered, and the gathers miss the cache).
        let mut renumbered = vec![NO_TET; mesh.tets.len()];
        let mut order = Vec::with_capacity(mesh.tets.len());
        let face_tets = mesh
            .face_tets
            .iter()
            .map(|pair| {
                pair.map(|t| {
                    if t == NO_TET {
                        return NO_TET;
                    }
                    if renumbered[t as usize] == NO_TET {
                        renumbered[t as usize] = order.len() as u32;
                        order.push(t as usize);
                    }
                    renumbered[t as usize]
                })
            })
            .collect();
        let mut tet_faces = Vec::with_capacity(order.len());
        let mut tet_weights = Vec::with_capacity(order.len());
        for &t in &order {
            let g = mesh.tet_gradients(t);
            let v = mesh.tet_volumes[t];
            // Local vertex order sorted by face index (faces opposite the vertices).
            let mut local = [0usize, 1, 2, 3];
            local.sort_by_key(|&k| mesh.tet_faces[t][k]);
            tet_faces.push(local.map(|k| mesh.tet_faces[t][k]));
            let mut w = [0.0; 6];
            for a in 0..4 {
                for b in a + 1..4 {
                    w[PAIR[a][b]] = 9.0 * v * g[local[a]].dot(g[local[b]]);
                }
            }
            tet_weights.push(w);
        }
        let mut stiffness = Stiffness { face_tets, tet_faces, tet_weights, row_codes: Vec::new() };
        stiffness.row_codes = (0..stiffness.rows())
            .map(|i| {
                let [t0, t1] = stiffness.face_tets[i];
                if t1 == NO_TET {
                    return 0;
                }
                let pos = |t: u32| position_in(&stiffness.tet_faces[t as usize], i as u32);
                // The six entries' columns, sorted, recording which tet each came from.
                let (a0, a1) = (pos(t0), pos(t1));
                let mut entries = [(0u32, 0u16); 6];
                for (tet, (t, a)) in [(t0, a0), (t1, a1)].into_iter().enumerate() {
                    let faces = stiffness.tet_faces[t as usize];
                    for (k, l) in OTHERS[a].into_iter().enumerate() {
                        entries[3 * tet + k] = (faces[l], tet as u16);
                    }
                }
                entries.sort_unstable_by_key(|e| e.0);
                let mask = entries.iter().enumerate().fold(0u16, |acc, (k, e)| acc | e.1 << k);
                a0 as u16 | (a1 as u16) << 2 | mask << 4
            })
            .collect();
        stiffness
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.face_tets.len()
    }

    /// Tet `t`'s three entries `(l, L_il)` of row `i` (a face of `t`), ascending in `l`.
    #[inline(always)]
    fn tet_entries(&self, t: usize, i: u32) -> [(u32, f64); 3] {
        let faces = &self.tet_faces[t];
        let w = &self.tet_weights[t];
        let a = position_in(faces, i);
        OTHERS[a].map(|l| (faces[l], w[PAIR[a][l]]))
    }

    /// The off-diagonal entries `(j, L_ij)` of row `i`, ascending in `j` (`[..count]` of the array; 3 or 6).
    #[inline(always)]
    pub(crate) fn off_diagonal_row(&self, i: usize) -> ([(u32, f64); 6], usize) {
        let mut row = [(0u32, 0.0); 6];
        let [t0, t1] = self.face_tets[i];
        if t1 == crate::geometry::mesh::NO_TET {
            let a = self.tet_entries(t0 as usize, i as u32);
            row[..3].copy_from_slice(&a);
            return (row, 3);
        }
        let (f0, f1) = (&self.tet_faces[t0 as usize], &self.tet_faces[t1 as usize]);
        let (w0, w1) = (&self.tet_weights[t0 as usize], &self.tet_weights[t1 as usize]);
        let faces = [f0[0], f0[1], f0[2], f0[3], f1[0], f1[1], f1[2], f1[3]];
        let w =
            [w0[0], w0[1], w0[2], w0[3], w0[4], w0[5], w1[0], w1[1], w1[2], w1[3], w1[4], w1[5], 0.0, 0.0, 0.0, 0.0];
        let code = ROW_LAYOUTS[self.row_codes[i] as usize];
        for (k, slot) in row.iter_mut().enumerate() {
            let c = (code >> (8 * k)) as usize;
            *slot = (faces[c & 7], w[(c >> 3) & 15]);
        }
        (row, 6)
    }

    /// `(L f)_i = Σ_{j≠i} L_ij (f_j − f_i)` for nine-vector fields (the difference form: exact for constants).
    #[inline(always)]
    pub fn apply_row(&self, i: usize, f: &[Sh9]) -> Sh9 {
        let mut out = [0.0; 9];
        let fi = &f[i];
        let (row, count) = self.off_diagonal_row(i);
        for &(j, w) in &row[..count] {
            let fj = &f[j as usize];
            for m in 0..9 {
                out[m] += w * (fj[m] - fi[m]);
            }
        }
        out
    }

    /// `(L f)_i` and the row's share of the quadratic form, `−½ Σ_{j≠i} L_ij ‖f_j − f_i‖² = f_i·(L f)_i` summed
    /// over `i` (the difference form, so a constant field has exactly zero energy).
    #[inline(always)]
    pub(crate) fn apply_row_with_energy(&self, i: usize, f: &[Sh9]) -> (Sh9, f64) {
        let out = self.apply_row(i, f);
        (out, sh::dot(&f[i], &out))
    }

    /// The diagonal entry `L_ii = −Σ_{j≠i} L_ij`, so that constants are exactly in the null space in floating point
    /// too (it is so in exact arithmetic: `Σ_l ∇w_l = 0`).
    pub fn diagonal(&self, i: usize) -> f64 {
        let (row, count) = self.off_diagonal_row(i);
        -row[..count].iter().map(|e| e.1).sum::<f64>()
    }

    /// The matrix in CSR form (`[n_f]` rows, columns ascending, the diagonal stored).
    pub fn to_csr(&self) -> Csr {
        self.to_csr_where(|_, _| true)
    }

    /// [`Stiffness::to_csr`] keeping only the off-diagonal entries `(i, j)` with `keep(i, j)` (the diagonal, that of
    /// `L`, always).
    pub(crate) fn to_csr_where(&self, keep: impl Fn(usize, usize) -> bool) -> Csr {
        let n = self.rows();
        let mut offsets = Vec::with_capacity(n + 1);
        let mut cols = Vec::with_capacity(7 * n);
        let mut vals = Vec::with_capacity(7 * n);
        offsets.push(0u32);
        for i in 0..n {
            let (row, count) = self.off_diagonal_row(i);
            let row = &row[..count];
            let diagonal = -row.iter().map(|e| e.1).sum::<f64>();
            let split = row.partition_point(|e| (e.0 as usize) < i);
            let kept = |e: &&(u32, f64)| keep(i, e.0 as usize);
            for &(j, w) in row[..split].iter().filter(kept) {
                cols.push(j);
                vals.push(w);
            }
            cols.push(i as u32);
            vals.push(diagonal);
            for &(j, w) in row[split..].iter().filter(kept) {
                cols.push(j);
                vals.push(w);
            }
            offsets.push(cols.len() as u32);
        }
        cols.shrink_to_fit();
        vals.shrink_to_fit();
        Csr { rows: n, cols_count: n, offsets, cols, vals }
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

    /// [`EnergyModel::evaluate_angles`] for rotation increments ([`NodeVariables::Increments`]), also writing every node's
    /// rotation `exp(x_i)·bases[i]` to `rotations: [n_f]` (left untouched for aligned boundary nodes). It computes
    /// the nodes one at a time, without the batches of `evaluate_angles`' path (the solver's), which the tests
    /// check against it.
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
    /// `rotations` (rotation increments only, [`NodeVariables::Increments`]) every node's rotation `exp(x_i)·bases[i]` is
    /// written there as well (left untouched for aligned boundary nodes).
    pub fn evaluate_along(
        &self,
        point: &VariablePoint,
        param: &Parameterization,
        sh_scratch: &mut [Sh9],
        rotations: Option<&mut [glam::DQuat]>,
        grad: &mut [f64],
    ) -> (Energy, f64) {
        match (rotations, param.variables) {
            (Some(rotations), NodeVariables::Increments { bases, .. }) => {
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
            (None, NodeVariables::Increments { bases, .. }) => {
                // Rotation increments, in batches of `sh::LANES` nodes: the batch's rotations and their SH at once
                // (vectorized; the aligned boundary nodes' lanes left at zero and unused).
                crate::parallel::for_each_chunk(sh_scratch, 1, |first, part| {
                    for (b, batch) in part.chunks_mut(sh::LANES).enumerate() {
                        let start = first + b * sh::LANES;
                        let (mut x, mut base) = ([[0.0; sh::LANES]; 3], [[0.0; sh::LANES]; 4]);
                        let mut rotating = [false; sh::LANES];
                        for (l, out) in batch.iter_mut().enumerate() {
                            let i = start + l;
                            let xi = point.node(i);
                            if let Some((a, slot)) = param.aligned_slot(self, i) {
                                *out = a.sh(slot, param.theta(slot, &xi));
                            } else {
                                let r = bases[i];
                                (x[0][l], x[1][l], x[2][l]) = (xi[0], xi[1], xi[2]);
                                (base[0][l], base[1][l], base[2][l], base[3][l]) = (r.x, r.y, r.z, r.w);
                                rotating[l] = true;
                            }
                        }
                        let f = sh::frame_sh_from_quaternion_lanes(&increment_rotation_lanes(&x, &base).0);
                        for (l, out) in batch.iter_mut().enumerate() {
                            if rotating[l] {
                                *out = std::array::from_fn(|m| f[m][l]);
                            }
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
                if param.increments() && param.aligned_slot(self, i).is_none() {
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
    let q = crate::geometry::math::quaternion_from_rotation_vector([x[0], x[1], x[2]]) * base;
    q * (1.5 - 0.5 * q.length_squared())
}

/// [`increment_rotation`] for [`sh::LANES`] nodes at once (struct of arrays: `x[c][l]`, `base[c][l]` and the
/// result in glam's `x, y, z, w` order), with exactly the one-at-a-time function's bits on every lane: the lanes
/// marked small (the exponential map's four-term series, `|x| ≤ 0.01`) batched, the others recomputed by it.
#[inline]
pub fn increment_rotation_lanes(
    x: &[[f64; sh::LANES]; 3],
    base: &[[f64; sh::LANES]; 4],
) -> ([[f64; sh::LANES]; 4], [bool; sh::LANES]) {
    let (e, small) = crate::geometry::math::small_rotation_vector_quaternions(x);
    let mut out = [[0.0; sh::LANES]; 4];
    for l in 0..sh::LANES {
        // glam's `DQuat::mul_quat`, then the renormalization of `increment_rotation`.
        let (x0, y0, z0, w0) = (e[0][l], e[1][l], e[2][l], e[3][l]);
        let (x1, y1, z1, w1) = (base[0][l], base[1][l], base[2][l], base[3][l]);
        let qx = w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1;
        let qy = w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1;
        let qz = w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1;
        let qw = w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1;
        let f = 1.5 - 0.5 * (qx * qx + qy * qy + qz * qz + qw * qw);
        (out[0][l], out[1][l], out[2][l], out[3][l]) = (qx * f, qy * f, qz * f, qw * f);
    }
    if small.contains(&false) {
        recompute_large_increments(x, base, &small, &mut out);
    }
    (out, small)
}

/// The lanes of [`increment_rotation_lanes`] outside its series, one at a time (out of line: rare once steps are
/// small).
#[cold]
#[inline(never)]
fn recompute_large_increments(
    x: &[[f64; sh::LANES]; 3],
    base: &[[f64; sh::LANES]; 4],
    small: &[bool; sh::LANES],
    out: &mut [[f64; sh::LANES]; 4],
) {
    for l in (0..sh::LANES).filter(|&l| !small[l]) {
        let b = glam::DQuat::from_xyzw(base[0][l], base[1][l], base[2][l], base[3][l]);
        let r = increment_rotation(&[x[0][l], x[1][l], x[2][l]], b);
        (out[0][l], out[1][l], out[2][l], out[3][l]) = (r.x, r.y, r.z, r.w);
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
            let euler = crate::field::frame::euler_from_rotation(&b);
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
    let x = crate::geometry::math::normalized(helper - n * n.dot(helper));
    glam::DMat3::from_cols(x, n.cross(x), n)
}

/// How the optimizer's variables map to SH per node (see [`crate::field::optimize`]). Three variables per node
/// (`x[3i..3i+3]`); a node uses one or three of them.
#[derive(Debug, Clone, Copy, Default)]
pub struct Parameterization<'a> {
    /// What the three variables of a free node are.
    pub variables: NodeVariables<'a>,
    /// Boundary nodes held aligned, one angle `θ` each about the normal (see [`NodeVariables`] for how `θ` is read
    /// from the variables), or `None` for the penalty only.
    pub aligned: Option<&'a AlignedBoundary>,
}

/// The variables of the solver kinds ([`crate::field::optimize::SolverKind`]), with the per-node data they are
/// taken about.
#[derive(Debug, Clone, Copy, Default)]
pub enum NodeVariables<'a> {
    /// The paper's ZYZ angles, `f̂ = R̂(Φ) ĥ`; an aligned boundary node's angle is `θ = x[3i]`.
    #[default]
    Euler,
    /// ZYZ angles about a reference per node, `f̂ = R̂(Φ) R̂0_i ĥ` with `offsets[i] = R̂0_i ĥ` (`[n_f]`); an aligned
    /// boundary node's angle is `θ = x[3i]`.
    EulerAbout { offsets: &'a [Sh9] },
    /// Rotation increments: the node's frame is `exp(x_i)·bases[i]` (`x_i` a rotation vector about world axes,
    /// `bases` unit quaternions, `[n_f]`); the aligned boundary node of slot `b` has `θ = boundary_angles[b] + x[3i]`
    /// (`boundary_angles: [n_b]`, unused without aligned nodes).
    Increments { bases: &'a [glam::DQuat], boundary_angles: &'a [f64] },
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
        match self.variables {
            NodeVariables::Increments { boundary_angles, .. } => boundary_angles[slot] + x[0],
            NodeVariables::Euler | NodeVariables::EulerAbout { .. } => 0.0 + x[0],
        }
    }

    /// Rotation increments (differentiated by the generators, `G_k f̂`).
    #[inline]
    fn increments(&self) -> bool {
        matches!(self.variables, NodeVariables::Increments { .. })
    }

    /// `f̂_i` for the node's variables (`x: [3]`).
    #[inline]
    pub fn node_sh(&self, model: &EnergyModel, i: usize, x: &[f64]) -> Sh9 {
        if let Some((a, b)) = self.aligned_slot(model, i) {
            return a.sh(b, self.theta(b, x));
        }
        let phi = [x[0], x[1], x[2]];
        match self.variables {
            NodeVariables::Increments { bases, .. } => sh::frame_sh_from_quaternion(increment_rotation(x, bases[i])),
            NodeVariables::Euler => sh::frame_sh(phi),
            NodeVariables::EulerAbout { offsets } => sh::rotate_euler(phi, &offsets[i]),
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
        let phi = [x[0], x[1], x[2]];
        let (_, d) = match self.variables {
            // d/dω_k R̂(exp(ω) R) ĥ = G_k f̂ (left-trivialized: exact along the path x + α d at every α).
            NodeVariables::Increments { .. } => return (sh::generator_products(f), 3),
            NodeVariables::Euler => sh::frame_sh_with_derivatives(phi),
            NodeVariables::EulerAbout { offsets } => sh::rotate_euler_with_derivatives(phi, &offsets[i]),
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

/// E_f of `rotations` (one per face node, columns = axes) on `mesh`, by code paths other than the solver's: E_s tet
/// by tet from eq. 11–12, E_a from the Euler-angle form of eq. 8–9. The check behind `crossframe energy`.
pub fn independent_energy(mesh: &TetMesh, rotations: &[DMat3], w_a: f64) -> Energy {
    let field: Vec<Sh9> = rotations.iter().map(crate::field::frame::frame_sh_of_rotation).collect();
    let residuals = tet_smoothness_residuals(mesh, &field);
    let raw_smooth: f64 = residuals.iter().zip(&mesh.tet_volumes).map(|(r, v)| r * v).sum();
    let mut raw_align = 0.0;
    for ((&f, n), area) in mesh.boundary_faces.iter().zip(&mesh.boundary_normals).zip(&mesh.boundary_areas) {
        let c = sh::alignment_coefficient_euler(n.to_array(), &field[f as usize]) - sh::ALIGNED_COEFFICIENT;
        raw_align += area * c * c;
    }
    let smooth = raw_smooth / mesh.total_volume.pcbrt();
    let align = w_a * raw_align / mesh.boundary_area;
    Energy { smooth, align, total: smooth + align, raw_smooth, raw_align }
}
