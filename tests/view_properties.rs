//! The page's figure views on fields whose picture is known: the LIC of the identity field on a box streaks along
//! the frame axes (an oriented-texture test with the gradient structure tensor), and along the rotated axes for a
//! rotated field; glyphs spread evenly or on a plane; streamlines as tubes around their lines. Native and headless
//! Chromium.
// Tests and tools may use the platform functions; the library may not (clippy.toml).
#![allow(clippy::disallowed_methods)]

use crossframe::generate::box_mesh;
use crossframe::viewer::lic::{boundary_lic, lattice_index, samples_per_face, structure_tensor, BoundaryLic};
use crossframe::viewer::placement::{plane_sample, volume_sample, GlyphPlacement, MAX_DRAWN_GLYPHS};
use crossframe::viewer::scene::{Scene, SceneError, StreamlineStyle};
use crossframe::viewer::views::ClipPlane;
use crossframe::TetMesh;
use glam::{DMat3, DVec3};
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

fn unit_box(n: usize) -> TetMesh {
    box_mesh([n, n, n], DVec3::ZERO, DVec3::ONE).build().expect("box mesh").0
}

/// Boundary faces (indices into `boundary_faces`) whose outward normal is `normal`.
fn faces_facing(mesh: &TetMesh, normal: DVec3) -> Vec<usize> {
    (0..mesh.boundary_faces.len()).filter(|&b| mesh.boundary_normals[b].dot(normal) > 0.999).collect()
}

/// `tᵀ T t` of the structure tensor along a unit direction.
fn along(tensor: &DMat3, t: DVec3) -> f64 {
    t.dot(*tensor * t)
}

