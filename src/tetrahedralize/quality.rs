//! The quality report of a tetrahedralization: inversions, dihedral angles, volume and boundary error, features kept,
//! genus and manifoldness.
//!
//! Distances are relative to the input's bounding-box diagonal; angles are in degrees. A dihedral angle at edge
//! `(i, j)` is `π − ∠(n_k, n_l)` with `n_k`, `n_l` the outward normals of the faces opposite the other two vertices.

use super::features::{FeatureSet, SegmentGrid};
use crate::geometry::bvh::Bvh;
use crate::geometry::math::PortableMath;
use crate::geometry::surface::Surface;
use crate::geometry::RawTetMesh;
use glam::DVec3;

/// Feature length counts as kept where a tet-mesh boundary edge passes within this share of the diagonal.
pub const FEATURE_TOLERANCE: f64 = 0.005;

/// Measures of a tet mesh against its input surface.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct QualityReport {
    pub tets: usize,
    pub vertices: usize,
    pub inverted_tets: usize,
    pub min_dihedral_degrees: f64,
    pub max_dihedral_degrees: f64,
    /// Smallest dihedral angle among tets with no vertex within one lattice cell of an input feature edge (where
    /// snapping moves vertices and the stuffing guarantee does not hold).
    pub min_dihedral_away_from_features_degrees: f64,
    /// Share of tets with a dihedral angle under 10°.
    pub share_under_10_degrees: f64,
    /// `|V_tets − V_surface| / V_surface`.
    pub volume_error: f64,
    /// 99th percentile and maximum of the distance from the tet boundary (vertices and face centres) to the input.
    pub boundary_distance_p99: f64,
    pub boundary_distance_max: f64,
    /// Share of the input's feature length within [`FEATURE_TOLERANCE`] of a tet-mesh boundary edge (1 without
    /// features).
    pub feature_length_kept: f64,
    pub input_feature_length: f64,
    /// Genus of the tet mesh's boundary and of the input (`None` when not a closed manifold).
    pub boundary_genus: Option<i64>,
    pub input_genus: Option<i64>,
    /// Every boundary edge in exactly two boundary faces and every boundary vertex with a single fan.
    pub boundary_manifold: bool,
}

/// The six dihedral angles of a tet (radians), in edge order (0,1) (0,2) (0,3) (1,2) (1,3) (2,3).
pub fn dihedral_angles(p: [DVec3; 4]) -> [f64; 6] {
    let normal = |k: usize| {
        let [a, b, c] = crate::geometry::mesh::FACE_OF_TET[k].map(|l| p[l]);
        (b - a).cross(c - a).normalize_or_zero()
    };
    let n = [normal(0), normal(1), normal(2), normal(3)];
    // Edge (i, j) lies on the faces opposite the other two vertices k, l.
    let others = [(2, 3), (1, 3), (1, 2), (0, 3), (0, 2), (0, 1)];
    others.map(|(k, l)| std::f64::consts::PI - n[k].dot(n[l]).clamp(-1.0, 1.0).pacos())
}

/// Genus (`Σ (2 − χ)/2` over components) and manifoldness of a closed triangle set.
pub fn surface_topology(vertex_count: usize, faces: &[[u32; 3]]) -> (Option<i64>, bool) {
    let mut edges: Vec<(u32, u32)> =
        faces.iter().flat_map(|f| (0..3).map(move |k| (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3])))).collect();
    edges.sort_unstable();
    let mut manifold = true;
    let mut unique = 0i64;
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        manifold &= j - i == 2;
        unique += 1;
        i = j;
    }
    // Vertex fans: the faces around a vertex must form one cycle through shared edges.
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); vertex_count];
    for (f, t) in faces.iter().enumerate() {
        for &v in t {
            around[v as usize].push(f as u32);
        }
    }
    let mut parent: Vec<u32> = (0..vertex_count as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    let mut used = 0i64;
    for (v, fan) in around.iter().enumerate() {
        if fan.is_empty() {
            continue;
        }
        used += 1;
        // Count connected pieces of the fan (faces sharing an edge through v).
        let n = fan.len();
        let mut seen = vec![false; n];
        let mut stack = vec![0usize];
        seen[0] = true;
        let mut reached = 1;
        while let Some(a) = stack.pop() {
            for b in 0..n {
                if !seen[b] {
                    let (fa, fb) = (faces[fan[a] as usize], faces[fan[b] as usize]);
                    let shared = fa.iter().filter(|x| fb.contains(x)).count();
                    if shared >= 2 {
                        seen[b] = true;
                        reached += 1;
                        stack.push(b);
                    }
                }
            }
        }
        manifold &= reached == n;
        let _ = v;
    }
    for f in faces {
        let a = find(&mut parent, f[0]);
        for &w in &f[1..] {
            let b = find(&mut parent, w);
            parent[b as usize] = a;
        }
    }
    let mut components = 0i64;
    for (v, fan) in around.iter().enumerate() {
        if !fan.is_empty() && find(&mut parent, v as u32) == v as u32 {
            components += 1;
        }
    }
    let chi = used - unique + faces.len() as i64;
    let genus = (manifold && (2 * components - chi) % 2 == 0).then_some((2 * components - chi) / 2);
    (genus, manifold)
}

