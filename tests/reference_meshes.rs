//! Integration tests on the real meshes in `../shared/meshes/tets` (skipped with a notice when absent).
#![cfg(not(target_arch = "wasm32"))]

use crossframe::field::analysis::{boundary_alignment_angles, find_singular_edges};
use crossframe::field::optimize::{Solver, SolverParams, StopReason};
use crossframe::geometry::mesh::TetMesh;
use crossframe::io::{self, FieldFile};
use std::path::{Path, PathBuf};

fn shared_mesh(name: &str) -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes/tets").join(name);
    if path.exists() {
        Some(path)
    } else {
        eprintln!("notice: {} not found; skipping this test", path.display());
        None
    }
}

fn load(path: &Path) -> TetMesh {
    io::read_tet_mesh_file(path).expect("read").build().expect("valid mesh").0
}

fn median_degrees(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2].to_degrees()
}

#[test]
fn sphere_3k_converges_in_both_modes_and_beats_no_optimization() {
    let Some(path) = shared_mesh("sphere_3k.mesh.gz") else { return };
    let mesh = load(&path);
    for params in [SolverParams::default(), SolverParams::paper()] {
        let mut solver = Solver::new(mesh.clone(), params).expect("solver");
        let report = solver.run_to_completion();
        assert_eq!(report.stop_reason, Some(StopReason::Converged), "{params:?}");
        assert!(report.iteration > 10);
        // The optimization improves on the projected initialization by a clear margin.
        let mut start = Solver::new(mesh.clone(), SolverParams { max_iterations: 0, ..params }).expect("solver");
        let initial = start.run_to_completion().energy.total;
        assert!(report.energy.total < 0.9 * initial, "{} vs initial {initial}", report.energy.total);
        let frames = solver.frame_rotations();
        let median = median_degrees(boundary_alignment_angles(solver.mesh(), &frames));
        assert!(median < 3.0, "median boundary misalignment {median}°");
    }
}

/// The per-vertex initialization (the default) leads to about as low an E_f as Algorithm 1's per-face-node one: at
/// `w_init = 0.01` within 2%; at the default 10 within 6%, the bound the coarse sphere_3k needs.
#[test]
fn the_vertex_initialization_ends_as_low_as_the_face_one_on_sphere_3k() {
    use crossframe::field::optimize::InitSpace;
    let Some(path) = shared_mesh("sphere_3k.mesh.gz") else { return };
    let mesh = load(&path);
    for (init_alignment_weight, slack) in [(0.01, 1.02), (SolverParams::default().init_alignment_weight, 1.06)] {
        let energy = |init_space| {
            let params = SolverParams { init_space, init_alignment_weight, ..SolverParams::default() };
            Solver::new(mesh.clone(), params).expect("solver").run_to_completion().energy.total
        };
        let (vertices, faces) = (energy(InitSpace::Vertices), energy(InitSpace::Faces));
        assert!(
            vertices <= slack * faces,
            "w_init {init_alignment_weight}: E_f {vertices} (vertices) vs {faces} (faces)"
        );
    }
}

#[test]
fn fandisk_20k_converges_aligned_and_the_file_reproduces_its_energy() {
    let Some(path) = shared_mesh("fandisk_20k.mesh") else { return };
    let mesh = load(&path);
    let mut solver = Solver::new(mesh, SolverParams::default()).expect("solver");
    let report = solver.run_to_completion();
    assert_eq!(report.stop_reason, Some(StopReason::Converged));
    let frames = solver.frame_rotations();
    let median = median_degrees(boundary_alignment_angles(solver.mesh(), &frames));
    assert!(median < 0.5, "median boundary misalignment {median}°");
    // The published peer field scores E_f = 1161 on this mesh (../shared/meshes/README.md).
    assert!(report.energy.total < 1161.0, "E_f = {}", report.energy.total);
    let singular = find_singular_edges(solver.mesh(), &frames);
    assert!(singular.len() < 105, "{} singular edges", singular.len());
    let file = FieldFile::new(solver.mesh(), &solver.frames(), report.energy, 1e3);
    let back = FieldFile::from_json(&file.to_json()).expect("parse");
    let (m, rotations) = back.mesh_and_rotations().expect("the file's mesh and frames");
    let e = crossframe::field::energy::independent_energy(&m, &rotations, 1e3);
    assert!(
        (e.total - report.energy.total).abs() <= 1e-6 * report.energy.total,
        "{} vs {}",
        e.total,
        report.energy.total
    );
}

#[test]
fn the_same_input_gives_bit_identical_frames() {
    let Some(path) = shared_mesh("sphere_3k.mesh.gz") else { return };
    let run = || Solver::new(load(&path), SolverParams::default()).expect("solver").run_to_completion_frames();
    assert!(run() == run());
}

trait RunFrames {
    fn run_to_completion_frames(self) -> Vec<f64>;
}

impl RunFrames for Solver {
    fn run_to_completion_frames(mut self) -> Vec<f64> {
        self.run_to_completion();
        self.frames()
    }
}
