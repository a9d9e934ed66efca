//! Line integral convolution of the field on the boundary (paper Fig. 4, where the 3D cross-frames restricted to
//! the tangent planes are drawn with Palacios & Zhang's tensor-field LIC; here the classic LIC of Cabral & Leedom
//! 1993, once per tangent direction of the cross).
//!
//! Every boundary face carries a triangular lattice of samples (`level` subdivisions per edge). At each sample,
//! two streaks are integrated over the surface: one starting along the face's first tangent frame axis, one along
//! its second (the two frame axes farthest from the normal, in axis order, projected onto the face). A streak is
//! a polyline of [`STEPS`] steps each way; at every step it continues along whichever of the four tangent
//! directions ±a, ±b of the face it is in is closest to where it was going (the cross field has no sign and no
//! order), crossing edges by unfolding the direction into the neighbouring face. The sample's value is the mean
//! of a solid value noise (lattice spacing = two sample spacings) along the streak, so neighbouring samples along
//! a streak agree and samples across it do not: streaks that follow the field.
//!
//! Shapes: [`BoundaryLic::values`] is `[2 m n_b]`, per boundary face (in `mesh.boundary_faces` order) its `m =
//! (level + 1)(level + 2) / 2` lattice samples ([`lattice_index`]), each two values in [0, 1] (streaks along the
//! first and along the second tangent direction), contrast-stretched to mean ½. Deterministic (integer hashing,
//! no transcendental functions).

use crate::geometry::mesh::TetMesh;
use glam::{DMat3, DVec3};

/// Steps of a streak each way from its sample (of one sample spacing each; the noise cell is two).
pub const STEPS: usize = 16;
/// Samples computed at most (the lattice level is chosen to stay below, down to level 1: more boundary faces than a
/// sixth of this get their corners only).
pub const MAX_SAMPLES: usize = 160_000;
/// The coarsest and finest lattice levels (at level 1 the samples are the faces' corners).
const LEVELS: (u32, u32) = (1, 16);
const NONE: u32 = u32::MAX;

/// The LIC texture of the boundary: `level` subdivisions per face edge, `values` `[2 m n_b]` (see the module), and
/// per boundary face the frame axis left out as the normal's (0, 1, 2 = x, y, z: the families are the other two, in
/// order), for colouring each family by its axis.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundaryLic {
    pub level: u32,
    pub values: Vec<f32>,
    pub normal_axes: Vec<u8>,
}

/// Samples per face at `level`: `(level + 1)(level + 2) / 2`.
pub fn samples_per_face(level: u32) -> usize {
    let n = level as usize;
    (n + 1) * (n + 2) / 2
}

/// Index of lattice sample `(i, j)` (`i + j ≤ level`; the sample at `v0 + i/level (v1 − v0) + j/level (v2 − v0)`,
/// `v0, v1, v2` the face's vertices in `mesh.faces` order) among its face's samples: rows of constant `j`.
pub fn lattice_index(level: u32, i: u32, j: u32) -> usize {
    let (n, i, j) = (level as usize, i as usize, j as usize);
    j * (n + 1) - j * j.saturating_sub(1) / 2 + i
}

/// The lattice level that keeps `boundary_faces` faces within `max_samples` samples.
pub fn lattice_level(boundary_faces: usize, max_samples: usize) -> u32 {
    let mut level = LEVELS.1;
    while level > LEVELS.0 && samples_per_face(level) * boundary_faces > max_samples {
        level -= 1;
    }
    level
}

/// The boundary as the streaks walk it: per boundary face its corners, unit normal, barycentric gradients, the
/// faces across its three edges (edge `k` is opposite corner `k`) and its two tangent directions.
struct Surface {
    corners: Vec<[DVec3; 3]>,
    normals: Vec<DVec3>,
    gradients: Vec<[DVec3; 3]>,
    neighbours: Vec<[u32; 3]>,
    tangents: Vec<[DVec3; 2]>,
    normal_axes: Vec<u8>,
}

