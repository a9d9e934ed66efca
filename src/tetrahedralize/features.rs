//! Sharp features of the input surface and the snapping of the tet mesh's boundary onto them (after Quartet:
//! corners first, then feature curves).
//!
//! A feature edge is a manifold input edge whose two faces' normals differ by more than the feature angle. Corners
//! are feature vertices of feature degree ≠ 2, or where a curve turns by more than 50°. Curves are chains of feature
//! edges between corners; closed loops are cut at three anchors. Snapping: each corner takes the nearest boundary
//! vertex; between the two vertices at a curve's ends, the shortest path over boundary edges (weighted by length plus
//! the distance to the curve) snaps onto the curve, vertex by vertex to its closest point.

use crate::geometry::bvh::closest_on_segment;
use crate::geometry::math::PortableMath;
use crate::geometry::surface::Surface;
use glam::DVec3;
use std::collections::{BinaryHeap, HashMap};

/// Feature curves and corners of a surface.
#[derive(Debug, Clone, Default)]
pub struct FeatureSet {
    /// Polylines from anchor to anchor (corners or loop anchors), `[n_curves] [points]`.
    pub curves: Vec<Vec<DVec3>>,
    /// Corners and loop anchors.
    pub anchors: Vec<DVec3>,
    /// Every feature edge, for measuring (`[n] [a, b]`).
    pub edges: Vec<[DVec3; 2]>,
    pub total_length: f64,
}

/// Detects sharp edges and corners (see the module docs).
pub fn detect_features(surface: &Surface, angle_degrees: f64) -> FeatureSet {
    let cos_limit = angle_degrees.to_radians().pcos();
    let v = &surface.vertices;
    let normals: Vec<DVec3> = surface
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i as usize]);
            (b - a).cross(c - a).normalize_or_zero()
        })
        .collect();
    let mut keys: Vec<(u32, u32, u32)> = Vec::with_capacity(3 * surface.triangles.len());
    for (f, t) in surface.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            keys.push((a.min(b), a.max(b), f as u32));
        }
    }
    keys.sort_unstable();
    let mut feature_edges: Vec<[u32; 2]> = Vec::new();
    let mut i = 0;
    while i < keys.len() {
        let mut j = i + 1;
        while j < keys.len() && keys[j].0 == keys[i].0 && keys[j].1 == keys[i].1 {
            j += 1;
        }
        if j - i == 2 && normals[keys[i].2 as usize].dot(normals[keys[i + 1].2 as usize]) < cos_limit {
            feature_edges.push([keys[i].0, keys[i].1]);
        }
        i = j;
    }
    let mut set = FeatureSet::default();
    if feature_edges.is_empty() {
        return set;
    }
    let mut adjacency: HashMap<u32, Vec<(u32, usize)>> = HashMap::new();
    for (e, &[a, b]) in feature_edges.iter().enumerate() {
        adjacency.entry(a).or_default().push((b, e));
        adjacency.entry(b).or_default().push((a, e));
        set.edges.push([v[a as usize], v[b as usize]]);
        set.total_length += (v[a as usize] - v[b as usize]).length();
    }
    let mut corner_ids: Vec<u32> = adjacency
        .iter()
        .filter(|(&vertex, nb)| {
            if nb.len() != 2 {
                return true;
            }
            let p = v[vertex as usize];
            let d0 = (p - v[nb[0].0 as usize]).normalize_or_zero();
            let d1 = (v[nb[1].0 as usize] - p).normalize_or_zero();
            d0.dot(d1) < 50f64.to_radians().pcos()
        })
        .map(|(&vertex, _)| vertex)
        .collect();
    corner_ids.sort_unstable();
    let mut is_corner: HashMap<u32, ()> = corner_ids.iter().map(|&c| (c, ())).collect();
    let mut used = vec![false; feature_edges.len()];
    let walk = |start: u32, first: (u32, usize), used: &mut Vec<bool>, is_corner: &HashMap<u32, ()>| {
        let mut chain = vec![start, first.0];
        used[first.1] = true;
        let mut current = first.0;
        while !is_corner.contains_key(&current) {
            let next = adjacency[&current].iter().find(|(_, e)| !used[*e]).copied();
            match next {
                Some((w, e)) => {
                    used[e] = true;
                    chain.push(w);
                    current = w;
                }
                None => break,
            }
        }
        chain
    };
    let mut chains: Vec<Vec<u32>> = Vec::new();
    for &c in &corner_ids {
        let mut nb = adjacency[&c].clone();
        nb.sort_unstable();
        for step in nb {
            if !used[step.1] {
                chains.push(walk(c, step, &mut used, &is_corner));
            }
        }
    }
    // Closed loops: anchor at their smallest vertex, cut in three.
    let mut loop_starts: Vec<u32> = feature_edges.iter().filter(|_| true).map(|e| e[0]).collect();
    loop_starts.sort_unstable();
    for s in loop_starts {
        let Some(step) = adjacency[&s].iter().copied().filter(|st| !used[st.1]).min() else { continue };
        is_corner.insert(s, ());
        let chain = walk(s, step, &mut used, &is_corner);
        let n = chain.len() - 1;
        if n >= 3 {
            let cuts = [0, n / 3, 2 * n / 3, n];
            for w in cuts.windows(2) {
                chains.push(chain[w[0]..=w[1]].to_vec());
            }
        } else {
            chains.push(chain);
        }
    }
    let mut anchors: Vec<u32> = chains.iter().flat_map(|c| [c[0], c[c.len() - 1]]).collect();
    anchors.sort_unstable();
    anchors.dedup();
    set.anchors = anchors.iter().map(|&a| v[a as usize]).collect();
    set.curves = chains.iter().map(|c| c.iter().map(|&i| v[i as usize]).collect()).collect();
    set
}

