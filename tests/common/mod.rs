//! Shared test helpers: a seeded random generator and random rotations (no global randomness anywhere).
#![allow(dead_code)]
// Tests may use the platform functions; the library may not (clippy.toml).
#![allow(clippy::disallowed_methods)]

use glam::{DMat3, DQuat, DVec3};

/// SplitMix64: small, seeded, the same on every platform.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
    /// Uniform unit vector.
    pub fn unit_vector(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(self.normal(), self.normal(), self.normal());
            if v.length() > 1e-6 {
                return v.normalize();
            }
        }
    }
    /// Uniform random rotation (normalized Gaussian quaternion).
    pub fn rotation(&mut self) -> DMat3 {
        loop {
            let q = DQuat::from_xyzw(self.normal(), self.normal(), self.normal(), self.normal());
            if q.length() > 1e-6 {
                return DMat3::from_quat(q.normalize());
            }
        }
    }
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// A Gauss–Legendre × uniform-azimuth product rule on the sphere, exact for polynomials up to degree 2·nz − 1 in z
/// and trigonometric degree < n_phi: `(points, weights)`.
pub fn sphere_quadrature(nz: usize, n_phi: usize) -> Vec<([f64; 3], f64)> {
    let mut out = Vec::new();
    for i in 0..nz {
        // Newton on the Legendre polynomial P_nz.
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nz as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=nz {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = nz as f64 * (x * p1 - p0) / (x * x - 1.0);
            x -= p1 / dp;
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        let r = (1.0 - x * x).sqrt();
        for j in 0..n_phi {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / n_phi as f64;
            out.push(([r * phi.cos(), r * phi.sin(), x], w * 2.0 * std::f64::consts::PI / n_phi as f64));
        }
    }
    out
}
