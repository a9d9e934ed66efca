//! The default field's singular structure: solved from two initializations, the kept field is one of the two single
//! solves bit for bit and the one `prefer` picks; on the built-in torus its singular lines are closed loops inside
//! the volume. Native and headless Chromium.

use crossframe::field::analysis::{find_singular_edges, summarize_singular_graph, SingularGraph};
use crossframe::field::optimize::{prefer, Solver, SolverParams, StepReport};
use crossframe::generate::{builtin_model, builtin_surface};
use crossframe::tetrahedralize::{tetrahedralize_surface, TetSize, TetraParams};
use crossframe::TetMesh;
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

fn solve(mesh: &TetMesh, params: SolverParams) -> (Vec<f64>, StepReport, SingularGraph) {
    let mut solver = Solver::new(mesh.clone(), params).expect("valid parameters");
    let report = solver.run_to_completion();
    let edges = find_singular_edges(solver.mesh(), &solver.frame_rotations());
    (solver.frames(), report, summarize_singular_graph(solver.mesh(), &edges))
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn two_initializations_keep_one_of_the_two_fields_and_the_preferred_one() {
    // The ball's first field is clean (the second solve is skipped); the small rounded box's is not.
    let (ball, _) = builtin_model("ball").expect("built in").build().expect("mesh");
    let tetra = TetraParams { size: TetSize::Count(5000), ..TetraParams::default() };
    for mesh in [ball, surface_mesh("rounded-box", &tetra)] {
        keeps_the_preferred_field(&mesh);
    }
}

fn surface_mesh(name: &str, tetra: &TetraParams) -> TetMesh {
    let surface =
        crossframe::geometry::surface::clean_surface(builtin_surface(name).expect("built in")).expect("clean");
    tetrahedralize_surface(&surface, tetra).expect("tetrahedralized").mesh.build().expect("mesh").0
}

fn keeps_the_preferred_field(mesh: &TetMesh) {
    let params = SolverParams::default();
    let second = params.second_init_alignment_weight.expect("the default solves from two initializations");
    let (frames, report, _) = solve(mesh, params);
    let single =
        |w: f64| solve(mesh, SolverParams { init_alignment_weight: w, second_init_alignment_weight: None, ..params });
    let (first_frames, first_report, first_graph) = single(params.init_alignment_weight);
    let (second_frames, second_report, second_graph) = single(second);
    assert_eq!(first_report.candidates, 1);
    // The second solve runs only when the first left short pieces touching the boundary.
    let second_runs = first_graph.short_touching_components > 0;
    assert_eq!(report.candidates, if second_runs { 2 } else { 1 });
    let keep_second = second_runs
        && prefer(
            (second_graph.short_touching_components, second_report.energy.total),
            (first_graph.short_touching_components, first_report.energy.total),
        );
    let (kept_frames, kept_report) =
        if keep_second { (&second_frames, &second_report) } else { (&first_frames, &first_report) };
    assert!(frames == *kept_frames, "the kept field is the preferred single solve's, bit for bit");
    assert_eq!(report.energy.total.to_bits(), kept_report.energy.total.to_bits());
    assert_eq!((report.iteration, report.candidate), (kept_report.iteration, if keep_second { 2 } else { 1 }));
    assert!(report.done && report.converged);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn prefer_puts_structure_first_within_five_percent_of_energy() {
    // Fewer short pieces touching the boundary wins while it costs at most 5% of E_f.
    assert!(prefer((0, 104.0), (3, 100.0)));
    assert!(!prefer((0, 106.0), (3, 100.0)));
    assert!(prefer((3, 100.0), (0, 106.0)));
    // Equal structure: the lower energy.
    assert!(prefer((2, 99.0), (2, 100.0)) && !prefer((2, 100.0), (2, 99.0)));
    // Never both ways.
    for a in [(0, 100.0), (1, 103.0), (1, 90.0), (4, 120.0)] {
        for b in [(0, 100.0), (1, 103.0), (1, 90.0), (4, 120.0)] {
            assert!(!(prefer(a, b) && prefer(b, a)), "{a:?} {b:?}");
        }
    }
}

/// A solid torus admits an aligned field whose singular lines are closed loops around the core: the default field
/// has them, and no singular edge reaches the surface.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_default_field_on_the_torus_has_closed_singular_loops_off_the_surface() {
    let surface =
        crossframe::geometry::surface::clean_surface(builtin_surface("torus").expect("built in")).expect("clean");
    let mesh = tetrahedralize_surface(&surface, &TetraParams::default()).expect("tetrahedralized").mesh;
    let (mesh, _) = mesh.build().expect("mesh");
    let (_, report, graph) = solve(&mesh, SolverParams::default());
    assert!(report.converged, "{report:?}");
    assert_eq!((report.candidate, report.candidates), (2, 2), "the second initialization's field");
    assert!(graph.edges > 0 && graph.closed_loops == graph.components, "{graph:?}");
    assert_eq!((graph.touching_edges, graph.boundary_vertices, graph.short_components), (0, 0, 0), "{graph:?}");
}
