//! The tet mesh cut by the integer grid of an integer parameterization: every tet split into convex pieces, one per
//! integer cell `[k, k+1]³` of its chart that it meets, in exact arithmetic.
//!
//! Corner values are taken in fixed point (multiples of `1/SCALE`), so a cube-group transition with an integer
//! translation maps them exactly; every cut vertex is the intersection of three constraints (a tet face `λ_i = 0` or
//! a grid plane `u_a = k`), solved exactly with `i128` cofactors. Its barycentric coordinates, reduced, name it on
//! its carrier (a vertex, an edge, a face or the tet's interior): the tets around an edge or face find the same
//! vertices, in any chart, so the pieces of neighbouring tets match face for face.

use crate::geometry::hash::HashMap;
use crate::geometry::mesh::TetMesh;
use glam::DVec3;

/// Fixed-point scale of the corner values.
pub(super) const SCALE: i64 = 4096;
/// The largest fixed-point magnitude accepted (4096 cells): keeps every cofactor and sign test within `i128`.
pub(super) const MAX_FIXED: i64 = 1 << 24;

/// Corner values in fixed point, `[n_t][corner][axis]`.
pub(super) type FixedCorners = [[i64; 3]; 4];

/// Corner values in fixed point, values within `snap` of an integer set to it (the same rule in every chart, since
/// cube-group transitions with integer translations preserve the distance to the nearest integer). `None` for a value
/// out of range or not finite.
pub(super) fn quantize(uvw: &[[DVec3; 4]], snap: f64) -> Option<Vec<FixedCorners>> {
    let snap_fixed = (snap * SCALE as f64).round() as i64;
    let mut out = Vec::with_capacity(uvw.len());
    for corners in uvw {
        let mut q = [[0i64; 3]; 4];
        for (c, u) in corners.iter().enumerate() {
            for a in 0..3 {
                let x = u[a] * SCALE as f64;
                if !(x.abs() < MAX_FIXED as f64) {
                    return None;
                }
                let mut v = x.round() as i64;
                let nearest = (v as f64 / SCALE as f64).round() as i64 * SCALE;
                if (v - nearest).abs() <= snap_fixed {
                    v = nearest;
                }
                q[c][a] = v;
            }
        }
        out.push(q);
    }
    Some(out)
}

/// A global vertex of the cut, named on its carrier by reduced barycentric coordinates (carrier vertices sorted).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Key {
    Vertex(u32),
    Edge([u32; 2], [i128; 2]),
    Face([u32; 3], [i128; 3]),
    Interior(u32, [i128; 4]),
}

/// What a polygon of a piece lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) enum Support {
    /// The tet's face opposite local vertex `i`.
    TetFace(u8),
    /// The grid plane `u_axis = k` of the tet's chart.
    Plane(u8, i64),
}

/// One vertex of a piece: its global index, the grid planes it lies on in the tet's chart (per axis), and its
/// parameter values in that chart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PieceVertex {
    pub id: u32,
    /// The planes, [`NO_PLANE`] for none (grid planes lie within ±4096 cells, [`MAX_FIXED`]).
    planes: [i32; 3],
    pub uvw: DVec3,
}

const NO_PLANE: i32 = i32::MIN;

impl PieceVertex {
    fn new(id: u32, planes: [Option<i64>; 3], uvw: DVec3) -> PieceVertex {
        PieceVertex { id, planes: planes.map(|k| k.map_or(NO_PLANE, |k| k as i32)), uvw }
    }

    /// The grid planes it lies on, per axis.
    pub fn planes(&self) -> [Option<i64>; 3] {
        self.planes.map(|k| (k != NO_PLANE).then_some(k as i64))
    }

    pub fn plane(&self, axis: u8) -> Option<i64> {
        let k = self.planes[axis as usize];
        (k != NO_PLANE).then_some(k as i64)
    }
}

