//! Meshes of mixed elements — hexahedra, prisms, pyramids, tetrahedra — as a hex-dominant mesher writes them, and an
//! independent check of their validity: orientation (every corner of every element positive), conformity (a face is
//! shared by at most two elements, a quad never faces triangles) and volume.
//!
//! Vertex orders are VTK's (and Medit's): a **hexahedron** `0 1 2 3` is its bottom face, counterclockwise seen from
//! inside (from above), and `4 5 6 7` the top face above them; a **prism** (wedge) `0 1 2` its bottom triangle,
//! counterclockwise seen from inside, `3 4 5` above them; a **pyramid** `0 1 2 3` its quad base, counterclockwise seen
//! from the apex `4`; a **tetrahedron** `0 1 2 3` with `det[1−0, 2−0, 3−0] > 0`.

use crate::geometry::hash::HashMap;
use glam::DVec3;

/// A mixed-element volume mesh. Indices are 0-based into `vertices`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MixedMesh {
    pub vertices: Vec<DVec3>,
    pub hexahedra: Vec<[u32; 8]>,
    pub prisms: Vec<[u32; 6]>,
    pub pyramids: Vec<[u32; 5]>,
    pub tetrahedra: Vec<[u32; 4]>,
}

/// The corners of each element with their three edge neighbours, in an order whose determinant is positive for a
/// positively oriented element (right-handed at every corner).
const HEX_CORNERS: [[usize; 4]; 8] =
    [[0, 1, 3, 4], [1, 2, 0, 5], [2, 3, 1, 6], [3, 0, 2, 7], [4, 7, 5, 0], [5, 4, 6, 1], [6, 5, 7, 2], [7, 6, 4, 3]];
const PRISM_CORNERS: [[usize; 4]; 6] =
    [[0, 1, 2, 3], [1, 2, 0, 4], [2, 0, 1, 5], [3, 5, 4, 0], [4, 3, 5, 1], [5, 4, 3, 2]];

/// Faces of each element, as vertex positions within it, outward (counterclockwise seen from outside).
pub(crate) const HEX_FACES: [[usize; 4]; 6] =
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]];
const PRISM_TRIANGLES: [[usize; 3]; 2] = [[0, 2, 1], [3, 4, 5]];
const PRISM_QUADS: [[usize; 4]; 3] = [[0, 1, 4, 3], [1, 2, 5, 4], [2, 0, 3, 5]];
const PYRAMID_TRIANGLES: [[usize; 3]; 4] = [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]];
const TET_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

fn det(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    a.dot(b.cross(c))
}

/// What [`MixedMesh::check`] finds. A valid mesh has every count zero.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Validity {
    /// Elements with a corner whose Jacobian is not positive (hexahedra, prisms), or with a non-positive volume
    /// (pyramids: either diagonal split; tetrahedra).
    pub inverted: usize,
    /// Faces (by vertex set) held by more than two elements.
    pub overshared_faces: usize,
    /// Quad faces whose two triangles of either diagonal split are also faces of other elements (a quad facing two
    /// triangles), and quads shared by a quad of one element and triangles of another.
    pub nonconforming_quads: usize,
    /// Indices out of range or repeated within an element.
    pub bad_indices: usize,
    /// Vertices no element uses.
    pub unused_vertices: usize,
    /// Edges of the faces held by one element (the mesh's boundary surface) not shared by exactly two such faces: a
    /// crack inside (a face met by several smaller ones) or a boundary that does not close.
    pub open_boundary_edges: usize,
    /// The total volume (sum of elements; hexahedra by the trilinear map's exact 2×2×2 Gauss rule).
    pub volume: f64,
    /// Minimum and median scaled Jacobian of the hexahedra (1 for a cube; 0 when there are none).
    pub hex_min_scaled_jacobian: f64,
    pub hex_median_scaled_jacobian: f64,
}

impl Validity {
    pub fn is_valid(&self) -> bool {
        self.inverted == 0
            && self.overshared_faces == 0
            && self.nonconforming_quads == 0
            && self.bad_indices == 0
            && self.unused_vertices == 0
            && self.open_boundary_edges == 0
    }
}

impl MixedMesh {
    pub fn element_count(&self) -> usize {
        self.hexahedra.len() + self.prisms.len() + self.pyramids.len() + self.tetrahedra.len()
    }

