//! From cells to a conforming mesh of mixed elements.
//!
//! Each cell becomes one of three kinds:
//! - **hexahedron**: a whole box with a good enough scaled Jacobian, its eight corners;
//! - **cone**: the cell's boundary surface joined to one interior apex — a pyramid on every quad it shares with a
//!   hexahedron, a tet on every triangle. The cell's boundary polygons on one grid plane (towards one neighbour, or on
//!   the domain boundary where it lies on an iso-surface) are merged and re-triangulated, dropping the vertices that
//!   lie along a box edge between their neighbours, so a hexahedron's face reaches the cone as one quad and its edges
//!   carry no vertices;
//! - **pieces**: each convex piece joined to its own centroid (always valid), where the cone is not.
//!
//! Conformity is kept by construction (both sides of a polygon group use one triangulation) and checked: a cone
//! whose boundary surface does not close (a vertex left on a hexahedron's edge) turns the hexahedra of its open
//! edges into cones; a hexahedron beside a piecewise cell turns into a cone; a cone not star-shaped from its apex
//! turns into pieces. The loop ends because every round only demotes.

use super::cells::{face_plane, Cells, Chart, Holder, Polygons};
use super::cut::Cut;
use crate::geometry::hash::{HashMap, HashSet};
use crate::geometry::mixed::{MixedMesh, HEX_FACES};
use glam::{DVec2, DVec3};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Hex([u32; 8]),
    Cone,
    Pieces,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum GroupKey {
    /// Between two cells on one grid plane (of the first cell's chart).
    Interface(u32, u32, (u8, i64)),
    /// A cell's boundary polygons on one grid plane (an iso-surface of the boundary).
    BoundaryPlane(u32, (u8, i64)),
    /// Any other polygon, alone.
    Loose(u32),
}

struct Group {
    key: GroupKey,
    first: u32,
    second: Option<u32>,
    /// The group's polygons, each by its holder on the first cell's side.
    holders: Vec<Holder>,
}

/// How a group reaches the elements this round.
enum Rendering {
    /// Between two hexahedra, or a hexahedron's face on the boundary: no element of its own.
    Skip,
    /// Merged loops (`(vertex, 2D position, planes in the first cell's chart)`), and polygons kept as they are (fans
    /// from their smallest vertex), outward from the first cell.
    Faces { merged: Merged, loose: Loose },
}

/// The polygons of a group kept as they are: all of them, or some.
enum Loose {
    All,
    Some(Vec<Holder>),
}

impl Loose {
    fn holders<'a>(&'a self, g: &'a Group) -> &'a [Holder] {
        match self {
            Loose::All => &g.holders,
            Loose::Some(h) => h,
        }
    }
}

/// Merged loops: the group's cached merge of all its polygons, or loops of this round's own.
enum Merged {
    All,
    Own(Vec<Vec<LoopVertex>>),
}

impl Merged {
    fn loops<'a>(&'a self, cache: &'a GroupCache) -> &'a [Vec<LoopVertex>] {
        match self {
            Merged::All => cache.merged_all.as_ref().and_then(|m| m.as_deref()).unwrap_or(&[]),
            Merged::Own(l) => l,
        }
    }
}

impl Rendering {
    fn loose(_: &Group) -> Rendering {
        Rendering::Faces { merged: Merged::Own(Vec::new()), loose: Loose::All }
    }
}

#[derive(Debug, Clone, Copy)]
struct LoopVertex {
    id: u32,
    at: DVec2,
    planes: [Option<i64>; 3],
}

/// What the assembly did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct AssemblyStats {
    pub rounds: usize,
    pub candidates: usize,
    pub demoted: usize,
    pub cone_cells: usize,
    pub piece_cells: usize,
    /// Cones (a cone may cover several cells), cones found not closed, not star-shaped, and joins of cells.
    pub cones: usize,
    pub open_cones: usize,
    pub star_failures: usize,
    pub joins: usize,
    /// Demotions (with repeats): beside a cell of pieces, a face reaching the other side not as one quad, a
    /// vertex left on an edge.
    pub demoted_beside_pieces: usize,
    pub demoted_face_not_quad: usize,
    pub demoted_crack: usize,
    pub demoted_joined: usize,
}

pub(super) struct Input<'a> {
    pub cut: &'a Cut,
    pub polys: &'a Polygons,
    pub cells: &'a Cells,
}

fn build_groups(input: &Input<'_>) -> (Vec<Group>, Vec<Vec<(u32, bool)>>) {
    let Input { cut, polys, cells } = *input;
    let mut index: HashMap<GroupKey, u32> = HashMap::default();
    let mut groups: Vec<Group> = Vec::new();
    let mut of_cell: Vec<Vec<(u32, bool)>> = vec![Vec::new(); cells.pieces.len()];
    for (poly, holders) in polys.holders.iter().enumerate() {
        let [Some(h0), h1] = *holders else { continue };
        let c0 = cells.of_piece[h0.0 as usize];
        let c1 = h1.map(|h| cells.of_piece[h.0 as usize]);
        if c1 == Some(c0) {
            continue; // inside a cell
        }
        // The first side is the cell of lower index.
        let (first, holder, second) = match (c1, h1) {
            (Some(c), Some(h)) if c < c0 => (c, h, Some(c0)),
            _ => (c0, h0, c1),
        };
        let plane = face_plane(cut, holder.0, holder.1).map(|(a, k)| {
            let chart = cells.chart_of_piece[holder.0 as usize];
            map_plane(chart, a, k)
        });
        let key = match (second, plane) {
            (Some(s), Some(p)) => GroupKey::Interface(first, s, p),
            (None, Some(p)) => GroupKey::BoundaryPlane(first, p),
            _ => GroupKey::Loose(poly as u32),
        };
        let next = groups.len() as u32;
        let g = *index.entry(key).or_insert(next);
        if g == next {
            groups.push(Group { key, first, second, holders: Vec::new() });
            of_cell[first as usize].push((g, true));
            if let Some(s) = second {
                of_cell[s as usize].push((g, false));
            }
        }
        groups[g as usize].holders.push(holder);
    }
    (groups, of_cell)
}

