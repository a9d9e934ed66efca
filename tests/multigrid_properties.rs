//! Properties of the smoothed-aggregation V-cycle ([`crossframe::linalg::multigrid`]) and of the initialization it
//! preconditions ([`crossframe::field::init`]); of the additive multilevel operator and the L-BFGS preconditioner built on
//! it ([`crossframe::field::preconditioner`]). Run natively and in headless Chromium.
#![allow(clippy::needless_range_loop)]
// Tests may use the platform functions; the library may not (clippy.toml).
#![allow(clippy::disallowed_methods)]

mod common;

use common::Rng;
use crossframe::field::energy::EnergyModel;
use crossframe::field::init::LinearInit;
use crossframe::field::optimize::{BoundaryMode, InitSpace, Solver, SolverParams, PAPER_INIT_ALIGNMENT_WEIGHT};
use crossframe::field::preconditioner::LaplacianPreconditioner;
use crossframe::generate::{ball_mesh, box_mesh};
use crossframe::linalg::multigrid::{AdditiveMultilevel, Multigrid};
use crossframe::linalg::Csr;

use crossframe::field::sh::{self, Sh9};
use glam::DVec3;
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

/// The ball of the optimizer test (6: 2.6k face nodes).
const BALL_N: usize = 6;

/// The face-node stiffness matrix of a ball with a small boundary shift (SPD), as the initialization builds it.
fn ball_matrix(n: usize) -> Csr {
    let (mesh, _) = ball_mesh(n, 1.0).build().expect("ball");
    let model = EnergyModel::new(&mesh, 1e3);
    let mut k = model.stiffness.to_csr();
    for (b, &f) in model.boundary_faces.iter().enumerate() {
        k.add_to_diagonal(f as usize, 1e-3 * model.boundary_areas[b]);
    }
    k
}

/// The ball's face-node stiffness restricted to interior face nodes (boundary nodes held fixed): SPD.
fn dirichlet_ball_matrix(n: usize) -> Csr {
    let (mesh, _) = ball_mesh(n, 1.0).build().expect("ball");
    let model = EnergyModel::new(&mesh, 1e3);
    let k = model.stiffness.to_csr();
    let mut row = vec![0u32; k.rows];
    for &b in &model.boundary_faces {
        row[b as usize] = u32::MAX;
    }
    let mut rows = 0u32;
    for r in row.iter_mut().filter(|r| **r == 0) {
        *r = rows;
        rows += 1;
    }
    let (mut offsets, mut cols, mut vals) = (vec![0u32], Vec::new(), Vec::new());
    for i in (0..k.rows).filter(|&i| row[i] != u32::MAX) {
        for q in k.offsets[i] as usize..k.offsets[i + 1] as usize {
            let c = row[k.cols[q] as usize];
            if c != u32::MAX {
                cols.push(c);
                vals.push(k.vals[q]);
            }
        }
        offsets.push(cols.len() as u32);
    }
    Csr { rows: rows as usize, cols_count: rows as usize, offsets, cols, vals }
}

