//! Properties of E_s, E_a, E_f (eq. 10–14), their gradients, and the solver. Run natively and in headless Chromium.
// Tests may use the platform functions; the library may not (clippy.toml).
#![allow(clippy::disallowed_methods)]

mod common;

use common::Rng;
use crossframe::field::analysis::find_singular_edges;
use crossframe::field::energy::{AlignedBoundary, EnergyModel, NodeVariables, Parameterization, Stiffness};
use crossframe::field::frame::{euler_from_rotation, frame_sh_of_rotation};
use crossframe::field::optimize::{BoundaryMode, NoClock, Solver, SolverKind, SolverParams};
use crossframe::field::sh::Sh9;
use crossframe::generate::{ball_mesh, box_mesh};
use crossframe::geometry::mesh::TetMesh;
use glam::{DMat3, DQuat, DVec3};
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

fn ball(n: usize) -> TetMesh {
    ball_mesh(n, 1.0).build().expect("ball mesh").0
}

fn random_frames(rng: &mut Rng, n: usize) -> Vec<DMat3> {
    (0..n).map(|_| rng.rotation()).collect()
}

fn sh_of(frames: &[DMat3]) -> Vec<Sh9> {
    frames.iter().map(frame_sh_of_rotation).collect()
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn stiffness_is_symmetric_with_zero_row_sums() {
    let mesh = ball(3);
    let stiffness = Stiffness::from_mesh(&mesh);
    let l = stiffness.to_csr();
    for i in 0..l.rows {
        let (s, e) = (l.offsets[i] as usize, l.offsets[i + 1] as usize);
        let sum: f64 = l.vals[s..e].iter().sum();
        assert!(sum.abs() < 1e-12 * stiffness.diagonal(i).abs().max(1.0));
        assert!(l.cols[s..e].windows(2).all(|w| w[0] < w[1]), "row {i} not ascending");
        for k in s..e {
            let j = l.cols[k] as usize;
            let (s2, e2) = (l.offsets[j] as usize, l.offsets[j + 1] as usize);
            let back = (s2..e2).find(|&q| l.cols[q] as usize == i).map(|q| l.vals[q]);
            assert_eq!(back, Some(l.vals[k]));
        }
    }
}

/// The per-tet (matrix-free) stiffness against a dense assembly straight from eq. 10–12 (`L_il = Σ_tets 9V ∇λ_a·∇λ_b`,
/// tet by tet in the mesh's own order): the same off-diagonal entries bit for bit, the diagonal and the rows'
/// products `(L f)_i` to round-off, three off-diagonal entries on boundary rows and six inside.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn stiffness_rows_equal_a_dense_assembly() {
    let mesh = ball(3);
    let n = mesh.face_count();
    let mut dense = vec![vec![0.0f64; n]; n];
    // The pattern: faces sharing a tet (some entries are exactly 0, at right angles).
    let mut pattern = vec![std::collections::BTreeSet::new(); n];
    for t in 0..mesh.tets.len() {
        let g = mesh.tet_gradients(t);
        let v = mesh.tet_volumes[t];
        for a in 0..4 {
            for b in 0..4 {
                let (i, l) = (mesh.tet_faces[t][a] as usize, mesh.tet_faces[t][b] as usize);
                dense[i][l] += 9.0 * v * g[a].dot(g[b]);
                pattern[i].insert(l);
            }
        }
    }
    let stiffness = Stiffness::from_mesh(&mesh);
    let csr = stiffness.to_csr();
    let mut rng = Rng::new(5);
    let f: Vec<Sh9> = (0..n).map(|_| std::array::from_fn(|_| rng.normal())).collect();
    let boundary: std::collections::HashSet<u32> = mesh.boundary_faces.iter().copied().collect();
    for i in 0..n {
        let stored: Vec<(usize, f64)> = csr.row(i).collect();
        let expected: Vec<usize> = pattern[i].iter().copied().collect();
        assert_eq!(stored.iter().map(|e| e.0).collect::<Vec<_>>(), expected, "row {i}'s columns");
        assert_eq!(stored.len(), if boundary.contains(&(i as u32)) { 4 } else { 7 }, "row {i}");
        for &(l, value) in &stored {
            if l == i {
                assert!(
                    (value - dense[i][i]).abs() <= 1e-12 * dense[i][i].abs(),
                    "row {i}: {value} vs {}",
                    dense[i][i]
                );
            } else {
                assert_eq!(value.to_bits(), dense[i][l].to_bits(), "entry ({i}, {l})");
            }
        }
        let row = stiffness.apply_row(i, &f);
        let scale: f64 = (0..n).map(|l| dense[i][l].abs()).sum::<f64>() * 10.0;
        for m in 0..9 {
            let reference: f64 = (0..n).map(|l| dense[i][l] * f[l][m]).sum();
            assert!((row[m] - reference).abs() <= 1e-12 * scale, "(L f)_{i}[{m}]: {} vs {reference}", row[m]);
        }
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn smoothness_is_zero_for_a_constant_field_and_positive_otherwise() {
    let mesh = ball(4);
    let model = EnergyModel::new(&mesh, 1e3);
    let mut rng = Rng::new(21);
    let r = rng.rotation();
    let e = model.evaluate(&vec![frame_sh_of_rotation(&r); mesh.face_count()]);
    assert!(e.raw_smooth.abs() < 1e-9, "E_s = {}", e.raw_smooth);
    assert!(e.raw_align > 0.0, "a constant field cannot align with a sphere");
    let e = model.evaluate(&sh_of(&random_frames(&mut rng, mesh.face_count())));
    assert!(e.raw_smooth > 1.0);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn identity_field_on_an_axis_aligned_box_has_zero_energy() {
    let mesh = box_mesh([3, 2, 4], DVec3::new(-1.0, 0.5, 2.0), DVec3::new(2.0, 1.5, 3.0)).build().expect("box").0;
    let model = EnergyModel::new(&mesh, 1e3);
    let e = model.evaluate(&vec![crossframe::field::sh::REFERENCE; mesh.face_count()]);
    assert!(e.total.abs() < 1e-10, "E_f = {}", e.total);
    // A rotated constant field is smooth but not aligned.
    let r = DMat3::from_rotation_z(0.3);
    let e = model.evaluate(&vec![frame_sh_of_rotation(&r); mesh.face_count()]);
    assert!(e.raw_smooth.abs() < 1e-9 && e.align > 1.0);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn gradients_match_central_differences() {
    let mesh = ball(2);
    let model = EnergyModel::new(&mesh, 1e3);
    let mut rng = Rng::new(22);
    let n = mesh.face_count();
    let frames = random_frames(&mut rng, n);
    // With respect to the SH coefficients.
    let f = sh_of(&frames);
    let mut grad = vec![[0.0; 9]; n];
    let e0 = model.evaluate_with_sh_gradient(&f, &mut grad);
    assert!((e0.total - model.evaluate(&f).total).abs() < 1e-9 * e0.total);
    let eps = 1e-6;
    for _ in 0..20 {
        let (i, m) = ((rng.next_u64() as usize) % n, (rng.next_u64() as usize) % 9);
        let (mut p, mut q) = (f.clone(), f.clone());
        p[i][m] += eps;
        q[i][m] -= eps;
        let fd = (model.evaluate(&p).total - model.evaluate(&q).total) / (2.0 * eps);
        assert!((fd - grad[i][m]).abs() < 1e-5 * (1.0 + fd.abs()), "sh grad {fd} vs {}", grad[i][m]);
    }
    // With respect to the Euler angles, for both parameterizations.
    let angles: Vec<f64> = frames.iter().flat_map(euler_from_rotation).collect();
    let offsets: Vec<Sh9> = random_frames(&mut rng, n).iter().map(frame_sh_of_rotation).collect();
    let aligned = AlignedBoundary::new(&mesh);
    let base_angles: Vec<f64> = (0..mesh.boundary_faces.len()).map(|_| rng.range(-3.0, 3.0)).collect();
    let zeros = vec![0.0; 3 * n];
    let quats: Vec<DQuat> = frames.iter().map(DQuat::from_mat3).collect();
    let about = NodeVariables::EulerAbout { offsets: &offsets };
    let increments = |boundary_angles| NodeVariables::Increments { bases: &quats, boundary_angles };
    // (parameterization, the point at which to differentiate). Rotation increments are differentiated at 0, where
    // the left-trivialized gradient is the plain one.
    let cases = [
        (Parameterization::default(), &angles),
        (Parameterization { variables: about, aligned: None }, &angles),
        (Parameterization { variables: about, aligned: Some(&aligned) }, &angles),
        (Parameterization { variables: NodeVariables::Euler, aligned: Some(&aligned) }, &angles),
        (Parameterization { variables: increments(&[]), aligned: None }, &zeros),
        (Parameterization { variables: increments(&base_angles), aligned: Some(&aligned) }, &zeros),
    ];
    for (param, at) in &cases {
        let mut scratch = vec![[0.0; 9]; n];
        let mut g = vec![0.0; 3 * n];
        let e = model.evaluate_angles(at, param, &mut scratch, &mut g);
        if param.aligned.is_some() {
            assert!(e.raw_align.abs() < 1e-20, "aligned boundary has E_a = {}", e.raw_align);
        }
        let mut g_dummy = vec![0.0; 3 * n];
        for _ in 0..20 {
            let k = (rng.next_u64() as usize) % (3 * n);
            let (mut p, mut q) = ((*at).clone(), (*at).clone());
            p[k] += eps;
            q[k] -= eps;
            let ep = model.evaluate_angles(&p, param, &mut scratch, &mut g_dummy).total;
            let eq = model.evaluate_angles(&q, param, &mut scratch, &mut g_dummy).total;
            let fd = (ep - eq) / (2.0 * eps);
            assert!((fd - g[k]).abs() < 1e-5 * (1.0 + fd.abs()), "gradient {fd} vs {} ({param:?})", g[k]);
        }
    }
}

/// Rotation increments away from 0: the directional derivative `g(α d)·d` equals the derivative of `E(α d)` in α
/// (the path `exp(α d_i) R_i` is a one-parameter subgroup, so the left-trivialized gradient is exact along it), for
/// small and large steps (both branches of the exponential map), and `evaluate_increments` reports the frames.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn rotation_increments_are_differentiated_exactly_along_the_search_path() {
    let mesh = ball(2);
    let model = EnergyModel::new(&mesh, 1e3);
    let mut rng = Rng::new(31);
    let n = mesh.face_count();
    let quats: Vec<DQuat> = random_frames(&mut rng, n).iter().map(DQuat::from_mat3).collect();
    let aligned = AlignedBoundary::new(&mesh);
    let base_angles: Vec<f64> = (0..mesh.boundary_faces.len()).map(|_| rng.range(-3.0, 3.0)).collect();
    let d: Vec<f64> = (0..3 * n).map(|_| rng.range(-1.0, 1.0)).collect();
    let param = Parameterization {
        variables: NodeVariables::Increments { bases: &quats, boundary_angles: &base_angles },
        aligned: Some(&aligned),
    };
    let mut sh = vec![[0.0; 9]; n];
    let mut rotations = quats.clone();
    let mut g = vec![0.0; 3 * n];
    let at = |alpha: f64| d.iter().map(|v| alpha * v).collect::<Vec<f64>>();
    // α·|d_i| up to ~0.17 rad (series branch) and ~1.7 rad (libm branch).
    for alpha in [0.1, 1.0] {
        let e = model.evaluate_increments(&at(alpha), &param, &mut sh, &mut rotations, &mut g);
        let slope: f64 = g.iter().zip(&d).map(|(a, b)| a * b).sum();
        let h = 1e-6;
        let mut scratch = vec![[0.0; 9]; n];
        let mut dummy = vec![0.0; 3 * n];
        let ep = model.evaluate_angles(&at(alpha + h), &param, &mut scratch, &mut dummy).total;
        let em = model.evaluate_angles(&at(alpha - h), &param, &mut scratch, &mut dummy).total;
        let fd = (ep - em) / (2.0 * h);
        assert!((fd - slope).abs() < 1e-5 * (1.0 + fd.abs()), "α = {alpha}: slope {slope} vs {fd}");
        assert!((e.total - model.evaluate(&sh).total).abs() < 1e-9 * e.total);
        for i in 0..n {
            if model.boundary_slot[i] == u32::MAX {
                let expected = frame_sh_of_rotation(&DMat3::from_quat(rotations[i]));
                assert!((0..9).all(|m| (expected[m] - sh[i][m]).abs() < 1e-12), "node {i}: rotation and SH disagree");
                assert!((rotations[i].length() - 1.0).abs() < 1e-14);
            }
        }
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn energy_is_invariant_under_rigid_motion_and_scaling() {
    let raw = ball_mesh(3, 1.0);
    let (mesh, _) = raw.clone().build().expect("ball");
    let mut rng = Rng::new(23);
    let frames = random_frames(&mut rng, mesh.face_count());
    let e0 = EnergyModel::new(&mesh, 1e3).evaluate(&sh_of(&frames)).total;
    let q = rng.rotation();
    let t = DVec3::new(3.0, -2.0, 7.0);
    for scale in [1.0, 1e-6, 1e6] {
        let mut moved = raw.clone();
        for v in &mut moved.vertices {
            *v = scale * (q * *v) + t * scale;
        }
        let (m2, _) = moved.build().expect("moved ball");
        assert_eq!(m2.faces.len(), mesh.faces.len());
        // Match faces by their vertex triples (the face order follows positions); rotate the field with the mesh.
        let key = |f: &[u32; 3]| {
            let mut k = *f;
            k.sort_unstable();
            k
        };
        let mut index: Vec<([u32; 3], usize)> = mesh.faces.iter().enumerate().map(|(i, f)| (key(f), i)).collect();
        index.sort_unstable();
        let rotated: Vec<DMat3> = m2
            .faces
            .iter()
            .map(|f| {
                let pos = index.binary_search_by_key(&key(f), |e| e.0).expect("same faces");
                q * frames[index[pos].1]
            })
            .collect();
        let e = EnergyModel::new(&m2, 1e3).evaluate(&sh_of(&rotated)).total;
        assert!((e - e0).abs() <= 1e-9 * e0, "scale {scale}: {e} vs {e0}");
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn solver_from_random_frames_on_a_box_reaches_zero_energy_without_singularities() {
    let (mesh, _) = box_mesh([2, 2, 2], DVec3::ZERO, DVec3::ONE).build().expect("box");
    let mut rng = Rng::new(24);
    // Uniformly random frames at every face node.
    let frames: Vec<DMat3> = (0..mesh.face_count()).map(|_| rng.rotation()).collect();
    for (kind, boundary) in [
        (SolverKind::Paper, BoundaryMode::Penalty),
        (SolverKind::Offset, BoundaryMode::Penalty),
        (SolverKind::Offset, BoundaryMode::Aligned),
        (SolverKind::Rotation, BoundaryMode::Penalty),
        (SolverKind::Rotation, BoundaryMode::Aligned),
    ] {
        let params = SolverParams { kind, boundary, tolerance: 1e-12, ..SolverParams::default() };
        let mut solver = Solver::with_initial_frames(mesh.clone(), params, &frames).expect("solver");
        solver.set_clock(Box::new(NoClock));
        let start = solver.energy().total;
        let report = solver.run_to_completion();
        assert!(start > 1.0);
        assert!(report.energy.total < 1e-6, "{kind:?}: E_f = {}", report.energy.total);
        assert!(find_singular_edges(solver.mesh(), &solver.frame_rotations()).is_empty());
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn energy_never_increases_across_steps() {
    let mesh = ball(4);
    for (kind, boundary) in [
        (SolverKind::Paper, BoundaryMode::Penalty),
        (SolverKind::Offset, BoundaryMode::Aligned),
        (SolverKind::Rotation, BoundaryMode::Aligned),
    ] {
        let params = SolverParams { kind, boundary, max_iterations: 60, ..SolverParams::default() };
        let mut solver = Solver::new(mesh.clone(), params).expect("solver");
        solver.set_clock(Box::new(NoClock));
        let mut last = f64::INFINITY;
        let mut iterations = 0;
        while !solver.is_done() {
            let r = solver.step(0.0);
            if r.iteration > iterations {
                assert!(r.energy.total <= last * (1.0 + 1e-12), "{kind:?}: {} after {last}", r.energy.total);
                last = r.energy.total;
                iterations = r.iteration;
            }
        }
        assert!(iterations > 5);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn aligned_boundary_frames_stay_exactly_aligned() {
    let mesh = ball(4);
    for init_constrained in [false, true] {
        let params = SolverParams { max_iterations: 30, init_constrained, ..SolverParams::default() };
        let mut solver = Solver::new(mesh.clone(), params).expect("solver");
        solver.set_clock(Box::new(NoClock));
        let r = solver.run_to_completion();
        assert!(r.energy.raw_align.abs() < 1e-20);
        assert!(r.iteration > 0 && r.energy.total > 0.0);
        let angles = crossframe::field::analysis::boundary_alignment_angles(solver.mesh(), &solver.frame_rotations());
        let worst = angles.iter().fold(0.0f64, |m, a| m.max(*a));
        assert!(worst < 1e-6, "max misalignment {worst} (init_constrained {init_constrained})");
    }
    let solver = Solver::new(mesh, SolverParams::default()).expect("solver");
    // The nearest aligned angle recovers an aligned frame's rotation about the normal.
    let aligned = AlignedBoundary::new(solver.mesh());
    for b in 0..aligned.bases.len().min(50) {
        let theta = 0.3 + 0.01 * b as f64;
        let f = aligned.sh(b, theta);
        let back = aligned.nearest_angle(b, &f);
        let d = (4.0 * (back - theta)).rem_euclid(2.0 * std::f64::consts::PI);
        assert!(d < 1e-9 || (2.0 * std::f64::consts::PI - d) < 1e-9);
        let r = aligned.rotation(b, theta);
        assert!(crossframe::field::sh::dot(&crossframe::field::frame::frame_sh_of_rotation(&r), &f) > 12.0 - 1e-9);
    }
}

/// The batched rotation update (`increment_rotation_lanes`, the solver's hot loop) has exactly the bits of
/// `increment_rotation` on every lane it marks small, marks small every step up to |x| = 0.01, and leaves larger
/// ones to the one-at-a-time function.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn batched_rotation_increments_have_the_bits_of_the_single_ones() {
    use crossframe::field::energy::{increment_rotation, increment_rotation_lanes};
    use crossframe::field::sh::LANES;
    let mut rng = Rng::new(33);
    for round in 0..60 {
        let (mut x, mut base) = ([[0.0; LANES]; 3], [[0.0; LANES]; 4]);
        let mut steps = Vec::new();
        for l in 0..LANES {
            // Magnitudes from 1e−6 to ~0.05 rad, straddling the four-term series' bound.
            let size = 10f64.powf(rng.range(-6.0, -1.3));
            let v = DVec3::new(rng.normal(), rng.normal(), rng.normal()).normalize() * size;
            let r = DQuat::from_mat3(&rng.rotation()).normalize();
            (x[0][l], x[1][l], x[2][l]) = (v.x, v.y, v.z);
            (base[0][l], base[1][l], base[2][l], base[3][l]) = (r.x, r.y, r.z, r.w);
            steps.push((v, r));
        }
        let (q, small) = increment_rotation_lanes(&x, &base);
        for (l, (v, r)) in steps.iter().enumerate() {
            let norm = v.length();
            assert!(small[l] || norm > 0.0099, "round {round}, lane {l}: |x| = {norm} not marked small");
            assert!(!small[l] || norm < 0.0101, "round {round}, lane {l}: |x| = {norm} marked small");
            if small[l] {
                let single = increment_rotation(&v.to_array(), *r);
                let batch = [q[0][l], q[1][l], q[2][l], q[3][l]];
                assert_eq!(batch.map(f64::to_bits), single.to_array().map(f64::to_bits), "round {round}, lane {l}");
            }
        }
    }
}
