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

use super::cells::{face_plane, Cells, Chart, Polygons};
use super::cut::Cut;
use crate::geometry::mixed::MixedMesh;
use glam::{DVec2, DVec3};
use std::collections::{HashMap, HashSet};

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
    /// Polygons with their holder on the first cell's side.
    polygons: Vec<(u32, (u32, u16))>,
}

/// How a group reaches the elements this round.
enum Rendering {
    /// Between two hexahedra, or a hexahedron's face on the boundary: no element of its own.
    Skip,
    /// Merged loops (`(vertex, 2D position, planes in the first cell's chart)`), and polygons kept as they are (fans
    /// from their smallest vertex), outward from the first cell.
    Faces { merged: Vec<Vec<LoopVertex>>, loose: Vec<(u32, u16)> },
}

impl Rendering {
    fn loose(g: &Group) -> Rendering {
        Rendering::Faces { merged: Vec::new(), loose: g.polygons.iter().map(|p| p.1).collect() }
    }
}

#[derive(Debug, Clone, Copy)]
struct LoopVertex {
    id: u32,
    at: DVec2,
    planes: [Option<i64>; 3],
}

/// What the assembly did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AssemblyStats {
    pub rounds: usize,
    pub candidates: usize,
    pub demoted: usize,
    pub cone_cells: usize,
    pub piece_cells: usize,
}

pub(super) struct Input<'a> {
    pub cut: &'a Cut,
    pub polys: &'a Polygons,
    pub cells: &'a Cells,
}

fn build_groups(input: &Input<'_>) -> (Vec<Group>, Vec<Vec<(u32, bool)>>) {
    let Input { cut, polys, cells } = *input;
    let mut index: HashMap<GroupKey, u32> = HashMap::new();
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
            groups.push(Group { key, first, second, polygons: Vec::new() });
            of_cell[first as usize].push((g, true));
            if let Some(s) = second {
                of_cell[s as usize].push((g, false));
            }
        }
        groups[g as usize].polygons.push((poly as u32, holder));
    }
    (groups, of_cell)
}

/// Plane `u_a = k` of a chart in the chart's target.
fn map_plane(chart: Chart, a: u8, k: i64) -> (u8, i64) {
    let i = (0..3).find(|&i| chart.pi.perm[i] as u8 == a).unwrap_or(0);
    (i as u8, chart.pi.sign[i] as i64 * k + chart.t[i])
}

/// The outward loop of a polygon as held by `holder` (global vertex ids).
fn loop_of(cut: &Cut, holder: (u32, u16)) -> Vec<u32> {
    let piece = &cut.pieces[holder.0 as usize];
    piece.faces[holder.1 as usize].corners.iter().map(|&c| piece.vertices[c as usize].id).collect()
}