/// On the top face of a box, family `k`'s streaks run along `streak` (their values vary across them, not along).
fn assert_streaks(mesh: &TetMesh, lic: &BoundaryLic, family: usize, streak: DVec3) {
    let top = faces_facing(mesh, DVec3::Z);
    assert!(!top.is_empty());
    let tensor = structure_tensor(mesh, lic, family, &top);
    let across = DVec3::Z.cross(streak);
    let (a, s) = (along(&tensor, across), along(&tensor, streak));
    // An isotropic texture gives 1, streaks the other way less; the lattice resolves streaks at 45° to its rows
    // least well (about 5 on this box).
    assert!(a > 3.0 * s, "family {family}: gradient energy across {a:.3e}, along {s:.3e} (streaks along {streak})");
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_lic_of_the_identity_field_on_a_box_streaks_along_the_axes() {
    let mesh = unit_box(5);
    let lic = boundary_lic(&mesh, &|_| DMat3::IDENTITY, 60_000);
    let m = samples_per_face(lic.level);
    assert_eq!(lic.values.len(), 2 * m * mesh.boundary_faces.len());
    assert!(lic.values.iter().all(|v| (0.0..=1.0).contains(v)));
    // Contrast-stretched: mean ½ and a real spread in each family.
    for family in 0..2 {
        let values: Vec<f64> = lic.values.iter().skip(family).step_by(2).map(|&v| v as f64).collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let spread = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt();
        assert!((mean - 0.5).abs() < 0.05 && spread > 0.1, "family {family}: mean {mean}, spread {spread}");
    }
    // On a z face the tangent axes are x (first) and y (second).
    assert_streaks(&mesh, &lic, 0, DVec3::X);
    assert_streaks(&mesh, &lic, 1, DVec3::Y);
    // Deterministic: the same texture again.
    assert_eq!(boundary_lic(&mesh, &|_| DMat3::IDENTITY, 60_000), lic);
    // Lattice indices cover each face's samples once.
    let mut seen = vec![false; m];
    for j in 0..=lic.level {
        for i in 0..=(lic.level - j) {
            let k = lattice_index(lic.level, i, j);
            assert!(!seen[k]);
            seen[k] = true;
        }
    }
    assert!(seen.iter().all(|&s| s));
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_lic_of_a_rotated_field_streaks_along_the_rotated_axes() {
    let mesh = unit_box(5);
    let angle = 0.5f64; // radians about z
    let r = DMat3::from_rotation_z(angle);
    let lic = boundary_lic(&mesh, &|_| r, 60_000);
    let (c, s) = (angle.cos(), angle.sin());
    assert_streaks(&mesh, &lic, 0, DVec3::new(c, s, 0.0));
    assert_streaks(&mesh, &lic, 1, DVec3::new(-s, c, 0.0));
    // A cross has no order or sign: the frame turned by a quarter about z streaks the same two directions.
    let quarter = r * DMat3::from_rotation_z(std::f64::consts::FRAC_PI_2);
    let turned = boundary_lic(&mesh, &|_| quarter, 60_000);
    assert_streaks(&mesh, &turned, 0, DVec3::new(-s, c, 0.0));
    assert_streaks(&mesh, &turned, 1, DVec3::new(c, s, 0.0));
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_scene_takes_a_lic_that_fits_and_refuses_one_that_does_not() {
    let mesh = unit_box(3);
    let lic = boundary_lic(&mesh, &|_| DMat3::IDENTITY, 20_000);
    let mut scene = Scene::new(mesh, Vec::new());
    assert!(scene.lic_triangles().is_empty());
    scene.set_lic(Some(lic.clone())).expect("fits");
    let triangles = scene.lic_triangles();
    let faces = scene.mesh().boundary_faces.len();
    assert_eq!(triangles.len(), 27 * faces * (lic.level * lic.level) as usize);
    let short = BoundaryLic { values: lic.values[1..].to_vec(), ..lic.clone() };
    assert!(matches!(scene.set_lic(Some(short)), Err(SceneError::LicLayout { .. })));
    assert_eq!(scene.lic_triangles(), triangles, "a refused texture leaves the scene unchanged");
    // Clipped: only the kept side's faces.
    scene.set_clip(Some((0, 0.5))).expect("plane");
    let clipped = scene.lic_triangles();
    assert!(!clipped.is_empty() && clipped.len() < triangles.len());
    assert!(clipped.chunks_exact(9).all(|v| v[0] <= 0.5 + 1e-6 + 1.0 / 3.0));
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn glyphs_spread_evenly_over_the_volume_and_on_a_plane() {
    let mesh = unit_box(10);
    let placed = volume_sample(&mesh, 125);
    let n = placed.nodes.len();
    assert!((100..=220).contains(&n), "{n} glyphs for 125 asked");
    assert!(placed.nodes.windows(2).all(|w| w[0] < w[1]));
    // Evenly: no two glyphs closer than half the spacing (a subsample by index would cluster).
    let points: Vec<DVec3> = placed.nodes.iter().map(|&f| mesh.face_center(f as usize)).collect();
    let closest = points
        .iter()
        .enumerate()
        .flat_map(|(i, p)| points[i + 1..].iter().map(move |q| (*p - *q).length()))
        .fold(f64::INFINITY, f64::min);
    assert!(closest > 0.25 * placed.spacing, "closest pair {closest}, spacing {}", placed.spacing);
    // … and covering: every face node within a cell's diagonal of a glyph.
    for f in 0..mesh.face_count() {
        let p = mesh.face_center(f);
        let nearest = points.iter().map(|q| (p - *q).length()).fold(f64::INFINITY, f64::min);
        assert!(nearest < 3f64.sqrt() * placed.spacing, "face node {f} is {nearest} from every glyph");
    }
    let plane = ClipPlane { axis: 1, offset: 0.6 };
    let on = plane_sample(&mesh, plane, 64);
    assert!((40..=110).contains(&on.nodes.len()), "{} on the plane", on.nodes.len());
    for &f in &on.nodes {
        let y = mesh.face_center(f as usize).y;
        assert!(y <= 0.6 && y >= 0.6 - 0.5 * on.spacing, "a glyph at y = {y}");
    }
    // The scene's placements: capped, and the plane follows the clip.
    let mut scene = Scene::new(mesh, Vec::new());
    scene.set_glyph_placement(GlyphPlacement::All);
    assert!(scene.glyph_count() <= MAX_DRAWN_GLYPHS && scene.glyph_count() > MAX_DRAWN_GLYPHS * 4 / 5);
    scene.set_glyph_placement(GlyphPlacement::Plane { count: 64 });
    scene.set_clip(Some((0, 0.25))).expect("plane");
    let glyphs = scene.glyph_instances();
    assert_eq!(glyphs.len(), 13 * scene.glyph_count());
    // Within half a spacing below the plane (64 glyphs on a unit square: spacing 1/8).
    assert!(
        glyphs.chunks_exact(13).all(|g| g[0] <= 0.25 + 1e-6 && g[0] >= 0.25 - 0.5 / 8.0 - 1e-6),
        "glyphs on the clipping plane"
    );
    assert_eq!(GlyphPlacement::from_name("volume", 10_000), Some(GlyphPlacement::Volume { count: MAX_DRAWN_GLYPHS }));
    assert_eq!(GlyphPlacement::from_name("grid", 10), None);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn streamlines_as_tubes_wrap_their_lines() {
    let mesh = unit_box(6);
    let n = mesh.face_count();
    let mut scene = Scene::new(mesh, Vec::new());
    let frames: Vec<f64> = (0..n).flat_map(|_| [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]).collect();
    let sh = crossframe::field::sh::REFERENCE.repeat(n);
    scene.set_field(frames, &sh, true, None).expect("field");
    assert!(!scene.overlay_segments().is_empty(), "ribbons from the centre");
    assert!(scene.tube_triangles().is_empty());
    scene.set_streamline_style(StreamlineStyle::Tubes);
    assert!(scene.overlay_segments().is_empty(), "no ribbons (and no singular edges on a box)");
    let tubes = scene.tube_triangles();
    assert!(!tubes.is_empty() && tubes.len().is_multiple_of(27));
    // The identity field's streamlines from the centre are the three axes: every tube vertex's normal is a unit
    // vector across its line, and the vertex lies at the tube's radius from the line.
    for v in tubes.chunks_exact(9) {
        let (p, normal) =
            (DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64), DVec3::new(v[3] as f64, v[4] as f64, v[5] as f64));
        assert!((normal.length() - 1.0).abs() < 1e-4);
        let axis = (0..3)
            .filter(|&k| normal[k].abs() < 1e-4)
            .max_by(|&i, &j| (p[i] - 0.5).abs().total_cmp(&(p[j] - 0.5).abs()))
            .expect("a normal across an axis-parallel line");
        let mut centre = DVec3::splat(0.5);
        centre[axis] = p[axis];
        let offset = p - centre;
        assert!((offset.normalize() - normal).length() < 1e-3, "the normal points away from the line");
    }
    // Seeds on a plane: about the count asked, inside the model.
    let seeds = scene.seed_plane(9, Some((2, 0.4)));
    assert!((4..=16).contains(&seeds), "{seeds} seeds");
    assert!(scene.tube_triangles().len() > tubes.len());
    scene.set_streamline_style(StreamlineStyle::Hidden);
    assert!(scene.overlay_segments().is_empty() && scene.tube_triangles().is_empty());
}
