//! Isosurface stuffing (Labelle & Shewchuk 2007) on a uniform body-centred cubic lattice.
//!
//! The lattice has corner vertices on a grid of spacing `h` and a centre vertex in every cell; each pair of
//! neighbouring centres and each edge of the face between them span one tet (12 tets a cell, all congruent). Lattice
//! vertices are classified inside/outside by the generalized winding number of the surface (exactly near the
//! surface, by flood fill elsewhere). Where an edge crosses the surface its cut point is the crossing; a vertex
//! closer to a cut point than α times the edge length (α = 0.24999 on the long edges, 0.41189 on the short ones, the
//! paper's values) is warped onto it. Each tet is then replaced by the part of it inside the surface: whole, cut to
//! a tet, a pyramid or a prism, the quadrilaterals split along the diagonal at their smallest vertex index.
//!
//! Deviations from the paper: the lattice is uniform (no octree grading inside); the quadrilateral diagonal rule is
//! "smallest index" instead of the parity rule on black/red edges, which is also conforming across neighbours but
//! voids part of the angle guarantee; the cut points come from exact segment–triangle crossings of the input rather
//! than from a signed distance's zero.

use super::TetraError;
use crate::geometry::bvh::Bvh;
use glam::DVec3;
use std::collections::HashMap;

/// Lattice warp thresholds of Labelle & Shewchuk (long: axis-parallel edges of length h; short: √3/2·h).
const ALPHA_LONG: f64 = 0.24999;
const ALPHA_SHORT: f64 = 0.41189;

/// What stuffing produced: vertices (lattice vertices used, then cut points), positively oriented tets, and which
/// vertices lie on the surface.
pub struct Stuffed {
    pub vertices: Vec<DVec3>,
    pub tets: Vec<[u32; 4]>,
    pub on_surface: Vec<bool>,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum State {
    Inside,
    Outside,
    Zero,
}

struct Lattice {
    lo: DVec3,
    h: f64,
    n: [usize; 3],
    corners: usize,
}

impl Lattice {
    fn corner(&self, i: usize, j: usize, k: usize) -> u32 {
        (i + (self.n[0] + 1) * (j + (self.n[1] + 1) * k)) as u32
    }
    fn center(&self, i: usize, j: usize, k: usize) -> u32 {
        (self.corners + i + self.n[0] * (j + self.n[1] * k)) as u32
    }
    fn count(&self) -> usize {
        self.corners + self.n[0] * self.n[1] * self.n[2]
    }
    fn position(&self, v: u32) -> DVec3 {
        let v = v as usize;
        if v < self.corners {
            let (nx, ny) = (self.n[0] + 1, self.n[1] + 1);
            let (i, j, k) = (v % nx, (v / nx) % ny, v / (nx * ny));
            self.lo + self.h * DVec3::new(i as f64, j as f64, k as f64)
        } else {
            let c = v - self.corners;
            let (nx, ny) = (self.n[0], self.n[1]);
            let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
            self.lo + self.h * DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5)
        }
    }
    fn is_center(&self, v: u32) -> bool {
        v as usize >= self.corners
    }
    /// Lattice neighbours of `v` (corner–corner and centre–centre along the axes, corner–centre diagonals).
    fn neighbours(&self, v: u32, out: &mut Vec<u32>) {
        out.clear();
        let vi = v as usize;
        let [nx, ny, nz] = self.n;
        if vi < self.corners {
            let (i, j, k) = (vi % (nx + 1), (vi / (nx + 1)) % (ny + 1), vi / ((nx + 1) * (ny + 1)));
            let c = [i, j, k];
            let lim = [nx, ny, nz];
            for a in 0..3 {
                if c[a] > 0 {
                    let mut d = c;
                    d[a] -= 1;
                    out.push(self.corner(d[0], d[1], d[2]));
                }
                if c[a] < lim[a] {
                    let mut d = c;
                    d[a] += 1;
                    out.push(self.corner(d[0], d[1], d[2]));
                }
            }
            for dk in 0..2 {
                for dj in 0..2 {
                    for di in 0..2 {
                        if i + di >= 1 && j + dj >= 1 && k + dk >= 1 && i + di <= nx && j + dj <= ny && k + dk <= nz {
                            out.push(self.center(i + di - 1, j + dj - 1, k + dk - 1));
                        }
                    }
                }
            }
        } else {
            let ci = vi - self.corners;
            let (i, j, k) = (ci % nx, (ci / nx) % ny, ci / (nx * ny));
            let c = [i, j, k];
            for a in 0..3 {
                if c[a] > 0 {
                    let mut d = c;
                    d[a] -= 1;
                    out.push(self.center(d[0], d[1], d[2]));
                }
                if c[a] + 1 < self.n[a] {
                    let mut d = c;
                    d[a] += 1;
                    out.push(self.center(d[0], d[1], d[2]));
                }
            }
            for dk in 0..2 {
                for dj in 0..2 {
                    for di in 0..2 {
                        out.push(self.corner(i + di, j + dj, k + dk));
                    }
                }
            }
        }
    }
}

