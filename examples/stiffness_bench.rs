//! The per-tet stiffness against its CSR form: `cargo run --release --example stiffness_bench -- MESH`. Times one
//! pass of `(L f)_i` and `f_i·(L f)_i` over every row (what each energy evaluation does), one thread, best of 400,
//! for the matrix-free rows and for the same difference form over `Stiffness::to_csr`, and checks the two agree bit
//! for bit.
mod common;

use crossframe::field::energy::Stiffness;
use crossframe::field::sh::Sh9;
use crossframe::linalg::Csr;
use std::time::Instant;

/// `(L f)_i` in the difference form over a CSR row (the diagonal term adds `w·0`).
fn csr_row(l: &Csr, i: usize, f: &[Sh9]) -> Sh9 {
    let mut out = [0.0; 9];
    for (j, w) in l.row(i) {
        for m in 0..9 {
            out[m] += w * (f[j][m] - f[i][m]);
        }
    }
    out
}

fn best_of(runs: usize, mut pass: impl FnMut() -> f64) -> (f64, f64) {
    let (mut best, mut check) = (f64::MAX, 0.0);
    for _ in 0..runs {
        let t = Instant::now();
        check = pass();
        best = best.min(t.elapsed().as_secs_f64());
    }
    (best, check)
}

fn main() {
    let Some((_, mesh)) = common::mesh_from_first_argument("stiffness_bench") else {
        return;
    };
    let stiffness = Stiffness::from_mesh(&mesh);
    let csr = stiffness.to_csr();
    let n = stiffness.rows();
    let f: Vec<Sh9> = (0..n).map(|i| std::array::from_fn(|m| ((i * 7 + m * 13) % 29) as f64 * 0.1)).collect();
    let energy = |row: &dyn Fn(usize) -> Sh9| (0..n).map(|i| crossframe::field::sh::dot(&f[i], &row(i))).sum::<f64>();
    let (per_tet, e1) = best_of(400, || energy(&|i| stiffness.apply_row(i, &f)));
    let (per_row, e2) = best_of(400, || energy(&|i| csr_row(&csr, i, &f)));
    println!(
        "{n} rows: per-tet {:.2} ms, CSR {:.2} ms ({:+.0}%); storage {:.1} vs {:.1} MB; same bits: {}",
        per_tet * 1e3,
        per_row * 1e3,
        (per_tet / per_row - 1.0) * 100.0,
        (64 * mesh.tets.len() + 10 * n) as f64 / 1e6,
        (12 * csr.vals.len() + 4 * (n + 1)) as f64 / 1e6,
        e1.to_bits() == e2.to_bits()
    );
}
