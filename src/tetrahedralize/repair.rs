//! Repair after snapping: relaxes the vertices of poor tets, undoes what cannot be repaired, and fits the boundary.
//!
//! The quality measure is the trig-free normalized volume `q = 6√2·V / ℓ_rms³` (1 for the regular tet, ≤ 0 when
//! inverted). A vertex of a poor tet tries the average of its neighbours and steps along the gradient of the worst
//! incident tet's `q`; a move is kept only if it raises the smallest `q` around the vertex (Gauss–Seidel in index
//! order, so the result is deterministic). Constraints: interior vertices move freely, surface vertices are projected
//! back onto the input, feature vertices slide along their curve, corners stay. Vertices of tets that are still
//! inverted go back to their positions before snapping (which stuffing made valid), until no tet is inverted.

use super::features::{closest_on_polyline, Snapped, NO_CURVE};
use crate::geometry::bvh::Bvh;
use glam::DVec3;

/// Tets with `q` below this are relaxed.
const POOR_QUALITY: f64 = 0.3;

/// `q = 6√2·V/ℓ_rms³` of a tet.
pub fn tet_quality(p: [DVec3; 4]) -> f64 {
    let six_v = (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0]));
    let sum2: f64 =
        [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)].iter().map(|&(a, b)| (p[a] - p[b]).length_squared()).sum();
    let rms = (sum2 / 6.0).sqrt();
    if rms > 0.0 {
        std::f64::consts::SQRT_2 * six_v / (rms * rms * rms)
    } else {
        0.0
    }
}

/// Vertex → tets incidence (CSR: `offsets[n_v + 1]`, `tets`).
pub fn vertex_tets(vertex_count: usize, tets: &[[u32; 4]]) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; vertex_count + 1];
    for t in tets {
        for &v in t {
            offsets[v as usize + 1] += 1;
        }
    }
    for i in 0..vertex_count {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut list = vec![0u32; offsets[vertex_count] as usize];
    for (t, tet) in tets.iter().enumerate() {
        for &v in tet {
            list[fill[v as usize] as usize] = t as u32;
            fill[v as usize] += 1;
        }
    }
    (offsets, list)
}

/// How each vertex may move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Constraint {
    Free,
    /// On the input surface.
    Surface,
    /// On feature curve `i`.
    Curve(u32),
    Fixed,
}

/// The mesh being repaired.
pub struct Repair<'a> {
    pub vertices: &'a mut [DVec3],
    pub tets: &'a [[u32; 4]],
    pub constraint: Vec<Constraint>,
    pub original: &'a [DVec3],
    pub bvh: &'a Bvh,
    pub curves: &'a [Vec<DVec3>],
    offsets: Vec<u32>,
    incident: Vec<u32>,
}

