//! Hex-dominant meshes (§3.2, Fig. 7) on maps whose answer is known, each output checked independently
//! (`MixedMesh::check`: orientation of every corner, conformity of quads and triangles, a closed boundary, volume):
//! the identity map on a box gives only hexahedra with scaled Jacobian 1; rotated maps, sheared maps and a smooth
//! seeded warp give valid conforming meshes of the box's volume; the whole pipeline on a built-in CAD model; the
//! Medit and VTK writers round-trip. Native and headless Chromium.
// Tests and tools may use the platform functions; the library may not (clippy.toml).
#![allow(clippy::disallowed_methods)]

use crossframe::generate::box_mesh;
use crossframe::geometry::mixed::MixedMesh;
use crossframe::hexdom::{hex_dominant, HexDominantError, HexDominantParams};
use crossframe::TetMesh;
use glam::{DMat3, DVec3};
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

/// Per tet corner, `map(x)`.
fn values(mesh: &TetMesh, map: impl Fn(DVec3) -> DVec3) -> Vec<[DVec3; 4]> {
    mesh.tets.iter().map(|t| t.map(|i| map(mesh.vertices[i as usize]))).collect()
}

fn assert_valid(mesh: &MixedMesh, input_volume: f64, volume_tolerance: f64) {
    let v = mesh.check();
    assert!(v.is_valid(), "{v:?}");
    let relative = (v.volume - input_volume).abs() / input_volume;
    assert!(relative <= volume_tolerance, "volume {} of {input_volume}", v.volume);
}