/// Plane `u_a = k` of a chart in the chart's target.
fn map_plane(chart: Chart, a: u8, k: i64) -> (u8, i64) {
    let i = (0..3).find(|&i| chart.pi.perm[i] == a).unwrap_or(0);
    (i as u8, chart.pi.sign[i] as i64 * k + chart.t[i])
}

/// The outward loop of a polygon as held by `holder` (global vertex ids).
fn loop_of(cut: &Cut, holder: (u32, u16)) -> Vec<u32> {
    let piece = cut.piece(holder.0);
    piece.corners(&piece.faces[holder.1 as usize]).iter().map(|&c| piece.vertices[c as usize].id).collect()
}

/// Merges a group's polygons into loops in the first cell's chart; `None` if they do not form simple loops without
/// holes.
fn merge(input: &Input<'_>, polygons: &[(u32, u16)], axis: u8) -> Option<Vec<Vec<LoopVertex>>> {
    let Input { cut, cells, .. } = *input;
    let mut info: HashMap<u32, LoopVertex> = HashMap::default();
    let mut directed: HashSet<(u32, u32)> = HashSet::default();
    let (i, j) = match axis {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    for &holder in polygons {
        let piece = cut.piece(holder.0);
        let chart = cells.chart_of_piece[holder.0 as usize];
        let corners = piece.corners(&piece.faces[holder.1 as usize]);
        for k in 0..corners.len() {
            let v = &piece.vertices[corners[k] as usize];
            let r = chart.apply(v.uvw);
            info.entry(v.id).or_insert(LoopVertex {
                id: v.id,
                at: DVec2::new(r[i], r[j]),
                planes: chart.planes(v.planes()),
            });
            let w = piece.vertices[corners[(k + 1) % corners.len()] as usize].id;
            if !directed.remove(&(w, v.id)) {
                directed.insert((v.id, w));
            }
        }
    }
    // Boundary edges by origin; a vertex where two merged regions touch has several (split below).
    let mut out_edges: HashMap<u32, Vec<u32>> = HashMap::default();
    let mut sorted: Vec<(u32, u32)> = directed.into_iter().collect();
    sorted.sort_unstable();
    for &(a, b) in &sorted {
        out_edges.entry(a).or_default().push(b);
    }
    let mut loops = Vec::new();
    for &(a0, b0) in &sorted {
        let Some(list) = out_edges.get_mut(&a0) else { continue };
        let Some(k) = list.iter().position(|&x| x == b0) else { continue };
        list.swap_remove(k);
        // Trace edges until back at the start vertex with no other way on.
        let mut walk = vec![a0];
        let mut v = b0;
        while v != a0 {
            walk.push(v);
            if walk.len() > sorted.len() + 1 {
                return None;
            }
            let list = out_edges.get_mut(&v)?;
            let w = list.pop()?;
            v = w;
        }
        // Split at repeated vertices into simple loops.
        let mut stack: Vec<u32> = Vec::new();
        for &x in &walk {
            if let Some(pos) = stack.iter().position(|&y| y == x) {
                let sub: Vec<u32> = stack.drain(pos + 1..).collect();
                if sub.len() >= 2 {
                    let mut l = vec![x];
                    l.extend(sub);
                    loops.push(l);
                }
            } else {
                stack.push(x);
            }
        }
        if stack.len() >= 3 {
            loops.push(stack);
        } else if !stack.is_empty() && stack.len() < 3 && stack.len() != 1 {
            return None;
        }
    }
    let loops: Vec<Vec<LoopVertex>> = loops.into_iter().map(|l| l.iter().map(|v| info[v]).collect()).collect();
    if loops.iter().any(|l| l.len() < 3) {
        return None;
    }
    if loops.len() > 1 {
        for a in 0..loops.len() {
            for b in 0..loops.len() {
                if a != b && inside(loops[a][0].at, &loops[b]) {
                    return None;
                }
            }
        }
    }
    Some(loops)
}

/// Whether polygons lie on one plane in the world (to rounding): then merging them keeps the surface's shape.
fn flat(cut: &Cut, polygons: &[(u32, u16)]) -> bool {
    let mut points = Vec::new();
    let mut normal = DVec3::ZERO;
    for &h in polygons {
        let l: Vec<DVec3> = loop_of(cut, h).iter().map(|&v| cut.positions[v as usize]).collect();
        for k in 1..l.len() - 1 {
            normal += (l[k] - l[0]).cross(l[k + 1] - l[0]);
        }
        points.extend(l);
    }
    let length = normal.length();
    if !(length > 0.0) || points.is_empty() {
        return false;
    }
    let n = normal / length;
    let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        let d = n.dot(*p);
        (lo.min(d), hi.max(d))
    });
    let extent = points.iter().fold(0.0f64, |m, p| m.max((*p - points[0]).length()));
    hi - lo <= 1e-9 * extent.max(f64::MIN_POSITIVE)
}

fn inside(p: DVec2, l: &[LoopVertex]) -> bool {
    let mut c = false;
    for k in 0..l.len() {
        let (a, b) = (l[k].at, l[(k + 1) % l.len()].at);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            c = !c;
        }
    }
    c
}