impl Surface {
    fn new(mesh: &TetMesh, frame_of: &dyn Fn(usize) -> DMat3) -> Surface {
        let nb = mesh.boundary_faces.len();
        let mut corners = Vec::with_capacity(nb);
        let mut normals = Vec::with_capacity(nb);
        let mut gradients = Vec::with_capacity(nb);
        let mut tangents = Vec::with_capacity(nb);
        let mut normal_axes = Vec::with_capacity(nb);
        for (b, &f) in mesh.boundary_faces.iter().enumerate() {
            let p = mesh.faces[f as usize].map(|v| mesh.vertices[v as usize]);
            let twice_area = (p[1] - p[0]).cross(p[2] - p[0]);
            let n = mesh.boundary_normals[b];
            let area2 = twice_area.length_squared().max(1e-300);
            // ∇λ_k = (n̂ × (p_{k+2} − p_{k+1})) / (2A), with n̂ the unit normal of the corners' own order.
            let unit = twice_area / area2.sqrt();
            let g = std::array::from_fn(|k| unit.cross(p[(k + 2) % 3] - p[(k + 1) % 3]) / area2.sqrt());
            let r = frame_of(f as usize);
            let axes = [r.x_axis, r.y_axis, r.z_axis];
            let normal_axis =
                (0..3).max_by(|&i, &j| axes[i].dot(n).abs().total_cmp(&axes[j].dot(n).abs())).unwrap_or(2);
            let mut t = [DVec3::X, DVec3::Y];
            for (slot, k) in (0..3).filter(|&k| k != normal_axis).enumerate() {
                let d = axes[k] - n * axes[k].dot(n);
                t[slot] = if d.length_squared() > 1e-24 { d.normalize() } else { n.any_orthonormal_vector() };
            }
            corners.push(p);
            normal_axes.push(normal_axis as u8);
            normals.push(n);
            gradients.push(g);
            tangents.push(t);
        }
        // Faces across each edge: sort the (edge, face, corner) records by edge and pair equal neighbours.
        let mut records: Vec<(u32, u32, u32, u32)> = Vec::with_capacity(3 * nb);
        for (b, &f) in mesh.boundary_faces.iter().enumerate() {
            let v = mesh.faces[f as usize];
            for k in 0..3 {
                let (a, c) = (v[(k + 1) % 3], v[(k + 2) % 3]);
                records.push((a.min(c), a.max(c), b as u32, k as u32));
            }
        }
        records.sort_unstable();
        let mut neighbours = vec![[NONE; 3]; nb];
        let mut start = 0;
        while start < records.len() {
            let mut end = start + 1;
            while end < records.len() && records[end].0 == records[start].0 && records[end].1 == records[start].1 {
                end += 1;
            }
            // Only a manifold edge (two faces) joins; streaks stop at any other.
            if end - start == 2 {
                let (x, y) = (records[start], records[start + 1]);
                neighbours[x.2 as usize][x.3 as usize] = y.2;
                neighbours[y.2 as usize][y.3 as usize] = x.2;
            }
            start = end;
        }
        Surface { corners, normals, gradients, neighbours, tangents, normal_axes }
    }

    fn barycentric(&self, b: usize, p: DVec3) -> [f64; 3] {
        let c = &self.corners[b];
        let g = &self.gradients[b];
        // λ_k(p) = 1 + ∇λ_k · (p − p_k), written against each corner's own vertex for accuracy.
        std::array::from_fn(|k| 1.0 + g[k].dot(p - c[k]))
    }

    /// The direction in face `b` among ±a, ±b closest to `d`.
    fn closest_direction(&self, b: usize, d: DVec3) -> DVec3 {
        let [ta, tb] = self.tangents[b];
        let (da, db) = (ta.dot(d), tb.dot(d));
        if da.abs() >= db.abs() {
            ta * da.signum()
        } else {
            tb * db.signum()
        }
    }

