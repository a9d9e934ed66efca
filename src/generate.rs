//! Procedural tet meshes: the built-in models and test domains (made by this code, no data files).

use crate::geometry::math::PortableMath;
use crate::geometry::surface::RawSurface;
use crate::geometry::RawTetMesh;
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

/// Names accepted by [`builtin_surface`]: closed, outward-oriented triangle surfaces made by this code (also
/// shipped as OBJ files in `assets/`, which a test checks against this generator).
pub const BUILTIN_SURFACES: [&str; 5] = ["cad-part", "sphere", "torus", "rounded-box", "block-with-hole"];

/// A built-in surface by name (see [`BUILTIN_SURFACES`]).
pub fn builtin_surface(name: &str) -> Option<RawSurface> {
    match name {
        "sphere" => Some(sphere_surface(1.0, 3)),
        "torus" => Some(torus_surface(1.0, 0.4, 64, 24)),
        "rounded-box" => Some(rounded_box_surface(DVec3::new(1.0, 0.7, 0.5), 0.2, 12)),
        "block-with-hole" => Some(block_with_hole_surface(1.0, 0.4, 0.5, 64, 4)),
        "cad-part" => Some(cad_part_surface()),
        _ => None,
    }
}

/// Welds a list of triangle soups' corners by exact position: `(vertices, triangles)`.
fn weld(corners: &[[DVec3; 3]]) -> RawSurface {
    let mut index: std::collections::HashMap<[u64; 3], u32> = std::collections::HashMap::new();
    let mut surface = RawSurface::default();
    for tri in corners {
        let t = tri.map(|p| {
            let key = [p.x + 0.0, p.y + 0.0, p.z + 0.0].map(f64::to_bits);
            *index.entry(key).or_insert_with(|| {
                surface.vertices.push(p);
                (surface.vertices.len() - 1) as u32
            })
        });
        surface.triangles.push(t);
    }
    surface
}

/// An icosphere: the icosahedron subdivided `levels` times, vertices on the sphere of `radius`.
pub fn sphere_surface(radius: f64, levels: usize) -> RawSurface {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<DVec3> = [
        (-1.0, g, 0.0),
        (1.0, g, 0.0),
        (-1.0, -g, 0.0),
        (1.0, -g, 0.0),
        (0.0, -1.0, g),
        (0.0, 1.0, g),
        (0.0, -1.0, -g),
        (0.0, 1.0, -g),
        (g, 0.0, -1.0),
        (g, 0.0, 1.0),
        (-g, 0.0, -1.0),
        (-g, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| DVec3::new(x, y, z).normalize())
    .collect();
    let mut t: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid: std::collections::HashMap<(u32, u32), u32> = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(4 * t.len());
        for tri in &t {
            let m = [0, 1, 2].map(|k| {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    v.push(((v[a as usize] + v[b as usize]) * 0.5).normalize());
                    (v.len() - 1) as u32
                })
            });
            next.push([tri[0], m[0], m[2]]);
            next.push([tri[1], m[1], m[0]]);
            next.push([tri[2], m[2], m[1]]);
            next.push([m[0], m[1], m[2]]);
        }
        t = next;
    }
    RawSurface { vertices: v.into_iter().map(|p| p * radius).collect(), triangles: t }
}

/// A torus around the z axis: major radius `major`, minor radius `minor`, `nu × nv` quads.
pub fn torus_surface(major: f64, minor: f64, nu: usize, nv: usize) -> RawSurface {
    let (nu, nv) = (nu.max(3), nv.max(3));
    let mut vertices = Vec::with_capacity(nu * nv);
    for i in 0..nu {
        let u = std::f64::consts::TAU * i as f64 / nu as f64;
        for j in 0..nv {
            let w = std::f64::consts::TAU * j as f64 / nv as f64;
            let r = major + minor * w.pcos();
            vertices.push(DVec3::new(r * u.pcos(), r * u.psin(), minor * w.psin()));
        }
    }
    let id = |i: usize, j: usize| ((i % nu) * nv + (j % nv)) as u32;
    let mut triangles = Vec::with_capacity(2 * nu * nv);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    RawSurface { vertices, triangles }
}

/// The six faces of the cube `[−1, 1]³`, each an `n × n` grid, as welded triangles (outward).
fn cube_grid_corners(n: usize) -> Vec<[DVec3; 3]> {
    let n = n.max(1);
    let mut out = Vec::with_capacity(12 * n * n);
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
            let point = |i: usize, j: usize| {
                let mut p = DVec3::ZERO;
                p[axis] = sign;
                p[b] = -1.0 + 2.0 * i as f64 / n as f64;
                p[c] = -1.0 + 2.0 * j as f64 / n as f64;
                p
            };
            for i in 0..n {
                for j in 0..n {
                    let (p, q, r, s) = (point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1));
                    // (b, c, axis) is right-handed: counter-clockwise in (b, c) points along +axis.
                    if sign > 0.0 {
                        out.push([p, q, r]);
                        out.push([p, r, s]);
                    } else {
                        out.push([p, r, q]);
                        out.push([p, s, r]);
                    }
                }
            }
        }
    }
    out
}

