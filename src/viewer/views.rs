//! What the demo shows, as flat f32 buffers for the renderer (no GPU or web dependency, so it is tested natively).
//!
//! Buffer shapes (all world coordinates): triangles `[9 n]` (three corners); coloured triangles `[27 n]` (per
//! corner: position, normal, colour); segments `[12 n]` (endpoint a, colour a, endpoint b, colour b).
//! Axis colours: local x red, y green, z blue (paper Fig. 1).

use crate::field::analysis::{SingularEdge, SingularKind, Streamline};
use crate::field::sh::Sh9;
use crate::geometry::math::PortableMath;
use crate::geometry::mesh::{TetMesh, NO_TET};
use glam::{DMat3, DVec3};

/// Colours of the local axes x, y, z.
pub const AXIS_COLORS: [[f32; 3]; 3] = [[0.8, 0.1, 0.1], [0.1, 0.6, 0.15], [0.1, 0.25, 0.85]];

fn push3(out: &mut Vec<f32>, v: DVec3) {
    out.extend_from_slice(&[v.x as f32, v.y as f32, v.z as f32]);
}

/// The boundary faces as triangles `[9 n_b]`.
pub fn boundary_triangles(mesh: &TetMesh) -> Vec<f32> {
    let mut out = Vec::with_capacity(9 * mesh.boundary_faces.len());
    for &f in &mesh.boundary_faces {
        for v in mesh.faces[f as usize] {
            push3(&mut out, mesh.vertices[v as usize]);
        }
    }
    out
}

/// Boundary crosses (paper Fig. 4): at each listed boundary face (index into `mesh.boundary_faces`), the two frame
/// axes most tangent to the surface, as two segments of length `size` through the face centre, lifted off the
/// surface by `lift` along the normal. `frame_of(f)` gives face node `f`'s rotation.
pub(crate) fn boundary_crosses(
    mesh: &TetMesh,
    boundary: &[u32],
    frame_of: impl Fn(usize) -> DMat3,
    size: f64,
    lift: f64,
) -> Vec<f32> {
    let mut out = Vec::with_capacity(24 * boundary.len());
    for &b in boundary {
        let f = mesh.boundary_faces[b as usize] as usize;
        let n = mesh.boundary_normals[b as usize];
        let c = mesh.face_center(f) + n * lift;
        let r = frame_of(f);
        let axes = [r.x_axis, r.y_axis, r.z_axis];
        // The axis closest to the normal is left out.
        let normal_axis = (0..3).max_by(|&i, &j| axes[i].dot(n).abs().total_cmp(&axes[j].dot(n).abs())).unwrap_or(2);
        for k in (0..3).filter(|&k| k != normal_axis) {
            // Projected onto the tangent plane so that it lies on the surface.
            let d = (axes[k] - n * axes[k].dot(n)).normalize_or_zero() * (0.5 * size);
            push3(&mut out, c - d);
            out.extend_from_slice(&AXIS_COLORS[k]);
            push3(&mut out, c + d);
            out.extend_from_slice(&AXIS_COLORS[k]);
        }
    }
    out
}

/// Streamlines as segments, coloured by the local axis they follow.
pub(crate) fn streamline_segments(lines: &[Streamline], out: &mut Vec<f32>) {
    for l in lines {
        let color = AXIS_COLORS[l.axis.min(2) as usize];
        for w in l.points.windows(2) {
            for p in w {
                out.extend_from_slice(&[p[0] as f32, p[1] as f32, p[2] as f32]);
                out.extend_from_slice(&color);
            }
        }
    }
}

