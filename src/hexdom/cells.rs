//! The integer cells of the cut: pieces joined across the tet faces inside a cell, each piece's chart relative to
//! its cell's first piece, and which cells are whole boxes (hexahedron candidates).

use super::cut::{Cut, FixedCorners, Support, SCALE};
use crate::geometry::hash::HashMap;
use crate::geometry::mesh::{TetMesh, NO_TET};
use crate::parameterization::cut::SignedPermutation;
use glam::DVec3;

/// An affine chart change `u ↦ Π u + t` with `t` integer (cells).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) struct Chart {
    pub pi: SignedPermutation,
    pub t: [i64; 3],
}

impl Chart {
    pub const IDENTITY: Chart = Chart { pi: SignedPermutation::IDENTITY, t: [0; 3] };

    fn apply_int(pi: SignedPermutation, x: [i64; 3]) -> [i64; 3] {
        [0, 1, 2].map(|i| pi.sign[i] as i64 * x[pi.perm[i] as usize])
    }

    /// `self ∘ other`: apply `other` first.
    pub fn then_from(self, other: Chart) -> Chart {
        let rotated = Self::apply_int(self.pi, other.t);
        Chart { pi: self.pi.compose(other.pi), t: [0, 1, 2].map(|i| rotated[i] + self.t[i]) }
    }

    pub fn apply(self, u: DVec3) -> DVec3 {
        self.pi.apply(u) + DVec3::new(self.t[0] as f64, self.t[1] as f64, self.t[2] as f64)
    }

    /// Plane memberships (per axis, the integer a point lies on) mapped to the target chart.
    pub fn planes(self, planes: [Option<i64>; 3]) -> [Option<i64>; 3] {
        [0, 1, 2].map(|i| planes[self.pi.perm[i] as usize].map(|k| self.pi.sign[i] as i64 * k + self.t[i]))
    }

    /// The cell `[k, k+1]³` mapped to the target chart (by its lower corner).
    pub fn cell(self, c: [i64; 3]) -> [i64; 3] {
        [0, 1, 2].map(|i| {
            let k = c[self.pi.perm[i] as usize];
            if self.pi.sign[i] > 0 {
                k + self.t[i]
            } else {
                -k - 1 + self.t[i]
            }
        })
    }
}

/// Per interior face: the chart change from its second tet to its first (`u_p = Π u_q + t` on the face), if the
/// fixed-point values follow one exactly.
pub(super) fn face_charts(mesh: &TetMesh, u: &[FixedCorners]) -> Vec<Option<Chart>> {
    let group: Vec<SignedPermutation> =
        crate::field::frame::cube_group().iter().map(SignedPermutation::from_matrix).collect();
    (0..mesh.face_count())
        .map(|f| {
            let [p, q] = mesh.face_tets[f];
            if q == NO_TET {
                return None;
            }
            let values = |t: u32| {
                let tet = mesh.tets[t as usize];
                mesh.faces[f].map(|v| {
                    let c = tet.iter().position(|&w| w == v).unwrap_or(0);
                    u[t as usize][c]
                })
            };
            let (up, uq) = (values(p), values(q));
            group.iter().find_map(|&pi| {
                let t0: [i64; 3] = {
                    let r = Chart::apply_int(pi, uq[0]);
                    [0, 1, 2].map(|i| up[0][i] - r[i])
                };
                if t0.iter().any(|&x| x.rem_euclid(SCALE) != 0) {
                    return None;
                }
                (1..3)
                    .all(|k| {
                        let r = Chart::apply_int(pi, uq[k]);
                        (0..3).all(|i| up[k][i] - r[i] == t0[i])
                    })
                    .then_some(Chart { pi, t: t0.map(|x| x / SCALE) })
            })
        })
        .collect()
}

/// A polygon of the cut as held by one piece: `(piece, face index)`.
pub(super) type Holder = (u32, u16);

/// Every distinct polygon (by vertex set) with its one or two holders.
pub(super) struct Polygons {
    pub holders: Vec<[Option<Holder>; 2]>,
    /// Per piece, per face: its polygon.
    pub of_face: Vec<Vec<u32>>,
}

