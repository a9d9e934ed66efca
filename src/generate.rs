//! Procedural tet meshes: the built-in models and test domains (made by this code, no data files).

use crate::io::RawTetMesh;
use glam::DVec3;

/// Names accepted by [`builtin_model`].
pub const BUILTIN_MODELS: [&str; 3] = ["ball", "box", "slab"];

/// An `nx × ny × nz` grid of cubes over `[lo, hi]`, each cut into six tets along its main diagonal (Kuhn
/// subdivision, conforming across cubes), all positively oriented.
pub fn box_mesh(n: [usize; 3], lo: DVec3, hi: DVec3) -> RawTetMesh {
    let [nx, ny, nz] = n.map(|v| v.max(1));
    let idx = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
    let mut vertices = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                let t = DVec3::new(i as f64 / nx as f64, j as f64 / ny as f64, k as f64 / nz as f64);
                vertices.push(lo + (hi - lo) * t);
            }
        }
    }
    let perms = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    let mut tets = Vec::with_capacity(6 * nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                for p in perms {
                    let mut c = [i, j, k];
                    let mut tet = [idx(c[0], c[1], c[2]); 4];
                    for (s, &axis) in p.iter().enumerate() {
                        c[axis] += 1;
                        tet[s + 1] = idx(c[0], c[1], c[2]);
                    }
                    let q = tet.map(|v| vertices[v as usize]);
                    if (q[1] - q[0]).dot((q[2] - q[0]).cross(q[3] - q[0])) < 0.0 {
                        tet.swap(2, 3);
                    }
                    tets.push(tet);
                }
            }
        }
    }
    RawTetMesh { vertices, tets }
}

/// A ball of the given radius: a `n³` Kuhn grid of the cube `[−1, 1]³` mapped onto the ball by the smooth
/// cube-to-sphere map `x' = x·√(1 − y²/2 − z²/2 + y²z²/3)` (and cyclically).
pub fn ball_mesh(n: usize, radius: f64) -> RawTetMesh {
    let mut m = box_mesh([n, n, n], DVec3::splat(-1.0), DVec3::splat(1.0));
    for v in &mut m.vertices {
        let (x2, y2, z2) = (v.x * v.x, v.y * v.y, v.z * v.z);
        *v = radius
            * DVec3::new(
                v.x * (1.0 - y2 / 2.0 - z2 / 2.0 + y2 * z2 / 3.0).max(0.0).sqrt(),
                v.y * (1.0 - z2 / 2.0 - x2 / 2.0 + z2 * x2 / 3.0).max(0.0).sqrt(),
                v.z * (1.0 - x2 / 2.0 - y2 / 2.0 + x2 * y2 / 3.0).max(0.0).sqrt(),
            );
    }
    m
}

/// A built-in model by name: `ball` (about 10k tets), `box` (1.3k), `slab` (a 2:1:½ box, 3k).
pub fn builtin_model(name: &str) -> Option<RawTetMesh> {
    match name {
        "ball" => Some(ball_mesh(12, 1.0)),
        "box" => Some(box_mesh([6, 6, 6], DVec3::ZERO, DVec3::ONE)),
        "slab" => Some(box_mesh([16, 8, 4], DVec3::ZERO, DVec3::new(2.0, 1.0, 0.5))),
        _ => None,
    }
}