fn multiply(a: &Csr, x: &[f64]) -> Vec<f64> {
    (0..a.rows).map(|i| a.row(i).map(|(j, v)| v * x[j]).sum()).collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn vcycle(mg: &Multigrid, b: &[f64]) -> Vec<f64> {
    let rhs: Vec<[f64; 1]> = b.iter().map(|&v| [v]).collect();
    let mut x = vec![[0.0]; b.len()];
    mg.apply(&rhs, &mut x);
    x.iter().map(|v| v[0]).collect()
}

fn additive(op: &AdditiveMultilevel, b: &[f64]) -> Vec<f64> {
    let rhs: Vec<[f64; 1]> = b.iter().map(|&v| [v]).collect();
    let mut x = vec![[0.0]; b.len()];
    op.apply(&rhs, &mut x);
    x.iter().map(|v| v[0]).collect()
}

/// Preconditioned CG iterations to a relative residual of 1e−8 (`mg = None`: Jacobi).
fn pcg_iterations(a: &Csr, mg: Option<&Multigrid>, b: &[f64]) -> usize {
    match mg {
        Some(mg) => pcg_iterations_with(a, &|r| vcycle(mg, r), b),
        None => jacobi_iterations(a, b),
    }
}

fn jacobi_iterations(a: &Csr, b: &[f64]) -> usize {
    let diag = a.diagonal();
    pcg_iterations_with(a, &|r| r.iter().zip(&diag).map(|(v, d)| v / d).collect(), b)
}

fn pcg_iterations_with(a: &Csr, precondition: &dyn Fn(&[f64]) -> Vec<f64>, b: &[f64]) -> usize {
    let mut x = vec![0.0; b.len()];
    let mut r = b.to_vec();
    let mut z = precondition(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let b_norm = dot(b, b).sqrt();
    for it in 1..=500 {
        let q = multiply(a, &p);
        let alpha = rz / dot(&p, &q);
        for i in 0..x.len() {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        if dot(&r, &r).sqrt() < 1e-8 * b_norm {
            return it;
        }
        z = precondition(&r);
        let rz_new = dot(&r, &z);
        for i in 0..p.len() {
            p[i] = z[i] + rz_new / rz * p[i];
        }
        rz = rz_new;
    }
    500
}

/// The V-cycle is a symmetric positive definite operator — what CG needs of a preconditioner — on a matrix with
/// positive off-diagonal entries (CR stiffness) and several levels, and it coarsens.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_v_cycle_is_symmetric_and_positive_definite() {
    let a = ball_matrix(6);
    let mg = Multigrid::new(a.clone());
    let sizes = mg.level_sizes();
    assert!(sizes.len() >= 3, "levels {sizes:?}");
    assert!(sizes.windows(2).all(|w| w[1] < w[0]), "levels {sizes:?}");
    assert_symmetric_positive_definite(&|r| vcycle(&mg, r), a.rows, &mut Rng::new(41), 5);
}

/// `u·Bv = v·Bu` and `u·Bu > 0` for `trials` random pairs of `[n]` vectors.
fn assert_symmetric_positive_definite(b: &dyn Fn(&[f64]) -> Vec<f64>, n: usize, rng: &mut Rng, trials: usize) {
    for _ in 0..trials {
        let u: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let v: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let (bu, bv) = (b(&u), b(&v));
        let (uv, vu) = (dot(&u, &bv), dot(&v, &bu));
        assert!((uv - vu).abs() <= 1e-9 * (dot(&u, &bu) * dot(&v, &bv)).sqrt(), "u·Bv = {uv}, v·Bu = {vu}");
        assert!(dot(&u, &bu) > 0.0 && dot(&v, &bv) > 0.0);
    }
}

/// The point of the V-cycle: several times fewer CG iterations than Jacobi preconditioning, on a coarse and an
/// eight times finer mesh; and it treats each component of a block as a scalar right-hand side.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_v_cycle_cuts_cg_iterations_several_fold() {
    let mut rng = Rng::new(5);
    let mut counts = Vec::new();
    for n in [4, 8] {
        let a = ball_matrix(n);
        let mg = Multigrid::new(a.clone());
        let b: Vec<f64> = (0..a.rows).map(|_| rng.normal()).collect();
        counts.push(pcg_iterations(&a, Some(&mg), &b));
        counts.push(pcg_iterations(&a, None, &b));
        // Nine right-hand sides at once give each one's scalar V-cycle.
        let blocks: Vec<Sh9> = b.iter().map(|&v| std::array::from_fn(|m| v * (m as f64 + 1.0))).collect();
        let mut out = vec![[0.0; 9]; a.rows];
        mg.apply(&blocks, &mut out);
        let scalar = vcycle(&mg, &b);
        for (o, s) in out.iter().zip(&scalar) {
            for m in 0..9 {
                assert!((o[m] - s * (m as f64 + 1.0)).abs() <= 1e-12 * (1.0 + s.abs() * 9.0));
            }
        }
    }
    // [V-cycle, Jacobi] on each mesh (measured: 43 vs 201 and 103 vs 479).
    for pair in counts.chunks(2) {
        assert!(3 * pair[0] <= pair[1], "iterations (V-cycle, Jacobi) {counts:?}");
    }
}

/// On an axis-aligned box the initialization's minimizer is the constant reference field ĥ (zero gradient, every
/// face aligned: `a(n)·ĥ = √7`), in both spaces: a wrong stiffness, boundary term or right-hand side moves it.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn both_initializations_recover_the_constant_field_on_a_box() {
    let (mesh, _) = box_mesh([3, 4, 2], DVec3::new(-1.0, 0.0, 0.5), DVec3::new(2.0, 1.5, 1.5)).build().expect("box");
    let model = EnergyModel::new(&mesh, 1e3);
    for vertices in [false, true] {
        let mut init = if vertices {
            LinearInit::new_on_vertices(&model, &mesh, 0.01, 1e-10, 2000)
        } else {
            LinearInit::new(&model, 0.01, 1e-10, 2000)
        };
        while !init.is_done() {
            init.iterate(&model);
        }
        assert!(init.iterations() < 200, "{} CG iterations", init.iterations());
        let x = init.solution();
        assert_eq!(x.len(), mesh.face_count());
        for f in x {
            let d: f64 = (0..9).map(|m| (f[m] - sh::REFERENCE[m]).powi(2)).sum::<f64>().sqrt();
            assert!(d < 1e-6, "vertices = {vertices}: a face-node vector is {d} away from ĥ");
        }
    }
}