/// A face of a piece: its support and its corners (a range of [`Cut`]'s corners, each an index into the piece's
/// vertices), counterclockwise seen from outside the piece for a tet of positive volume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PieceFace {
    pub support: Support,
    corners: [u32; 2],
}

/// A convex piece: one tet within one integer cell of its chart; its vertices and faces are ranges of one of
/// [`Cut`]'s blocks.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Piece {
    pub tet: u32,
    pub cell: [i64; 3],
    block: u32,
    vertices: [u32; 2],
    faces: [u32; 2],
}

/// A piece with its vertices and faces.
#[derive(Clone, Copy)]
pub(super) struct PieceRef<'a> {
    pub tet: u32,
    pub cell: [i64; 3],
    pub vertices: &'a [PieceVertex],
    pub faces: &'a [PieceFace],
    corners: &'a [u32],
}

impl<'a> PieceRef<'a> {
    /// A face's corners (indices into `vertices`).
    pub fn corners(&self, face: &PieceFace) -> &'a [u32] {
        &self.corners[face.corners[0] as usize..face.corners[1] as usize]
    }
}

/// The vertices, faces and face corners of the pieces of a run of tets, in flat arrays (made in parallel, kept as
/// they are).
#[derive(Debug, Clone, Default)]
struct Block {
    vertices: Vec<PieceVertex>,
    faces: Vec<PieceFace>,
    corners: Vec<u32>,
}

/// The cut: global vertices (world positions) and pieces, in tet order.
#[derive(Debug, Clone, Default)]
pub(super) struct Cut {
    pub positions: Vec<DVec3>,
    pieces: Vec<Piece>,
    blocks: Vec<Block>,
    /// Per tet: the sign of its parameter-space volume (`det` of the fixed-point corner differences).
    pub orientation: Vec<i8>,
}

impl Cut {
    pub fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    pub fn piece(&self, p: u32) -> PieceRef<'_> {
        let piece = &self.pieces[p as usize];
        let block = &self.blocks[piece.block as usize];
        PieceRef {
            tet: piece.tet,
            cell: piece.cell,
            vertices: &block.vertices[piece.vertices[0] as usize..piece.vertices[1] as usize],
            faces: &block.faces[piece.faces[0] as usize..piece.faces[1] as usize],
            corners: &block.corners,
        }
    }
}

/// Exact barycentric coordinates `n / d` (`d > 0`, reduced).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Bary {
    n: [i128; 4],
    d: i128,
}

fn gcd(mut a: i128, mut b: i128) -> i128 {
    a = a.abs();
    b = b.abs();
    while b != 0 {
        let r = a % b;
        a = b;
        b = r;
    }
    a
}

fn det3(m: [[i128; 3]; 3]) -> i128 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// A homogeneous constraint on barycentric coordinates: `row · λ = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Constraint {
    Face(u8),
    Plane(u8, i64),
}

/// The per-tet data of the exact computations.
struct TetCut<'a> {
    u: &'a FixedCorners,
    arena: Vec<ArenaVertex>,
    crossings: HashMap<(u32, u32, u8, i64), u32>,
}

#[derive(Debug, Clone)]
struct ArenaVertex {
    bary: Bary,
    planes: [Option<i64>; 3],
}

impl ArenaVertex {
    fn constraints(&self) -> impl Iterator<Item = Constraint> + '_ {
        (0..4u8)
            .filter(|&i| self.bary.n[i as usize] == 0)
            .map(Constraint::Face)
            .chain((0..3u8).filter_map(|a| self.planes[a as usize].map(|k| Constraint::Plane(a, k))))
    }
}

impl<'a> TetCut<'a> {
    fn row(&self, c: Constraint) -> [i128; 4] {
        match c {
            Constraint::Face(i) => {
                let mut r = [0; 4];
                r[i as usize] = 1;
                r
            }
            Constraint::Plane(a, k) => {
                let target = (k * SCALE) as i128;
                [0, 1, 2, 3].map(|i| self.u[i][a as usize] as i128 - target)
            }
        }
    }