/// Streamlines as lit tubes (coloured triangles `[27 n]`, per corner: position, normal, colour; paper Fig. 5):
/// `sides` facets around each polyline of radius `radius`, every `stride`-th point kept, the ring frames carried
/// along the line by parallel transport (no twist), coloured by the local axis the line follows.
pub(crate) fn streamline_tubes(lines: &[Streamline], radius: f64, sides: usize, stride: usize, out: &mut Vec<f32>) {
    let sides = sides.max(3);
    for l in lines {
        let mut points: Vec<DVec3> = l.points.iter().step_by(stride.max(1)).map(|p| DVec3::from_array(*p)).collect();
        if let Some(last) = l.points.last().map(|p| DVec3::from_array(*p)) {
            if points.last() != Some(&last) {
                points.push(last);
            }
        }
        points.dedup_by(|a, b| (*a - *b).length_squared() < 1e-24);
        if points.len() < 2 {
            continue;
        }
        let color = AXIS_COLORS[l.axis.min(2) as usize];
        let tangent = |i: usize| {
            let (a, b) = (points[i.saturating_sub(1)], points[(i + 1).min(points.len() - 1)]);
            (b - a).normalize_or_zero()
        };
        let mut normal = tangent(0).any_orthonormal_vector();
        let mut rings: Vec<Vec<(DVec3, DVec3)>> = Vec::with_capacity(points.len());
        for (i, &p) in points.iter().enumerate() {
            let t = tangent(i);
            normal = (normal - t * normal.dot(t)).normalize_or(t.any_orthonormal_vector());
            let binormal = t.cross(normal);
            rings.push(
                (0..sides)
                    .map(|s| {
                        let angle = std::f64::consts::TAU * s as f64 / sides as f64;
                        let (sin, cos) = angle.psin_cos();
                        let n = normal * cos + binormal * sin;
                        (p + n * radius, n)
                    })
                    .collect(),
            );
        }
        for w in rings.windows(2) {
            for s in 0..sides {
                let s1 = (s + 1) % sides;
                for (ring, k) in [(0, s), (1, s), (1, s1), (0, s), (1, s1), (0, s1)] {
                    let (p, n) = w[ring][k];
                    push3(out, p);
                    push3(out, n);
                    out.extend_from_slice(&color);
                }
            }
        }
    }
}

/// Colours of singular edges by type: valence 3 (index +¼) magenta, valence 5 (index −¼) amber, others near black
/// (none of them an axis colour, so that streamlines stay apart).
pub const SINGULAR_COLORS: [(SingularKind, [f32; 3]); 3] = [
    (SingularKind::Valence3, [0.85, 0.1, 0.75]),
    (SingularKind::Valence5, [0.95, 0.6, 0.0]),
    (SingularKind::Other, [0.05, 0.05, 0.05]),
];

/// The colour of a singular edge of `kind` ([`SINGULAR_COLORS`]).
pub fn singular_color(kind: SingularKind) -> [f32; 3] {
    SINGULAR_COLORS.iter().find(|(k, _)| *k == kind).map_or([0.05, 0.05, 0.05], |(_, c)| *c)
}

/// Singular edges as segments coloured by their type.
pub(crate) fn singular_segments(mesh: &TetMesh, edges: &[SingularEdge], out: &mut Vec<f32>) {
    for s in edges {
        for v in s.edge {
            push3(out, mesh.vertices[v as usize]);
            out.extend_from_slice(&singular_color(s.kind));
        }
    }
}

/// A clipping plane: tets whose centroid has `coordinate[axis] ≤ offset` are kept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipPlane {
    pub axis: usize,
    pub offset: f64,
}

impl ClipPlane {
    /// Whether a point is on the kept side.
    pub fn keeps(&self, p: DVec3) -> bool {
        p[self.axis.min(2)] <= self.offset
    }
}

/// The colour of each element type in [`mixed_elements`]: hexahedra blue, prisms green, pyramids amber, tets red.
pub const ELEMENT_COLORS: [[f32; 3]; 4] =
    [[0.30, 0.55, 0.90], [0.45, 0.75, 0.40], [0.95, 0.72, 0.25], [0.88, 0.36, 0.30]];