fn cross2(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// Ear clipping of a simple loop; triangles keep the loop's orientation.
fn ear_clip(l: &[(u32, DVec2)]) -> Option<Vec<[u32; 3]>> {
    let area: f64 = (0..l.len()).map(|k| l[k].1.perp_dot(l[(k + 1) % l.len()].1)).sum();
    let s = area.signum();
    let mut rest: Vec<(u32, DVec2)> = l.to_vec();
    let mut out = Vec::with_capacity(l.len().saturating_sub(2));
    while rest.len() > 3 {
        let n = rest.len();
        let ear = (0..n).find(|&k| {
            let (a, b, c) = (rest[(k + n - 1) % n].1, rest[k].1, rest[(k + 1) % n].1);
            if !(s * cross2(a, b, c) > 1e-12) {
                return false;
            }
            (0..n).filter(|&m| m != k && m != (k + n - 1) % n && m != (k + 1) % n).all(|m| {
                let p = rest[m].1;
                !(s * cross2(a, b, p) >= 0.0 && s * cross2(b, c, p) >= 0.0 && s * cross2(c, a, p) >= 0.0)
            })
        })?;
        out.push([rest[(ear + n - 1) % n].0, rest[ear].0, rest[(ear + 1) % n].0]);
        rest.remove(ear);
    }
    if rest.len() == 3 {
        let (a, b, c) = (rest[0].1, rest[1].1, rest[2].1);
        if !(s * cross2(a, b, c) > 1e-12) {
            return None;
        }
        out.push([rest[0].0, rest[1].0, rest[2].0]);
    }
    Some(out)
}

/// A loop's world positions projected onto its mean plane (Newell's normal), for a loop degenerate in parameter
/// space (a region the map collapses).
fn projected(positions: &[DVec3], l: &[(u32, DVec2)]) -> Vec<(u32, DVec2)> {
    let p: Vec<DVec3> = l.iter().map(|v| positions[v.0 as usize]).collect();
    let mut n = DVec3::ZERO;
    for k in 0..p.len() {
        n += p[k].cross(p[(k + 1) % p.len()]);
    }
    let n = n.normalize_or_zero();
    let e1 = n.any_orthonormal_vector();
    let e2 = n.cross(e1);
    l.iter().zip(&p).map(|(v, x)| (v.0, DVec2::new(x.dot(e1), x.dot(e2)))).collect()
}

fn fan(l: &[u32]) -> Vec<[u32; 3]> {
    let m = (0..l.len()).min_by_key(|&k| l[k]).unwrap_or(0);
    let r: Vec<u32> = (0..l.len()).map(|k| l[(m + k) % l.len()]).collect();
    (1..r.len().saturating_sub(1)).map(|k| [r[0], r[k], r[k + 1]]).collect()
}

/// The tets whose volume must be positive for a cone over `faces` (outward) from an apex: per triangle one, per quad
/// its four corner tets (both diagonal splits), each as three points `(a, b, c)` with volume `det(b−a, c−a, x−a)`.
fn cone_constraints(positions: &[DVec3], faces: &[Vec<u32>]) -> Option<Vec<[DVec3; 3]>> {
    let mut out = Vec::with_capacity(faces.len());
    for f in faces {
        let p: Vec<DVec3> = f.iter().map(|&v| positions[v as usize]).collect();
        match p.len() {
            3 => out.push([p[0], p[2], p[1]]),
            4 => {
                let q = [p[0], p[3], p[2], p[1]];
                out.extend([[q[0], q[1], q[2]], [q[0], q[2], q[3]], [q[0], q[1], q[3]], [q[1], q[2], q[3]]]);
            }
            _ => return None,
        }
    }
    Some(out)
}

/// An apex from which every cone tet has volume above `tiny`: the constraints are half-spaces, so the apex is found
/// by relaxation (Agmon–Motzkin: step onto the most violated one with a margin), from `start`.
fn find_apex(constraints: &[[DVec3; 3]], start: DVec3, size: f64, tiny: f64) -> Option<DVec3> {
    // Unit normals and offsets: volume = (n·x − d)·|n|.
    let planes: Vec<(DVec3, f64, f64)> = constraints
        .iter()
        .filter_map(|[a, b, c]| {
            let n = (*b - *a).cross(*c - *a);
            let l = n.length();
            (l > 0.0).then(|| (n / l, (n / l).dot(*a), l))
        })
        .collect();
    if planes.len() < constraints.len() {
        return None;
    }
    for margin in [1e-3 * size, 1e-5 * size, 1e-8 * size] {
        let mut x = start;
        for _ in 0..400 {
            let mut worst = (f64::INFINITY, 0usize);
            let mut ok = true;
            for (k, &(n, d, l)) in planes.iter().enumerate() {
                let s = n.dot(x) - d;
                if !(s * l > tiny) {
                    ok = false;
                }
                if s < worst.0 {
                    worst = (s, k);
                }
            }
            if ok {
                return Some(x);
            }
            let (n, _, _) = planes[worst.1];
            x += n * (margin - worst.0);
        }
    }
    None
}

/// An apex for a cone over `surface`, if the surface is star-shaped from some point.
fn apex_of(positions: &[DVec3], surface: &[Vec<u32>]) -> Option<DVec3> {
    let mut ids: Vec<u32> = surface.iter().flatten().copied().collect();
    ids.sort_unstable();
    ids.dedup();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for &v in &ids {
        lo = lo.min(positions[v as usize]);
        hi = hi.max(positions[v as usize]);
    }
    let size = (hi - lo).max_element().max(f64::MIN_POSITIVE);
    let tiny = 1e-12 * size * size * size;
    let mean = ids.iter().map(|&v| positions[v as usize]).sum::<DVec3>() / ids.len().max(1) as f64;
    cone_constraints(positions, surface).and_then(|k| find_apex(&k, mean, size, tiny))
}

/// A surface without the faces met in both orientations (the faces between two joined cones).
fn cancel_pairs(faces: Vec<Vec<u32>>) -> Vec<Vec<u32>> {
    let canonical = |f: &[u32]| {
        let m = (0..f.len()).min_by_key(|&k| f[k]).unwrap_or(0);
        (0..f.len()).map(|k| f[(m + k) % f.len()]).collect::<Vec<u32>>()
    };
    let mut count: HashMap<Vec<u32>, usize> = HashMap::default();
    for f in &faces {
        *count.entry(canonical(f)).or_default() += 1;
    }
    faces
        .into_iter()
        .filter(|f| {
            let mut r = f.clone();
            r.reverse();
            !count.contains_key(&canonical(&r))
        })
        .collect()
}

/// Directed edges of a closed outward surface: each once, each reverse once.
fn open_edges(faces: &[Vec<u32>]) -> Vec<(u32, u32)> {
    let mut count: HashMap<(u32, u32), i32> = HashMap::default();
    for f in faces {
        for k in 0..f.len() {
            *count.entry((f[k], f[(k + 1) % f.len()])).or_default() += 1;
        }
    }
    let mut open: Vec<(u32, u32)> =
        count.iter().filter(|(&(a, b), &n)| n != 1 || count.get(&(b, a)) != Some(&1)).map(|(&e, _)| e).collect();
    open.sort_unstable();
    open
}

const HEX_EDGES: [[usize; 2]; 12] =
    [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6], [3, 7]];

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

/// The most cells one cone may cover (a cell not star-shaped from any point joins a neighbour's cone).
const MAX_CLUSTER: usize = 8;