/// The additive multilevel operator (the L-BFGS preconditioner's) is symmetric positive definite — what L-BFGS
/// needs of `H₀` — on the interior (Dirichlet) stiffness of a coarse and a finer ball, and it coarsens.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_additive_operator_is_symmetric_positive_definite() {
    let mut rng = Rng::new(17);
    for n in [4, 8] {
        let a = dirichlet_ball_matrix(n);
        let mg = Multigrid::with_smoothed_levels(a.clone(), 0).into_additive();
        let sizes = mg.level_sizes();
        assert!(sizes.len() >= 2 && sizes.windows(2).all(|w| w[1] < w[0]), "levels {sizes:?}");
        assert_symmetric_positive_definite(&|r| additive(&mg, r), a.rows, &mut rng, 3);
    }
}

/// The memory-lean constructions give the same bits: `galerkin_product(R, A, P)` equals `R.multiply(&A.multiply(&P))`
/// for smoothed and unsmoothed prolongations, and `AdditiveMultilevel::new` (level matrices dropped as it goes)
/// applies exactly as `Multigrid::with_smoothed_levels(..).into_additive()`.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn lean_constructions_match_the_plain_ones_bit_for_bit() {
    let mut rng = Rng::new(29);
    let a = dirichlet_ball_matrix(10);
    for smoothed in [0, 1, 3] {
        let plain = Multigrid::with_smoothed_levels(a.clone(), smoothed).into_additive();
        let lean = AdditiveMultilevel::new(a.clone(), smoothed);
        assert_eq!(plain.level_sizes(), lean.level_sizes());
        assert!(plain.level_sizes().len() >= 3, "levels {:?}", plain.level_sizes());
        for _ in 0..3 {
            let b: Vec<f64> = (0..a.rows).map(|_| rng.normal()).collect();
            let (x, y) = (additive(&plain, &b), additive(&lean, &b));
            assert!(x.iter().zip(&y).all(|(u, v)| u.to_bits() == v.to_bits()), "smoothed {smoothed}");
        }
    }
    // A random sparse R, A, P (repeated columns within a row of P's product included).
    let random = |rng: &mut Rng, rows: usize, cols: usize, per_row: usize| {
        let mut offsets = vec![0u32];
        let (mut c, mut v) = (Vec::new(), Vec::new());
        for _ in 0..rows {
            let mut row: Vec<u32> = (0..per_row).map(|_| (rng.uniform() * cols as f64) as u32).collect();
            row.sort_unstable();
            row.dedup();
            for j in row {
                c.push(j);
                v.push(rng.normal());
            }
            offsets.push(c.len() as u32);
        }
        Csr { rows, cols_count: cols, offsets, cols: c, vals: v }
    };
    let (a, p) = (random(&mut rng, 300, 300, 6), random(&mut rng, 300, 40, 3));
    let r = p.transpose();
    let (plain, fused) = (r.multiply(&a.multiply(&p)), crossframe::linalg::csr::galerkin_product(&r, &a, &p));
    assert_eq!((plain.offsets.clone(), plain.cols.clone()), (fused.offsets.clone(), fused.cols.clone()));
    assert!(plain.vals.iter().zip(&fused.vals).all(|(u, v)| u.to_bits() == v.to_bits()));
}