    /// Moves `(face, p)` by `length` along `d` (in the face's plane), unfolding across edges; `d` is updated to
    /// the direction in the face reached. `false` where the walk leaves the surface (an open or non-manifold edge).
    fn advance(&self, face: &mut usize, p: &mut DVec3, d: &mut DVec3, mut length: f64) -> bool {
        // The edge just crossed (in the current face): a walk along or through a vertex must not cross straight
        // back through it at no progress.
        let mut entered = 3;
        for _ in 0..16 {
            let b = *face;
            let l = self.barycentric(b, *p);
            let g = &self.gradients[b];
            let mut exit = (f64::INFINITY, 3);
            for k in 0..3 {
                let rate = g[k].dot(*d);
                // Moving along an edge (rate ≈ 0) is not leaving through it.
                if rate < -1e-9 * g[k].length() {
                    let t = l[k].max(0.0) / -rate;
                    if k == entered && t <= 1e-12 * length.max(1e-300) {
                        continue;
                    }
                    if t < exit.0 {
                        exit = (t, k);
                    }
                }
            }
            if exit.0 >= length {
                *p += *d * length;
                return true;
            }
            let (t, k) = exit;
            *p += *d * t;
            length -= t;
            // Through a vertex (two barycentrics vanish): step off it sideways by a hair, so that one edge is
            // crossed rather than the walk circling the vertex.
            let at = self.barycentric(b, *p);
            if at.iter().filter(|&&x| x.abs() < 1e-9).count() >= 2 {
                let c = &self.corners[b];
                let hair = 1e-6 * (c[1] - c[0]).length().max((c[2] - c[0]).length());
                *p += self.normals[b].cross(*d).normalize_or_zero() * hair;
                entered = 3;
                continue;
            }
            let next = self.neighbours[b][k];
            if next == NONE {
                return false;
            }
            let next = next as usize;
            // Unfold: keep the component along the shared edge, turn the rest into the neighbour's plane, pointing
            // away from the edge.
            let c = &self.corners[b];
            let (e0, e1) = (self.corners[b][(k + 1) % 3], self.corners[b][(k + 2) % 3]);
            let edge = (e1 - e0).normalize_or_zero();
            let along = d.dot(edge);
            let across = (1.0 - along * along).max(0.0).sqrt();
            let mut w = self.normals[next].cross(edge).normalize_or_zero();
            let centroid = self.corners[next].iter().sum::<DVec3>() / 3.0;
            if w.dot(centroid - c[(k + 1) % 3]) < 0.0 {
                w = -w;
            }
            *d = (edge * along + w * across).normalize_or_zero();
            *face = next;
            // Back onto the neighbour's plane (the faces meet at an angle).
            *p -= self.normals[next] * self.normals[next].dot(*p - self.corners[next][0]);
            // The same edge in the neighbour: the corner that is neither of its ends.
            entered = (0..3)
                .find(|&j| {
                    let q = self.corners[next][j];
                    q != e0 && q != e1
                })
                .unwrap_or(3);
        }
        true
    }
}

/// Solid value noise in [0, 1): hashed values on an integer lattice of spacing `cell`, interpolated trilinearly.
struct Noise {
    origin: DVec3,
    inv_cell: f64,
}