/// A uniform hash grid of segments for nearest-segment queries within a radius.
pub struct SegmentGrid {
    cell: f64,
    segments: Vec<[DVec3; 2]>,
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl SegmentGrid {
    /// Indexes `segments` for queries of radius up to `radius`.
    pub fn new(segments: Vec<[DVec3; 2]>, radius: f64) -> SegmentGrid {
        let mean = segments.iter().map(|s| (s[1] - s[0]).length()).sum::<f64>() / segments.len().max(1) as f64;
        let cell = radius.max(mean).max(f64::MIN_POSITIVE);
        let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
        for (k, s) in segments.iter().enumerate() {
            let lo = ((s[0].min(s[1]) - DVec3::splat(radius)) / cell).floor();
            let hi = ((s[0].max(s[1]) + DVec3::splat(radius)) / cell).floor();
            for z in lo.z as i64..=hi.z as i64 {
                for y in lo.y as i64..=hi.y as i64 {
                    for x in lo.x as i64..=hi.x as i64 {
                        cells.entry([x, y, z]).or_default().push(k as u32);
                    }
                }
            }
        }
        SegmentGrid { cell, segments, cells }
    }

    /// The nearest point of any segment within the indexed radius of `p` (distance, point).
    pub fn nearest(&self, p: DVec3) -> Option<(f64, DVec3)> {
        let c = (p / self.cell).floor();
        let list = self.cells.get(&[c.x as i64, c.y as i64, c.z as i64])?;
        let mut best: Option<(f64, DVec3)> = None;
        for &k in list {
            let [a, b] = self.segments[k as usize];
            let q = a.lerp(b, closest_on_segment(p, a, b));
            let d = (q - p).length();
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, q));
            }
        }
        best
    }
}

/// What [`snap_to_features`] moved: `locked[v]` for the snapped vertices, every vertex's position before, and the
/// curve a snapped vertex slides on (`curve_of[v]`, index into [`FeatureSet::curves`]; [`NO_CURVE`] for corners and
/// unsnapped vertices).
pub struct Snapped {
    pub locked: Vec<bool>,
    pub original: Vec<DVec3>,
    pub curve_of: Vec<u32>,
}

/// No curve: see [`Snapped::curve_of`].
pub const NO_CURVE: u32 = u32::MAX;

/// Boundary vertices and boundary edges (`[n_v]` adjacency) of a tet set.
pub fn boundary_graph(vertex_count: usize, tets: &[[u32; 4]]) -> (Vec<bool>, Vec<Vec<u32>>) {
    let faces = crate::geometry::boundary_faces(tets);
    let mut on = vec![false; vertex_count];
    let mut adjacency: Vec<Vec<u32>> = vec![Vec::new(); vertex_count];
    for f in &faces {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            on[a as usize] = true;
            if !adjacency[a as usize].contains(&b) {
                adjacency[a as usize].push(b);
            }
            if !adjacency[b as usize].contains(&a) {
                adjacency[b as usize].push(a);
            }
        }
    }
    (on, adjacency)
}

#[derive(PartialEq)]
struct Entry(f64, u32);
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // A min-heap on the distance, ties by index.
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// Closest point on a polyline and its distance.
pub fn closest_on_polyline(p: DVec3, line: &[DVec3]) -> (f64, DVec3) {
    let mut best = (f64::INFINITY, p);
    for w in line.windows(2) {
        let q = w[0].lerp(w[1], closest_on_segment(p, w[0], w[1]));
        let d = (q - p).length();
        if d < best.0 {
            best = (d, q);
        }
    }
    best
}