fn unit_box() -> TetMesh {
    box_mesh([4, 4, 4], DVec3::ZERO, DVec3::ONE).build().expect("box").0
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_identity_map_on_a_box_gives_only_hexahedra_with_scaled_jacobian_one() {
    let mesh = unit_box();
    // Cells of a fifth and of a third of the side: finer and coarser than the tets.
    for h in [0.2, 1.0 / 3.0] {
        let made = hex_dominant(&mesh, &values(&mesh, |x| x / h), &HexDominantParams::default()).expect("meshed");
        let r = &made.report;
        let n = (1.0 / h).round() as usize;
        assert_eq!((r.hexahedra, r.pyramids, r.prisms, r.tetrahedra), (n * n * n, 0, 0, 0), "h {h}: {r:?}");
        assert!((r.hex_min_scaled_jacobian - 1.0).abs() < 1e-9 && (r.hex_volume_share - 1.0).abs() < 1e-12);
        assert_eq!(r.volume_loss, Default::default(), "nothing is lost on a box");
        assert_valid(&made.mesh, 1.0, 1e-12);
        // Every hexahedron is an axis-aligned cube of side h.
        for hex in &made.mesh.hexahedra {
            let p = hex.map(|v| made.mesh.vertices[v as usize]);
            assert!(((p[6] - p[0]) - DVec3::splat(h)).abs().max_element() < 1e-12, "{p:?}");
        }
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_rotated_grid_on_a_box_is_a_valid_mixed_mesh_of_its_volume() {
    let mesh = unit_box();
    // A quarter turn keeps the box's faces on grid planes: hexahedra only. A generic rotation cuts cells at the
    // boundary: cones and pyramids there, still one closed, conforming, positive mesh of the same volume.
    let quarter = DMat3::from_rotation_z(std::f64::consts::FRAC_PI_2);
    let made = hex_dominant(&mesh, &values(&mesh, |x| quarter * x / 0.25), &HexDominantParams::default()).unwrap();
    assert_eq!((made.report.hexahedra, made.report.tetrahedra), (64, 0), "{:?}", made.report);
    assert_valid(&made.mesh, 1.0, 1e-12);
    let generic = DMat3::from_euler(glam::EulerRot::ZYX, 0.3, 0.2, 0.1);
    let made = hex_dominant(&mesh, &values(&mesh, |x| generic * x / 0.2), &HexDominantParams::default()).unwrap();
    let r = &made.report;
    assert!(r.hexahedra > 0 && r.tetrahedra > 0 && r.pyramids > 0, "{r:?}");
    assert!(r.hex_min_scaled_jacobian >= 0.3);
    assert_valid(&made.mesh, 1.0, 1e-9);
    assert_loss_accounts_for_the_rest(r);
    // The grid is turned against the box: what is not hexahedra is cells the boundary cuts (or their neighbours),
    // none inverted.
    assert!(r.volume_loss.boundary_not_box > 0.0 && r.volume_loss.flipped == 0.0, "{:?}", r.volume_loss);
}

/// The loss's shares and the hexahedra's make up all of the cells' volume (to 1e-3: the hexahedra's volume is that
/// of their trilinear shapes, the cells' that of their planar pieces).
fn assert_loss_accounts_for_the_rest(r: &crossframe::hexdom::HexDominantReport) {
    let l = &r.volume_loss;
    let shares = [
        l.flipped,
        l.boundary_not_box,
        l.interior_not_box,
        l.low_jacobian,
        l.demoted_beside_pieces,
        l.demoted_face_not_quad,
        l.demoted_crack,
        l.demoted_joined,
    ];
    assert!(shares.iter().all(|&s| (0.0..=1.0).contains(&s)), "{l:?}");
    let sum = shares.iter().sum::<f64>() + r.hex_volume_share;
    assert!((sum - 1.0).abs() < 1e-3, "hexahedra {} and losses {l:?} sum to {sum}", r.hex_volume_share);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn sheared_and_warped_maps_give_valid_meshes_and_the_threshold_holds() {
    let mesh = box_mesh([5, 4, 3], DVec3::ZERO, DVec3::new(1.5, 1.2, 0.9)).build().unwrap().0;
    let volume = 1.5 * 1.2 * 0.9;
    // A shear: whole cells are parallelepipeds, their scaled Jacobian cos-like below 1.
    let shear = DMat3::from_cols(DVec3::X, DVec3::new(0.4, 1.0, 0.0), DVec3::Z);
    let made = hex_dominant(&mesh, &values(&mesh, |x| shear * x / 0.15), &HexDominantParams::default()).unwrap();
    assert_valid(&made.mesh, volume, 1e-9);
    assert!(made.report.hexahedra > 0);
    assert_loss_accounts_for_the_rest(&made.report);
    // Above the sheared cells' scaled Jacobian (1/√1.16 ≈ 0.93) no box is a hexahedron: the loss says why.
    let strict = HexDominantParams { min_scaled_jacobian: 0.95, ..HexDominantParams::default() };
    let made = hex_dominant(&mesh, &values(&mesh, |x| shear * x / 0.15), &strict).unwrap();
    assert_eq!(made.report.hexahedra, 0, "{:?}", made.report);
    assert!(made.report.volume_loss.low_jacobian > 0.5, "{:?}", made.report.volume_loss);
    assert_loss_accounts_for_the_rest(&made.report);
    // A smooth seeded warp: cells bend; hexahedra below the threshold are left to cones.
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (a, b, c) = (next() * 6.0, next() * 6.0, next() * 6.0);
    let warp = move |x: DVec3| {
        DVec3::new(
            x.x + 0.05 * (a + 3.0 * x.y).sin(),
            x.y + 0.05 * (b + 3.0 * x.z).sin(),
            x.z + 0.05 * (c + 3.0 * x.x).sin(),
        ) / 0.12
    };
    for threshold in [0.3, 0.8] {
        let params = HexDominantParams { min_scaled_jacobian: threshold, ..HexDominantParams::default() };
        let made = hex_dominant(&mesh, &values(&mesh, warp), &params).unwrap();
        assert_valid(&made.mesh, volume, 1e-3);
        assert!(made.report.hexahedra > 0 && made.report.hex_min_scaled_jacobian >= threshold, "{:?}", made.report);
        assert_loss_accounts_for_the_rest(&made.report);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_writers_round_trip_a_hex_dominant_mesh() {
    let mesh = unit_box();
    let generic = DMat3::from_euler(glam::EulerRot::ZYX, 0.5, -0.3, 0.2);
    let made = hex_dominant(&mesh, &values(&mesh, |x| generic * x / 0.3), &HexDominantParams::default()).unwrap();
    let medit = crossframe::io::read_medit_mixed(crossframe::io::write_medit_mixed(&made.mesh).as_bytes()).unwrap();
    let vtk = crossframe::io::read_vtk(crossframe::io::write_vtk(&made.mesh, "test").as_bytes()).unwrap();
    for back in [medit, vtk] {
        assert_eq!(
            (back.hexahedra.len(), back.pyramids.len(), back.tetrahedra.len()),
            (made.mesh.hexahedra.len(), made.mesh.pyramids.len(), made.mesh.tetrahedra.len())
        );
        assert_valid(&back, 1.0, 1e-9);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn bad_values_are_refused_with_a_reason() {
    let mesh = unit_box();
    let params = HexDominantParams::default();
    let short = values(&mesh, |x| x)[1..].to_vec();
    assert!(matches!(hex_dominant(&mesh, &short, &params), Err(HexDominantError::WrongLength { .. })));
    let nan = values(&mesh, |x| if x.x > 0.5 { DVec3::NAN } else { x });
    assert_eq!(hex_dominant(&mesh, &nan, &params).err(), Some(HexDominantError::OutOfRange));
    let huge = values(&mesh, |x| x * 1e9);
    assert_eq!(hex_dominant(&mesh, &huge, &params).err(), Some(HexDominantError::OutOfRange));
}

/// The whole pipeline on a built-in CAD model: field, integer parameterization, mesh (natively only: a few
/// seconds in a debug build).
#[cfg(not(target_arch = "wasm32"))]
#[test]
fn a_cad_model_from_its_field_is_mostly_hexahedra_and_valid() {
    use crossframe::parameterization::{Mode, ParameterizationParams, Parameterizer};
    use crossframe::tetrahedralize::{tetrahedralize_surface, TetSize, TetraParams};
    let surface =
        crossframe::geometry::surface::clean_surface(crossframe::generate::builtin_surface("cad-part").unwrap())
            .unwrap();
    let tetra = TetraParams { size: TetSize::Count(6000), ..TetraParams::default() };
    let mesh = tetrahedralize_surface(&surface, &tetra).unwrap().mesh.build().unwrap().0;
    let mut solver = crossframe::Solver::new(mesh, crossframe::SolverParams::default()).unwrap();
    solver.run_to_completion();
    let frames = solver.frame_rotations();
    let mesh = solver.mesh().clone();
    // A coarse grid keeps the test quick; the benchmark runs the default size.
    let size = 2.0 * crossframe::hexdom::default_size(&mesh);
    let params = ParameterizationParams { size: Some(size), mode: Mode::Integer, ..ParameterizationParams::default() };
    let mut p = Parameterizer::new(mesh.clone(), &frames, params).unwrap();
    let uvw = p.run_to_completion().uvw.clone();
    let made = hex_dominant(&mesh, &uvw, &HexDominantParams::default()).unwrap();
    assert_valid(&made.mesh, mesh.total_volume, 0.01);
    assert!(made.report.hex_volume_share > 0.8, "{:?}", made.report);
    assert!(made.report.hex_min_scaled_jacobian >= 0.3);
}

/// A CAD part whose cut once gave a pyramid on four vertices that were not its hexahedron's face (with a coarser
/// snap): every output of the mesher passes the independent check, here at two snaps. Needs `../shared/meshes`
/// (skipped, saying so, without it).
#[cfg(not(target_arch = "wasm32"))]
#[test]
fn a_cad_part_is_valid_at_two_snaps() {
    use crossframe::parameterization::{Mode, ParameterizationParams, Parameterizer};
    use crossframe::tetrahedralize::{tetrahedralize_surface, TetSize, TetraParams};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes/surfaces/mambo_s5.obj");
    let Ok(bytes) = std::fs::read(&path) else {
        eprintln!("skipped: {} is not here", path.display());
        return;
    };
    let raw = crossframe::io::read_surface_bytes("mambo_s5.obj", &bytes).unwrap();
    let surface = crossframe::geometry::surface::clean_surface(raw).unwrap();
    let tetra = TetraParams { size: TetSize::Count(20_000), ..TetraParams::default() };
    let mesh = tetrahedralize_surface(&surface, &tetra).unwrap().mesh.build().unwrap().0;
    let mut solver = crossframe::Solver::new(mesh, crossframe::SolverParams::default()).unwrap();
    solver.run_to_completion();
    let frames = solver.frame_rotations();
    let mesh = solver.mesh().clone();
    let size = crossframe::hexdom::default_size(&mesh);
    let params = ParameterizationParams { size: Some(size), mode: Mode::Integer, ..ParameterizationParams::default() };
    let mut p = Parameterizer::new(mesh.clone(), &frames, params).unwrap();
    let uvw = p.run_to_completion().uvw.clone();
    for snap in [1.0 / 64.0, 1.0 / 16.0] {
        let made = hex_dominant(&mesh, &uvw, &HexDominantParams { snap, ..HexDominantParams::default() }).unwrap();
        assert_valid(&made.mesh, mesh.total_volume, 0.01);
        assert!(made.report.hex_volume_share > 0.6, "snap {snap}: {:?}", made.report);
    }
}