/// A mesh of mixed elements as opaque coloured triangles (`[27 n]`: per corner position, normal, colour): each
/// element's faces shrunk by `shrink` towards its centroid, so that elements read as cells, coloured by type
/// ([`ELEMENT_COLORS`]); with a plane, only the elements whose centroid it keeps (whole elements on one side, as in
/// Fig. 7's sections).
pub fn mixed_elements(mesh: &crate::geometry::mixed::MixedMesh, plane: Option<ClipPlane>, shrink: f64) -> Vec<f32> {
    use crate::geometry::mixed::HEX_FACES;
    const PRISM: [&[usize]; 5] = [&[0, 2, 1], &[3, 4, 5], &[0, 1, 4, 3], &[1, 2, 5, 4], &[2, 0, 3, 5]];
    const PYRAMID: [&[usize]; 5] = [&[0, 3, 2, 1], &[0, 1, 4], &[1, 2, 4], &[2, 3, 4], &[3, 0, 4]];
    const TET: [&[usize]; 4] = [&[1, 2, 3], &[0, 3, 2], &[0, 1, 3], &[0, 2, 1]];
    let hex: Vec<&[usize]> = HEX_FACES.iter().map(|f| &f[..]).collect();
    let mut out = Vec::new();
    let mut element = |ids: &[u32], faces: &[&[usize]], color: [f32; 3]| {
        let p: Vec<DVec3> = ids.iter().map(|&i| mesh.vertices[i as usize]).collect();
        let c = p.iter().sum::<DVec3>() / p.len() as f64;
        if plane.is_some_and(|pl| !pl.keeps(c)) {
            return;
        }
        let q: Vec<DVec3> = p.iter().map(|&x| c + (x - c) * shrink).collect();
        for f in faces {
            for k in 1..f.len() - 1 {
                let (a, b, d) = (q[f[0]], q[f[k]], q[f[k + 1]]);
                let n = (b - a).cross(d - a).normalize_or_zero();
                for x in [a, b, d] {
                    out.extend([x.x, x.y, x.z, n.x, n.y, n.z].map(|v| v as f32));
                    out.extend(color);
                }
            }
        }
    };
    for h in &mesh.hexahedra {
        element(h, &hex, ELEMENT_COLORS[0]);
    }
    for w in &mesh.prisms {
        element(w, &PRISM, ELEMENT_COLORS[1]);
    }
    for y in &mesh.pyramids {
        element(y, &PYRAMID, ELEMENT_COLORS[2]);
    }
    for t in &mesh.tetrahedra {
        element(t, &TET, ELEMENT_COLORS[3]);
    }
    out
}

/// Blue → white → red for `t ∈ [0, 1]`.
pub(crate) fn diverging_color(t: f64) -> [f32; 3] {
    let t = t.clamp(0.0, 1.0) as f32;
    if t < 0.5 {
        let s = 2.0 * t;
        [0.15 + 0.85 * s, 0.3 + 0.7 * s, 0.9 + 0.1 * s]
    } else {
        let s = 2.0 * (t - 0.5);
        [1.0 - 0.1 * s, 1.0 - 0.8 * s, 1.0 - 0.85 * s]
    }
}

