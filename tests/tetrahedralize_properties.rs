//! Properties of the tetrahedralizer on procedural shapes whose answers are known. Native and headless Chromium.

use crossframe::generate::{block_with_hole_surface, builtin_surface, sphere_surface, torus_surface, BUILTIN_SURFACES};
use crossframe::geometry::surface::{clean_surface, RawSurface, Surface};
use crossframe::tetrahedralize::{tetrahedralize_surface, TetSize, TetraParams, Tetrahedralization};
use glam::DVec3;
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

fn mesh(raw: RawSurface, tets: usize) -> (Surface, Tetrahedralization) {
    let surface = clean_surface(raw).expect("a valid surface");
    let params = TetraParams { size: TetSize::Count(tets), ..TetraParams::default() };
    let t = tetrahedralize_surface(&surface, &params).expect("tetrahedralized");
    (surface, t)
}

/// Signed volumes of all tets, straight from the vertices.
fn tet_volumes(t: &Tetrahedralization) -> Vec<f64> {
    t.mesh
        .tets
        .iter()
        .map(|tet| {
            let p = tet.map(|i| t.mesh.vertices[i as usize]);
            (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0])) / 6.0
        })
        .collect()
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_sphere_keeps_its_volume_within_one_percent_and_every_tet_is_positive() {
    let (_, t) = mesh(sphere_surface(1.0, 4), 8000);
    let volumes = tet_volumes(&t);
    assert!(volumes.iter().all(|&v| v > 0.0), "a tet is inverted or flat");
    let total: f64 = volumes.iter().sum();
    let ball = 4.0 / 3.0 * std::f64::consts::PI;
    assert!((total - ball).abs() / ball < 0.01, "volume {total} vs the ball's {ball}");
    // The mesh builds (no duplicate tets, no face in three tets) and needs no reorientation.
    let (built, report) = t.mesh.clone().build().expect("a valid tet mesh");
    assert_eq!(report.reoriented_tets, 0);
    assert_eq!(report.unreferenced_vertices, 0);
    // Every boundary vertex lies on the sphere within the chordal tolerance of the cell size.
    for &f in &built.boundary_faces {
        for v in built.faces[f as usize] {
            let r = built.vertices[v as usize].length();
            assert!((r - 1.0).abs() < 0.2 * t.cell_size, "boundary vertex at radius {r}");
        }
    }
    assert!(t.quality.min_dihedral_degrees > 10.0, "{:?}", t.quality);
    assert!(t.quality.boundary_manifold && t.quality.boundary_genus == Some(0));
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_torus_and_a_block_with_a_hole_keep_genus_one() {
    for raw in [torus_surface(1.0, 0.4, 48, 16), block_with_hole_surface(1.0, 0.4, 0.5, 48, 2)] {
        let (surface, t) = mesh(raw, 6000);
        assert_eq!(surface.genus, Some(1));
        assert_eq!(t.quality.boundary_genus, Some(1), "{:?}", t.quality);
        assert!(t.quality.boundary_manifold);
        assert_eq!(t.quality.inverted_tets, 0);
        assert!(t.quality.volume_error < 0.02, "{:?}", t.quality);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_tet_count_follows_the_request() {
    let surface = clean_surface(sphere_surface(1.0, 3)).expect("sphere");
    for n in [2000, 16000] {
        let params = TetraParams { size: TetSize::Count(n), ..TetraParams::default() };
        let t = tetrahedralize_surface(&surface, &params).expect("tetrahedralized");
        let ratio = t.mesh.tets.len() as f64 / n as f64;
        assert!((0.8..1.3).contains(&ratio), "{} tets for {n} asked", t.mesh.tets.len());
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn sharp_edges_of_the_cad_part_are_kept() {
    let raw = builtin_surface("cad-part").expect("built in");
    let (_, t) = mesh(raw, 8000);
    let q = &t.quality;
    assert!(q.input_feature_length > 0.0);
    assert!(q.feature_length_kept > 0.9, "{q:?}");
    assert_eq!(q.inverted_tets, 0);
    assert!(q.min_dihedral_degrees > 5.0, "{q:?}");
    assert!(q.volume_error < 0.01, "{q:?}");
    // Without snapping the same mesh misses much of the feature length (the test can fail).
    let surface = clean_surface(builtin_surface("cad-part").expect("built in")).expect("clean");
    let plain = TetraParams { size: TetSize::Count(8000), snap_features: false, ..TetraParams::default() };
    let u = tetrahedralize_surface(&surface, &plain).expect("tetrahedralized");
    assert!(u.quality.feature_length_kept < q.feature_length_kept - 0.2, "{:?}", u.quality);
}

/// Scales and moves a surface.
fn transformed(raw: &RawSurface, scale: f64, offset: DVec3) -> RawSurface {
    RawSurface {
        vertices: raw.vertices.iter().map(|&p| p * scale + offset).collect(),
        triangles: raw.triangles.clone(),
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn scale_and_position_do_not_change_the_mesh_and_repeated_runs_are_identical() {
    let raw = builtin_surface("cad-part").expect("built in");
    let (_, reference) = mesh(raw.clone(), 3000);
    let (_, again) = mesh(raw.clone(), 3000);
    assert_eq!(reference.mesh, again.mesh, "two runs differ");
    // Scale by a power of two (exact in floating point) and shift by a multiple of it: the lattice is the same.
    for (scale, offset) in [(1.0 / 1024.0, DVec3::new(0.25, -0.5, 1.0)), (65536.0, DVec3::new(-1e5, 3e5, 0.0))] {
        let (_, t) = mesh(transformed(&raw, scale, offset), 3000);
        assert_eq!(t.mesh.tets.len(), reference.mesh.tets.len(), "scale {scale}");
        let q = &t.quality;
        let r = &reference.quality;
        assert!((q.min_dihedral_degrees - r.min_dihedral_degrees).abs() < 1.0, "{q:?} vs {r:?}");
        assert!((q.volume_error - r.volume_error).abs() < 1e-3, "{q:?} vs {r:?}");
        assert_eq!(q.inverted_tets, 0);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn inconsistent_orientation_holes_and_nested_shells_still_give_the_intended_solid() {
    let sphere = sphere_surface(1.0, 3);
    // Flip every third face: cleaning reorients them.
    let mut flipped = sphere.clone();
    for t in flipped.triangles.iter_mut().step_by(3) {
        t.swap(1, 2);
    }
    let s = clean_surface(flipped).expect("clean");
    assert!(s.report.flipped_faces > 0);
    let ball = 4.0 / 3.0 * std::f64::consts::PI;
    assert!((s.volume - clean_surface(sphere.clone()).expect("clean").volume).abs() < 1e-12);
    // A hole (ten faces removed): the winding number still fills the ball.
    let mut open = sphere.clone();
    open.triangles.truncate(open.triangles.len() - 10);
    let (surface, t) = mesh(open, 4000);
    assert!(surface.report.open_edges > 0 && surface.genus.is_none());
    let total: f64 = tet_volumes(&t).iter().sum();
    assert!((total - ball).abs() / ball < 0.03, "volume {total}");
    // A sphere inside a larger one, both outward: the inner becomes a cavity.
    let inner = transformed(&sphere, 0.5, DVec3::ZERO);
    let mut nested = transformed(&sphere, 1.0, DVec3::ZERO);
    let base = nested.vertices.len() as u32;
    nested.vertices.extend_from_slice(&inner.vertices);
    nested.triangles.extend(inner.triangles.iter().map(|t| t.map(|i| i + base)));
    let (surface, t) = mesh(nested, 6000);
    assert_eq!(surface.report.cavities, 1);
    let shell = ball * (1.0 - 0.125);
    let total: f64 = tet_volumes(&t).iter().sum();
    assert!((total - shell).abs() / shell < 0.03, "volume {total} vs {shell}");
    assert_eq!(surface.shells, 2);
    assert_eq!(t.quality.boundary_genus, Some(0), "two spheres, each of genus 0");
    assert!(t.quality.boundary_manifold);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn every_built_in_surface_is_closed_and_meshes_cleanly() {
    for name in BUILTIN_SURFACES {
        let raw = builtin_surface(name).expect("built in");
        let surface = clean_surface(raw).expect("clean");
        assert!(surface.report.warnings().is_empty(), "{name}: {:?}", surface.report.warnings());
        assert!(surface.genus.is_some(), "{name} is not closed");
        let params = TetraParams { size: TetSize::Count(3000), ..TetraParams::default() };
        let t = tetrahedralize_surface(&surface, &params).expect("tetrahedralized");
        assert_eq!(t.quality.inverted_tets, 0, "{name}");
        assert_eq!(t.quality.boundary_genus, surface.genus, "{name}");
        t.mesh.build().expect("a valid tet mesh");
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_feature_curve_whose_ends_no_boundary_path_joins_is_skipped() {
    // Found by the `tetrahedralize` fuzz target: two triangles (an open, bent sheet) whose winding number fills a
    // thin wedge; the feature curve along the bend has no boundary path between its ends, which used to panic.
    let v = |x: i8, y: i8, z: i8| DVec3::new(x as f64, y as f64, z as f64);
    let raw = RawSurface {
        vertices: vec![v(49, -1, 43), v(-3, 43, 10), v(42, -1, -9), v(0, 6, -9)],
        triangles: vec![[2, 1, 0], [2, 0, 3]],
    };
    let Ok(surface) = clean_surface(raw) else { return };
    let params = TetraParams { size: TetSize::Count(500), ..TetraParams::default() };
    if let Ok(t) = tetrahedralize_surface(&surface, &params) {
        assert_eq!(t.quality.inverted_tets, 0);
        t.mesh.build().expect("a valid tet mesh");
    }
}