/// Snaps boundary vertices onto the features (see the module docs). Anchors closer than half a cell share one
/// vertex; a curve whose two ends share one is not snapped.
pub fn snap_to_features(vertices: &mut [DVec3], tets: &[[u32; 4]], features: &FeatureSet, h: f64) -> Snapped {
    let original = vertices.to_vec();
    let mut locked = vec![false; vertices.len()];
    let mut curve_of = vec![NO_CURVE; vertices.len()];
    let (on_boundary, adjacency) = boundary_graph(vertices.len(), tets);
    let boundary: Vec<u32> = (0..vertices.len() as u32).filter(|&v| on_boundary[v as usize]).collect();
    // A hash grid of boundary vertices for nearest-vertex queries.
    let cell = h;
    let key = |p: DVec3| {
        let c = (p / cell).floor();
        [c.x as i64, c.y as i64, c.z as i64]
    };
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for &b in &boundary {
        grid.entry(key(vertices[b as usize])).or_default().push(b);
    }
    let nearest_free = |p: DVec3, locked: &[bool]| -> Option<u32> {
        let c = key(p);
        let mut best: Option<(f64, u32)> = None;
        for dz in -2..=2 {
            for dy in -2..=2 {
                for dx in -2..=2 {
                    if let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        for &v in list {
                            let d = (original[v as usize] - p).length();
                            if !locked[v as usize] && best.is_none_or(|(bd, bv)| d < bd || (d == bd && v < bv)) {
                                best = Some((d, v));
                            }
                        }
                    }
                }
            }
        }
        best.filter(|(d, _)| *d <= 2.0 * h).map(|(_, v)| v)
    };
    // Corners and anchors.
    let mut anchor_vertex: HashMap<[u64; 3], u32> = HashMap::new();
    let bits = |p: DVec3| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
    let mut placed: Vec<(DVec3, u32)> = Vec::new();
    for &a in &features.anchors {
        // Anchors closer than half a cell share a vertex (the mesh cannot separate them).
        if let Some(&(_, v)) = placed.iter().find(|(p, _)| (*p - a).length() < 0.5 * h) {
            anchor_vertex.insert(bits(a), v);
            continue;
        }
        if let Some(v) = nearest_free(a, &locked) {
            placed.push((a, v));
            vertices[v as usize] = a;
            locked[v as usize] = true;
            anchor_vertex.insert(bits(a), v);
        }
    }
    // Curves: shortest boundary paths between their end vertices.
    let mut dist: HashMap<u32, (f64, u32)> = HashMap::new();
    for (c, curve) in features.curves.iter().enumerate() {
        let (Some(&s), Some(&t)) =
            (anchor_vertex.get(&bits(curve[0])), anchor_vertex.get(&bits(curve[curve.len() - 1])))
        else {
            continue;
        };
        if s == t {
            continue;
        }
        // Dijkstra in a corridor around the curve, widened once if that fails; then allowed through vertices
        // already locked (they stay where they are).
        let mut found = false;
        for (corridor, through_locked) in [(1.5, false), (3.0, false), (3.0, true)] {
            dist.clear();
            let mut heap = BinaryHeap::new();
            dist.insert(s, (0.0, u32::MAX));
            heap.push(Entry(0.0, s));
            let mut pops = 0usize;
            while let Some(Entry(d, v)) = heap.pop() {
                if v == t {
                    found = true;
                    break;
                }
                pops += 1;
                if pops > 200_000 {
                    break;
                }
                if d > dist.get(&v).map_or(f64::INFINITY, |x| x.0) {
                    continue;
                }
                for &w in &adjacency[v as usize] {
                    let penalty = if locked[w as usize] && w != t {
                        if !through_locked {
                            continue;
                        }
                        10.0 * h
                    } else {
                        0.0
                    };
                    let (pv, pw) = (vertices[v as usize], vertices[w as usize]);
                    let (dw, _) = closest_on_polyline(pw, curve);
                    if dw > corridor * h {
                        continue;
                    }
                    let (dm, _) = closest_on_polyline((pv + pw) * 0.5, curve);
                    let nd = d + (pw - pv).length() + 4.0 * dm + 2.0 * dw + penalty;
                    if nd < dist.get(&w).map_or(f64::INFINITY, |x| x.0) {
                        dist.insert(w, (nd, v));
                        heap.push(Entry(nd, w));
                    }
                }
            }
            if found {
                break;
            }
        }
        if !found {
            // No boundary path joins the curve's ends (e.g. they lie on different pieces of a thin solid).
            continue;
        }
        // The path from s to t, then shortcuts: a vertex whose two path neighbours share a boundary edge is
        // skipped (otherwise the triangle of the three collapses onto the curve).
        let mut path = vec![t];
        let mut v = dist[&t].1;
        while v != u32::MAX {
            path.push(v);
            if v == s {
                break;
            }
            v = dist[&v].1;
        }
        let mut shortened: Vec<u32> = Vec::with_capacity(path.len());
        for &v in &path {
            while shortened.len() >= 2 && adjacency[shortened[shortened.len() - 2] as usize].contains(&v) {
                shortened.pop();
            }
            shortened.push(v);
        }
        for &v in &shortened[1..shortened.len() - 1] {
            if locked[v as usize] {
                continue;
            }
            let (_, q) = closest_on_polyline(vertices[v as usize], curve);
            vertices[v as usize] = q;
            locked[v as usize] = true;
            curve_of[v as usize] = c as u32;
        }
    }
    Snapped { locked, original, curve_of }
}