/// The section of the tet mesh by `plane` (whole tets, as polyscope does): the faces between kept and removed
/// tets coloured by the kept tet's residual `E_s(T)` (eq. 11, paper Fig. 6) on a log scale between the 5th and 99th
/// percentiles, and the kept boundary faces in grey. Returns the coloured triangles `[27 n]` and the kept-tet mask.
pub fn section(mesh: &TetMesh, residuals: &[f64], plane: ClipPlane) -> (Vec<f32>, Vec<bool>) {
    let kept: Vec<bool> = mesh
        .tets
        .iter()
        .map(|t| plane.keeps(t.iter().map(|&v| mesh.vertices[v as usize]).sum::<DVec3>() / 4.0))
        .collect();
    let mut logs: Vec<f64> = residuals.iter().filter(|r| **r > 0.0).map(|r| libm::log(*r)).collect();
    logs.sort_by(f64::total_cmp);
    let at = |q: f64| logs.get(((logs.len().max(1) - 1) as f64 * q).round() as usize).copied().unwrap_or(0.0);
    let (lo, hi) = (at(0.05), at(0.99));
    let span = (hi - lo).max(1e-12);
    let mut out = Vec::new();
    for (f, ft) in mesh.face_tets.iter().enumerate() {
        let (a, b) = (ft[0], ft[1]);
        let ka = kept[a as usize];
        let kb = b != NO_TET && kept[b as usize];
        let (tet, color) = if b == NO_TET {
            if !ka {
                continue;
            }
            (a, [0.75, 0.77, 0.8])
        } else if ka != kb {
            let t = if ka { a } else { b };
            let r = residuals.get(t as usize).copied().unwrap_or(0.0);
            let x = if r > 0.0 { (libm::log(r) - lo) / span } else { 0.0 };
            (t, diverging_color(x))
        } else {
            continue;
        };
        // Orient the face outward from the kept tet.
        let [p, q, s] = mesh.faces[f].map(|v| mesh.vertices[v as usize]);
        let centroid = mesh.tets[tet as usize].iter().map(|&v| mesh.vertices[v as usize]).sum::<DVec3>() / 4.0;
        let mut n = (q - p).cross(s - p).normalize_or_zero();
        let corners = if n.dot(p - centroid) < 0.0 {
            n = -n;
            [p, s, q]
        } else {
            [p, q, s]
        };
        for c in corners {
            push3(&mut out, c);
            push3(&mut out, n);
            out.extend_from_slice(&color);
        }
    }
    (out, kept)
}

/// The boundary faces of the kept tets that lie on the mesh boundary are drawn by [`section`]; this lists which face
/// nodes are on the kept side (for glyphs and crosses).
pub(crate) fn face_kept(mesh: &TetMesh, kept: &[bool]) -> Vec<bool> {
    mesh.face_tets.iter().map(|ft| kept[ft[0] as usize] || (ft[1] != NO_TET && kept[ft[1] as usize])).collect()
}

/// The descriptor function `f(s) = Σ_m c_m Y_4^m(s)` of one face node (paper Fig. 2) as a deformed sphere around
/// `center`: radius `radius·(0.3 + 0.7·g(s))` with `g` the value rescaled to [0, 1] over the sphere, coloured blue
/// (low) to red (high). `resolution` rings of latitude.
pub(crate) fn descriptor_glyph(center: DVec3, coefficients: &Sh9, radius: f64, resolution: usize) -> Vec<f32> {
    let (nt, np) = (resolution.max(4), 2 * resolution.max(4));
    let dir = |i: usize, j: usize| {
        let theta = std::f64::consts::PI * i as f64 / nt as f64;
        let phi = std::f64::consts::TAU * j as f64 / np as f64;
        DVec3::new(theta.psin() * phi.pcos(), theta.psin() * phi.psin(), theta.pcos())
    };
    let mut values = vec![0.0; (nt + 1) * (np + 1)];
    for i in 0..=nt {
        for j in 0..=np {
            values[i * (np + 1) + j] = crate::field::sh::evaluate(coefficients, dir(i, j).to_array());
        }
    }
    let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let g = |v: f64| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
    let point = |i: usize, j: usize| {
        let v = values[i * (np + 1) + j];
        (center + dir(i, j) * (radius * (0.3 + 0.7 * g(v))), diverging_color(g(v)))
    };
    let mut out = Vec::with_capacity(nt * np * 54);
    for i in 0..nt {
        for j in 0..np {
            let quad = [point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)];
            for tri in [[0, 1, 2], [0, 2, 3]] {
                let [a, b, c] = tri.map(|k| quad[k]);
                let n = (b.0 - a.0).cross(c.0 - a.0).normalize_or_zero();
                for (p, color) in [a, b, c] {
                    push3(&mut out, p);
                    push3(&mut out, n);
                    out.extend_from_slice(&color);
                }
            }
        }
    }
    out
}