/// A polygon's name: two independent hashes of its sorted vertex ids and their count (a collision of both is a
/// 2⁻¹²⁸ event; the ids themselves would cost an allocation per face).
fn polygon_key(ids: &mut [u32]) -> (u64, u64, usize) {
    ids.sort_unstable();
    let (mut a, mut b) = (0xcbf2_9ce4_8422_2325u64, 0x9e37_79b9_7f4a_7c15u64);
    for &v in ids.iter() {
        a = (a ^ v as u64).wrapping_mul(0x0000_0100_0000_01b3);
        b = (b.rotate_left(5) ^ v as u64).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    (a, b, ids.len())
}

pub(super) fn polygons(cut: &Cut) -> Result<Polygons, String> {
    let mut index: HashMap<(u64, u64, usize), u32> = HashMap::default();
    let mut holders: Vec<[Option<Holder>; 2]> = Vec::new();
    let mut of_face = Vec::with_capacity(cut.piece_count());
    let mut ids: Vec<u32> = Vec::new();
    for p in 0..cut.piece_count() {
        let piece = cut.piece(p as u32);
        let mut faces = Vec::with_capacity(piece.faces.len());
        for (fi, face) in piece.faces.iter().enumerate() {
            ids.clear();
            ids.extend(piece.corners(face).iter().map(|&c| piece.vertices[c as usize].id));
            let key = polygon_key(&mut ids);
            let next = holders.len() as u32;
            let id = *index.entry(key).or_insert(next);
            if id == next {
                holders.push([None, None]);
            }
            let slot = &mut holders[id as usize];
            let h = Some((p as u32, fi as u16));
            if slot[0].is_none() {
                slot[0] = h;
            } else if slot[1].is_none() {
                slot[1] = h;
            } else {
                return Err(format!("a polygon of the cut has three holders (piece {p})"));
            }
            faces.push(id);
        }
        of_face.push(faces);
    }
    Ok(Polygons { holders, of_face })
}

/// The grid plane `(axis, k)` of a piece's face, in the piece's tet chart, if it lies on one.
pub(super) fn face_plane(cut: &Cut, piece: u32, face: u16) -> Option<(u8, i64)> {
    let p = cut.piece(piece);
    let face = &p.faces[face as usize];
    if let Support::Plane(a, k) = face.support {
        return Some((a, k));
    }
    let f = p.corners(face);
    (0..3u8).find_map(|a| {
        let first = p.vertices[f[0] as usize].plane(a)?;
        f.iter().all(|&c| p.vertices[c as usize].plane(a) == Some(first)).then_some((a, first))
    })
}

/// The cells: per piece its cell and its chart into the cell's reference chart (the cell's first piece's).
pub(super) struct Cells {
    pub of_piece: Vec<u32>,
    pub chart_of_piece: Vec<Chart>,
    pub pieces: Vec<Vec<u32>>,
    /// The cell's `[k, k+1]³` in its reference chart.
    pub reference: Vec<[i64; 3]>,
    /// Charts that disagree around a loop inside the cell (a singular edge through it), or a face transition that
    /// does not hold exactly.
    pub twisted: Vec<bool>,
}

/// Joins pieces across interior tet-face polygons that do not lie on a grid plane.
pub(super) fn cells(mesh: &TetMesh, cut: &Cut, polys: &Polygons, charts: &[Option<Chart>]) -> Cells {
    let n = cut.piece_count();
    // Links: (piece a, piece b, chart from b's tet to a's tet).
    let mut links: Vec<Vec<(u32, Option<Chart>)>> = vec![Vec::new(); n];
    for h in &polys.holders {
        let [Some((pa, fa)), Some((pb, _))] = *h else { continue };
        let (a, b) = (cut.piece(pa), cut.piece(pb));
        if a.tet == b.tet {
            continue; // a grid plane inside a tet: between cells
        }
        let Support::TetFace(i) = a.faces[fa as usize].support else { continue };
        let f = mesh.tet_faces[a.tet as usize][i as usize] as usize;
        let [p, _] = mesh.face_tets[f];
        // charts[f]: second tet → first tet.
        let (to_a, to_b) = match charts[f] {
            Some(c) if p == a.tet => (Some(c), Some(inverse(c))),
            Some(c) => (Some(inverse(c)), Some(c)),
            None => (None, None),
        };
        // One cell when the two pieces' cells agree in one chart: always across a polygon off the grid planes; on a
        // grid plane only for a piece flat in parameter space (a tet collapsed onto the plane joins the cell above).
        if let Some(c) = to_a {
            if c.cell(b.cell) != a.cell {
                continue;
            }
        } else if face_plane(cut, pa, fa).is_some() {
            continue;
        }
        links[pa as usize].push((pb, to_a));
        links[pb as usize].push((pa, to_b));
    }
    let mut of_piece = vec![u32::MAX; n];
    let mut chart_of_piece = vec![Chart::IDENTITY; n];
    let (mut pieces, mut reference, mut twisted) = (Vec::new(), Vec::new(), Vec::new());
    for start in 0..n {
        if of_piece[start] != u32::MAX {
            continue;
        }
        let c = pieces.len() as u32;
        let mut members = vec![start as u32];
        let mut bad = false;
        of_piece[start] = c;
        let mut head = 0;
        while head < members.len() {
            let p = members[head];
            head += 1;
            for &(q, to_p) in &links[p as usize] {
                let Some(to_p) = to_p else {
                    bad = true;
                    if of_piece[q as usize] == u32::MAX {
                        of_piece[q as usize] = c;
                        members.push(q);
                    }
                    continue;
                };
                let chart = chart_of_piece[p as usize].then_from(to_p);
                if of_piece[q as usize] == u32::MAX {
                    of_piece[q as usize] = c;
                    chart_of_piece[q as usize] = chart;
                    members.push(q);
                } else if chart_of_piece[q as usize] != chart {
                    bad = true;
                }
            }
        }
        reference.push(cut.piece(start as u32).cell);
        pieces.push(members);
        twisted.push(bad);
    }
    Cells { of_piece, chart_of_piece, pieces, reference, twisted }
}

pub(super) fn inverse(c: Chart) -> Chart {
    let pi = c.pi.inverse();
    let t = Chart::apply_int(pi, c.t).map(|x| -x);
    Chart { pi, t }
}

/// A whole cell's eight corners in VTK order (`(u, v, w)` = 000, 100, 110, 010, 001, 101, 111, 011 of its
/// reference box), when the cell is one box: untwisted, no piece from a tet of negative parameter volume, every
/// face on the cell's boundary on one of the box's six planes, and parameter volume 1.
pub(super) fn box_corners(cut: &Cut, polys: &Polygons, cells: &Cells, cell: u32) -> Option<[u32; 8]> {
    let c = cell as usize;
    if cells.twisted[c] {
        return None;
    }
    let lo = cells.reference[c];
    let mut corners = [u32::MAX; 8];
    let mut volume = 0.0;
    for &p in &cells.pieces[c] {
        let piece = cut.piece(p);
        if cut.orientation[piece.tet as usize] < 0 {
            return None;
        }
        let chart = cells.chart_of_piece[p as usize];
        let reference: Vec<DVec3> = piece.vertices.iter().map(|v| chart.apply(v.uvw)).collect();
        for (fi, face) in piece.faces.iter().enumerate() {
            // Parameter volume by the divergence theorem over a fan of the face.
            let corners = piece.corners(face);
            let a = reference[corners[0] as usize];
            for w in corners[1..].windows(2) {
                let (b, d) = (reference[w[0] as usize], reference[w[1] as usize]);
                volume += a.dot(b.cross(d)) / 6.0;
            }
            let poly = polys.of_face[p as usize][fi] as usize;
            let inside = polys.holders[poly].iter().flatten().all(|&(q, _)| cells.of_piece[q as usize] == cell);
            let held_twice = polys.holders[poly].iter().flatten().count() == 2;
            if inside && held_twice {
                continue;
            }
            // On the cell's boundary: all corners on one plane of the box.
            let on_box = (0..3).any(|axis| {
                [lo[axis], lo[axis] + 1].iter().any(|&k| {
                    corners.iter().all(|&v| chart.planes(piece.vertices[v as usize].planes())[axis] == Some(k))
                })
            });
            if !on_box {
                return None;
            }
        }
        for v in piece.vertices {
            let planes = chart.planes(v.planes());
            if let [Some(x), Some(y), Some(z)] = planes {
                let (dx, dy, dz) = (x - lo[0], y - lo[1], z - lo[2]);
                if !(0..=1).contains(&dx) || !(0..=1).contains(&dy) || !(0..=1).contains(&dz) {
                    return None;
                }
                let slot = match (dx, dy) {
                    (0, 0) => 0,
                    (1, 0) => 1,
                    (1, 1) => 2,
                    _ => 3,
                } + 4 * dz as usize;
                if corners[slot] != u32::MAX && corners[slot] != v.id {
                    return None;
                }
                corners[slot] = v.id;
            }
        }
    }
    ((volume - 1.0).abs() < 1e-6 && corners.iter().all(|&v| v != u32::MAX)).then_some(corners)
}