    /// The point where three constraints meet, if they are independent there.
    fn solve(&self, cs: [Constraint; 3]) -> Option<Bary> {
        let rows = cs.map(|c| self.row(c));
        let mut n = [0i128; 4];
        for (i, slot) in n.iter_mut().enumerate() {
            let mut m = [[0i128; 3]; 3];
            for (r, row) in rows.iter().enumerate() {
                let mut col = 0;
                for (j, &x) in row.iter().enumerate() {
                    if j != i {
                        m[r][col] = x;
                        col += 1;
                    }
                }
            }
            let sign = if i % 2 == 0 { 1 } else { -1 };
            *slot = sign * det3(m);
        }
        let mut d: i128 = n.iter().sum();
        if d == 0 {
            return None;
        }
        if d < 0 {
            n = n.map(|x| -x);
            d = -d;
        }
        let g = n.iter().fold(d, |g, &x| gcd(g, x));
        Some(Bary { n: n.map(|x| x / g), d: d / g })
    }

    /// `Σ λ_i (U_ia − K)` scaled by `d`: the side of plane `u_a = k` (exact).
    fn side(&self, v: u32, a: u8, k: i64) -> std::cmp::Ordering {
        let vertex = &self.arena[v as usize];
        if let Some(own) = vertex.planes[a as usize] {
            return own.cmp(&k);
        }
        let target = (k * SCALE) as i128;
        let s: i128 = (0..4).map(|i| vertex.bary.n[i] * (self.u[i][a as usize] as i128 - target)).sum();
        s.cmp(&0)
    }

    /// `(⌊min u_a⌋, ⌈max u_a⌉)` over a polytope's vertices, exactly.
    fn range(&self, poly: &Poly, a: u8) -> (i64, i64) {
        let (mut lo, mut hi) = (i64::MAX, i64::MIN);
        for (_, l) in &poly.faces {
            for &v in l {
                let vertex = &self.arena[v as usize];
                let (f, c) = match vertex.planes[a as usize] {
                    Some(k) => (k, k),
                    None => {
                        let s: i128 = (0..4).map(|i| vertex.bary.n[i] * self.u[i][a as usize] as i128).sum();
                        let q = vertex.bary.d * SCALE as i128;
                        let f = s.div_euclid(q) as i64;
                        (f, f + 1)
                    }
                };
                lo = lo.min(f);
                hi = hi.max(c);
            }
        }
        (lo, hi)
    }

    fn push(&mut self, bary: Bary) -> u32 {
        let mut planes = [None; 3];
        for (a, slot) in planes.iter_mut().enumerate() {
            let s: i128 = (0..4).map(|i| bary.n[i] * self.u[i][a] as i128).sum();
            let q = bary.d * SCALE as i128;
            if s.rem_euclid(q) == 0 {
                *slot = Some(s.div_euclid(q) as i64);
            }
        }
        self.arena.push(ArenaVertex { bary, planes });
        (self.arena.len() - 1) as u32
    }

    /// The vertex where the segment `p`–`q` of a piece crosses plane `u_a = k` (shared by the faces of the segment).
    fn crossing(&mut self, p: u32, q: u32, a: u8, k: i64) -> Option<u32> {
        let key = (p.min(q), p.max(q), a, k);
        if let Some(&v) = self.crossings.get(&key) {
            return Some(v);
        }
        let common: Vec<Constraint> = self.arena[p as usize]
            .constraints()
            .filter(|c| self.arena[q as usize].constraints().any(|d| d == *c))
            .collect();
        let plane = Constraint::Plane(a, k);
        let mut found = None;
        'pairs: for i in 0..common.len() {
            for j in i + 1..common.len() {
                if let Some(b) = self.solve([common[i], common[j], plane]) {
                    found = Some(b);
                    break 'pairs;
                }
            }
        }
        let v = self.push(found?);
        self.crossings.insert(key, v);
        Some(v)
    }
}