/// Merges a group's polygons into loops in the first cell's chart; `None` if they do not form simple loops without
/// holes.
fn merge(input: &Input<'_>, polygons: &[(u32, u16)], axis: u8) -> Option<Vec<Vec<LoopVertex>>> {
    let Input { cut, cells, .. } = *input;
    let mut info: HashMap<u32, LoopVertex> = HashMap::new();
    let mut directed: HashSet<(u32, u32)> = HashSet::new();
    let (i, j) = match axis {
        0 => (1, 2),
        1 => (2, 0),
        _ => (0, 1),
    };
    for &holder in polygons {
        let piece = &cut.pieces[holder.0 as usize];
        let chart = cells.chart_of_piece[holder.0 as usize];
        let corners = &piece.faces[holder.1 as usize].corners;
        for k in 0..corners.len() {
            let v = &piece.vertices[corners[k] as usize];
            let r = chart.apply(v.uvw);
            info.entry(v.id).or_insert(LoopVertex {
                id: v.id,
                at: DVec2::new(r[i], r[j]),
                planes: chart.planes(v.planes),
            });
            let w = piece.vertices[corners[(k + 1) % corners.len()] as usize].id;
            if !directed.remove(&(w, v.id)) {
                directed.insert((v.id, w));
            }
        }
    }
    // Boundary edges by origin; a vertex where two merged regions touch has several (split below).
    let mut out_edges: HashMap<u32, Vec<u32>> = HashMap::new();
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

fn fan(l: &[u32]) -> Vec<[u32; 3]> {
    let m = (0..l.len()).min_by_key(|&k| l[k]).unwrap_or(0);
    let r: Vec<u32> = (0..l.len()).map(|k| l[(m + k) % l.len()]).collect();
    (1..r.len().saturating_sub(1)).map(|k| [r[0], r[k], r[k + 1]]).collect()
}

fn det(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    a.dot(b.cross(c))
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
    let margin = 1e-3 * size;
    let mut x = start;
    for _ in 0..200 {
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
    None
}

/// Directed edges of a closed outward surface: each once, each reverse once.
fn open_edges(faces: &[Vec<u32>]) -> Vec<(u32, u32)> {
    let mut count: HashMap<(u32, u32), i32> = HashMap::new();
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

/// Assembles the mesh from the initial kinds.
pub(super) fn assemble(input: &Input<'_>, mut kinds: Vec<Kind>) -> (MixedMesh, AssemblyStats) {
    let Input { cut, cells, .. } = *input;
    let positions = &cut.positions;
    let (groups, of_cell) = build_groups(input);
    let mut stats = AssemblyStats {
        candidates: kinds.iter().filter(|k| matches!(k, Kind::Hex(_))).count(),
        ..AssemblyStats::default()
    };
    let ncells = kinds.len();
    let cell_size = |c: usize| {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = -lo;
        for &p in &cells.pieces[c] {
            for v in &cut.pieces[p as usize].vertices {
                lo = lo.min(positions[v.id as usize]);
                hi = hi.max(positions[v.id as usize]);
            }
        }
        (hi - lo).max_element().max(f64::MIN_POSITIVE)
    };
    let mut surfaces: Vec<Vec<Vec<u32>>> = vec![Vec::new(); ncells];
    let mut apexes: Vec<Option<DVec3>> = vec![None; ncells];
    let mut loose = vec![false; groups.len()];
    loop {
        let mut force_loose: Vec<usize> = Vec::new();
        stats.rounds += 1;
        let mut demote: HashSet<u32> = HashSet::new();
        let mut to_pieces: HashSet<u32> = HashSet::new();
        for g in &groups {
            if let (Some(s), GroupKey::Interface(..)) = (g.second, g.key) {
                for (a, b) in [(g.first, s), (s, g.first)] {
                    if matches!(kinds[a as usize], Kind::Hex(_)) && kinds[b as usize] == Kind::Pieces {
                        dbg_count("hex-by-pieces");
                        demote.insert(a);
                    }
                }
            }
        }
        if demote.is_empty() {
            // Vertices on the edges of hexahedra (corners included), in the hexahedra's own pieces.
            let mut on_hex_edges: HashSet<u32> = HashSet::new();
            for c in 0..ncells {
                if let Kind::Hex(_) = kinds[c] {
                    let lo = cells.reference[c];
                    for &p in &cells.pieces[c] {
                        let chart = cells.chart_of_piece[p as usize];
                        for v in &cut.pieces[p as usize].vertices {
                            let r = chart.planes(v.planes);
                            let sides = (0..3).filter(|&a| r[a] == Some(lo[a]) || r[a] == Some(lo[a] + 1)).count();
                            if sides >= 2 {
                                on_hex_edges.insert(v.id);
                            }
                        }
                    }
                }
            }
            // Renderings.
            let renderings: Vec<Rendering> = groups
                .iter()
                .enumerate()
                .map(|(gi, g)| {
                    let sides = [Some(g.first), g.second];
                    let kind = |c: Option<u32>| c.map(|c| kinds[c as usize]);
                    let hexes = sides.iter().flatten().filter(|&&c| matches!(kinds[c as usize], Kind::Hex(_))).count();
                    let total = sides.iter().flatten().count();
                    if hexes == total {
                        return Rendering::Skip;
                    }
                    let pieces = sides.iter().any(|&c| kind(c) == Some(Kind::Pieces));
                    if pieces || cells.twisted[g.first as usize] || loose[gi] {
                        return Rendering::loose(g);
                    }
                    match g.key {
                        GroupKey::Interface(_, _, (a, _)) => {
                            let all: Vec<(u32, u16)> = g.polygons.iter().map(|p| p.1).collect();
                            match merge(input, &all, a) {
                                Some(merged) => Rendering::Faces { merged, loose: Vec::new() },
                                None => {
                                    dbg_count("unmergeable");
                                    Rendering::loose(g)
                                }
                            }
                        }
                        // On the boundary only the polygons along a hexahedron's edge are merged: the others keep
                        // the surface's shape.
                        GroupKey::BoundaryPlane(_, (a, _)) => {
                            let all: Vec<(u32, u16)> = g.polygons.iter().map(|p| p.1).collect();
                            let (along, rest): (Vec<(u32, u16)>, Vec<(u32, u16)>) = if flat(cut, &all) {
                                (all, Vec::new())
                            } else {
                                all.into_iter().partition(|&h| loop_of(cut, h).iter().any(|v| on_hex_edges.contains(v)))
                            };
                            if along.is_empty() {
                                return Rendering::loose(g);
                            }
                            match merge(input, &along, a) {
                                Some(merged) => Rendering::Faces { merged, loose: rest },
                                None => {
                                    dbg_count("unmergeable");
                                    Rendering::loose(g)
                                }
                            }
                        }
                        GroupKey::Loose(_) => Rendering::loose(g),
                    }
                })
                .collect();
            // Vertices that must stay.
            let mut blocked: HashSet<u32> = HashSet::new();
            for (g, r) in groups.iter().zip(&renderings) {
                if let Rendering::Faces { merged, loose } = r {
                    for &h in loose {
                        blocked.extend(loop_of(cut, h));
                    }
                    {
                        for l in merged {
                            let n = l.len();
                            for k in 0..n {
                                let (a, b, c) = (&l[(k + n - 1) % n], &l[k], &l[(k + 1) % n]);
                                let collinear = (0..3).any(|x| {
                                    b.planes[x].is_some()
                                        && a.planes[x] == b.planes[x]
                                        && c.planes[x] == b.planes[x]
                                        && {
                                            // Both neighbours on the same box edge line as b: two shared planes.
                                            (0..3)
                                                .filter(|&y| {
                                                    b.planes[y].is_some()
                                                        && a.planes[y] == b.planes[y]
                                                        && c.planes[y] == b.planes[y]
                                                })
                                                .count()
                                                >= 2
                                        }
                                });
                                if !collinear {
                                    blocked.insert(b.id);
                                }
                            }
                        }
                    }
                }
            }
            for c in 0..ncells {
                if kinds[c] == Kind::Pieces {
                    for &p in &cells.pieces[c] {
                        blocked.extend(cut.pieces[p as usize].vertices.iter().map(|v| v.id));
                    }
                }
            }
            // Each group's faces, outward from its first cell.
            let mut faces_of: Vec<Vec<Vec<u32>>> = Vec::with_capacity(groups.len());
            for (gi, (g, r)) in groups.iter().zip(&renderings).enumerate() {
                let mut faces = Vec::new();
                match r {
                    Rendering::Skip => {}
                    Rendering::Faces { merged: loops, loose } => {
                        for &h in loose {
                            faces.extend(fan(&loop_of(cut, h)).into_iter().map(|t| t.to_vec()));
                        }
                        let hex_side = [Some(g.first), g.second]
                            .into_iter()
                            .flatten()
                            .find(|&c| matches!(kinds[c as usize], Kind::Hex(_)));
                        for l in loops {
                            let kept: Vec<(u32, DVec2)> =
                                l.iter().filter(|v| blocked.contains(&v.id)).map(|v| (v.id, v.at)).collect();
                            if hex_side.is_some() && kept.len() == 4 {
                                faces.push(kept.iter().map(|v| v.0).collect());
                                continue;
                            }
                            if let Some(h) = hex_side {
                                dbg_count("hexface-not-4");
                                if std::env::var("HD_DEBUG4").is_ok() {
                                    eprintln!(
                                        "hexface loop {:?} kept {}",
                                        l.iter().map(|v| (v.id, blocked.contains(&v.id), v.planes)).collect::<Vec<_>>(),
                                        kept.len()
                                    );
                                }
                                demote.insert(h);
                            }
                            match ear_clip(&kept) {
                                Some(tris) => faces.extend(tris.into_iter().map(|t| t.to_vec())),
                                None => {
                                    // Degenerate in parameter space (a flat tet's polygons): kept as they are.
                                    dbg_count("ear");
                                    force_loose.push(gi);
                                }
                            }
                        }
                    }
                }
                faces_of.push(faces);
            }
            // Cone cells: close, then find an apex.
            let mut hexes_at: HashMap<u32, Vec<u32>> = HashMap::new();
            for (h, k) in kinds.iter().enumerate() {
                if let Kind::Hex(corners) = k {
                    for &v in corners {
                        hexes_at.entry(v).or_default().push(h as u32);
                    }
                }
            }
            for c in 0..ncells {
                if kinds[c] != Kind::Cone {
                    continue;
                }
                let mut surface: Vec<Vec<u32>> = Vec::new();
                for &(g, first) in &of_cell[c] {
                    for f in &faces_of[g as usize] {
                        if first {
                            surface.push(f.clone());
                        } else {
                            surface.push(f.iter().rev().copied().collect());
                        }
                    }
                }
                let open = open_edges(&surface);
                if !open.is_empty() {
                    // A vertex left on a hexahedron's edge: that hexahedron becomes a cone.
                    let ends: HashSet<u32> = open.iter().flat_map(|&(a, b)| [a, b]).collect();
                    let mut found = false;
                    for &v in &ends {
                        for &h in hexes_at.get(&v).map_or(&[][..], |l| l.as_slice()) {
                            if let Kind::Hex(corners) = kinds[h as usize] {
                                if HEX_EDGES
                                    .iter()
                                    .any(|e| ends.contains(&corners[e[0]]) && ends.contains(&corners[e[1]]))
                                {
                                    demote.insert(h);
                                    found = true;
                                }
                            }
                        }
                    }
                    if !found {
                        if std::env::var("HD_DEBUG3").is_ok() && stats.rounds == 1 {
                            eprintln!("cell {c} open {:?}", &open[..open.len().min(12)]);
                            for &(g, first) in &of_cell[c] {
                                let gg = &groups[g as usize];
                                let (m, l) = match &renderings[g as usize] {
                                    Rendering::Skip => (usize::MAX, 0),
                                    Rendering::Faces { merged, loose } => (merged.len(), loose.len()),
                                };
                                let kinds2: Vec<String> = [Some(gg.first), gg.second]
                                    .iter()
                                    .flatten()
                                    .map(|&x| {
                                        format!(
                                            "{:?}",
                                            match kinds[x as usize] {
                                                Kind::Hex(_) => "H",
                                                Kind::Cone => "C",
                                                Kind::Pieces => "P",
                                            }
                                        )
                                    })
                                    .collect();
                                eprintln!(
                                    "  group {g} {:?} first {first} sides {:?} merged {m} loose {l} faces {:?}",
                                    gg.key, kinds2, faces_of[g as usize]
                                );
                                if let Rendering::Faces { merged, .. } = &renderings[g as usize] {
                                    for lp in merged {
                                        eprintln!(
                                            "    loop {:?}",
                                            lp.iter()
                                                .map(|v| (v.id, blocked.contains(&v.id), v.planes))
                                                .collect::<Vec<_>>()
                                        );
                                    }
                                }
                            }
                        }
                        dbg_count("open-no-hex");
                        to_pieces.insert(c as u32);
                    } else {
                        dbg_count("open-hex");
                    }
                    continue;
                }
                let size = cell_size(c);
                let tiny = 1e-12 * size * size * size;
                let mut ids: Vec<u32> = surface.iter().flatten().copied().collect();
                ids.sort_unstable();
                ids.dedup();
                let mean = ids.iter().map(|&v| positions[v as usize]).sum::<DVec3>() / ids.len().max(1) as f64;
                match cone_constraints(positions, &surface).and_then(|k| find_apex(&k, mean, size, tiny)) {
                    Some(apex) => {
                        surfaces[c] = surface;
                        apexes[c] = Some(apex);
                    }
                    None => {
                        dbg_count("apex");
                        to_pieces.insert(c as u32);
                    }
                }
            }
        }
        if std::env::var("HD_DEBUG").is_ok() {
            eprintln!("round {} demote {} to_pieces {}", stats.rounds, demote.len(), to_pieces.len());
            dbg_dump();
        }
        if !force_loose.is_empty() {
            // Re-render those groups before judging any cell.
            for g in force_loose {
                loose[g] = true;
            }
            continue;
        }
        if demote.is_empty() && to_pieces.is_empty() {
            break;
        }
        for h in demote {
            if matches!(kinds[h as usize], Kind::Hex(_)) {
                kinds[h as usize] = Kind::Cone;
                stats.demoted += 1;
            }
        }
        for c in to_pieces {
            kinds[c as usize] = Kind::Pieces;
        }
    }
    // Elements.
    let mut out = MixedMesh { vertices: positions.clone(), ..MixedMesh::default() };
    for c in 0..ncells {
        match kinds[c] {
            Kind::Hex(h) => out.hexahedra.push(h),
            Kind::Cone => {
                stats.cone_cells += 1;
                let apex = out.vertices.len() as u32;
                out.vertices.push(apexes[c].unwrap_or(DVec3::ZERO));
                for f in &surfaces[c] {
                    match f.len() {
                        3 => out.tetrahedra.push([f[0], f[2], f[1], apex]),
                        _ => out.pyramids.push([f[0], f[3], f[2], f[1], apex]),
                    }
                }
            }
            Kind::Pieces => {
                stats.piece_cells += 1;
                for &p in &cells.pieces[c] {
                    let piece = &cut.pieces[p as usize];
                    let apex = out.vertices.len() as u32;
                    let mean = piece.vertices.iter().map(|v| positions[v.id as usize]).sum::<DVec3>()
                        / piece.vertices.len() as f64;
                    out.vertices.push(mean);
                    for face in &piece.faces {
                        let l: Vec<u32> = face.corners.iter().map(|&k| piece.vertices[k as usize].id).collect();
                        for t in fan(&l) {
                            out.tetrahedra.push([t[0], t[2], t[1], apex]);
                        }
                    }
                }
            }
        }
    }
    compact(&mut out);
    (out, stats)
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

thread_local! { static DBG: std::cell::RefCell<std::collections::BTreeMap<&'static str, usize>> = Default::default(); }
fn dbg_count(k: &'static str) {
    DBG.with(|d| *d.borrow_mut().entry(k).or_default() += 1);
}
fn dbg_dump() {
    DBG.with(|d| {
        eprintln!("  {:?}", d.borrow());
        d.borrow_mut().clear();
    });
}