/// The vertices on a whole cell's box edges (corners included), from its own pieces.
fn box_edge_vertices(input: &Input<'_>, c: usize) -> Vec<u32> {
    let Input { cut, cells, .. } = *input;
    let lo = cells.reference[c];
    let mut out = Vec::new();
    for &p in &cells.pieces[c] {
        let chart = cells.chart_of_piece[p as usize];
        for v in cut.piece(p).vertices {
            let r = chart.planes(v.planes());
            if (0..3).filter(|&a| r[a] == Some(lo[a]) || r[a] == Some(lo[a] + 1)).count() >= 2 {
                out.push(v.id);
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// The hexahedra and the vertices on their edges (with how many hexahedra have each), kept as hexahedra are
/// turned into cones.
struct HexEdges {
    of_cell: Vec<Vec<u32>>,
    count: HashMap<u32, u32>,
}

impl HexEdges {
    fn new(input: &Input<'_>, kinds: &[Kind]) -> HexEdges {
        let mut of_cell = vec![Vec::new(); kinds.len()];
        let mut count: HashMap<u32, u32> = HashMap::default();
        for (c, k) in kinds.iter().enumerate() {
            if let Kind::Hex(_) = k {
                of_cell[c] = box_edge_vertices(input, c);
                for &v in &of_cell[c] {
                    *count.entry(v).or_default() += 1;
                }
            }
        }
        HexEdges { of_cell, count }
    }

    fn contains(&self, v: u32) -> bool {
        self.count.contains_key(&v)
    }

    /// Cell `c` is no longer a hexahedron: the vertices that are now on no hexahedron's edge.
    fn remove(&mut self, c: usize) -> Vec<u32> {
        let mut left = Vec::new();
        for v in std::mem::take(&mut self.of_cell[c]) {
            if let Some(n) = self.count.get_mut(&v) {
                *n -= 1;
                if *n == 0 {
                    self.count.remove(&v);
                    left.push(v);
                }
            }
        }
        left
    }
}

/// How a group is drawn this round.
/// Per group, what does not change between rounds: whether its polygons are flat in the world, and the merge of all
/// of them.
#[derive(Default)]
struct GroupCache {
    flat: Option<bool>,
    merged_all: Option<Option<Vec<Vec<LoopVertex>>>>,
    /// The last round's faces and what they were made from (see [`assemble`]).
    faces: Option<(Vec<u32>, FacesOutcome)>,
}

/// A group's faces for one rendering, or what stops them.
#[derive(Debug)]
enum FacesOutcome {
    Faces(Vec<Vec<u32>>),
    /// A hexahedron's face does not reach the other side as its quad.
    NotQuad,
    /// A merged loop could not be triangulated.
    Degenerate,
}

fn render(
    input: &Input<'_>,
    g: &Group,
    kinds: &[Kind],
    same_cone: bool,
    loose: bool,
    on_hex_edges: &HexEdges,
    cache: &mut GroupCache,
) -> Rendering {
    let Input { cut, cells, .. } = *input;
    let sides = [Some(g.first), g.second];
    let hexes = sides.iter().flatten().filter(|&&c| matches!(kinds[c as usize], Kind::Hex(_))).count();
    if same_cone || hexes == sides.iter().flatten().count() {
        return Rendering::Skip;
    }
    let pieces = sides.iter().flatten().any(|&c| kinds[c as usize] == Kind::Pieces);
    if pieces || cells.twisted[g.first as usize] || loose {
        return Rendering::loose(g);
    }
    let all: &[Holder] = &g.holders;
    let merge_all = |cache: &mut GroupCache, axis: u8| {
        let merged = cache.merged_all.get_or_insert_with(|| merge(input, all, axis));
        match merged {
            Some(_) => Rendering::Faces { merged: Merged::All, loose: Loose::Some(Vec::new()) },
            None => Rendering::loose(g),
        }
    };
    let (axis, along, rest) = match g.key {
        GroupKey::Interface(_, _, (a, _)) => return merge_all(cache, a),
        // On the boundary only the polygons at a hexahedron's edges are merged, unless the surface is flat there:
        // the others keep the surface's shape.
        GroupKey::BoundaryPlane(_, (a, _)) => {
            if *cache.flat.get_or_insert_with(|| flat(cut, all)) {
                return merge_all(cache, a);
            }
            let (along, rest): (Vec<Holder>, Vec<Holder>) =
                all.iter().partition(|&&h| loop_of(cut, h).iter().any(|&v| on_hex_edges.contains(v)));
            (a, along, rest)
        }
        GroupKey::Loose(_) => return Rendering::loose(g),
    };
    if along.is_empty() {
        return Rendering::loose(g);
    }
    match merge(input, &along, axis) {
        Some(merged) => Rendering::Faces { merged: Merged::Own(merged), loose: Loose::Some(rest) },
        None => Rendering::loose(g),
    }
}

/// Whether `b` lies on a box edge line together with its loop neighbours `a` and `c` (two grid planes shared).
fn collinear(a: &LoopVertex, b: &LoopVertex, c: &LoopVertex) -> bool {
    (0..3).filter(|&y| b.planes[y].is_some() && a.planes[y] == b.planes[y] && c.planes[y] == b.planes[y]).count() >= 2
}

/// A cluster's cone: the cells it covers, the round it was made in, its surface (outward) and apex.
struct Cone {
    members: Vec<u32>,
    made_in: usize,
    surface: Vec<Vec<u32>>,
    apex: DVec3,
}

/// What became of a cluster's cone this round.
enum ConeOutcome {
    /// Its cells and faces are as when its cone was made.
    Kept,
    /// Its surface does not close: the hexahedra whose edges the open edges run along (none: the cells become
    /// pieces).
    Open(Vec<u32>),
    Made(Cone),
    /// Not star-shaped from any point found.
    Failing(Vec<Vec<u32>>),
}

fn sorted(set: HashSet<u32>) -> Vec<u32> {
    let mut v: Vec<u32> = set.into_iter().collect();
    v.sort_unstable();
    v
}

/// Per vertex, the groups on grid planes with a polygon through it (`[n_v]`, flattened): the groups whose rendering
/// or faces may change with the vertex (a loose polygon's group is drawn as it is, whatever its vertices).
struct VertexGroups {
    start: Vec<u32>,
    groups: Vec<u32>,
}

impl VertexGroups {
    fn new(cut: &Cut, groups: &[Group], vertices: usize) -> VertexGroups {
        let each = |f: &mut dyn FnMut(u32, u32)| {
            for (gi, g) in groups.iter().enumerate() {
                if let GroupKey::Loose(_) = g.key {
                    continue;
                }
                for &(p, face) in &g.holders {
                    let piece = cut.piece(p);
                    for &c in piece.corners(&piece.faces[face as usize]) {
                        f(piece.vertices[c as usize].id, gi as u32);
                    }
                }
            }
        };
        // Counted, then filled; a vertex met again in the same group is skipped (its last entry is that group).
        let mut last = vec![u32::MAX; vertices];
        let mut count = vec![0u32; vertices + 1];
        each(&mut |v, g| {
            if last[v as usize] != g {
                last[v as usize] = g;
                count[v as usize + 1] += 1;
            }
        });
        for k in 0..vertices {
            count[k + 1] += count[k];
        }
        let mut groups_of = vec![0u32; count[vertices] as usize];
        let mut fill = count.clone();
        last.iter_mut().for_each(|l| *l = u32::MAX);
        each(&mut |v, g| {
            if last[v as usize] != g {
                last[v as usize] = g;
                groups_of[fill[v as usize] as usize] = g;
                fill[v as usize] += 1;
            }
        });
        VertexGroups { start: count, groups: groups_of }
    }

    fn of(&self, v: u32) -> &[u32] {
        &self.groups[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }
}

/// Groups marked for a new rendering.
struct Marks {
    marked: Vec<bool>,
    list: Vec<u32>,
}

impl Marks {
    fn mark(&mut self, g: u32) {
        if !std::mem::replace(&mut self.marked[g as usize], true) {
            self.list.push(g);
        }
    }
}

/// The cells' kinds with what depends on them: the hexahedra's edge vertices and corners, the groups to render
/// again, and the cells turned into pieces since the last round.
struct Work {
    kinds: Vec<Kind>,
    hex_edges: HexEdges,
    hexes_at: HashMap<u32, Vec<u32>>,
    dirty: Marks,
    /// Cells turned into pieces: not yet counted in the kept vertices, not yet looked beside.
    new_pieces: Vec<u32>,
    pieces_unseen: Vec<u32>,
}

impl Work {
    fn new(input: &Input<'_>, kinds: Vec<Kind>, groups: usize) -> Work {
        let hex_edges = HexEdges::new(input, &kinds);
        let mut hexes_at: HashMap<u32, Vec<u32>> = HashMap::default();
        for (h, k) in kinds.iter().enumerate() {
            if let Kind::Hex(corners) = k {
                for &v in corners {
                    hexes_at.entry(v).or_default().push(h as u32);
                }
            }
        }
        let dirty = Marks { marked: vec![true; groups], list: (0..groups as u32).collect() };
        let pieces: Vec<u32> = (0..kinds.len() as u32).filter(|&c| kinds[c as usize] == Kind::Pieces).collect();
        Work { kinds, hex_edges, hexes_at, dirty, new_pieces: pieces.clone(), pieces_unseen: pieces }
    }

    fn mark_cell(&mut self, c: u32, of_cell: &[Vec<(u32, bool)>]) {
        for &(g, _) in &of_cell[c as usize] {
            self.dirty.mark(g);
        }
    }

    /// Turns hexahedron `c` into a cone cell; whether it was one.
    fn turn_to_cone(&mut self, c: u32, of_cell: &[Vec<(u32, bool)>], groups_at: &VertexGroups) -> bool {
        let Kind::Hex(corners) = self.kinds[c as usize] else { return false };
        self.kinds[c as usize] = Kind::Cone;
        for v in self.hex_edges.remove(c as usize) {
            for &g in groups_at.of(v) {
                self.dirty.mark(g);
            }
        }
        for v in corners {
            if let Some(l) = self.hexes_at.get_mut(&v) {
                l.retain(|&h| h != c);
            }
        }
        self.mark_cell(c, of_cell);
        true
    }

    fn turn_to_pieces(&mut self, c: u32, of_cell: &[Vec<(u32, bool)>]) {
        if self.kinds[c as usize] != Kind::Pieces {
            self.kinds[c as usize] = Kind::Pieces;
            self.new_pieces.push(c);
            self.pieces_unseen.push(c);
            self.mark_cell(c, of_cell);
        }
    }
}

/// Calls `f` with every vertex a rendering keeps (with repeats): the corners of its polygons kept as they are and the
/// corners of its merged loops.
fn for_blocked(cut: &Cut, g: &Group, r: &Rendering, cache: &GroupCache, mut f: impl FnMut(u32)) {
    let Rendering::Faces { merged, loose } = r else { return };
    for &(p, face) in loose.holders(g) {
        let piece = cut.piece(p);
        for &c in piece.corners(&piece.faces[face as usize]) {
            f(piece.vertices[c as usize].id);
        }
    }
    for l in merged.loops(cache) {
        let n = l.len();
        for k in 0..n {
            if !collinear(&l[(k + n - 1) % n], &l[k], &l[(k + 1) % n]) {
                f(l[k].id);
            }
        }
    }
}

/// Why a hexahedron candidate became part of a cone (the first reason it was demoted for).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Demotion {
    BesidePieces,
    FaceNotQuad,
    Crack,
    Joined,
}

/// How the cells ended: their final kinds, and for each candidate turned into a cone why.
pub(super) struct Fates {
    pub kinds: Vec<Kind>,
    pub demoted: Vec<Option<Demotion>>,
}

/// Assembles the mesh from the initial kinds.
pub(super) fn assemble(input: &Input<'_>, kinds: Vec<Kind>) -> (MixedMesh, AssemblyStats, Fates) {
    let Input { cut, cells, .. } = *input;
    let positions = &cut.positions;
    let (groups, of_cell) = build_groups(input);
    let ncells = kinds.len();
    let mut stats = AssemblyStats {
        candidates: kinds.iter().filter(|k| matches!(k, Kind::Hex(_))).count(),
        ..AssemblyStats::default()
    };
    let mut parent: Vec<u32> = (0..ncells as u32).collect();
    let mut loose = vec![false; groups.len()];
    let mut caches: Vec<GroupCache> = (0..groups.len()).map(|_| GroupCache::default()).collect();
    let groups_at = VertexGroups::new(cut, &groups, positions.len());
    let mut work = Work::new(input, kinds, groups.len());
    let mut cones: HashMap<u32, Cone> = HashMap::default();
    // Per vertex, how many renderings (and cells of pieces) keep it.
    let mut blocked = vec![0u32; positions.len()];
    let mut renderings: Vec<Rendering> = (0..groups.len()).map(|_| Rendering::Skip).collect();
    // Per group: whether its cache holds faces of the current rendering, whether its outcome asks for a change
    // (looked at again every round until it is made), and the round its faces last changed.
    let mut has_faces = vec![false; groups.len()];
    let mut pending = vec![false; groups.len()];
    let mut changed_in = vec![0usize; groups.len()];
    let mut demoted_by: Vec<Option<Demotion>> = vec![None; ncells];
    loop {
        stats.rounds += 1;
        let round = stats.rounds;
        let mut demote: HashSet<u32> = HashSet::default();
        // The first reason each cell of `demote` was put there for this round.
        let mut reason: HashMap<u32, Demotion> = HashMap::default();
        // A hexahedron beside a cell of pieces cannot share its face as one quad (cells only become pieces, so the
        // cells made pieces since the last look are the ones to look beside).
        for c in std::mem::take(&mut work.pieces_unseen) {
            for &(gi, _) in &of_cell[c as usize] {
                let g = &groups[gi as usize];
                if let (Some(s), GroupKey::Interface(..)) = (g.second, g.key) {
                    let other = if g.first == c { s } else { g.first };
                    if matches!(work.kinds[other as usize], Kind::Hex(_)) {
                        stats.demoted_beside_pieces += 1;
                        demote.insert(other);
                        reason.entry(other).or_insert(Demotion::BesidePieces);
                    }
                }
            }
        }
        if !demote.is_empty() {
            for h in sorted(demote) {
                if work.turn_to_cone(h, &of_cell, &groups_at) {
                    stats.demoted += 1;
                    demoted_by[h as usize] = reason.get(&h).copied();
                }
            }
            continue;
        }

        let root: Vec<u32> = (0..ncells as u32).map(|c| find(&mut parent, c)).collect();
        // The renderings of the groups something changed for, and the vertices that must stay: in polygons kept as
        // they are, corners of merged loops, in cells of pieces (counted, so that a change is undone exactly).
        let mut flipped: Vec<u32> = Vec::new();
        let mut look = std::mem::take(&mut work.dirty.list);
        for &gi in &look {
            let gi = gi as usize;
            work.dirty.marked[gi] = false;
            let g = &groups[gi];
            let same = g.second.is_some_and(|s| root[s as usize] == root[g.first as usize]);
            let r = render(input, g, &work.kinds, same, loose[gi], &work.hex_edges, &mut caches[gi]);
            for_blocked(cut, g, &renderings[gi], &caches[gi], |v| {
                blocked[v as usize] -= 1;
                if blocked[v as usize] == 0 {
                    flipped.push(v);
                }
            });
            for_blocked(cut, g, &r, &caches[gi], |v| {
                blocked[v as usize] += 1;
                if blocked[v as usize] == 1 {
                    flipped.push(v);
                }
            });
            renderings[gi] = r;
        }
        for c in std::mem::take(&mut work.new_pieces) {
            for &p in &cells.pieces[c as usize] {
                for v in cut.piece(p).vertices {
                    blocked[v.id as usize] += 1;
                    if blocked[v.id as usize] == 1 {
                        flipped.push(v.id);
                    }
                }
            }
        }
        // Each group's faces, outward from its first cell, for the groups whose rendering, kept vertices or cells
        // changed, and those still asking for a change (the others keep the last round's).
        let mut seen = vec![false; groups.len()];
        look.retain(|&g| !std::mem::replace(&mut seen[g as usize], true));
        for v in flipped {
            for &g in groups_at.of(v) {
                if !std::mem::replace(&mut seen[g as usize], true) {
                    look.push(g);
                }
            }
        }
        for (g, p) in pending.iter().enumerate() {
            if *p && !std::mem::replace(&mut seen[g], true) {
                look.push(g as u32);
            }
        }
        look.sort_unstable();
        let mut newly_loose = Vec::new();
        for &gi in &look {
            let gi = gi as usize;
            let g = &groups[gi];
            let had = has_faces[gi];
            has_faces[gi] = false;
            pending[gi] = false;
            let Rendering::Faces { merged, loose } = &renderings[gi] else {
                if had {
                    changed_in[gi] = round;
                }
                continue;
            };
            let loose = loose.holders(g);
            let kinds = &work.kinds;
            let hex_side =
                [Some(g.first), g.second].into_iter().flatten().find(|&c| matches!(kinds[c as usize], Kind::Hex(_)));
            let loops = merged.loops(&caches[gi]);
            let mut signature: Vec<u32> = vec![hex_side.map_or(u32::MAX, |h| h)];
            for &(p, f) in loose {
                signature.extend([p, f as u32]);
            }
            for l in loops {
                signature.push(u32::MAX);
                signature.extend(l.iter().filter(|v| blocked[v.id as usize] > 0).map(|v| v.id));
            }
            if !matches!(&caches[gi].faces, Some((sig, _)) if *sig == signature) {
                let mut faces = Vec::new();
                for &h in loose {
                    faces.extend(fan(&loop_of(cut, h)).into_iter().map(|t| t.to_vec()));
                }
                let mut outcome = None;
                for l in loops {
                    let kept: Vec<(u32, DVec2)> =
                        l.iter().filter(|v| blocked[v.id as usize] > 0).map(|v| (v.id, v.at)).collect();
                    if let Some(h) = hex_side {
                        // The hexahedron's face must reach the cone as its quad: the loop, once its vertices on
                        // box edges are dropped, is one of the hexahedron's faces.
                        let Kind::Hex(corners) = kinds[h as usize] else { continue };
                        let mut ids: Vec<u32> = kept.iter().map(|v| v.0).collect();
                        ids.sort_unstable();
                        let is_face = kept.len() == 4
                            && HEX_FACES.iter().any(|f| {
                                let mut q = f.map(|k| corners[k]);
                                q.sort_unstable();
                                q[..] == ids[..]
                            });
                        if is_face {
                            faces.push(kept.iter().map(|v| v.0).collect());
                        } else {
                            outcome = Some(FacesOutcome::NotQuad);
                        }
                        continue;
                    }
                    match ear_clip(&kept).or_else(|| ear_clip(&projected(positions, &kept))) {
                        Some(tris) => faces.extend(tris.into_iter().map(|t| t.to_vec())),
                        None => outcome = outcome.or(Some(FacesOutcome::Degenerate)),
                    }
                }
                caches[gi].faces = Some((signature, outcome.unwrap_or(FacesOutcome::Faces(faces))));
                changed_in[gi] = round;
            }
            match caches[gi].faces.as_ref().map(|f| &f.1) {
                Some(FacesOutcome::Faces(_)) => has_faces[gi] = true,
                Some(FacesOutcome::NotQuad) => {
                    pending[gi] = true;
                    stats.demoted_face_not_quad += 1;
                    if let Some(h) = hex_side {
                        demote.insert(h);
                        reason.entry(h).or_insert(Demotion::FaceNotQuad);
                    }
                }
                Some(FacesOutcome::Degenerate) => {
                    pending[gi] = true;
                    newly_loose.push(gi);
                }
                None => {}
            }
            if had != has_faces[gi] {
                changed_in[gi] = round;
            }
        }
        if !newly_loose.is_empty() {
            for g in newly_loose {
                loose[g] = true;
                work.dirty.mark(g as u32);
            }
            continue;
        }
        if !demote.is_empty() {
            // Judge the cones once the hexahedra they meet are settled.
            for h in sorted(demote) {
                if work.turn_to_cone(h, &of_cell, &groups_at) {
                    stats.demoted += 1;
                    demoted_by[h as usize] = reason.get(&h).copied();
                }
            }
            continue;
        }
        // Cones, one per cluster of cells; a cluster whose cells and faces are as when its cone was made keeps it.
        let mut members: HashMap<u32, Vec<u32>> = HashMap::default();
        for c in 0..ncells {
            if work.kinds[c] == Kind::Cone {
                members.entry(root[c]).or_default().push(c as u32);
            }
        }
        let mut roots: Vec<u32> = members.keys().copied().collect();
        roots.sort_unstable();
        let mut previous = std::mem::take(&mut cones);
        let mut to_pieces: Vec<u32> = Vec::new();
        let mut joins: Vec<(u32, u32)> = Vec::new();
        let mut failing: Vec<(u32, Vec<Vec<u32>>)> = Vec::new();
        // Each cluster's outcome, in parallel (clusters in order, so the result does not depend on the threads).
        let outcomes: Vec<ConeOutcome> = {
            let (kinds, hexes_at, previous) = (&work.kinds, &work.hexes_at, &previous);
            let (caches, has_faces, changed_in, members) = (&caches, &has_faces, &changed_in, &members);
            let of_cell = &of_cell;
            let parts: Vec<&[u32]> = roots.chunks(256).collect();
            crate::parallel::map_parts(parts, |_, part| {
                part.iter()
                    .map(|&r| {
                        let cluster = &members[&r];
                        if let Some(cone) = previous.get(&r) {
                            let unchanged = cone.members == *cluster
                                && cluster.iter().all(|&c| {
                                    of_cell[c as usize].iter().all(|&(g, _)| changed_in[g as usize] <= cone.made_in)
                                });
                            if unchanged {
                                return ConeOutcome::Kept;
                            }
                        }
                        let mut surface: Vec<Vec<u32>> = Vec::new();
                        for &c in cluster {
                            for &(g, first) in &of_cell[c as usize] {
                                let faces = match (&caches[g as usize].faces, has_faces[g as usize]) {
                                    (Some((_, FacesOutcome::Faces(f))), true) => &f[..],
                                    _ => &[],
                                };
                                for f in faces {
                                    surface.push(if first { f.clone() } else { f.iter().rev().copied().collect() });
                                }
                            }
                        }
                        let open = open_edges(&surface);
                        if !open.is_empty() {
                            // A vertex left on a hexahedron's edge: that hexahedron becomes a cone.
                            let ends: HashSet<u32> = open.iter().flat_map(|&(a, b)| [a, b]).collect();
                            let mut ends_sorted: Vec<u32> = ends.iter().copied().collect();
                            ends_sorted.sort_unstable();
                            let mut cracked = Vec::new();
                            for &v in &ends_sorted {
                                for &h in hexes_at.get(&v).map_or(&[][..], |l| l.as_slice()) {
                                    if let Kind::Hex(corners) = kinds[h as usize] {
                                        if HEX_EDGES
                                            .iter()
                                            .any(|e| ends.contains(&corners[e[0]]) && ends.contains(&corners[e[1]]))
                                        {
                                            cracked.push(h);
                                        }
                                    }
                                }
                            }
                            return ConeOutcome::Open(cracked);
                        }
                        let known = previous.get(&r).filter(|c| c.surface == surface).map(|c| c.apex);
                        match known.or_else(|| apex_of(positions, &surface)) {
                            Some(apex) => {
                                ConeOutcome::Made(Cone { members: cluster.clone(), made_in: round, surface, apex })
                            }
                            None => ConeOutcome::Failing(surface),
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .into_iter()
            .flatten()
            .collect()
        };
        for (&r, outcome) in roots.iter().zip(outcomes) {
            match outcome {
                ConeOutcome::Kept => {
                    if let Some(cone) = previous.remove(&r) {
                        cones.insert(r, cone);
                    }
                }
                ConeOutcome::Open(cracked) => {
                    stats.open_cones += 1;
                    stats.demoted_crack += cracked.len();
                    if cracked.is_empty() {
                        to_pieces.extend(&members[&r]);
                    }
                    for &h in &cracked {
                        reason.entry(h).or_insert(Demotion::Crack);
                    }
                    demote.extend(cracked);
                }
                ConeOutcome::Made(cone) => {
                    cones.insert(r, cone);
                }
                ConeOutcome::Failing(surface) => {
                    stats.star_failures += 1;
                    failing.push((r, surface));
                }
            }
        }
        // A cluster not star-shaped from any point tries one cone with each neighbouring cluster in turn (cones first,
        // then most shared polygons); else its cells become pieces.
        let mut taken: HashSet<u32> = HashSet::default();
        for (r, surface) in failing {
            let cluster = &members[&r];
            // Neighbours by shared polygons: (is a cone, count) ranks cones first.
            let mut shared: HashMap<u32, (bool, usize)> = HashMap::default();
            if cluster.len() < MAX_CLUSTER {
                for &c in cluster {
                    for &(g, _) in &of_cell[c as usize] {
                        let g = &groups[g as usize];
                        let (Some(s), GroupKey::Interface(..)) = (g.second, g.key) else { continue };
                        let other = if g.first == c { s } else { g.first };
                        let o = root[other as usize];
                        if o == r || taken.contains(&o) {
                            continue;
                        }
                        let is_cone = match work.kinds[other as usize] {
                            Kind::Cone if cones.contains_key(&o) => true,
                            Kind::Hex(_) => false,
                            _ => continue,
                        };
                        shared.entry(o).or_insert((is_cone, 0)).1 += g.holders.len();
                    }
                }
            }
            let mut order: Vec<((bool, usize), u32)> = shared.into_iter().map(|(o, n)| (n, o)).collect();
            order.sort_unstable_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
            let mut joined = false;
            for &((is_cone, _), o) in &order {
                let (other_surface, size) = if is_cone {
                    (cones[&o].surface.clone(), members[&o].len())
                } else {
                    let Kind::Hex(h) = work.kinds[o as usize] else { continue };
                    (HEX_FACES.iter().map(|f| f.iter().map(|&k| h[k]).collect()).collect(), 1)
                };
                if size + cluster.len() > MAX_CLUSTER {
                    continue;
                }
                let union = cancel_pairs(surface.iter().chain(other_surface.iter()).cloned().collect());
                if !open_edges(&union).is_empty() {
                    continue;
                }
                if let Some(apex) = apex_of(positions, &union) {
                    cones.remove(&o);
                    // Made again next round from the joined cells' faces (this apex kept if they are the same).
                    cones.insert(r.min(o), Cone { members: Vec::new(), made_in: round, surface: union, apex });
                    joins.push((r, o));
                    taken.insert(r);
                    taken.insert(o);
                    joined = true;
                    break;
                }
            }
            if !joined {
                to_pieces.extend(cluster);
            }
        }
        if demote.is_empty() && to_pieces.is_empty() && joins.is_empty() {
            break;
        }
        for h in sorted(demote) {
            if work.turn_to_cone(h, &of_cell, &groups_at) {
                stats.demoted += 1;
                demoted_by[h as usize] = reason.get(&h).copied();
            }
        }
        for (r, other) in joins {
            if work.turn_to_cone(other, &of_cell, &groups_at) {
                stats.demoted += 1;
                stats.demoted_joined += 1;
                demoted_by[other as usize] = Some(Demotion::Joined);
            }
            // The groups between the two clusters are now inside one cone.
            for c in members.get(&r).into_iter().chain(members.get(&other)).flatten().chain([&other]) {
                work.mark_cell(*c, &of_cell);
            }
            let (a, b) = (find(&mut parent, r), find(&mut parent, other));
            if a != b {
                parent[a.max(b) as usize] = a.min(b);
                stats.joins += 1;
            }
        }
        for c in to_pieces {
            work.turn_to_pieces(c, &of_cell);
        }
    }
    let kinds = work.kinds;
    // Elements.
    let mut out = MixedMesh { vertices: positions.clone(), ..MixedMesh::default() };
    let mut roots: Vec<&u32> = cones.keys().collect();
    roots.sort_unstable();
    for r in roots {
        let Cone { surface, apex, .. } = &cones[r];
        stats.cones += 1;
        let a = out.vertices.len() as u32;
        out.vertices.push(*apex);
        for f in surface {
            match f.len() {
                3 => out.tetrahedra.push([f[0], f[2], f[1], a]),
                _ => out.pyramids.push([f[0], f[3], f[2], f[1], a]),
            }
        }
    }
    for c in 0..ncells {
        match kinds[c] {
            Kind::Hex(h) => out.hexahedra.push(h),
            Kind::Cone => stats.cone_cells += 1,
            Kind::Pieces => {
                stats.piece_cells += 1;
                for &p in &cells.pieces[c] {
                    let piece = cut.piece(p);
                    let apex = out.vertices.len() as u32;
                    let mean = piece.vertices.iter().map(|v| positions[v.id as usize]).sum::<DVec3>()
                        / piece.vertices.len() as f64;
                    out.vertices.push(mean);
                    for face in piece.faces {
                        let l: Vec<u32> = piece.corners(face).iter().map(|&k| piece.vertices[k as usize].id).collect();
                        for t in fan(&l) {
                            out.tetrahedra.push([t[0], t[2], t[1], apex]);
                        }
                    }
                }
            }
        }
    }
    compact(&mut out);
    (out, stats, Fates { kinds, demoted: demoted_by })
}

/// Drops the vertices no element uses, renumbering the rest in order.
fn compact(mesh: &mut MixedMesh) {
    let mut used = vec![false; mesh.vertices.len()];
    let elements = mesh
        .hexahedra
        .iter()
        .flatten()
        .chain(mesh.prisms.iter().flatten())
        .chain(mesh.pyramids.iter().flatten())
        .chain(mesh.tetrahedra.iter().flatten());
    for &v in elements {
        used[v as usize] = true;
    }
    let mut map = vec![u32::MAX; used.len()];
    let mut vertices = Vec::new();
    for (i, &u) in used.iter().enumerate() {
        if u {
            map[i] = vertices.len() as u32;
            vertices.push(mesh.vertices[i]);
        }
    }
    mesh.vertices = vertices;
    let m = |v: &mut u32| *v = map[*v as usize];
    mesh.hexahedra.iter_mut().flatten().for_each(m);
    mesh.prisms.iter_mut().flatten().for_each(m);
    mesh.pyramids.iter_mut().flatten().for_each(m);
    mesh.tetrahedra.iter_mut().flatten().for_each(m);
}