/// Measures `mesh` against `surface` (see [`QualityReport`]).
///
/// `cell` is the lattice spacing: tets with a vertex within one cell of a feature edge count as "at features".
pub fn measure_quality(
    mesh: &RawTetMesh,
    surface: &Surface,
    bvh: &Bvh,
    features: &FeatureSet,
    cell: f64,
) -> QualityReport {
    let diag = surface.diagonal;
    let feature_grid = (!features.edges.is_empty()).then(|| SegmentGrid::new(features.edges.clone(), cell));
    let near_feature: Vec<bool> = mesh
        .vertices
        .iter()
        .map(|p| feature_grid.as_ref().and_then(|g| g.nearest(*p)).is_some_and(|(d, _)| d <= cell))
        .collect();
    let mut r = QualityReport {
        tets: mesh.tets.len(),
        vertices: mesh.vertices.len(),
        min_dihedral_degrees: 180.0,
        min_dihedral_away_from_features_degrees: 180.0,
        input_feature_length: features.total_length,
        input_genus: surface.genus,
        ..Default::default()
    };
    let mut under_10 = 0usize;
    let mut volume = 0.0;
    for t in &mesh.tets {
        let p = t.map(|i| mesh.vertices[i as usize]);
        let six_v = (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0]));
        volume += six_v / 6.0;
        if !(six_v > 0.0) {
            r.inverted_tets += 1;
        }
        let angles = dihedral_angles(p);
        let (mn, mx) = angles.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        let (mn, mx) = (mn.to_degrees(), mx.to_degrees());
        r.min_dihedral_degrees = r.min_dihedral_degrees.min(mn);
        r.max_dihedral_degrees = r.max_dihedral_degrees.max(mx);
        if !t.iter().any(|&v| near_feature[v as usize]) {
            r.min_dihedral_away_from_features_degrees = r.min_dihedral_away_from_features_degrees.min(mn);
        }
        if mn < 10.0 {
            under_10 += 1;
        }
    }
    r.share_under_10_degrees = under_10 as f64 / mesh.tets.len().max(1) as f64;
    r.volume_error = (volume - surface.volume).abs() / surface.volume;

    let faces = crate::geometry::boundary_faces(&mesh.tets);
    let mut samples: Vec<DVec3> = Vec::new();
    let mut seen = vec![false; mesh.vertices.len()];
    for f in &faces {
        let [a, b, c] = f.map(|i| mesh.vertices[i as usize]);
        samples.push((a + b + c) / 3.0);
        for &v in f {
            if !seen[v as usize] {
                seen[v as usize] = true;
                samples.push(mesh.vertices[v as usize]);
            }
        }
    }
    let mut distances = vec![0.0; samples.len()];
    crate::parallel::for_each_chunk(&mut distances, 1, |first, part| {
        for (k, d) in part.iter_mut().enumerate() {
            *d = bvh.closest_point(samples[first + k]).distance / diag;
        }
    });
    distances.sort_by(f64::total_cmp);
    if let Some(&max) = distances.last() {
        r.boundary_distance_max = max;
        r.boundary_distance_p99 = distances[((distances.len() - 1) as f64 * 0.99).round() as usize];
    }
    let (genus, manifold) = surface_topology(mesh.vertices.len(), &faces);
    r.boundary_genus = genus;
    r.boundary_manifold = manifold;

    // Feature length kept: four samples per input feature edge against the boundary edges of the tet mesh.
    if features.edges.is_empty() {
        r.feature_length_kept = 1.0;
    } else {
        let mut edges: Vec<(u32, u32)> = faces
            .iter()
            .flat_map(|f| (0..3).map(move |k| (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]))))
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let tol = FEATURE_TOLERANCE * diag;
        let grid = SegmentGrid::new(
            edges.iter().map(|&(a, b)| [mesh.vertices[a as usize], mesh.vertices[b as usize]]).collect(),
            tol,
        );
        let mut kept = 0.0;
        for [a, b] in &features.edges {
            let len = (*b - *a).length();
            for s in [0.125, 0.375, 0.625, 0.875] {
                if grid.nearest(a.lerp(*b, s)).is_some_and(|(d, _)| d <= tol) {
                    kept += 0.25 * len;
                }
            }
        }
        r.feature_length_kept = kept / features.total_length.max(f64::MIN_POSITIVE);
    }
    r
}