/// The nearest crossing `t > 0` of the ray `origin + t·dir` with the mesh boundary (faces on the kept side only,
/// when `kept` is given, plus the section faces between kept and removed tets), as `(t, face node)`.
pub(crate) fn pick(mesh: &TetMesh, origin: DVec3, dir: DVec3, kept: Option<&[bool]>) -> Option<(f64, usize)> {
    let far = origin + dir;
    let mut best: Option<(f64, usize)> = None;
    for (f, ft) in mesh.face_tets.iter().enumerate() {
        let shown = match kept {
            None => ft[1] == NO_TET,
            Some(k) => {
                let ka = k[ft[0] as usize];
                let kb = ft[1] != NO_TET && k[ft[1] as usize];
                (ft[1] == NO_TET && ka) || (ft[1] != NO_TET && ka != kb)
            }
        };
        if !shown {
            continue;
        }
        let [a, b, c] = mesh.faces[f].map(|v| mesh.vertices[v as usize]);
        if let Some(t) = crate::geometry::bvh::segment_triangle(origin, far, a, b, c) {
            if best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, f));
            }
        }
    }
    best
}

/// The tet on the kept side of face `f` (the one a picked point enters).
pub(crate) fn tet_behind(mesh: &TetMesh, f: usize, kept: Option<&[bool]>) -> usize {
    let ft = mesh.face_tets[f];
    match kept {
        Some(k) if ft[1] != NO_TET && k[ft[1] as usize] => ft[1] as usize,
        _ => ft[0] as usize,
    }
}

/// A point just inside tet `t`, towards its centroid from `p`.
pub(crate) fn inside_point(mesh: &TetMesh, t: usize, p: DVec3) -> DVec3 {
    let centroid = mesh.tets[t].iter().map(|&v| mesh.vertices[v as usize]).sum::<DVec3>() / 4.0;
    p.lerp(centroid, 0.05)
}

/// Fig. 1's second row: cubes "spread by a parameterization along the current cross-frame field and rotated by the
/// current local frame" — what [`parameterization_cubes`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterizationCubes {
    /// Glyph instances `[13 n]` (centre, the tet frame's three columns, edge length), as the frame glyphs.
    pub instances: Vec<f32>,
    /// Per tet its four corners' `(u, v, w)`, `[12 n_t]` (for the checkerboard).
    pub uvw: Vec<f32>,
    /// The grid's spacing `h` (mesh units).
    pub size: f64,
    /// Whether integer points were left out at the cap.
    pub truncated: bool,
    pub quality: crate::parameterization::quality::Quality,
}

/// Edge of a drawn cube as a share of the grid spacing (the gaps show the grid).
const CUBE_SHARE: f64 = 0.6;

/// The free parameterization of `face_frames` (`[n_f]`, columns = axes) on `mesh` with cells of `spacing` × the mean
/// edge length, and a cube at each of its integer points inside the volume (at most `max_cubes`), rotated by its tet's
/// frame.
pub fn parameterization_cubes(
    mesh: &TetMesh,
    face_frames: &[DMat3],
    spacing: f64,
    max_cubes: usize,
) -> Result<ParameterizationCubes, String> {
    use crate::parameterization::{grid, ParameterizationParams, Parameterizer};
    let size = spacing * crate::field::analysis::mean_edge_length(mesh);
    let params = ParameterizationParams { size: Some(size), ..ParameterizationParams::default() };
    let mut p = Parameterizer::new(mesh.clone(), face_frames, params).map_err(|e| e.to_string())?;
    let result = p.run_to_completion();
    let (points, truncated) = grid::integer_points(&mesh.vertices, &mesh.tets, &result.uvw, max_cubes);
    let mut instances = Vec::with_capacity(13 * points.len());
    for g in &points {
        let r = result.tet_frames[g.tet as usize];
        instances.extend_from_slice(&g.position.as_vec3().to_array());
        for axis in [r.x_axis, r.y_axis, r.z_axis] {
            instances.extend_from_slice(&axis.as_vec3().to_array());
        }
        instances.push((CUBE_SHARE * result.size) as f32);
    }
    let uvw = result.uvw.iter().flatten().flat_map(|u| u.as_vec3().to_array()).collect();
    Ok(ParameterizationCubes { instances, uvw, size: result.size, truncated, quality: result.quality })
}