    /// The scaled Jacobian of one hexahedron: the smallest over its eight corners of `det(e₁, e₂, e₃) / (|e₁||e₂||e₃|)`
    /// with `e` the corner's three edges (Verdict's definition).
    pub fn hex_scaled_jacobian(&self, h: &[u32; 8]) -> f64 {
        let p = h.map(|v| self.vertices[v as usize]);
        HEX_CORNERS
            .iter()
            .map(|&[c, a, b, d]| {
                let (e1, e2, e3) = (p[a] - p[c], p[b] - p[c], p[d] - p[c]);
                let scale = e1.length() * e2.length() * e3.length();
                if scale > 0.0 {
                    det(e1, e2, e3) / scale
                } else {
                    0.0
                }
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The volume of a hexahedron: the trilinear map's Jacobian integrated by the 2×2×2 Gauss rule (exact for it).
    pub fn hex_volume(&self, h: &[u32; 8]) -> f64 {
        let p = h.map(|v| self.vertices[v as usize]);
        let g = 0.5 / 3f64.sqrt();
        let mut volume = 0.0;
        for &s in &[0.5 - g, 0.5 + g] {
            for &t in &[0.5 - g, 0.5 + g] {
                for &r in &[0.5 - g, 0.5 + g] {
                    // x(s, t, r) over the unit cube, corners in VTK order.
                    let ds = (p[1] - p[0]) * (1.0 - t) * (1.0 - r)
                        + (p[2] - p[3]) * t * (1.0 - r)
                        + (p[5] - p[4]) * (1.0 - t) * r
                        + (p[6] - p[7]) * t * r;
                    let dt = (p[3] - p[0]) * (1.0 - s) * (1.0 - r)
                        + (p[2] - p[1]) * s * (1.0 - r)
                        + (p[7] - p[4]) * (1.0 - s) * r
                        + (p[6] - p[5]) * s * r;
                    let dr = (p[4] - p[0]) * (1.0 - s) * (1.0 - t)
                        + (p[5] - p[1]) * s * (1.0 - t)
                        + (p[7] - p[3]) * (1.0 - s) * t
                        + (p[6] - p[2]) * s * t;
                    volume += 0.125 * det(ds, dt, dr);
                }
            }
        }
        volume
    }

    /// Every face once (the first element's loop, outward from it): triangles and quads, in element order.
    pub fn faces(&self) -> Vec<Vec<u32>> {
        let mut seen: crate::geometry::hash::HashSet<[u32; 4]> = Default::default();
        let mut out = Vec::new();
        let mut add = |l: Vec<u32>| {
            let mut k = [u32::MAX; 4];
            k[..l.len().min(4)].copy_from_slice(&l[..l.len().min(4)]);
            k.sort_unstable();
            if seen.insert(k) {
                out.push(l);
            }
        };
        for h in &self.hexahedra {
            for f in HEX_FACES {
                add(f.iter().map(|&k| h[k]).collect());
            }
        }
        for w in &self.prisms {
            for f in PRISM_TRIANGLES {
                add(f.iter().map(|&k| w[k]).collect());
            }
            for f in PRISM_QUADS {
                add(f.iter().map(|&k| w[k]).collect());
            }
        }
        for y in &self.pyramids {
            add(vec![y[0], y[3], y[2], y[1]]);
            for f in PYRAMID_TRIANGLES {
                add(f.iter().map(|&k| y[k]).collect());
            }
        }
        for t in &self.tetrahedra {
            for f in TET_FACES {
                add(f.iter().map(|&k| t[k]).collect());
            }
        }
        out
    }

    /// Checks the mesh (see [`Validity`]).
    pub fn check(&self) -> Validity {
        let mut v = Validity::default();
        let n = self.vertices.len();
        let mut used = vec![false; n];
        let fine = |ids: &[u32], used: &mut [bool]| {
            let ok = ids.iter().all(|&i| (i as usize) < n)
                && ids.iter().enumerate().all(|(k, a)| ids[k + 1..].iter().all(|b| b != a));
            if ok {
                for &i in ids {
                    used[i as usize] = true;
                }
            }
            ok
        };
        let mut scaled = Vec::with_capacity(self.hexahedra.len());
        // Faces by sorted vertex set → (count, whether any holder sees it as a quad).
        let mut triangles: HashMap<[u32; 3], u32> = HashMap::default();
        let mut quads: HashMap<[u32; 4], u32> = HashMap::default();
        // The loop of every face as first met, for the boundary surface's edges.
        let mut loops: HashMap<[u32; 4], [u32; 4]> = HashMap::default();
        let tri_key = |a: u32, b: u32, c: u32| {
            let mut k = [a, b, c];
            k.sort_unstable();
            k
        };
        let pad = |t: [u32; 3]| [t[0], t[1], t[2], u32::MAX];
        let quad_key = |q: [u32; 4]| {
            let mut k = q;
            k.sort_unstable();
            k
        };
        for h in &self.hexahedra {
            if !fine(h, &mut used) {
                v.bad_indices += 1;
                continue;
            }
            let sj = self.hex_scaled_jacobian(h);
            if !(sj > 0.0) {
                v.inverted += 1;
            }
            scaled.push(sj);
            v.volume += self.hex_volume(h);
            for f in HEX_FACES {
                let q = f.map(|k| h[k]);
                *quads.entry(quad_key(q)).or_default() += 1;
                loops.entry(quad_key(q)).or_insert(q);
            }
        }
        for w in &self.prisms {
            if !fine(w, &mut used) {
                v.bad_indices += 1;
                continue;
            }
            let p = w.map(|i| self.vertices[i as usize]);
            if PRISM_CORNERS.iter().any(|&[c, a, b, d]| !(det(p[a] - p[c], p[b] - p[c], p[d] - p[c]) > 0.0)) {
                v.inverted += 1;
            }
            // Three tets: (0 1 2 3), (1 2 3 4), (2 3 4 5).
            v.volume += [[0, 1, 2, 3], [1, 2, 3, 4], [2, 3, 4, 5]]
                .iter()
                .map(|&[a, b, c, d]| det(p[b] - p[a], p[c] - p[a], p[d] - p[a]) / 6.0)
                .sum::<f64>();
            for f in PRISM_TRIANGLES {
                let t = [w[f[0]], w[f[1]], w[f[2]]];
                *triangles.entry(tri_key(t[0], t[1], t[2])).or_default() += 1;
                loops.entry(pad(tri_key(t[0], t[1], t[2]))).or_insert(pad(t));
            }
            for f in PRISM_QUADS {
                let q = f.map(|k| w[k]);
                *quads.entry(quad_key(q)).or_default() += 1;
                loops.entry(quad_key(q)).or_insert(q);
            }
        }
        for y in &self.pyramids {
            if !fine(y, &mut used) {
                v.bad_indices += 1;
                continue;
            }
            let p = y.map(|i| self.vertices[i as usize]);
            let tet = |a: usize, b: usize, c: usize| det(p[b] - p[a], p[c] - p[a], p[4] - p[a]) / 6.0;
            let (s1, s2) = (tet(0, 1, 2) + tet(0, 2, 3), tet(0, 1, 3) + tet(1, 2, 3));
            if !(tet(0, 1, 2) > 0.0 && tet(0, 2, 3) > 0.0 && tet(0, 1, 3) > 0.0 && tet(1, 2, 3) > 0.0) {
                v.inverted += 1;
            }
            v.volume += 0.5 * (s1 + s2);
            let base = [y[0], y[3], y[2], y[1]];
            *quads.entry(quad_key(base)).or_default() += 1;
            loops.entry(quad_key(base)).or_insert(base);
            for f in PYRAMID_TRIANGLES {
                let t = [y[f[0]], y[f[1]], y[f[2]]];
                *triangles.entry(tri_key(t[0], t[1], t[2])).or_default() += 1;
                loops.entry(pad(tri_key(t[0], t[1], t[2]))).or_insert(pad(t));
            }
        }
        for t in &self.tetrahedra {
            if !fine(t, &mut used) {
                v.bad_indices += 1;
                continue;
            }
            let p = t.map(|i| self.vertices[i as usize]);
            let vol = det(p[1] - p[0], p[2] - p[0], p[3] - p[0]) / 6.0;
            if !(vol > 0.0) {
                v.inverted += 1;
            }
            v.volume += vol;
            for f in TET_FACES {
                let l = [t[f[0]], t[f[1]], t[f[2]]];
                *triangles.entry(tri_key(l[0], l[1], l[2])).or_default() += 1;
                loops.entry(pad(tri_key(l[0], l[1], l[2]))).or_insert(pad(l));
            }
        }
        v.overshared_faces = triangles.values().chain(quads.values()).filter(|&&c| c > 2).count();
        // A quad conforms when nothing else holds a triangle inside it (either diagonal).
        for q in quads.keys() {
            let [a, b, c, d] = *q;
            // The four triangles of a quad's vertex set, whatever its cyclic order.
            let inside = [tri_key(a, b, c), tri_key(a, b, d), tri_key(a, c, d), tri_key(b, c, d)];
            if inside.iter().any(|k| triangles.contains_key(k)) {
                v.nonconforming_quads += 1;
            }
        }
        v.unused_vertices = used.iter().filter(|&&u| !u).count();
        let mut edges: HashMap<[u32; 2], u32> = HashMap::default();
        let once = triangles.iter().filter(|(_, &c)| c == 1).map(|(k, _)| pad(*k));
        for key in once.chain(quads.iter().filter(|(_, &c)| c == 1).map(|(k, _)| *k)) {
            let l = &loops[&key];
            let n = if l[3] == u32::MAX { 3 } else { 4 };
            for k in 0..n {
                let (a, b) = (l[k], l[(k + 1) % n]);
                *edges.entry([a.min(b), a.max(b)]).or_default() += 1;
            }
        }
        v.open_boundary_edges = edges.values().filter(|&&c| c != 2).count();
        scaled.sort_unstable_by(f64::total_cmp);
        v.hex_min_scaled_jacobian = scaled.first().copied().unwrap_or(0.0);
        v.hex_median_scaled_jacobian = scaled.get(scaled.len() / 2).copied().unwrap_or(0.0);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An `n³` grid of unit cubes as hexahedra.
    fn cubes(n: u32) -> MixedMesh {
        let m = n + 1;
        let id = |i: u32, j: u32, k: u32| i + m * (j + m * k);
        let mut mesh = MixedMesh::default();
        for k in 0..m {
            for j in 0..m {
                for i in 0..m {
                    mesh.vertices.push(DVec3::new(i as f64, j as f64, k as f64));
                }
            }
        }
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    mesh.hexahedra.push([
                        id(i, j, k),
                        id(i + 1, j, k),
                        id(i + 1, j + 1, k),
                        id(i, j + 1, k),
                        id(i, j, k + 1),
                        id(i + 1, j, k + 1),
                        id(i + 1, j + 1, k + 1),
                        id(i, j + 1, k + 1),
                    ]);
                }
            }
        }
        mesh
    }

    #[test]
    fn a_grid_of_cubes_is_valid_with_scaled_jacobian_one() {
        let mesh = cubes(3);
        let v = mesh.check();
        assert!(v.is_valid(), "{v:?}");
        assert!((v.volume - 27.0).abs() < 1e-12 && (v.hex_min_scaled_jacobian - 1.0).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn inversion_oversharing_and_a_quad_facing_triangles_are_found() {
        // Mirrored: every corner negative.
        let mut flipped = cubes(1);
        for p in &mut flipped.vertices {
            p.x = -p.x;
        }
        assert_eq!(flipped.check().inverted, 1);
        // A cube's top quad faced by two tets split along a diagonal: non-conforming.
        let mut mixed = cubes(1);
        let apex = mixed.vertices.len() as u32;
        mixed.vertices.push(DVec3::new(0.5, 0.5, 1.5));
        // The top face (the hexahedron's 4 5 6 7, counterclockwise from above): tets over its two triangles.
        let h = mixed.hexahedra[0];
        let top = [h[4], h[5], h[6], h[7]];
        mixed.tetrahedra.push([top[0], top[1], top[2], apex]);
        mixed.tetrahedra.push([top[0], top[2], top[3], apex]);
        let v = mixed.check();
        assert_eq!((v.inverted, v.nonconforming_quads), (0, 1), "{v:?}");
        // The same apex as a pyramid on the quad conforms.
        let mut capped = cubes(1);
        capped.vertices.push(DVec3::new(0.5, 0.5, 1.5));
        capped.pyramids.push([top[0], top[1], top[2], top[3], 8]);
        let v = capped.check();
        assert!(v.is_valid(), "{v:?}");
        assert!((v.volume - (1.0 + 0.5 / 3.0)).abs() < 1e-12, "{v:?}");
        // A third element on one face.
        let mut triple = cubes(2);
        let extra = triple.hexahedra[0];
        triple.hexahedra.push(extra);
        assert!(triple.check().overshared_faces > 0);
        // A prism, valid; and bad indices.
        let prism = MixedMesh {
            vertices: vec![
                DVec3::ZERO,
                DVec3::X,
                DVec3::Y,
                DVec3::Z,
                DVec3::new(1.0, 0.0, 1.0),
                DVec3::new(0.0, 1.0, 1.0),
            ],
            prisms: vec![[0, 1, 2, 3, 4, 5]],
            ..MixedMesh::default()
        };
        let v = prism.check();
        assert!(v.is_valid() && (v.volume - 0.5).abs() < 1e-12, "{v:?}");
        let bad = MixedMesh { tetrahedra: vec![[0, 1, 2, 9]], ..prism.clone() };
        assert_eq!(bad.check().bad_indices, 1);
    }
}
