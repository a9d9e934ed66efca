//! Cost of the L-BFGS preconditioner: `cargo run --release --example pc_bench -- MESH`.
mod common;

use crossframe::field::preconditioner::LaplacianPreconditioner;
use std::time::Instant;
fn main() {
    let Some((_, mesh)) = common::mesh_from_first_argument("pc_bench") else {
        return;
    };
    let model = crossframe::field::energy::EnergyModel::new(&mesh, 1e3);
    let t = Instant::now();
    let pc = LaplacianPreconditioner::new(&model.stiffness, &model.boundary_faces);
    println!("setup {:.1} ms, levels {:?}", t.elapsed().as_secs_f64() * 1e3, pc.level_sizes());
    let n = model.stiffness.rows();
    let q: Vec<f64> = (0..3 * n).map(|i| ((i * 31) % 17) as f64 - 8.0).collect();
    let mut z = vec![0.0; 3 * n];
    let t = Instant::now();
    for _ in 0..100 {
        pc.apply(&q, &mut z);
    }
    println!("apply {:.2} ms", t.elapsed().as_secs_f64() / 100.0 * 1e3);
    let mut f = vec![[0.0; 9]; n];
    let t = Instant::now();
    for _ in 0..20 {
        model.evaluate_with_sh_gradient(&vec![crossframe::field::sh::REFERENCE; n], &mut f);
    }
    println!("SH energy + gradient {:.2} ms", t.elapsed().as_secs_f64() / 20.0 * 1e3);
}