/// What the preconditioner is for: on the paper's problem (penalty boundary, face-node initialization with
/// `w_init = 100`) L-BFGS with `H₀ = γB` reaches the same energy as with `H₀ = γI` (within 0.5%) in far fewer
/// iterations.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_preconditioned_optimizer_reaches_the_same_energy_in_fewer_iterations() {
    let (mesh, _) = ball_mesh(BALL_N, 1.0).build().expect("ball");
    let mut results = Vec::new();
    for precondition in [true, false] {
        let params = SolverParams {
            precondition,
            boundary: BoundaryMode::Penalty,
            init_alignment_weight: PAPER_INIT_ALIGNMENT_WEIGHT,
            init_space: InitSpace::Faces,
            ..SolverParams::default()
        };
        let mut solver = Solver::new(mesh.clone(), params).expect("params");
        let report = solver.run_to_completion();
        results.push((report.iteration, report.energy.total));
    }
    let ((its_b, e_b), (its_i, e_i)) = (results[0], results[1]);
    // Measured: 26 iterations to E_f 947.040 (γB) against 58 to 947.054 (γI).
    assert!(e_b <= 1.005 * e_i, "E_f {e_b} (γB) vs {e_i} (γI)");
    assert!(3 * its_b <= 2 * its_i, "iterations {its_b} (γB) vs {its_i} (γI)");
}

/// The L-BFGS preconditioner holds boundary face nodes fixed in the interior system: the interior output does not
/// depend on boundary inputs, a boundary node's output is its input over `L_bb`, and the operator is symmetric
/// positive definite on `[3 n_f]` vectors.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_lbfgs_preconditioner_decouples_the_boundary() {
    let (mesh, _) = ball_mesh(5, 1.0).build().expect("ball");
    let model = EnergyModel::new(&mesh, 1e3);
    let pc = LaplacianPreconditioner::new(&model.stiffness, &model.boundary_faces);
    let n = 3 * mesh.face_count();
    let apply = |q: &[f64]| {
        let mut out = vec![0.0; n];
        pc.apply(q, &mut out);
        out
    };
    let mut rng = Rng::new(23);
    let q: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let mut q_changed = q.clone();
    for &b in &model.boundary_faces {
        for k in 0..3 {
            q_changed[3 * b as usize + k] += 10.0 * rng.normal();
        }
    }
    let (out, out_changed) = (apply(&q), apply(&q_changed));
    let mut is_boundary = vec![false; mesh.face_count()];
    for &b in &model.boundary_faces {
        is_boundary[b as usize] = true;
    }
    for i in 0..mesh.face_count() {
        for k in 0..3 {
            let (o, c) = (out[3 * i + k], out_changed[3 * i + k]);
            if is_boundary[i] {
                let expected = q_changed[3 * i + k] / model.stiffness.diagonal(i);
                assert!((c - expected).abs() <= 1e-12 * expected.abs().max(1e-300), "boundary {i}: {c} vs {expected}");
            } else {
                assert!((o - c).abs() <= 1e-12 * o.abs().max(1e-12), "interior {i} moved: {o} vs {c}");
            }
        }
    }
    assert_symmetric_positive_definite(&apply, n, &mut rng, 2);
    // The forms L-BFGS uses: in place, and qᵀBq without forming Bq, are the same operator (to round-off).
    let mut in_place = q.clone();
    pc.apply_in_place(&mut in_place);
    let scale = out.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (a, b) in in_place.iter().zip(&out) {
        assert!((a - b).abs() <= 1e-13 * scale, "in place {a} vs {b}");
    }
    let (form, reference) = (pc.quadratic_form(&q), dot(&q, &out));
    assert!(reference > 0.0 && (form - reference).abs() <= 1e-12 * reference, "qᵀBq {form} vs {reference}");
}

/// A matrix whose coarsening stalls — decoupled rows, as the L-BFGS preconditioner of a mesh of separate tets has
/// (every face on the boundary) — is not factorized densely at 20k rows (3.2 GB and hours): the coarsest level is
/// solved by its diagonal, which is exact here.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn a_stalled_coarsening_is_solved_by_the_diagonal() {
    let n = 20_000;
    let diagonal: Vec<f64> = (0..n).map(|i| 1.0 + (i % 7) as f64).collect();
    let a = Csr {
        rows: n,
        cols_count: n,
        offsets: (0..=n as u32).collect(),
        cols: (0..n as u32).collect(),
        vals: diagonal.clone(),
    };
    let mg = Multigrid::new(a);
    assert_eq!(mg.level_sizes(), vec![n]);
    let b: Vec<f64> = (0..n).map(|i| (i % 11) as f64 - 5.0).collect();
    let x = vcycle(&mg, &b);
    for i in 0..n {
        assert!((x[i] - b[i] / diagonal[i]).abs() <= 1e-12 * (1.0 + x[i].abs()), "row {i}");
    }
    let x = additive(&mg.into_additive(), &b);
    for i in 0..n {
        assert!((x[i] - b[i] / diagonal[i]).abs() <= 1e-12 * (1.0 + x[i].abs()), "row {i}");
    }
}