#[derive(Debug, Clone)]
struct Poly {
    faces: Vec<(Support, Vec<u32>)>,
}

/// Splits a convex polytope by plane `u_a = k`: (below, above); `None` for an empty side.
fn split(cut: &mut TetCut<'_>, poly: Poly, a: u8, k: i64) -> Option<(Option<Poly>, Option<Poly>)> {
    use std::cmp::Ordering::*;
    let mut signs: HashMap<u32, std::cmp::Ordering> = HashMap::default();
    for (_, l) in &poly.faces {
        for &v in l {
            signs.entry(v).or_insert_with(|| cut.side(v, a, k));
        }
    }
    let (any_below, any_above) = (signs.values().any(|&s| s == Less), signs.values().any(|&s| s == Greater));
    if !any_below {
        return Some((None, Some(poly)));
    }
    if !any_above {
        return Some((Some(poly), None));
    }
    let mut below = Vec::new();
    let mut above = Vec::new();
    let (mut cap_below, mut cap_above) = (HashMap::default(), HashMap::default());
    for (support, l) in &poly.faces {
        let (mut lb, mut la) = (Vec::new(), Vec::new());
        let n = l.len();
        for i in 0..n {
            let (p, q) = (l[i], l[(i + 1) % n]);
            let (sp, sq) = (signs[&p], signs.get(&q).copied().unwrap_or(Equal));
            if sp != Greater {
                lb.push(p);
            }
            if sp != Less {
                la.push(p);
            }
            if (sp == Less && sq == Greater) || (sp == Greater && sq == Less) {
                let m = cut.crossing(p, q, a, k)?;
                signs.insert(m, Equal);
                lb.push(m);
                la.push(m);
            }
        }
        for (lp, caps, out) in [(lb, &mut cap_below, &mut below), (la, &mut cap_above, &mut above)] {
            if lp.len() < 3 {
                continue;
            }
            let m = lp.len();
            for i in 0..m {
                let (x, y) = (lp[i], lp[(i + 1) % m]);
                if signs[&x] == Equal && signs[&y] == Equal {
                    caps.insert(y, x);
                }
            }
            out.push((*support, lp));
        }
    }
    let chain = |caps: &HashMap<u32, u32>| -> Option<Vec<u32>> {
        let (&start, _) = caps.iter().min_by_key(|(&s, _)| s)?;
        let mut l = vec![start];
        let mut v = caps[&start];
        while v != start {
            if l.len() > caps.len() {
                return None;
            }
            l.push(v);
            v = *caps.get(&v)?;
        }
        (l.len() == caps.len() && l.len() >= 3).then_some(l)
    };
    below.push((Support::Plane(a, k), chain(&cap_below)?));
    above.push((Support::Plane(a, k), chain(&cap_above)?));
    Some((Some(Poly { faces: below }), Some(Poly { faces: above })))
}

/// Why a tet could not be cut: a split met an inconsistency that exact arithmetic should exclude.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct CutFailure {
    pub tet: u32,
}

/// The pieces of one tet, with arena vertices (tet-local).
/// A tet's pieces, each with its cell, and the tet-local vertices they index.
type TetPieces = (Vec<([i64; 3], Poly)>, Vec<ArenaVertex>);

