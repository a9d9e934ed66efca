//! Repair after snapping: relaxes the vertices of inverted and poor tets, and undoes snaps that cannot be repaired.
//!
//! The quality measure is the trig-free normalized volume `q = 6√2·V / ℓ_rms³` (1 for the regular tet, ≤ 0 when
//! inverted). Interior vertices move towards the average of their neighbours; boundary vertices that are not locked
//! to a feature do the same and are projected back onto the surface; a move is kept only if it raises the smallest
//! `q` of the tets around the vertex (Gauss–Seidel, deterministic order). Locked (feature) vertices of tets still
//! inverted after that go back to where they were before snapping.

use super::bvh::Bvh;
use glam::DVec3;

/// Tets with `q` below this are relaxed.
const POOR_QUALITY: f64 = 0.15;
const PASSES: usize = 8;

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

/// Relaxes poor tets and undoes unrepairable snaps; returns the number of snaps undone.
pub fn repair_mesh(
    vertices: &mut [DVec3],
    tets: &[[u32; 4]],
    on_surface: &[bool],
    locked: &mut [bool],
    original: &[DVec3],
    bvh: &Bvh,
) -> usize {
    let (offsets, incident) = vertex_tets(vertices.len(), tets);
    let (on_boundary, _) = super::features::boundary_graph(vertices.len(), tets);
    let min_quality_at = |v: usize, vertices: &[DVec3]| {
        incident[offsets[v] as usize..offsets[v + 1] as usize]
            .iter()
            .map(|&t| tet_quality(tets[t as usize].map(|i| vertices[i as usize])))
            .fold(f64::INFINITY, f64::min)
    };
    let mut undone = 0;
    for round in 0..2 {
        for _ in 0..PASSES {
            let mut candidates: Vec<u32> = Vec::new();
            for t in tets {
                if tet_quality(t.map(|i| vertices[i as usize])) < POOR_QUALITY {
                    candidates.extend_from_slice(t);
                }
            }
            if candidates.is_empty() {
                return undone;
            }
            candidates.sort_unstable();
            candidates.dedup();
            let mut moved = false;
            for &v in &candidates {
                let v = v as usize;
                if locked[v] {
                    continue;
                }
                let before = min_quality_at(v, vertices);
                // Average of the neighbours (boundary neighbours only for a boundary vertex).
                let mut sum = DVec3::ZERO;
                let mut n = 0.0;
                for &t in &incident[offsets[v] as usize..offsets[v + 1] as usize] {
                    for &w in &tets[t as usize] {
                        let w = w as usize;
                        if w != v && (!on_boundary[v] || on_boundary[w]) {
                            sum += vertices[w];
                            n += 1.0;
                        }
                    }
                }
                if n == 0.0 {
                    continue;
                }
                let old = vertices[v];
                let target = sum / n;
                for step in [1.0, 0.5, 0.25] {
                    let mut p = old.lerp(target, step);
                    if on_boundary[v] || on_surface[v] {
                        p = bvh.closest_point(p).point;
                    }
                    vertices[v] = p;
                    if min_quality_at(v, vertices) > before + 1e-12 {
                        moved = true;
                        break;
                    }
                    vertices[v] = old;
                }
            }
            if !moved {
                break;
            }
        }
        if round == 1 {
            break;
        }
        // Undo the snaps of vertices of tets that are still inverted or flat.
        let mut any = false;
        for t in tets {
            if tet_quality(t.map(|i| vertices[i as usize])) <= 1e-3 {
                for &v in t {
                    let v = v as usize;
                    if locked[v] && vertices[v] != original[v] {
                        vertices[v] = original[v];
                        locked[v] = false;
                        undone += 1;
                        any = true;
                    }
                }
            }
        }
        if !any {
            break;
        }
    }
    undone
}
