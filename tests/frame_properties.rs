//! Rotations, the cube group, matching and projection (Algorithm 1). Run natively and in headless Chromium.
// Tests and tools may use the platform functions; the library may not (clippy.toml).
#![allow(clippy::disallowed_methods)]

mod common;

use common::{max_abs_diff, Rng};
use crossframe::field::frame::{
    best_matching_rotation, cross_frame_distance, cube_group, euler_from_rotation, frame_sh_of_rotation,
    nearest_cube_rotation, project_to_cross_frame, project_to_cross_frame_near, rotation_angle, rotation_from_euler,
};
use crossframe::field::sh::Sh9;
use glam::DMat3;
use wasm_bindgen_test::wasm_bindgen_test;

#[cfg(target_arch = "wasm32")]
wasm_bindgen_test::wasm_bindgen_test_configure!(run_in_browser);

fn close(a: &DMat3, b: &DMat3, tol: f64) -> bool {
    max_abs_diff(&a.to_cols_array(), &b.to_cols_array()) < tol
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn euler_angles_round_trip_including_gimbal_lock() {
    let mut rng = Rng::new(11);
    for _ in 0..200 {
        let r = rng.rotation();
        let a = euler_from_rotation(&r);
        assert!(a[1] >= 0.0 && a[1] <= std::f64::consts::PI);
        assert!(close(&rotation_from_euler(a), &r, 1e-12));
    }
    for r in [DMat3::from_rotation_z(0.7), DMat3::from_rotation_y(std::f64::consts::PI) * DMat3::from_rotation_z(0.3)] {
        assert!(close(&rotation_from_euler(euler_from_rotation(&r)), &r, 1e-12));
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn cube_group_is_a_group_of_24_rotations() {
    let g = cube_group();
    assert!(close(&g[0], &DMat3::IDENTITY, 1e-15));
    for (i, a) in g.iter().enumerate() {
        assert!((a.determinant() - 1.0).abs() < 1e-15);
        assert!(close(&(a.transpose() * *a), &DMat3::IDENTITY, 1e-15));
        for b in &g[i + 1..] {
            assert!(!close(a, b, 1e-9));
        }
        for b in g {
            assert!(g.iter().any(|c| close(c, &(*a * *b), 1e-12)));
        }
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn best_matching_rotation_finds_the_transition() {
    let mut rng = Rng::new(12);
    for _ in 0..100 {
        let a = rng.rotation();
        let k = (rng.next_u64() % 24) as usize;
        let small = DMat3::from_axis_angle(rng.unit_vector(), rng.range(0.0, 0.3));
        // b = a·Mₖᵀ·small-ish: then b·Mₖ ≈ a.
        let b = small * a * cube_group()[k].transpose();
        assert_eq!(best_matching_rotation(&a, &b), k);
        assert!(cross_frame_distance(&a, &b) < 0.3 + 1e-9);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn projection_recovers_rotations_exactly_from_their_sh() {
    let mut rng = Rng::new(13);
    for _ in 0..300 {
        let r = rng.rotation();
        let p = project_to_cross_frame(&frame_sh_of_rotation(&r));
        assert!(cross_frame_distance(&p.rotation, &r) < 1e-6, "angle {}", cross_frame_distance(&p.rotation, &r));
        assert!(p.residual < 1e-5);
        // Scale does not matter.
        let scaled: Sh9 = frame_sh_of_rotation(&r).map(|v| 0.01 * v);
        assert!(cross_frame_distance(&project_to_cross_frame(&scaled).rotation, &r) < 1e-6);
    }
}

#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn projection_is_close_for_noisy_sh_and_never_worse_than_the_truth() {
    let mut rng = Rng::new(14);
    for _ in 0..300 {
        let r = rng.rotation();
        let f = frame_sh_of_rotation(&r);
        let noisy: Sh9 = std::array::from_fn(|i| f[i] + 0.1 * rng.normal());
        let p = project_to_cross_frame(&noisy);
        assert!(cross_frame_distance(&p.rotation, &r) < 0.15, "{}", cross_frame_distance(&p.rotation, &r));
        // A global maximizer of f̂₀·R̂ĥ scores at least as well as the rotation the noise was added to.
        let dot = |a: &Sh9, b: &Sh9| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        assert!(dot(&noisy, &p.sh) >= dot(&noisy, &f) - 1e-9);
        assert!(rotation_angle(&(p.rotation.transpose() * p.rotation)) < 1e-6);
    }
}

/// The closed-form nearest cube rotation of a quaternion is the cube-group element the matrix scan picks, for random
/// rotations and for ones near each of the 24 elements (either sign of the quaternion).
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn nearest_cube_rotation_matches_the_matrix_scan() {
    let mut rng = Rng::new(16);
    let group = cube_group();
    let mut rotations: Vec<DMat3> = (0..300).map(|_| rng.rotation()).collect();
    for g in group {
        let axis = glam::DVec3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
        rotations.push(DMat3::from_axis_angle(axis, 0.3 * rng.uniform()) * *g);
    }
    for (k, r) in rotations.iter().enumerate() {
        let expected = group[best_matching_rotation(r, &DMat3::IDENTITY)];
        for q in [glam::DQuat::from_mat3(r), -glam::DQuat::from_mat3(r)] {
            let m = DMat3::from_quat(nearest_cube_rotation(q));
            assert!(close(&m, &expected, 1e-12), "rotation {k}: {m:?} vs {expected:?}");
        }
    }
}

/// Seeded from three vertex cross-frames (random representatives, so the cube symmetry is exercised), the projection
/// of their mean finds the global search's maximum where they agree — within 10° of one another it scores as the
/// 192-start search does — and is the global search itself where they do not (40° and more apart).
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn projection_from_agreeing_neighbours_matches_the_global_search() {
    let mut rng = Rng::new(15);
    let dot = |a: &Sh9, b: &Sh9| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (mut near_used, mut fell_back) = (0, 0);
    for trial in 0..400 {
        let spread = if trial % 2 == 0 { 0.08 } else { 0.7 };
        let center = rng.rotation();
        let vertices: Vec<DMat3> = (0..3)
            .map(|_| {
                let axis = glam::DVec3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
                let symmetry = cube_group()[(rng.uniform() * 24.0) as usize % 24];
                DMat3::from_axis_angle(axis, spread * rng.uniform()) * center * symmetry
            })
            .collect();
        let neighbours: Vec<_> = vertices.iter().map(|r| project_to_cross_frame(&frame_sh_of_rotation(r))).collect();
        let shs: Vec<Sh9> = vertices.iter().map(frame_sh_of_rotation).collect();
        let mean: Sh9 = std::array::from_fn(|i| (shs[0][i] + shs[1][i] + shs[2][i]) / 3.0 + 0.02 * rng.normal());
        let near = project_to_cross_frame_near(&mean, &neighbours);
        let global = project_to_cross_frame(&mean);
        let agree = (0..3).all(|a| (a + 1..3).all(|b| dot(&neighbours[a].sh, &neighbours[b].sh) >= 9.5));
        if agree {
            near_used += 1;
            assert!(dot(&mean, &near.sh) >= dot(&mean, &global.sh) - 1e-9, "trial {trial}");
            assert!(rotation_angle(&(near.rotation.transpose() * near.rotation)) < 1e-6);
        } else {
            fell_back += 1;
            assert_eq!(near.rotation.to_cols_array(), global.rotation.to_cols_array(), "trial {trial}");
        }
    }
    // Both branches were exercised.
    assert!(near_used > 150 && fell_back > 100, "{near_used} {fell_back}");
}

/// The exponential map of rotation vectors matches `sin`/`cos` to a few ulps on both sides of each series switch
/// (four terms up to `|ω| = 0.01`, eight up to `|ω| = ½`, `libm` beyond), in every direction tried.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn the_rotation_vector_exponential_is_exact_across_its_series() {
    let mut rng = Rng::new(41);
    for angle in [0.0, 1e-12, 1e-6, 1e-3, 0.0099, 0.01, 0.0101, 0.1, 0.4999, 0.5, 0.5001, 1.0, 3.0] {
        for _ in 0..20 {
            let axis = glam::DVec3::new(rng.normal(), rng.normal(), rng.normal()).normalize();
            let omega = axis * angle;
            let q = crossframe::geometry::math::quaternion_from_rotation_vector(omega.to_array());
            let (s, c) = (0.5 * angle).sin_cos();
            let expected = glam::DQuat::from_xyzw(axis.x * s, axis.y * s, axis.z * s, c);
            for (a, b) in q.to_array().iter().zip(expected.to_array()) {
                assert!((a - b).abs() <= 4e-16, "|ω| = {angle}: {q:?} vs {expected:?}");
            }
        }
    }
}

/// `seeded_rotation`: the identity at seed 0, unit quaternions, the same rotation for the same seed, and Haar
/// distributed over seeds — the mean matrix vanishes and the rotation angle θ follows `P(θ ≤ t) = (t − sin t)/π`.
#[wasm_bindgen_test]
#[cfg_attr(not(target_arch = "wasm32"), test)]
fn seeded_rotations_are_reproducible_and_uniform() {
    use crossframe::field::frame::seeded_rotation;
    assert_eq!(seeded_rotation(0), glam::DQuat::IDENTITY);
    assert_eq!(seeded_rotation(7), seeded_rotation(7));
    assert_ne!(seeded_rotation(7), seeded_rotation(8));
    let n = 4000;
    let mut mean = [0.0; 9];
    let mut angles = Vec::with_capacity(n);
    for seed in 1..=n as u64 {
        let q = seeded_rotation(seed);
        assert!((q.length() - 1.0).abs() < 1e-15, "seed {seed}: |q| = {}", q.length());
        let m = DMat3::from_quat(q);
        for (acc, v) in mean.iter_mut().zip(m.to_cols_array()) {
            *acc += v / n as f64;
        }
        angles.push(rotation_angle(&m));
    }
    // Each entry of a Haar rotation has variance 1/3: the mean of 4000 is within 0.04 (4.4σ).
    assert!(mean.iter().all(|v| v.abs() < 0.04), "mean rotation {mean:?}");
    for t in [0.5, 1.0, std::f64::consts::FRAC_PI_2, 2.0, 2.5, 3.0] {
        let share = angles.iter().filter(|&&a| a <= t).count() as f64 / n as f64;
        let expected = (t - t.sin()) / std::f64::consts::PI;
        // Binomial σ ≤ 0.008 at n = 4000.
        assert!((share - expected).abs() < 0.03, "P(θ ≤ {t}) = {share}, Haar {expected}");
    }
}