fn cut_tet(u: &FixedCorners) -> Option<TetPieces> {
    let mut cut = TetCut { u, arena: Vec::new(), crossings: HashMap::default() };
    for i in 0..4 {
        let mut n = [0i128; 4];
        n[i] = 1;
        cut.push(Bary { n, d: 1 });
    }
    let tet = Poly {
        faces: crate::geometry::mesh::FACE_OF_TET
            .iter()
            .enumerate()
            .map(|(i, f)| (Support::TetFace(i as u8), f.iter().map(|&c| c as u32).collect()))
            .collect(),
    };
    let mut polys = vec![([0i64; 3], tet)];
    for a in 0..3u8 {
        let mut next = Vec::new();
        for (mut cell, poly) in polys {
            // Only the planes strictly inside the piece's range cut it.
            let (lo, hi) = cut.range(&poly, a);
            let mut rest = Some(poly);
            for k in lo + 1..hi {
                let Some(p) = rest.take() else { break };
                let (below, above) = split(&mut cut, p, a, k)?;
                if let Some(b) = below {
                    cell[a as usize] = k - 1;
                    next.push((cell, b));
                }
                rest = above;
            }
            if let Some(p) = rest {
                cell[a as usize] = hi.max(lo + 1) - 1;
                next.push((cell, p));
            }
        }
        polys = next;
    }
    Some((polys, cut.arena))
}

/// The sign of the parameter-space volume of fixed-point corners.
pub(super) fn orientation(u: &FixedCorners) -> i8 {
    let d = |c: usize| [0, 1, 2].map(|a| (u[c][a] - u[0][a]) as i128);
    let (x, y, z) = (d(1), d(2), d(3));
    let det = det3([x, y, z]);
    det.signum() as i8
}

/// A run of tets' pieces (vertex ids numbering `keys`), and per such vertex its key and world position.
#[derive(Default)]
struct PartOut {
    pieces: Vec<Piece>,
    block: Block,
    keys: Vec<(Key, DVec3)>,
}

/// Cuts tet `t` into `out`.
fn cut_one(mesh: &TetMesh, u: &[FixedCorners], t: usize, out: &mut PartOut) -> Option<()> {
    let tet = &mesh.tets[t];
    let (polys, arena) = cut_tet(&u[t])?;
    let p = tet.map(|i| mesh.vertices[i as usize]);
    let mut local_of = vec![u32::MAX; arena.len()];
    let mut slot_of: Vec<(u32, u32)> = Vec::new();
    let b = &mut out.block;
    for (cell, poly) in polys {
        slot_of.clear();
        let (v0, f0) = (b.vertices.len() as u32, b.faces.len() as u32);
        for (support, l) in &poly.faces {
            let c0 = b.corners.len() as u32;
            for &v in l {
                let slot = match slot_of.iter().find(|x| x.0 == v) {
                    Some(&(_, s)) => s,
                    None => {
                        let av = &arena[v as usize];
                        if local_of[v as usize] == u32::MAX {
                            local_of[v as usize] = out.keys.len() as u32;
                            out.keys.push(key_of(tet, &p, &av.bary, t as u32));
                        }
                        let uvw = DVec3::from_array([0, 1, 2].map(|a| {
                            (0..4).map(|i| av.bary.n[i] as f64 * u[t][i][a] as f64).sum::<f64>()
                                / (av.bary.d as f64 * SCALE as f64)
                        }));
                        b.vertices.push(PieceVertex::new(local_of[v as usize], av.planes, uvw));
                        let s = b.vertices.len() as u32 - 1 - v0;
                        slot_of.push((v, s));
                        s
                    }
                };
                b.corners.push(slot);
            }
            b.faces.push(PieceFace { support: *support, corners: [c0, b.corners.len() as u32] });
        }
        out.pieces.push(Piece {
            tet: t as u32,
            cell,
            block: 0,
            vertices: [v0, b.vertices.len() as u32],
            faces: [f0, b.faces.len() as u32],
        });
    }
    Some(())
}