/// A box of half-extents `half` with edges and corners rounded by `radius` (a cube grid mapped onto the offset
/// surface of the inner box).
pub fn rounded_box_surface(half: DVec3, radius: f64, n: usize) -> RawSurface {
    let inner = (half - DVec3::splat(radius)).max(DVec3::ZERO);
    let corners: Vec<[DVec3; 3]> = cube_grid_corners(n)
        .into_iter()
        .map(|tri| {
            tri.map(|p| {
                // Stretch the unit cube to the half-extents, then push onto the rounded surface.
                let q = p * half;
                let c = q.clamp(-inner, inner);
                let d = q - c;
                c + d.normalize_or_zero() * radius
            })
        })
        .collect();
    weld(&corners)
}

/// A square block `[−a, a]² × [0, height]` with a cylindrical hole of `hole_radius` along z (`segments` around,
/// a multiple of 8 so that the square's corners are on the rays; `layers` along z).
pub fn block_with_hole_surface(a: f64, hole_radius: f64, height: f64, segments: usize, layers: usize) -> RawSurface {
    let n = segments.div_ceil(8).max(1) * 8;
    let layers = layers.max(1);
    let ray = |k: usize| {
        let t = std::f64::consts::TAU * k as f64 / n as f64;
        let d = DVec3::new(t.pcos(), t.psin(), 0.0);
        (d * hole_radius, d * (a / d.x.abs().max(d.y.abs())))
    };
    let at = |p: DVec3, z: f64| DVec3::new(p.x, p.y, z);
    let mut corners = Vec::new();
    for k in 0..n {
        let (i0, o0) = ray(k);
        let (i1, o1) = ray((k + 1) % n);
        // Caps: the annulus between the hole and the square.
        corners.push([at(i0, height), at(o0, height), at(o1, height)]);
        corners.push([at(i0, height), at(o1, height), at(i1, height)]);
        corners.push([at(i0, 0.0), at(o1, 0.0), at(o0, 0.0)]);
        corners.push([at(i0, 0.0), at(i1, 0.0), at(o1, 0.0)]);
        for l in 0..layers {
            let (z0, z1) = (height * l as f64 / layers as f64, height * (l + 1) as f64 / layers as f64);
            // Outer wall (normals out) and the hole's wall (normals towards the axis).
            corners.push([at(o0, z0), at(o1, z0), at(o1, z1)]);
            corners.push([at(o0, z0), at(o1, z1), at(o0, z1)]);
            corners.push([at(i0, z0), at(i1, z1), at(i1, z0)]);
            corners.push([at(i0, z0), at(i0, z1), at(i1, z1)]);
        }
    }
    weld(&corners)
}

/// Ear-clipping triangulation of a simple counter-clockwise polygon (indices into `poly`).
fn triangulate_polygon(poly: &[(f64, f64)]) -> Vec<[usize; 3]> {
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::new();
    while idx.len() > 3 {
        let n = idx.len();
        let ear = (0..n).find(|&k| {
            let (a, b, c) = (idx[(k + n - 1) % n], idx[k], idx[(k + 1) % n]);
            if cross(poly[a], poly[b], poly[c]) <= 0.0 {
                return false;
            }
            idx.iter().all(|&p| {
                p == a
                    || p == b
                    || p == c
                    || !(cross(poly[a], poly[b], poly[p]) >= 0.0
                        && cross(poly[b], poly[c], poly[p]) >= 0.0
                        && cross(poly[c], poly[a], poly[p]) >= 0.0)
            })
        });
        let k = ear.unwrap_or(0);
        out.push([idx[(k + n - 1) % n], idx[k], idx[(k + 1) % n]]);
        idx.remove(k);
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    out
}

/// The outline of the CAD-like part (counter-clockwise, in the xy plane): a base with a chamfer, a convex circular
/// top, and a step.
fn cad_part_profile() -> Vec<(f64, f64)> {
    let mut p = vec![(-1.5, 0.0), (1.5, 0.0), (1.5, 0.8), (1.2, 1.1)];
    // A circular arc bulging up from (1.2, 1.1) to (−0.4, 1.1), centre below the chord.
    let (c, r) = ((0.4, 0.5), (0.8f64.powi(2) + 0.6f64.powi(2)).sqrt());
    let (t0, t1) = ((1.1f64 - c.1).patan2(1.2 - c.0), (1.1f64 - c.1).patan2(-0.4 - c.0));
    for k in 1..24 {
        let t = t0 + (t1 - t0) * k as f64 / 24.0;
        p.push((c.0 + r * t.pcos(), c.1 + r * t.psin()));
    }
    p.extend_from_slice(&[(-0.4, 1.1), (-0.4, 0.7), (-1.5, 0.7)]);
    p
}

/// The CAD-like part: `cad_part_profile` extruded along z over `[−0.6, 0.6]`, the flat sides subdivided.
pub fn cad_part_surface() -> RawSurface {
    let profile = cad_part_profile();
    let depth = 0.6;
    let layers = 6;
    let caps = triangulate_polygon(&profile);
    let at = |k: usize, z: f64| DVec3::new(profile[k].0, profile[k].1, z);
    let mut corners = Vec::new();
    for t in &caps {
        corners.push([at(t[0], depth), at(t[1], depth), at(t[2], depth)]);
        corners.push([at(t[0], -depth), at(t[2], -depth), at(t[1], -depth)]);
    }
    let n = profile.len();
    for k in 0..n {
        let j = (k + 1) % n;
        for l in 0..layers {
            let z0 = -depth + 2.0 * depth * l as f64 / layers as f64;
            let z1 = -depth + 2.0 * depth * (l + 1) as f64 / layers as f64;
            corners.push([at(k, z0), at(j, z0), at(j, z1)]);
            corners.push([at(k, z0), at(j, z1), at(k, z1)]);
        }
    }
    weld(&corners)
}
