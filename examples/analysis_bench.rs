//! Cost of the analysis after a solve (singular edges, their graph, the centre's streamlines; medians of five):
//! `cargo run --release --example analysis_bench -- MESH` (set `RAYON_NUM_THREADS=1` for one core).
mod common;

use crossframe::field::analysis;
use crossframe::field::optimize::{Solver, SolverParams};
use std::time::Instant;

fn median_seconds(mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[2]
}

fn main() {
    let Some((path, mesh)) = common::mesh_from_first_argument("analysis_bench") else {
        return;
    };
    let mut solver = match Solver::new(mesh, SolverParams::default()) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return;
        }
    };
    solver.run_to_completion();
    let (mesh, rotations) = (solver.mesh(), solver.frame_rotations());
    let singular = analysis::find_singular_edges(mesh, &rotations);
    let edges = median_seconds(|| drop(std::hint::black_box(mesh.edges())));
    let search = median_seconds(|| drop(std::hint::black_box(analysis::find_singular_edges(mesh, &rotations))));
    let graph = median_seconds(|| {
        std::hint::black_box(analysis::summarize_singular_graph(mesh, &singular));
    });
    let (lo, hi) = mesh.bounds();
    let lines = median_seconds(|| {
        drop(std::hint::black_box(analysis::trace_streamlines(mesh, &rotations, (lo + hi) * 0.5, &Default::default())));
    });
    println!(
        "{path}: {} singular edges; find_singular_edges {:.1} ms (of which the edge table {:.1} ms), \
         summarize_singular_graph {:.2} ms, streamlines from the centre {:.1} ms",
        singular.len(),
        search * 1e3,
        edges * 1e3,
        graph * 1e3,
        lines * 1e3
    );
}
