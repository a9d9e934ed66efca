//! Properties of the smoothed-aggregation V-cycle ([`crossframe::multigrid`]) and of the initialization it
//! preconditions ([`crossframe::init`]). Run natively and in headless Chromium.
#![allow(clippy::needless_range_loop)]

mod common;

use common::Rng;
use crossframe::energy::EnergyModel;
use crossframe::generate::{ball_mesh, box_mesh};
use crossframe::init::LinearInit;
use crossframe::multigrid::{Csr, Multigrid};
use crossframe::sh::{self, Sh9};
use glam::DVec3;
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

/// The face-node stiffness matrix of a ball with a small boundary shift (SPD), as the initialization builds it.
fn ball_matrix(n: usize) -> Csr {
    let (mesh, _) = ball_mesh(n, 1.0).build().expect("ball");
    let model = EnergyModel::new(&mesh, 1e3);
    let k = &model.stiffness;
    let mut vals = k.vals.clone();
    for (b, &f) in model.boundary_faces.iter().enumerate() {
        let f = f as usize;
        for q in k.row_offsets[f] as usize..k.row_offsets[f + 1] as usize {
            if k.cols[q] as usize == f {
                vals[q] += 1e-3 * model.boundary_areas[b];
            }
        }
    }
    Csr { rows: k.rows(), cols_count: k.rows(), offsets: k.row_offsets.clone(), cols: k.cols.clone(), vals }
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

/// Preconditioned CG iterations to a relative residual of 1e−8 (`mg = None`: Jacobi).
fn pcg_iterations(a: &Csr, mg: Option<&Multigrid>, b: &[f64]) -> usize {
    let diag = a.diagonal();
    let precondition = |r: &[f64]| match mg {
        Some(mg) => vcycle(mg, r),
        None => r.iter().zip(&diag).map(|(v, d)| v / d).collect(),
    };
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
    let mut rng = Rng::new(41);
    for _ in 0..5 {
        let u: Vec<f64> = (0..a.rows).map(|_| rng.normal()).collect();
        let v: Vec<f64> = (0..a.rows).map(|_| rng.normal()).collect();
        let (mu, mv) = (vcycle(&mg, &u), vcycle(&mg, &v));
        let (uv, vu) = (dot(&u, &mv), dot(&v, &mu));
        assert!((uv - vu).abs() <= 1e-9 * (dot(&u, &mu) * dot(&v, &mv)).sqrt(), "u·Mv = {uv}, v·Mu = {vu}");
        assert!(dot(&u, &mu) > 0.0);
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