/// Largest lattice accepted (vertices): bounds memory and time before anything is allocated.
#[cfg(not(target_arch = "wasm32"))]
pub const MAX_LATTICE_VERTICES: usize = 60_000_000;
#[cfg(target_arch = "wasm32")]
pub const MAX_LATTICE_VERTICES: usize = 16_000_000;

/// Stuffs the solid bounded by the surface in `bvh` (bounding box `bounds`) with a lattice of spacing `h`.
pub fn stuff(bvh: &Bvh, bounds: (DVec3, DVec3), h: f64) -> Result<Stuffed, TetraError> {
    let lo = bounds.0 - DVec3::splat(1.5 * h);
    let ext = bounds.1 + DVec3::splat(1.5 * h) - lo;
    let n = [ext.x, ext.y, ext.z].map(|e| (e / h).ceil().max(1.0));
    let estimate = (n[0] + 1.0) * (n[1] + 1.0) * (n[2] + 1.0) + n[0] * n[1] * n[2];
    if !(estimate <= MAX_LATTICE_VERTICES as f64) {
        return Err(TetraError::TooLarge(format!(
            "the lattice would have {estimate:.3e} vertices (the limit here is {MAX_LATTICE_VERTICES}); ask for fewer \
             tets or a larger cell"
        )));
    }
    let n = n.map(|v| v as usize);
    let lattice = Lattice { lo, h, n, corners: (n[0] + 1) * (n[1] + 1) * (n[2] + 1) };
    let count = lattice.count();

    // Vertices within h of a triangle's box are "near": every lattice edge that crosses the surface joins two of them.
    let mut near = vec![false; count];
    for c in bvh.triangle_corners() {
        let tlo = c[0].min(c[1]).min(c[2]) - DVec3::splat(h);
        let thi = c[0].max(c[1]).max(c[2]) + DVec3::splat(h);
        let a = ((tlo - lo) / h).floor().max(DVec3::ZERO);
        let b = ((thi - lo) / h).ceil();
        let (a, b) = ([a.x, a.y, a.z].map(|v| v as usize), [b.x, b.y, b.z].map(|v| v as usize));
        for k in a[2]..=b[2].min(n[2]) {
            for j in a[1]..=b[1].min(n[1]) {
                for i in a[0]..=b[0].min(n[0]) {
                    near[lattice.corner(i, j, k) as usize] = true;
                    if i < n[0] && j < n[1] && k < n[2] {
                        near[lattice.center(i, j, k) as usize] = true;
                    }
                }
            }
        }
    }
    // Exact winding numbers at the near vertices.
    let near_list: Vec<u32> = (0..count as u32).filter(|&v| near[v as usize]).collect();
    let mut near_inside = vec![false; near_list.len()];
    crate::parallel::for_each_chunk(&mut near_inside, 1, |first, part| {
        for (k, inside) in part.iter_mut().enumerate() {
            *inside = bvh.winding_number(lattice.position(near_list[first + k])) > 0.5;
        }
    });
    let mut inside = vec![false; count];
    for (k, &v) in near_list.iter().enumerate() {
        inside[v as usize] = near_inside[k];
    }
    drop(near_inside);
    // Flood fill the far vertices: one winding number per connected far region.
    let mut seen = near.clone();
    let mut stack = Vec::new();
    let mut nb = Vec::with_capacity(14);
    for s in 0..count {
        if seen[s] {
            continue;
        }
        let value = bvh.winding_number(lattice.position(s as u32)) > 0.5;
        seen[s] = true;
        stack.push(s as u32);
        while let Some(v) = stack.pop() {
            inside[v as usize] = value;
            lattice.neighbours(v, &mut nb);
            for &w in &nb {
                if !seen[w as usize] {
                    seen[w as usize] = true;
                    stack.push(w);
                }
            }
        }
    }
    drop(seen);
    drop(near);

    // Candidate tets: at least one inside vertex; oriented positively on the lattice.
    let mut candidates: Vec<[u32; 4]> = Vec::new();
    for axis in 0..3 {
        let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let cell = [i, j, k];
                    if cell[axis] + 1 >= n[axis] {
                        continue;
                    }
                    let mut next = cell;
                    next[axis] += 1;
                    let c1 = lattice.center(i, j, k);
                    let c2 = lattice.center(next[0], next[1], next[2]);
                    // The face between them: corners at index cell[axis] + 1 along `axis`.
                    let square = [(0, 0), (1, 0), (1, 1), (0, 1)].map(|(db, dc)| {
                        let mut q = cell;
                        q[axis] += 1;
                        q[b] += db;
                        q[c] += dc;
                        lattice.corner(q[0], q[1], q[2])
                    });
                    for e in 0..4 {
                        let mut tet = [c1, c2, square[e], square[(e + 1) % 4]];
                        if !tet.iter().any(|&v| inside[v as usize]) {
                            continue;
                        }
                        let p = tet.map(|v| lattice.position(v));
                        if (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0])) < 0.0 {
                            tet.swap(2, 3);
                        }
                        candidates.push(tet);
                    }
                }
            }
        }
    }

    // Cut points of the edges with one inside and one outside vertex: parameter from the smaller index.
    let edge_key = |a: u32, b: u32| ((a.min(b) as u64) << 32) | a.max(b) as u64;
    let mut cut_edges: Vec<u64> = Vec::new();
    for tet in &candidates {
        for (x, y) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
            if inside[tet[x] as usize] != inside[tet[y] as usize] {
                cut_edges.push(edge_key(tet[x], tet[y]));
            }
        }
    }
    cut_edges.sort_unstable();
    cut_edges.dedup();
    let mut cut_t = vec![0.0f64; cut_edges.len()];
    crate::parallel::for_each_chunk(&mut cut_t, 1, |first, part| {
        let mut crossings = Vec::new();
        for (k, t) in part.iter_mut().enumerate() {
            let key = cut_edges[first + k];
            let (a, b) = ((key >> 32) as u32, key as u32);
            let (pa, pb) = (lattice.position(a), lattice.position(b));
            bvh.segment_crossings(pa, pb, &mut crossings);
            let a_inside = inside[a as usize];
            *t = if a_inside { crossings.first().copied() } else { crossings.last().copied() }
                .unwrap_or_else(|| {
                    // No crossing (holes, soups): bisect the winding number.
                    let (mut l, mut r) = (0.0, 1.0);
                    for _ in 0..30 {
                        let m = 0.5 * (l + r);
                        if (bvh.winding_number(pa.lerp(pb, m)) > 0.5) == a_inside {
                            l = m;
                        } else {
                            r = m;
                        }
                    }
                    0.5 * (l + r)
                })
                .clamp(1e-9, 1.0 - 1e-9);
        }
    });

    // Warp: each vertex to its nearest violating cut point.
    let mut warp: Vec<(f64, u32)> = vec![(f64::INFINITY, u32::MAX); count];
    for (e, &key) in cut_edges.iter().enumerate() {
        let (a, b) = ((key >> 32) as u32, key as u32);
        let alpha = if lattice.is_center(a) == lattice.is_center(b) { ALPHA_LONG } else { ALPHA_SHORT };
        let t = cut_t[e];
        if t < alpha && t < warp[a as usize].0 {
            warp[a as usize] = (t, e as u32);
        }
        if 1.0 - t < alpha && 1.0 - t < warp[b as usize].0 {
            warp[b as usize] = (1.0 - t, e as u32);
        }
    }
    let cut_point = |e: usize| {
        let key = cut_edges[e];
        lattice.position((key >> 32) as u32).lerp(lattice.position(key as u32), cut_t[e])
    };
    let state = |v: u32| {
        if warp[v as usize].1 != u32::MAX {
            State::Zero
        } else if inside[v as usize] {
            State::Inside
        } else {
            State::Outside
        }
    };

    // Output vertices: lattice vertices on demand, then cut points on demand.
    let mut out_index: HashMap<u64, u32> = HashMap::new();
    let mut vertices: Vec<DVec3> = Vec::new();
    let mut reference: Vec<DVec3> = Vec::new();
    let mut on_surface: Vec<bool> = Vec::new();
    let mut tets: Vec<[u32; 4]> = Vec::new();
    let mut lattice_vertex = |v: u32, vertices: &mut Vec<DVec3>, reference: &mut Vec<DVec3>, on: &mut Vec<bool>| {
        *out_index.entry(v as u64).or_insert_with(|| {
            let (f, e) = warp[v as usize];
            let _ = f;
            vertices.push(if e != u32::MAX { cut_point(e as usize) } else { lattice.position(v) });
            reference.push(lattice.position(v));
            on.push(e != u32::MAX);
            (vertices.len() - 1) as u32
        })
    };
    let mut cut_index: HashMap<u64, u32> = HashMap::new();
    for tet in &candidates {
        let s = tet.map(state);
        let n_out = s.iter().filter(|&&x| x == State::Outside).count();
        let n_in = s.iter().filter(|&&x| x == State::Inside).count();
        if n_in == 0 {
            continue;
        }
        let ids = tet.map(|v| lattice_vertex(v, &mut vertices, &mut reference, &mut on_surface));
        if n_out == 0 {
            tets.push(ids);
            continue;
        }
        // The cut point of lattice edge (x, y) (one inside, one outside).
        let mut cut =
            |x: usize, y: usize, vertices: &mut Vec<DVec3>, reference: &mut Vec<DVec3>, on: &mut Vec<bool>| {
                let key = edge_key(tet[x], tet[y]);
                *cut_index.entry(key).or_insert_with(|| {
                    let e = cut_edges.binary_search(&key).unwrap_or(0);
                    let p = cut_point(e);
                    vertices.push(p);
                    reference.push(p);
                    on.push(true);
                    (vertices.len() - 1) as u32
                })
            };
        let ins: Vec<usize> = (0..4).filter(|&k| s[k] == State::Inside).collect();
        let outs: Vec<usize> = (0..4).filter(|&k| s[k] == State::Outside).collect();
        let zeros: Vec<usize> = (0..4).filter(|&k| s[k] == State::Zero).collect();
        let mut emit = |t: [u32; 4]| tets.push(t);
        match (ins.len(), outs.len()) {
            (1, _) => {
                // A tet: the inside vertex, the zeros and the cut points towards the outside vertices.
                let mut t = vec![ids[ins[0]]];
                t.extend(zeros.iter().map(|&z| ids[z]));
                for &o in &outs {
                    t.push(cut(ins[0], o, &mut vertices, &mut reference, &mut on_surface));
                }
                emit([t[0], t[1], t[2], t[3]]);
            }
            (2, 1) => {
                // A pyramid: apex the zero vertex, base (a, b, bc, ac).
                let (a, b, o) = (ins[0], ins[1], outs[0]);
                let ac = cut(a, o, &mut vertices, &mut reference, &mut on_surface);
                let bc = cut(b, o, &mut vertices, &mut reference, &mut on_surface);
                let apex = ids[zeros[0]];
                for t in split_quad_pyramid(apex, [ids[a], ids[b], bc, ac]) {
                    emit(t);
                }
            }
            (2, 2) => {
                // A prism between triangles (a, ac, ad) and (b, bc, bd).
                let (a, b, c, d) = (ins[0], ins[1], outs[0], outs[1]);
                let ac = cut(a, c, &mut vertices, &mut reference, &mut on_surface);
                let ad = cut(a, d, &mut vertices, &mut reference, &mut on_surface);
                let bc = cut(b, c, &mut vertices, &mut reference, &mut on_surface);
                let bd = cut(b, d, &mut vertices, &mut reference, &mut on_surface);
                for t in split_prism([ids[a], ac, ad], [ids[b], bc, bd]) {
                    emit(t);
                }
            }
            (3, 1) => {
                // A prism between (a, b, c) and their cut points towards d.
                let (a, b, c, d) = (ins[0], ins[1], ins[2], outs[0]);
                let ad = cut(a, d, &mut vertices, &mut reference, &mut on_surface);
                let bd = cut(b, d, &mut vertices, &mut reference, &mut on_surface);
                let cd = cut(c, d, &mut vertices, &mut reference, &mut on_surface);
                for t in split_prism([ids[a], ids[b], ids[c]], [ad, bd, cd]) {
                    emit(t);
                }
            }
            _ => {}
        }
    }
    // Orient every tet positively in the reference (unwarped) configuration; drop reference-flat ones.
    tets.retain_mut(|t| {
        let p = t.map(|v| reference[v as usize]);
        let six_v = (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0]));
        if six_v < 0.0 {
            t.swap(2, 3);
        }
        six_v.abs() > 1e-12 * h * h * h
    });
    Ok(Stuffed { vertices, tets, on_surface })
}