impl Noise {
    fn lattice(x: i64, y: i64, z: i64) -> f64 {
        // The coordinates weighted by odd constants, then SplitMix64's finalizer.
        let mut h = (x as u64)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add((y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
            .wrapping_add((z as u64).wrapping_mul(0x1656_67B1_9E37_79F9));
        h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        h ^= h >> 31;
        (h >> 11) as f64 / (1u64 << 53) as f64
    }

    fn at(&self, p: DVec3) -> f64 {
        let q = (p - self.origin) * self.inv_cell;
        let base = q.floor();
        let f = q - base;
        let (x, y, z) = (base.x as i64, base.y as i64, base.z as i64);
        let mut v = 0.0;
        for (dx, wx) in [(0, 1.0 - f.x), (1, f.x)] {
            for (dy, wy) in [(0, 1.0 - f.y), (1, f.y)] {
                for (dz, wz) in [(0, 1.0 - f.z), (1, f.z)] {
                    v += wx * wy * wz * Noise::lattice(x + dx, y + dy, z + dz);
                }
            }
        }
        v
    }
}

/// The LIC of the field on `mesh`'s boundary (see the module): `frame_of(f)` is face node `f`'s rotation
/// (columns = axes); at most `max_samples` samples ([`MAX_SAMPLES`] is the page's).
pub fn boundary_lic(mesh: &TetMesh, frame_of: &dyn Fn(usize) -> DMat3, max_samples: usize) -> BoundaryLic {
    let nb = mesh.boundary_faces.len();
    let level = lattice_level(nb, max_samples);
    let m = samples_per_face(level);
    if nb == 0 {
        return BoundaryLic { level, values: Vec::new(), normal_axes: Vec::new() };
    }
    let surface = Surface::new(mesh, frame_of);
    let mean_edge = surface
        .corners
        .iter()
        .map(|c| ((c[1] - c[0]).length() + (c[2] - c[1]).length() + (c[0] - c[2]).length()) / 3.0)
        .sum::<f64>()
        / nb as f64;
    let spacing = (mean_edge / level as f64).max(1e-300);
    let (lo, _) = mesh.bounds();
    // Noise cells of two samples resolve the streaks' width on the lattice; steps of one sample.
    let noise = Noise { origin: lo, inv_cell: 0.5 / spacing };
    let step = spacing;
    let mut raw = vec![0.0f64; 2 * m * nb];
    crate::parallel::for_each_block(&mut raw, 64 * 2 * m, |first, block| {
        for (slot, samples) in block.chunks_exact_mut(2 * m).enumerate() {
            let b = first / (2 * m) + slot;
            let c = surface.corners[b];
            let mut k = 0;
            for j in 0..=level {
                for i in 0..=(level - j) {
                    let p =
                        c[0] + (c[1] - c[0]) * (i as f64 / level as f64) + (c[2] - c[0]) * (j as f64 / level as f64);
                    for family in 0..2 {
                        let start = surface.tangents[b][family];
                        let mut sum = noise.at(p);
                        let mut count = 1usize;
                        for sign in [1.0, -1.0] {
                            let (mut face, mut q, mut d) = (b, p, start * sign);
                            for _ in 0..STEPS {
                                d = surface.closest_direction(face, d);
                                if !surface.advance(&mut face, &mut q, &mut d, step) {
                                    break;
                                }
                                sum += noise.at(q);
                                count += 1;
                            }
                        }
                        samples[k] = sum / count as f64;
                        k += 1;
                    }
                }
            }
        }
    });
    // Contrast: each family to mean ½ and a fixed spread of its standard deviation.
    let mut values = vec![0.0f32; raw.len()];
    for family in 0..2 {
        let n = (raw.len() / 2) as f64;
        let mean = raw.iter().skip(family).step_by(2).sum::<f64>() / n;
        let var = raw.iter().skip(family).step_by(2).map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        let scale = if var > 0.0 { 0.22 / var.sqrt() } else { 0.0 };
        for (k, v) in raw.iter().enumerate().skip(family).step_by(2) {
            values[k] = (0.5 + (v - mean) * scale).clamp(0.0, 1.0) as f32;
        }
    }
    BoundaryLic { level, values, normal_axes: surface.normal_axes }
}

/// The LIC as coloured triangles `[27 n]` (per corner: position, outward normal, colour): each boundary face split
/// into `level²` triangles of its lattice, each family's streaks in its frame axis's colour (x red, y green, z blue,
/// as the crosses) over a light grey, on the boundary faces whose tet `kept` keeps (all without a clip). Empty when
/// `lic` does not fit `mesh` (another mesh's texture).
pub fn lic_triangles(mesh: &TetMesh, lic: &BoundaryLic, kept: Option<&[bool]>) -> Vec<f32> {
    let level = lic.level;
    let m = samples_per_face(level);
    let nb = mesh.boundary_faces.len();
    if level == 0 || lic.values.len() != 2 * m * nb || lic.normal_axes.len() != nb {
        return Vec::new();
    }
    let mut out = Vec::with_capacity(nb * (level * level) as usize * 27);
    let n = level as f64;
    for (b, &f) in mesh.boundary_faces.iter().enumerate() {
        let [t0, t1] = mesh.face_tets[f as usize];
        let tet = if t0 == crate::geometry::mesh::NO_TET { t1 } else { t0 };
        if kept.is_some_and(|k| !k.get(tet as usize).copied().unwrap_or(true)) {
            continue;
        }
        let c = mesh.faces[f as usize].map(|v| mesh.vertices[v as usize]);
        let normal = mesh.boundary_normals[b].as_vec3().to_array();
        let values = &lic.values[2 * m * b..2 * m * (b + 1)];
        let normal_axis = lic.normal_axes[b].min(2) as usize;
        let mut families = (0..3).filter(|&k| k != normal_axis).map(|k| crate::viewer::views::AXIS_COLORS[k]);
        let (first, second) = (families.next().unwrap_or([0.5; 3]), families.next().unwrap_or([0.5; 3]));
        let corner = |i: u32, j: u32, out: &mut Vec<f32>| {
            let p = c[0] + (c[1] - c[0]) * (i as f64 / n) + (c[2] - c[0]) * (j as f64 / n);
            let k = lattice_index(level, i, j);
            // Each family darkens the light base towards its axis colour where its streak is bright.
            let (a, b) = (values[2 * k].powi(2), values[2 * k + 1].powi(2));
            let colour: [f32; 3] = std::array::from_fn(|c| {
                let base = 0.93;
                let v = base - a * (base - first[c]) * 0.9 - b * (base - second[c]) * 0.9;
                v.clamp(0.0, 1.0)
            });
            out.extend_from_slice(&p.as_vec3().to_array());
            out.extend_from_slice(&normal);
            out.extend_from_slice(&colour);
        };
        for j in 0..level {
            for i in 0..(level - j) {
                corner(i, j, &mut out);
                corner(i + 1, j, &mut out);
                corner(i, j + 1, &mut out);
                if i + j + 1 < level {
                    corner(i + 1, j, &mut out);
                    corner(i + 1, j + 1, &mut out);
                    corner(i, j + 1, &mut out);
                }
            }
        }
    }
    out
}

/// The gradient structure tensor of one family's values over the boundary faces `faces` (indices into
/// `mesh.boundary_faces`): `Σ area · ∇v ∇vᵀ` over the lattice's triangles, `∇v` the linear gradient of the
/// values on each. Its dominant eigenvector is across the streaks. For tests and diagnostics.
pub fn structure_tensor(mesh: &TetMesh, lic: &BoundaryLic, family: usize, faces: &[usize]) -> DMat3 {
    let level = lic.level;
    let m = samples_per_face(level);
    let n = level as f64;
    let mut tensor = DMat3::ZERO;
    for &b in faces {
        let f = mesh.boundary_faces[b] as usize;
        let c = mesh.faces[f].map(|v| mesh.vertices[v as usize]);
        let at = |i: u32, j: u32| {
            let p = c[0] + (c[1] - c[0]) * (i as f64 / n) + (c[2] - c[0]) * (j as f64 / n);
            (p, lic.values[2 * m * b + 2 * lattice_index(level, i, j) + family] as f64)
        };
        let mut add = |a: (DVec3, f64), b: (DVec3, f64), c: (DVec3, f64)| {
            let (e1, e2) = (b.0 - a.0, c.0 - a.0);
            let normal = e1.cross(e2);
            let area2 = normal.length_squared();
            if area2 <= 0.0 {
                return;
            }
            // ∇v = ((v_b − v_a) (e2 × n̂) + (v_c − v_a) (n̂ × e1)) / |e1 × e2| for the linear interpolant.
            let unit = normal / area2.sqrt();
            let grad = ((b.1 - a.1) * e2.cross(unit) + (c.1 - a.1) * unit.cross(e1)) / area2.sqrt();
            let area = 0.5 * area2.sqrt();
            tensor += DMat3::from_cols(grad * grad.x, grad * grad.y, grad * grad.z) * area;
        };
        for j in 0..level {
            for i in 0..(level - j) {
                add(at(i, j), at(i + 1, j), at(i, j + 1));
                if i + j + 1 < level {
                    add(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                }
            }
        }
    }
    tensor
}
