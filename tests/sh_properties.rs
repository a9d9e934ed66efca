//! Properties of the band-4 SH representation (paper §2.2–2.4). One source, run natively (`cargo test`) and in
//! headless Chromium (`wasm-bindgen-test`).

mod common;

use common::{max_abs_diff, sphere_quadrature, Rng};
use crossframe::field::frame::{cube_group, euler_from_rotation, frame_sh_of_rotation, rotation_from_euler};
use crossframe::field::sh::{self, Sh9};
use glam::{DMat3, DVec3};
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

/// `(R̂ g)(s) = g(Rᵀ s)` projected on the basis by exact quadrature: `M[a][b] = ∫ Y_a(s) Y_b(Rᵀ s) ds`.
fn projected_rotation(r: &DMat3) -> sh::Mat9 {
    let mut m = [[0.0; 9]; 9];
    for (s, w) in sphere_quadrature(12, 24) {
        let ya = sh::basis(s);
        let rs = r.transpose() * DVec3::from_array(s);
        let yb = sh::basis(rs.to_array());
        for a in 0..9 {
            for b in 0..9 {
                m[a][b] += w * ya[a] * yb[b];
            }
        }
    }
    m
}

fn flat(m: &sh::Mat9) -> Vec<f64> {
    m.iter().flatten().copied().collect()
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn basis_is_orthonormal_under_exact_quadrature() {
    let mut gram = [[0.0; 9]; 9];
    for (s, w) in sphere_quadrature(12, 24) {
        let y = sh::basis(s);
        for a in 0..9 {
            for b in 0..9 {
                gram[a][b] += w * y[a] * y[b];
            }
        }
    }
    let identity: Vec<f64> = (0..81).map(|k| if k % 10 == 0 { 1.0 } else { 0.0 }).collect();
    assert!(max_abs_diff(&flat(&gram), &identity) < 1e-12);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn x_rotation_matches_numerical_projection() {
    let numeric = projected_rotation(&DMat3::from_rotation_x(std::f64::consts::FRAC_PI_2));
    assert!(max_abs_diff(&flat(&numeric), &flat(&sh::X_POS)) < 1e-12);
    let numeric_neg = projected_rotation(&DMat3::from_rotation_x(-std::f64::consts::FRAC_PI_2));
    assert!(max_abs_diff(&flat(&numeric_neg), &flat(&sh::transpose(&sh::X_POS))) < 1e-12);
    // The sparse kernels agree with the matrix.
    let mut rng = Rng::new(1);
    let v: Sh9 = std::array::from_fn(|_| rng.normal());
    let (p, n) = (sh::rotate_x_pos(&v), sh::rotate_x_neg(&v));
    assert!(max_abs_diff(&p, &sh::mat_vec(&sh::X_POS, &v)) < 1e-14);
    assert!(max_abs_diff(&n, &sh::mat_vec(&sh::transpose(&sh::X_POS), &v)) < 1e-14);
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn z_rotation_and_euler_matrix_match_numerical_projection() {
    let mut rng = Rng::new(2);
    for _ in 0..5 {
        let theta = rng.range(-4.0, 4.0);
        let numeric = projected_rotation(&DMat3::from_rotation_z(theta));
        let mut closed = [[0.0; 9]; 9];
        for j in 0..9 {
            let mut e = [0.0; 9];
            e[j] = 1.0;
            let c = sh::rotate_z(theta, &e);
            for i in 0..9 {
                closed[i][j] = c[i];
            }
        }
        assert!(max_abs_diff(&flat(&numeric), &flat(&closed)) < 1e-12);
        let angles = [rng.range(-3.0, 3.0), rng.range(0.0, 3.1), rng.range(-3.0, 3.0)];
        let numeric = projected_rotation(&rotation_from_euler(angles));
        assert!(max_abs_diff(&flat(&numeric), &flat(&sh::rotation_matrix_euler(angles))) < 1e-12);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn frame_sh_is_invariant_under_the_24_cube_rotations() {
    let mut rng = Rng::new(3);
    for _ in 0..50 {
        let r = rng.rotation();
        let f = frame_sh_of_rotation(&r);
        for m in cube_group() {
            let g = frame_sh_of_rotation(&(r * *m));
            assert!(max_abs_diff(&f, &g) < 1e-12, "{f:?} vs {g:?}");
        }
        // …and not under a generic rotation.
        let other = frame_sh_of_rotation(&(r * DMat3::from_rotation_x(0.3)));
        assert!(max_abs_diff(&f, &other) > 1e-2);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn sh_rotation_is_orthogonal_and_a_homomorphism() {
    let mut rng = Rng::new(4);
    for _ in 0..30 {
        let (a, b) = (rng.rotation(), rng.rotation());
        let ra = sh::rotation_matrix_euler(euler_from_rotation(&a));
        let rb = sh::rotation_matrix_euler(euler_from_rotation(&b));
        let rab = sh::rotation_matrix_euler(euler_from_rotation(&(a * b)));
        let identity: Vec<f64> = (0..81).map(|k| if k % 10 == 0 { 1.0 } else { 0.0 }).collect();
        assert!(max_abs_diff(&flat(&sh::mat_mul(&sh::transpose(&ra), &ra)), &identity) < 1e-12);
        assert!(max_abs_diff(&flat(&rab), &flat(&sh::mat_mul(&ra, &rb))) < 1e-12);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn frame_sh_has_norm_sqrt_12_and_reconstructs_the_descriptor() {
    let mut rng = Rng::new(5);
    let h = |t: DVec3| t.x * t.x * t.y * t.y + t.y * t.y * t.z * t.z + t.z * t.z * t.x * t.x;
    let c = sh::descriptor_scale();
    for _ in 0..50 {
        let r = rng.rotation();
        let f = frame_sh_of_rotation(&r);
        assert!((sh::norm(&f) - 12f64.sqrt()).abs() < 1e-12);
        for _ in 0..10 {
            let s = rng.unit_vector();
            let lhs = sh::evaluate(&f, s.to_array());
            let rhs = c * (h(r.transpose() * s) - 0.2);
            assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
        }
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn lemma_f4_is_sqrt7_iff_an_axis_is_along_z() {
    let mut rng = Rng::new(6);
    let s7 = 7f64.sqrt();
    for _ in 0..50 {
        // An axis along z: R = R_Z(θ) M for any cube rotation M.
        let m = cube_group()[(rng.next_u64() % 24) as usize];
        let r = DMat3::from_rotation_z(rng.range(-3.2, 3.2)) * m;
        assert!((frame_sh_of_rotation(&r)[4] - s7).abs() < 1e-12);
        // A random rotation: f̂(4) < √7, by an amount that grows with the misalignment.
        let r = rng.rotation();
        let best = [r.x_axis, r.y_axis, r.z_axis].iter().map(|a| a.z.abs()).fold(0.0, f64::max);
        let f4 = frame_sh_of_rotation(&r)[4];
        if best < 0.999 {
            assert!(f4 < s7 - 1e-4, "f4 = {f4} with best axis·z = {best}");
        }
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn alignment_is_sqrt7_iff_an_axis_is_parallel_to_n_and_both_forms_agree() {
    let mut rng = Rng::new(7);
    let s7 = 7f64.sqrt();
    for _ in 0..50 {
        let r = rng.rotation();
        let f = frame_sh_of_rotation(&r);
        for axis in [r.x_axis, r.y_axis, r.z_axis, -r.x_axis] {
            let a = sh::dot(&sh::alignment_row(axis.to_array()), &f);
            assert!((a - s7).abs() < 1e-12);
            assert!((sh::alignment_coefficient_euler(axis.to_array(), &f) - s7).abs() < 1e-12);
        }
        let n = rng.unit_vector();
        let best = [r.x_axis, r.y_axis, r.z_axis].iter().map(|a| a.dot(n).abs()).fold(0.0, f64::max);
        let a = sh::dot(&sh::alignment_row(n.to_array()), &f);
        if best < 0.999 {
            assert!(a < s7 - 1e-4);
        }
        // The addition-theorem row and eq. 8–9 agree on any nine-vector.
        let v: Sh9 = std::array::from_fn(|_| rng.normal());
        let via_row = sh::dot(&sh::alignment_row(n.to_array()), &v);
        let via_euler = sh::alignment_coefficient_euler(n.to_array(), &v);
        assert!((via_row - via_euler).abs() < 1e-12, "{via_row} vs {via_euler}");
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn euler_derivatives_match_central_differences() {
    let mut rng = Rng::new(8);
    let eps = 1e-6;
    for _ in 0..30 {
        let angles = [rng.range(-3.0, 3.0), rng.range(0.1, 3.0), rng.range(-3.0, 3.0)];
        let h0: Sh9 = std::array::from_fn(|_| rng.normal());
        let (f, d) = sh::frame_sh_with_derivatives(angles);
        let (g, dg) = sh::rotate_euler_with_derivatives(angles, &h0);
        assert!(max_abs_diff(&f, &sh::frame_sh(angles)) < 1e-14);
        assert!(max_abs_diff(&f, &sh::rotate_euler(angles, &sh::REFERENCE)) < 1e-13);
        assert!(max_abs_diff(&g, &sh::rotate_euler(angles, &h0)) < 1e-14);
        for k in 0..3 {
            let (mut p, mut m) = (angles, angles);
            p[k] += eps;
            m[k] -= eps;
            let fd: Vec<f64> = (0..9).map(|i| (sh::frame_sh(p)[i] - sh::frame_sh(m)[i]) / (2.0 * eps)).collect();
            assert!(max_abs_diff(&fd, &d[k]) < 1e-7);
            let fd: Vec<f64> =
                (0..9).map(|i| (sh::rotate_euler(p, &h0)[i] - sh::rotate_euler(m, &h0)[i]) / (2.0 * eps)).collect();
            assert!(max_abs_diff(&fd, &dg[k]) < 1e-7);
        }
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn generators_are_the_derivatives_of_axis_rotations() {
    let g = sh::generators();
    let eps = 1e-6;
    for (k, axis) in [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate() {
        let p = sh::rotation_matrix_euler(euler_from_rotation(&DMat3::from_axis_angle(axis, eps)));
        let m = sh::rotation_matrix_euler(euler_from_rotation(&DMat3::from_axis_angle(axis, -eps)));
        let fd: Vec<f64> = flat(&p).iter().zip(flat(&m)).map(|(a, b)| (a - b) / (2.0 * eps)).collect();
        assert!(max_abs_diff(&fd, &flat(&g[k])) < 1e-7, "axis {k}");
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn frame_sh_from_the_axes_equals_the_euler_form() {
    let mut rng = Rng::new(9);
    for _ in 0..100 {
        let r = rng.rotation();
        let axes = [r.x_axis.to_array(), r.y_axis.to_array(), r.z_axis.to_array()];
        assert!(max_abs_diff(&sh::frame_sh_from_axes(axes), &sh::frame_sh(euler_from_rotation(&r))) < 1e-12);
        let v: Sh9 = std::array::from_fn(|_| rng.normal());
        // The sparse products (entries below 1e−14 dropped) equal the dense ones, and so does the torque form.
        let g = sh::generator_products(&v);
        let w: Sh9 = std::array::from_fn(|_| rng.normal());
        let torque = sh::sparse_generators().torque(&w, &v);
        for (k, (gk, generator)) in g.iter().zip(sh::generators()).enumerate() {
            let dense = sh::mat_vec(generator, &v);
            assert!(max_abs_diff(gk, &dense) < 1e-13);
            assert!((torque[k] - sh::dot(&w, &dense)).abs() < 1e-12);
        }
    }
}

/// The batched SH of quaternions (`sh::frame_sh_from_quaternion_lanes`, the solver's hot loop) has exactly the bits
/// of the one-at-a-time `sh::frame_sh_from_quaternion`, lane by lane, whatever the other lanes hold (here random
/// unit quaternions, including a lane left at zero as the solver leaves boundary lanes).
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn batched_frame_sh_has_the_bits_of_the_single_one() {
    let mut rng = Rng::new(21);
    for _ in 0..50 {
        let quats: Vec<glam::DQuat> =
            (0..sh::LANES).map(|_| glam::DQuat::from_mat3(&rng.rotation()).normalize()).collect();
        let mut q = [[0.0; sh::LANES]; 4];
        for (l, r) in quats.iter().enumerate().skip(1) {
            (q[0][l], q[1][l], q[2][l], q[3][l]) = (r.x, r.y, r.z, r.w);
        }
        let batch = sh::frame_sh_from_quaternion_lanes(&q);
        for (l, r) in quats.iter().enumerate().skip(1) {
            let single = sh::frame_sh_from_quaternion(*r);
            for m in 0..9 {
                assert_eq!(batch[m][l].to_bits(), single[m].to_bits(), "lane {l}, coefficient {m}");
            }
        }
        assert!(batch.iter().all(|c| c[0].is_finite()));
    }
}