/// The two tets of a pyramid with apex `apex` over the quadrilateral `q` (in cyclic order), split along the diagonal
/// through the quadrilateral's smallest index (orientation is fixed later).
fn split_quad_pyramid(apex: u32, q: [u32; 4]) -> [[u32; 4]; 2] {
    let m = (0..4).min_by_key(|&k| q[k]).unwrap_or(0);
    let (d0, d2) = (q[m], q[(m + 2) % 4]);
    [[apex, d0, q[(m + 1) % 4], d2], [apex, d0, d2, q[(m + 3) % 4]]]
}

/// The three tets of the prism with triangles `a` and `b` (`a[k]`–`b[k]` the lateral edges), every quadrilateral
/// split along the diagonal through its smallest index (Dompierre et al. 1999), orientation fixed later.
fn split_prism(a: [u32; 3], b: [u32; 3]) -> [[u32; 4]; 3] {
    // Put the smallest of the six indices at a[0].
    let all = [a[0], a[1], a[2], b[0], b[1], b[2]];
    let m = (0..6).min_by_key(|&k| all[k]).unwrap_or(0);
    let (top, bottom) = if m < 3 { (a, b) } else { (b, a) };
    let r = m % 3;
    let t = [top[r], top[(r + 1) % 3], top[(r + 2) % 3]];
    let u = [bottom[r], bottom[(r + 1) % 3], bottom[(r + 2) % 3]];
    // The quadrilateral (t1, t2, u2, u1): diagonal t1–u2 or t2–u1.
    if t[1].min(u[2]) < t[2].min(u[1]) {
        [[t[0], t[1], t[2], u[2]], [t[0], t[1], u[2], u[1]], [t[0], u[1], u[2], u[0]]]
    } else {
        [[t[0], t[1], t[2], u[1]], [t[0], u[1], t[2], u[2]], [t[0], u[1], u[2], u[0]]]
    }
}