/// Cuts every tet of `mesh` by the integer grid of the fixed-point values `u` (`[n_t]`): runs of tets in parallel,
/// then the vertices numbered in tet order (the same numbers on any number of threads).
pub(super) fn cut_mesh(mesh: &TetMesh, u: &[FixedCorners]) -> Result<Cut, CutFailure> {
    let mut out = Cut { orientation: u.iter().map(orientation).collect(), ..Cut::default() };
    const PART: usize = 512;
    let parts: Vec<std::ops::Range<usize>> =
        (0..mesh.tets.len().div_ceil(PART)).map(|k| k * PART..((k + 1) * PART).min(mesh.tets.len())).collect();
    let cut: Vec<Result<PartOut, CutFailure>> = crate::parallel::map_parts(parts, |_, range| {
        let mut part = PartOut::default();
        for t in range {
            cut_one(mesh, u, t, &mut part).ok_or(CutFailure { tet: t as u32 })?;
        }
        Ok(part)
    });
    let mut ids: HashMap<Key, u32> = HashMap::default();
    for (b, part) in cut.into_iter().enumerate() {
        let mut part = part?;
        let global: Vec<u32> = std::mem::take(&mut part.keys)
            .into_iter()
            .map(|(key, position)| {
                let next = out.positions.len() as u32;
                let id = *ids.entry(key).or_insert(next);
                if id == next {
                    out.positions.push(position);
                }
                id
            })
            .collect();
        for v in &mut part.block.vertices {
            v.id = global[v.id as usize];
        }
        out.pieces.extend(part.pieces.into_iter().map(|p| Piece { block: b as u32, ..p }));
        out.blocks.push(part.block);
    }
    Ok(out)
}

/// The key and world position of a tet-local exact point.
fn key_of(tet: &[u32; 4], p: &[DVec3; 4], b: &Bary, t: u32) -> (Key, DVec3) {
    let support: Vec<usize> = (0..4).filter(|&i| b.n[i] != 0).collect();
    let mut by_vertex: Vec<(u32, i128, DVec3)> = support.iter().map(|&i| (tet[i], b.n[i], p[i])).collect();
    by_vertex.sort_unstable_by_key(|x| x.0);
    let position = by_vertex.iter().map(|x| x.2 * (x.1 as f64 / b.d as f64)).sum::<DVec3>();
    let key = match by_vertex.as_slice() {
        [(v, _, _)] => Key::Vertex(*v),
        [(a, _, _), (c, nc, _)] => Key::Edge([*a, *c], [*nc, b.d]),
        [(a, _, _), (x, nx, _), (y, ny, _)] => Key::Face([*a, *x, *y], [*nx, *ny, b.d]),
        _ => Key::Interior(t, [b.n[1], b.n[2], b.n[3], b.d]),
    };
    (key, position)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixed(u: [[f64; 3]; 4]) -> FixedCorners {
        u.map(|c| c.map(|x| (x * SCALE as f64).round() as i64))
    }

    #[test]
    fn a_unit_tet_in_one_cell_is_one_piece_and_a_big_one_is_cut_into_cells() {
        let small = fixed([[0.1, 0.1, 0.1], [0.9, 0.1, 0.1], [0.1, 0.9, 0.1], [0.1, 0.1, 0.9]]);
        let (pieces, _) = cut_tet(&small).unwrap();
        assert_eq!(pieces.len(), 1);
        assert_eq!(pieces[0].0, [0, 0, 0]);
        // The corner tet of a 2×2×2 cube: the cells it meets with volume.
        let big = fixed([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]);
        let (pieces, arena) = cut_tet(&big).unwrap();
        let mut cells: Vec<[i64; 3]> = pieces.iter().map(|p| p.0).collect();
        cells.sort_unstable();
        assert_eq!(cells, vec![[0, 0, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0]]);
        // Every piece is closed: each directed edge of its faces is met once in each direction.
        for (_, poly) in &pieces {
            let mut edges = HashMap::default();
            for (_, l) in &poly.faces {
                for i in 0..l.len() {
                    *edges.entry((l[i], l[(i + 1) % l.len()])).or_insert(0) += 1;
                }
            }
            for (&(a, b), &n) in &edges {
                assert_eq!((n, edges.get(&(b, a))), (1, Some(&1)), "edge {a}-{b}");
            }
        }
        // The grid point (1, 0, 0)... lies on the tet's edge: found with its plane memberships.
        assert!(arena.iter().any(|v| v.planes == [Some(1), Some(0), Some(0)]));
    }
}