impl<'a> Repair<'a> {
    /// `snapped` gives the feature vertices (and the positions before snapping); `on_surface[v]` the other
    /// surface vertices; every vertex of a boundary face is at least on the surface.
    pub fn new(
        vertices: &'a mut [DVec3],
        tets: &'a [[u32; 4]],
        on_surface: &[bool],
        snapped: &'a Snapped,
        bvh: &'a Bvh,
        curves: &'a [Vec<DVec3>],
    ) -> Repair<'a> {
        let (locked, curve_of, original) = (&snapped.locked, &snapped.curve_of, &snapped.original[..]);
        let (offsets, incident) = vertex_tets(vertices.len(), tets);
        let (on_boundary, _) = super::features::boundary_graph(vertices.len(), tets);
        let constraint = (0..vertices.len())
            .map(|v| {
                if locked[v] {
                    if curve_of[v] == NO_CURVE {
                        Constraint::Fixed
                    } else {
                        Constraint::Curve(curve_of[v])
                    }
                } else if on_surface[v] || on_boundary[v] {
                    Constraint::Surface
                } else {
                    Constraint::Free
                }
            })
            .collect();
        Repair { vertices, tets, constraint, original, bvh, curves, offsets, incident }
    }

    fn around(&self, v: usize) -> &[u32] {
        &self.incident[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }

    fn quality(&self, t: u32) -> f64 {
        tet_quality(self.tets[t as usize].map(|i| self.vertices[i as usize]))
    }

    fn min_quality_at(&self, v: usize) -> f64 {
        self.around(v).iter().map(|&t| self.quality(t)).fold(f64::INFINITY, f64::min)
    }

    fn constrain(&self, v: usize, p: DVec3) -> DVec3 {
        match self.constraint[v] {
            Constraint::Free => p,
            Constraint::Surface => self.bvh.closest_point(p).point,
            Constraint::Curve(c) => closest_on_polyline(p, &self.curves[c as usize]).1,
            Constraint::Fixed => self.vertices[v],
        }
    }

    /// Tries to raise the smallest `q` around `v`; returns whether it moved.
    fn improve_vertex(&mut self, v: usize) -> bool {
        if self.constraint[v] == Constraint::Fixed {
            return false;
        }
        let before = self.min_quality_at(v);
        let old = self.vertices[v];
        let mut sum = DVec3::ZERO;
        let mut n = 0.0;
        let mut worst = (f64::INFINITY, u32::MAX);
        let mut length = 0.0f64;
        let on_surface = self.constraint[v] != Constraint::Free;
        for &t in self.around(v) {
            let q = self.quality(t);
            if q < worst.0 {
                worst = (q, t);
            }
            for &w in &self.tets[t as usize] {
                let w = w as usize;
                if w != v {
                    length = length.max((self.vertices[w] - old).length());
                    if !on_surface || self.constraint[w] != Constraint::Free {
                        sum += self.vertices[w];
                        n += 1.0;
                    }
                }
            }
        }
        if n == 0.0 || worst.1 == u32::MAX {
            return false;
        }
        // Candidate directions: towards the neighbours' average, and up the worst tet's quality gradient.
        let tet = self.tets[worst.1 as usize];
        let local = tet.iter().position(|&i| i as usize == v).unwrap_or(0);
        let eps = 1e-4 * length.max(f64::MIN_POSITIVE);
        let base = tet.map(|i| self.vertices[i as usize]);
        let mut grad = DVec3::ZERO;
        for axis in 0..3 {
            let mut p = base;
            p[local][axis] += eps;
            let plus = tet_quality(p);
            p[local][axis] -= 2.0 * eps;
            let minus = tet_quality(p);
            grad[axis] = (plus - minus) / (2.0 * eps);
        }
        let mut candidates: Vec<DVec3> = Vec::with_capacity(8);
        let target = sum / n;
        for s in [1.0, 0.5, 0.25] {
            candidates.push(old.lerp(target, s));
        }
        if let Some(dir) = grad.try_normalize() {
            for s in [0.3, 0.15, 0.07, 0.03] {
                candidates.push(old + dir * (s * length));
            }
        }
        let mut best = (before, old);
        for c in candidates {
            let p = self.constrain(v, c);
            self.vertices[v] = p;
            let q = self.min_quality_at(v);
            if q > best.0 + 1e-9 {
                best = (q, p);
            }
        }
        self.vertices[v] = best.1;
        best.1 != old
    }

    /// Gauss–Seidel passes over the vertices of tets with `q < POOR_QUALITY`.
    pub fn relax(&mut self, passes: usize) {
        for _ in 0..passes {
            let mut candidates: Vec<u32> = Vec::new();
            for (t, tet) in self.tets.iter().enumerate() {
                if self.quality(t as u32) < POOR_QUALITY {
                    candidates.extend_from_slice(tet);
                }
            }
            if candidates.is_empty() {
                return;
            }
            candidates.sort_unstable();
            candidates.dedup();
            let mut moved = false;
            for &v in &candidates {
                moved |= self.improve_vertex(v as usize);
            }
            if !moved {
                return;
            }
        }
    }

    /// Returns vertices of inverted or flat tets to their original positions (and frees their constraint to the
    /// surface) until no tet is inverted; the number of feature vertices given up.
    pub fn undo_inverted(&mut self) -> usize {
        let mut given_up = 0;
        for _ in 0..100 {
            let mut any = false;
            for t in 0..self.tets.len() {
                if self.quality(t as u32) > 1e-4 {
                    continue;
                }
                for &v in &self.tets[t] {
                    let v = v as usize;
                    if self.vertices[v] != self.original[v] {
                        self.vertices[v] = self.original[v];
                        if matches!(self.constraint[v], Constraint::Curve(_) | Constraint::Fixed) {
                            self.constraint[v] = Constraint::Surface;
                            given_up += 1;
                        }
                        any = true;
                    }
                }
            }
            if !any {
                break;
            }
        }
        given_up
    }

    /// Releases a feature vertex of each tet whose smallest dihedral angle is under `min_degrees`: back to its
    /// position before snapping when that raises the worst quality around it, else freed on the surface where it
    /// is (for the next relaxation); returns how many were released.
    pub fn release_slivers(&mut self, min_degrees: f64) -> usize {
        let limit = min_degrees.to_radians();
        let mut released = 0;
        for t in 0..self.tets.len() {
            let tet = self.tets[t];
            let p = tet.map(|i| self.vertices[i as usize]);
            if super::quality::dihedral_angles(p).iter().all(|&a| a >= limit) {
                continue;
            }
            let mut done = false;
            for &v in &tet {
                let v = v as usize;
                if !matches!(self.constraint[v], Constraint::Curve(_) | Constraint::Fixed) {
                    continue;
                }
                let before = self.min_quality_at(v);
                let old = self.vertices[v];
                self.vertices[v] = self.original[v];
                if self.min_quality_at(v) > before {
                    self.constraint[v] = Constraint::Surface;
                    released += 1;
                    done = true;
                    break;
                }
                self.vertices[v] = old;
            }
            if !done {
                // Free a curve vertex (else a corner) where it is, for the next relaxation to move.
                let pick = tet
                    .iter()
                    .find(|&&v| matches!(self.constraint[v as usize], Constraint::Curve(_)))
                    .or_else(|| tet.iter().find(|&&v| self.constraint[v as usize] == Constraint::Fixed));
                if let Some(&v) = pick {
                    self.constraint[v as usize] = Constraint::Surface;
                    released += 1;
                }
            }
        }
        released
    }

    /// Moves every surface vertex (not features) along its normal by `fraction` of the mean signed gap between the
    /// input and the centres of its boundary faces, so that the faceted boundary straddles the curved input instead
    /// of being inscribed in it (halves the chordal distance, cancels most of the volume lost on convex parts).
    /// A move is kept only if the tets around the vertex stay above `POOR_QUALITY` or do not get worse.
    pub fn fit_boundary(&mut self, fraction: f64) {
        let faces = crate::geometry::boundary_faces(self.tets);
        let n = self.vertices.len();
        let mut gap = vec![0.0f64; n];
        let mut normal = vec![DVec3::ZERO; n];
        let mut count = vec![0u32; n];
        for f in &faces {
            let [a, b, c] = f.map(|i| self.vertices[i as usize]);
            let area_normal = (b - a).cross(c - a);
            let Some(unit) = area_normal.try_normalize() else { continue };
            let centre = (a + b + c) / 3.0;
            let closest = self.bvh.closest_point(centre).point;
            let signed = (closest - centre).dot(unit);
            for &v in f {
                gap[v as usize] += signed;
                normal[v as usize] += area_normal;
                count[v as usize] += 1;
            }
        }
        for v in 0..n {
            if self.constraint[v] != Constraint::Surface || count[v] == 0 {
                continue;
            }
            let Some(dir) = normal[v].try_normalize() else { continue };
            let shift = fraction * gap[v] / count[v] as f64;
            let before = self.min_quality_at(v);
            let old = self.vertices[v];
            self.vertices[v] = old + dir * shift;
            let after = self.min_quality_at(v);
            if !(after >= POOR_QUALITY || after >= before) {
                self.vertices[v] = old;
            }
        }
    }
}
