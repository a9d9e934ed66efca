//! Real band-4 spherical harmonics and their rotations (paper §2.3–2.4, eq. 4–9).
//!
//! # Basis, ordering, normalization, signs
//! A band-4 coefficient vector [`Sh9`] holds the coefficients of `Y_4^m`, `m = −4 … 4`, at index `4 + m`
//! (the paper's `f̂(4+m)`). The functions are the real, orthonormal (∫_{S²} Y_a Y_b = δ_ab) harmonics without the
//! Condon–Shortley phase, as in Green 2003 / Sloan's "Stupid SH tricks"; for a unit vector `s = (x, y, z)`:
//!
//! | m  | `Y_4^m(s)` |
//! |----|-----------|
//! | −4 | (3/4)·√(35/π)·xy(x²−y²) |
//! | −3 | (3/4)·√(35/(2π))·(3x²−y²)yz |
//! | −2 | (3/4)·√(5/π)·xy(7z²−1) |
//! | −1 | (3/4)·√(5/(2π))·yz(7z²−3) |
//! |  0 | (3/16)·√(1/π)·(35z⁴−30z²+3) |
//! |  1 | (3/4)·√(5/(2π))·xz(7z²−3) |
//! |  2 | (3/8)·√(5/π)·(x²−y²)(7z²−1) |
//! |  3 | (3/4)·√(35/(2π))·(x²−3y²)xz |
//! |  4 | (3/16)·√(35/π)·(x²(x²−3y²) − y²(3x²−y²)) |
//!
//! So `m > 0` goes with `cos(mφ)` and `m < 0` with `sin(|m|φ)` (φ the azimuth).
//!
//! # Rotations
//! A rotation `R` acts on spherical functions by `(R̂ g)(s) = g(Rᵀ s)`, which makes `R ↦ R̂` a homomorphism
//! (`R̂(AB) = R̂(A) R̂(B)`) into the orthogonal 9×9 matrices. All rotations are right-handed, angles in radians.
//! * [`rotate_z`]: `R̂_Z(θ)` mixes the pair (`4+m`, `4−m`): `a' = a·cos mθ − b·sin mθ`, `b' = a·sin mθ + b·cos mθ`
//!   where `a`, `b` are the `+m`, `−m` coefficients (derived from `cos(m(φ−θ))`, `sin(m(φ−θ))`).
//! * [`X_POS`]: `R̂_X(+π/2)` in closed form (found by exact quadrature projection and checked against it in the
//!   tests); `R̂_X(−π/2) = X_POSᵀ`.
//! * ZYZ Euler angles (α, β, γ): `R = R_Z(γ) R_Y(β) R_Z(α)` and, since `R_Y(β) = R_X(−π/2) R_Z(β) R_X(π/2)`,
//!   `R̂ = R̂_Z(γ) R̂_X(−π/2) R̂_Z(β) R̂_X(π/2) R̂_Z(α)` (eq. 4).
//!
//! # The cross-frame descriptor
//! `h(t) = t_x²t_y² + t_y²t_z² + t_z²t_x²` has mean 1/5 and band-4 part `−(2√π/15)(Y_4^0 + √(5/7) Y_4^4)` (the
//! printed eq. 6 has a wrong band-0 constant; see the reading notes). We use the scaled reference of eq. 7,
//! [`REFERENCE`] `= ĥ = √7·Y_4^0 + √5·Y_4^4` (norm √12), so that
//! `Σ_m f̂_m Y_4^m(s) = DESCRIPTOR_SCALE · (h(Rᵀ s) − 1/5)` with `DESCRIPTOR_SCALE = −15√7 / (2√π)`.

use crate::geometry::math::PortableMath;

/// Band-4 SH coefficients, index `4 + m` for `m = −4 … 4`.
pub type Sh9 = [f64; 9];
/// A 9×9 matrix acting on [`Sh9`], row-major: `out[a] = Σ_b m[a][b]·v[b]`.
pub type Mat9 = [[f64; 9]; 9];

const SQRT2: f64 = std::f64::consts::SQRT_2;
const SQRT5: f64 = 2.236_067_977_499_79;
const SQRT7: f64 = 2.645_751_311_064_590_7;
const SQRT14: f64 = 3.741_657_386_773_941_3;
const SQRT35: f64 = 5.916_079_783_099_616;

/// `ĥ`, the SH of the identity cross-frame `f_[I] = √7·Y_4^0 + √5·Y_4^4` (eq. 7). Its norm is √12.
pub const REFERENCE: Sh9 = [0.0, 0.0, 0.0, 0.0, SQRT7, 0.0, 0.0, 0.0, SQRT5];

/// The alignment target of eq. 8 and 13: `(R̂_{n→z} f̂)(4) = √7` iff a frame axis is parallel to `n`.
pub const ALIGNED_COEFFICIENT: f64 = SQRT7;

/// `c` in `Σ_m f̂_m Y_4^m(s) = c·(h(Rᵀs) − 1/5)` for `f̂ = R̂ ĥ`.
pub fn descriptor_scale() -> f64 {
    -15.0 * SQRT7 / (2.0 * std::f64::consts::PI.sqrt())
}

/// `R̂_X(+π/2)`, row-major (`out = X_POS · v`).
pub const X_POS: Mat9 = [
    [0.0, 0.0, 0.0, 0.0, 0.0, SQRT14 / 4.0, 0.0, -SQRT2 / 4.0, 0.0],
    [0.0, -0.75, 0.0, SQRT7 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0, SQRT2 / 4.0, 0.0, SQRT14 / 4.0, 0.0],
    [0.0, SQRT7 / 4.0, 0.0, 0.75, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.375, 0.0, SQRT5 / 4.0, 0.0, SQRT35 / 8.0],
    [-SQRT14 / 4.0, 0.0, -SQRT2 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, SQRT5 / 4.0, 0.0, 0.5, 0.0, -SQRT7 / 4.0],
    [SQRT2 / 4.0, 0.0, -SQRT14 / 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, SQRT35 / 8.0, 0.0, -SQRT7 / 4.0, 0.0, 0.125],
];

/// The nine band-4 harmonics at a unit vector `s` (not normalized here: pass a unit vector).
#[inline(always)]
pub fn basis(s: [f64; 3]) -> Sh9 {
    let [x, y, z] = s;
    let pi = std::f64::consts::PI;
    let (x2, y2, z2) = (x * x, y * y, z * z);
    [
        0.75 * (35.0 / pi).sqrt() * x * y * (x2 - y2),
        0.75 * (35.0 / (2.0 * pi)).sqrt() * (3.0 * x2 - y2) * y * z,
        0.75 * (5.0 / pi).sqrt() * x * y * (7.0 * z2 - 1.0),
        0.75 * (5.0 / (2.0 * pi)).sqrt() * y * z * (7.0 * z2 - 3.0),
        3.0 / 16.0 * (1.0 / pi).sqrt() * (35.0 * z2 * z2 - 30.0 * z2 + 3.0),
        0.75 * (5.0 / (2.0 * pi)).sqrt() * x * z * (7.0 * z2 - 3.0),
        0.375 * (5.0 / pi).sqrt() * (x2 - y2) * (7.0 * z2 - 1.0),
        0.75 * (35.0 / (2.0 * pi)).sqrt() * (x2 - 3.0 * y2) * x * z,
        3.0 / 16.0 * (35.0 / pi).sqrt() * (x2 * (x2 - 3.0 * y2) - y2 * (3.0 * x2 - y2)),
    ]
}

/// Evaluate `Σ_m f_m Y_4^m(s)`.
pub fn evaluate(f: &Sh9, s: [f64; 3]) -> f64 {
    dot(f, &basis(s))
}

/// `cos(mθ)`, `sin(mθ)` for `m = 1 … 4` (index `m − 1`), by the angle-addition recurrence.
#[inline]
fn multiples(theta: f64) -> ([f64; 4], [f64; 4]) {
    let (s1, c1) = theta.psin_cos();
    let c2 = c1 * c1 - s1 * s1;
    let s2 = 2.0 * s1 * c1;
    let c3 = c2 * c1 - s2 * s1;
    let s3 = s2 * c1 + c2 * s1;
    let c4 = c2 * c2 - s2 * s2;
    let s4 = 2.0 * s2 * c2;
    ([c1, c2, c3, c4], [s1, s2, s3, s4])
}

#[inline]
fn rotate_z_with(cs: &([f64; 4], [f64; 4]), v: &Sh9) -> Sh9 {
    let (c, s) = cs;
    let mut out = [0.0; 9];
    out[4] = v[4];
    for m in 1..=4 {
        let (a, b) = (v[4 + m], v[4 - m]);
        out[4 + m] = a * c[m - 1] - b * s[m - 1];
        out[4 - m] = a * s[m - 1] + b * c[m - 1];
    }
    out
}

#[inline]
fn rotate_z_derivative_with(cs: &([f64; 4], [f64; 4]), v: &Sh9) -> Sh9 {
    let (c, s) = cs;
    let mut out = [0.0; 9];
    for m in 1..=4 {
        let (a, b) = (v[4 + m], v[4 - m]);
        let mf = m as f64;
        out[4 + m] = -mf * (a * s[m - 1] + b * c[m - 1]);
        out[4 - m] = mf * (a * c[m - 1] - b * s[m - 1]);
    }
    out
}

/// `R̂_Z(θ) v`.
pub fn rotate_z(theta: f64, v: &Sh9) -> Sh9 {
    rotate_z_with(&multiples(theta), v)
}

const A: f64 = SQRT14 / 4.0;
const B: f64 = SQRT2 / 4.0;
const C: f64 = SQRT7 / 4.0;
const D: f64 = SQRT5 / 4.0;
const E: f64 = SQRT35 / 8.0;

/// `R̂_X(+π/2) v` ([`X_POS`] with its zeros skipped).
#[inline]
pub fn rotate_x_pos(v: &Sh9) -> Sh9 {
    [
        A * v[5] - B * v[7],
        -0.75 * v[1] + C * v[3],
        B * v[5] + A * v[7],
        C * v[1] + 0.75 * v[3],
        0.375 * v[4] + D * v[6] + E * v[8],
        -A * v[0] - B * v[2],
        D * v[4] + 0.5 * v[6] - C * v[8],
        B * v[0] - A * v[2],
        E * v[4] - C * v[6] + 0.125 * v[8],
    ]
}

/// `R̂_X(−π/2) v = X_POSᵀ v`.
#[inline]
pub fn rotate_x_neg(v: &Sh9) -> Sh9 {
    [
        -A * v[5] + B * v[7],
        -0.75 * v[1] + C * v[3],
        -B * v[5] - A * v[7],
        C * v[1] + 0.75 * v[3],
        0.375 * v[4] + D * v[6] + E * v[8],
        A * v[0] + B * v[2],
        D * v[4] + 0.5 * v[6] - C * v[8],
        -B * v[0] + A * v[2],
        E * v[4] - C * v[6] + 0.125 * v[8],
    ]
}

/// `R̂(α, β, γ) v` for ZYZ Euler angles `[α, β, γ]` in radians (eq. 4).
pub fn rotate_euler(angles: [f64; 3], v: &Sh9) -> Sh9 {
    let [alpha, beta, gamma] = angles;
    rotate_tail(&rotate_z(alpha, v), beta, gamma)
}

/// `R̂_Z(γ) R̂_X(−π/2) R̂_Z(β) R̂_X(π/2) u`.
#[inline]
fn rotate_tail(u: &Sh9, beta: f64, gamma: f64) -> Sh9 {
    let u = rotate_x_pos(u);
    let u = rotate_z(beta, &u);
    let u = rotate_x_neg(&u);
    rotate_z(gamma, &u)
}

/// `f̂ = R̂(α, β, γ) ĥ` (eq. 4 and 7). Uses that `ĥ` has only two non-zero entries, so only two columns of
/// `R̂_Z(α)` matter.
pub fn frame_sh(angles: [f64; 3]) -> Sh9 {
    let [alpha, beta, gamma] = angles;
    let (s4, c4) = (4.0 * alpha).psin_cos();
    let mut u = [0.0; 9];
    u[0] = SQRT5 * s4;
    u[4] = SQRT7;
    u[8] = SQRT5 * c4;
    rotate_tail(&u, beta, gamma)
}

/// The part of eq. 4 after `R̂_Z(α)`: `R̂_Z(γ) R̂_X(−π/2) R̂_Z(β) R̂_X(π/2)` applied to `u1 = R̂_Z(α) h0` and to its
/// α-derivative `d1a`, with the β- and γ-derivatives: `(f̂, [∂f̂/∂α, ∂f̂/∂β, ∂f̂/∂γ])`.
#[inline]
fn rotate_tail_with_derivatives(u1: &Sh9, d1a: &Sh9, beta: f64, gamma: f64) -> (Sh9, [Sh9; 3]) {
    let cb = multiples(beta);
    let cg = multiples(gamma);
    let u2 = rotate_x_pos(u1);
    let d2a = rotate_x_pos(d1a);
    let u3 = rotate_z_with(&cb, &u2);
    let d3a = rotate_z_with(&cb, &d2a);
    let d3b = rotate_z_derivative_with(&cb, &u2);
    let u4 = rotate_x_neg(&u3);
    let d4a = rotate_x_neg(&d3a);
    let d4b = rotate_x_neg(&d3b);
    let f = rotate_z_with(&cg, &u4);
    let da = rotate_z_with(&cg, &d4a);
    let db = rotate_z_with(&cg, &d4b);
    let dc = rotate_z_derivative_with(&cg, &u4);
    (f, [da, db, dc])
}

/// `f̂ = R̂(Φ) h0` and its exact partial derivatives `[∂f̂/∂α, ∂f̂/∂β, ∂f̂/∂γ]` for any start vector `h0`.
pub fn rotate_euler_with_derivatives(angles: [f64; 3], h0: &Sh9) -> (Sh9, [Sh9; 3]) {
    let [alpha, beta, gamma] = angles;
    let ca = multiples(alpha);
    rotate_tail_with_derivatives(&rotate_z_with(&ca, h0), &rotate_z_derivative_with(&ca, h0), beta, gamma)
}

/// [`frame_sh`] with its derivatives: `(f̂, [∂f̂/∂α, ∂f̂/∂β, ∂f̂/∂γ])`.
pub fn frame_sh_with_derivatives(angles: [f64; 3]) -> (Sh9, [Sh9; 3]) {
    let [alpha, beta, gamma] = angles;
    let (s4, c4) = (4.0 * alpha).psin_cos();
    // The two columns of R̂_Z(α) that ĥ selects, and their α-derivative.
    let mut u1 = [0.0; 9];
    u1[0] = SQRT5 * s4;
    u1[4] = SQRT7;
    u1[8] = SQRT5 * c4;
    let mut d1a = [0.0; 9];
    d1a[0] = 4.0 * SQRT5 * c4;
    d1a[8] = -4.0 * SQRT5 * s4;
    rotate_tail_with_derivatives(&u1, &d1a, beta, gamma)
}

/// `κ` in `R̂ ĥ = κ·(Y_4(R e_x) + Y_4(R e_y) + Y_4(R e_z))`: `8√(7π)/21`.
pub(crate) fn axes_scale() -> f64 {
    8.0 * (7.0 * std::f64::consts::PI).sqrt() / 21.0
}

/// `f̂_[R] = R̂ ĥ` straight from the rotation matrix, without Euler angles or trigonometry:
/// `κ Σ_a Y_4(r_a)` over the frame's axes `r_a` (the columns of `R`). This follows from
/// `h(t) = ½(1 − Σ_a t_a⁴)` and the Funk–Hecke theorem: the band-4 part of `(r·s)⁴` is `∝ P_4(r·s) ∝ Σ_m Y_4^m(r) Y_4^m(s)`.
/// `axes` are the three columns (unit, orthonormal).
pub fn frame_sh_from_axes(axes: [[f64; 3]; 3]) -> Sh9 {
    let k = axes_scale();
    let (a, b, c) = (basis(axes[0]), basis(axes[1]), basis(axes[2]));
    std::array::from_fn(|m| k * (a[m] + b[m] + c[m]))
}

/// `f̂ = R̂ ĥ` of the rotation given by a unit quaternion (`glam` order `x, y, z, w`), via its matrix columns.
#[inline]
pub fn frame_sh_from_quaternion(q: glam::DQuat) -> Sh9 {
    let r = glam::DMat3::from_quat(q);
    frame_sh_from_axes([r.x_axis.to_array(), r.y_axis.to_array(), r.z_axis.to_array()])
}

pub use crate::geometry::math::LANES;

/// [`frame_sh_from_quaternion`] for [`LANES`] quaternions at once, struct of arrays: `q[c][l]` is component `c`
/// (`x, y, z, w`) of quaternion `l`, and the result's `[m][l]` coefficient `m` of its SH. Lane by lane the same
/// operations in the same order as the one-at-a-time function (the matrix as `glam::DMat3::from_quat` forms it),
/// so the same bits; written as loops over lanes without branches, which the compiler turns into vector
/// instructions (on x86-64 with the build's `target-cpu=native`).
#[inline]
pub fn frame_sh_from_quaternion_lanes(q: &[[f64; LANES]; 4]) -> [[f64; LANES]; 9] {
    let k = axes_scale();
    let mut out = [[0.0; LANES]; 9];
    for l in 0..LANES {
        let (x, y, z, w) = (q[0][l], q[1][l], q[2][l], q[3][l]);
        let (x2, y2, z2) = (x + x, y + y, z + z);
        let (xx, xy, xz) = (x * x2, x * y2, x * z2);
        let (yy, yz, zz) = (y * y2, y * z2, z * z2);
        let (wx, wy, wz) = (w * x2, w * y2, w * z2);
        let a = basis([1.0 - (yy + zz), xy + wz, xz - wy]);
        let b = basis([xy - wz, 1.0 - (xx + zz), yz + wx]);
        let c = basis([xz + wy, yz - wx, 1.0 - (xx + yy)]);
        for m in 0..9 {
            out[m][l] = k * (a[m] + b[m] + c[m]);
        }
    }
    out
}

/// The non-zero pattern of the generators' upper triangles, `(row, column)` (each `G_k` is skew, so the lower
/// triangle is its negated mirror): in the real band-4 basis `G_z` pairs `m` with `−m`, and `G_x`, `G_y` couple
/// `|m|` with `|m| ± 1` — 18 entries of 243. Fixed at compile time so that the products below are straight-line
/// code; [`sparse_generators`] checks every other entry is zero and takes the values from [`generators`].
const X_PATTERN: [(usize, usize); 7] = [(0, 7), (1, 6), (1, 8), (2, 5), (2, 7), (3, 4), (3, 6)];
const Y_PATTERN: [(usize, usize); 7] = [(0, 1), (1, 2), (2, 3), (4, 5), (5, 6), (6, 7), (7, 8)];
const Z_PATTERN: [(usize, usize); 4] = [(0, 8), (1, 7), (2, 6), (3, 5)];

/// The three generators as their upper-triangle values on `X_PATTERN`, `Y_PATTERN`, `Z_PATTERN`.
pub struct SparseGenerators {
    x: [f64; 7],
    y: [f64; 7],
    z: [f64; 4],
}

/// `G v` for a skew generator with upper-triangle `pattern` and `values`.
#[inline(always)]
fn skew_product<const P: usize>(pattern: &[(usize, usize); P], values: &[f64; P], v: &Sh9) -> Sh9 {
    let mut out = [0.0; 9];
    for (&(r, c), &w) in pattern.iter().zip(values) {
        out[r] += w * v[c];
        out[c] -= w * v[r];
    }
    out
}

/// `g·G f = Σ_{r<c} G_rc (g_r f_c − g_c f_r)` for a skew generator.
#[inline(always)]
fn skew_form<const P: usize>(pattern: &[(usize, usize); P], values: &[f64; P], g: &Sh9, f: &Sh9) -> f64 {
    let mut s = 0.0;
    for (&(r, c), &w) in pattern.iter().zip(values) {
        s += w * (g[r] * f[c] - g[c] * f[r]);
    }
    s
}

impl SparseGenerators {
    /// `[G_x v, G_y v, G_z v]`.
    #[inline]
    pub fn products(&self, v: &Sh9) -> [Sh9; 3] {
        [
            skew_product(&X_PATTERN, &self.x, v),
            skew_product(&Y_PATTERN, &self.y, v),
            skew_product(&Z_PATTERN, &self.z, v),
        ]
    }

    /// `[g·G_x f, g·G_y f, g·G_z f]`: the left-trivialized gradient of `g·R̂(exp(ω)) f` at `ω = 0`.
    #[inline]
    pub fn torque(&self, g: &Sh9, f: &Sh9) -> [f64; 3] {
        [
            skew_form(&X_PATTERN, &self.x, g, f),
            skew_form(&Y_PATTERN, &self.y, g, f),
            skew_form(&Z_PATTERN, &self.z, g, f),
        ]
    }
}

/// [`generators`] on their fixed sparsity pattern (see [`SparseGenerators`]).
pub fn sparse_generators() -> &'static SparseGenerators {
    static SPARSE: std::sync::OnceLock<SparseGenerators> = std::sync::OnceLock::new();
    SPARSE.get_or_init(|| {
        let g = generators();
        let patterns: [&[(usize, usize)]; 3] = [&X_PATTERN, &Y_PATTERN, &Z_PATTERN];
        for (k, pattern) in patterns.iter().enumerate() {
            for r in 0..9 {
                for c in 0..9 {
                    let listed = pattern.contains(&(r, c)) || pattern.contains(&(c, r));
                    // Skew, and zero off the pattern (to round-off of the construction).
                    assert!((g[k][r][c] + g[k][c][r]).abs() < 1e-12, "generator {k} is not skew at ({r}, {c})");
                    assert!(listed || g[k][r][c].abs() < 1e-12, "generator {k} has ({r}, {c}) off its pattern");
                }
            }
        }
        SparseGenerators {
            x: X_PATTERN.map(|(r, c)| g[0][r][c]),
            y: Y_PATTERN.map(|(r, c)| g[1][r][c]),
            z: Z_PATTERN.map(|(r, c)| g[2][r][c]),
        }
    })
}

/// `G_x v`, `G_y v`, `G_z v` (see [`generators`]): the derivatives of `R̂(exp(ω)) v` at `ω = 0`.
#[inline]
pub fn generator_products(v: &Sh9) -> [Sh9; 3] {
    sparse_generators().products(v)
}

/// The full 9×9 matrix `R̂(α, β, γ)` (column `j` is `R̂ e_j`). For tests and tools; the solver never forms it.
pub fn rotation_matrix_euler(angles: [f64; 3]) -> Mat9 {
    let mut m = [[0.0; 9]; 9];
    for j in 0..9 {
        let mut e = [0.0; 9];
        e[j] = 1.0;
        let col = rotate_euler(angles, &e);
        for i in 0..9 {
            m[i][j] = col[i];
        }
    }
    m
}

/// The alignment row `a(n) = √(4π/9)·Y_4(n)` for a unit normal `n`: `a(n)·f̂ = (R̂_{n→z} f̂)(4)` by the addition
/// theorem (reading notes), equal to the Euler-angle form of eq. 8–9 ([`alignment_coefficient_euler`]).
pub fn alignment_row(n: [f64; 3]) -> Sh9 {
    let scale = (4.0 * std::f64::consts::PI / 9.0).sqrt();
    let mut y = basis(n);
    for v in &mut y {
        *v *= scale;
    }
    y
}

/// `(R̂_{n→z} f̂)(4)` computed literally as in eq. 8–9: `α = −atan2(n_y, n_x)`, `β = −acos(n_z)`, `γ = 0`, where
/// `R(α, β, γ)` is read as the rotation with `n = Z(−α) Y(−β) Z(−γ) z`, i.e. `R_{n→z} = R_Z(γ) R_Y(β) R_Z(α)`.
pub fn alignment_coefficient_euler(n: [f64; 3], f: &Sh9) -> f64 {
    let alpha = -n[1].patan2(n[0]);
    let beta = -n[2].clamp(-1.0, 1.0).pacos();
    rotate_euler([alpha, beta, 0.0], f)[4]
}

/// `a·b` for nine-vectors.
#[inline]
pub fn dot(a: &Sh9, b: &Sh9) -> f64 {
    let mut s = 0.0;
    for i in 0..9 {
        s += a[i] * b[i];
    }
    s
}

/// `m·v`.
pub fn mat_vec(m: &Mat9, v: &Sh9) -> Sh9 {
    let mut out = [0.0; 9];
    for i in 0..9 {
        out[i] = dot(&m[i], v);
    }
    out
}

/// `a·b` for 9×9 matrices.
pub fn mat_mul(a: &Mat9, b: &Mat9) -> Mat9 {
    let mut out = [[0.0; 9]; 9];
    for i in 0..9 {
        for j in 0..9 {
            let mut s = 0.0;
            for k in 0..9 {
                s += a[i][k] * b[k][j];
            }
            out[i][j] = s;
        }
    }
    out
}

/// The infinitesimal generators `G_k = d/dθ R̂(rotation about world axis k by θ)` at θ = 0, for k = x, y, z.
/// Skew-symmetric; `R̂(exp(ω)) ≈ I + Σ_k ω_k G_k`.
pub fn generators() -> &'static [Mat9; 3] {
    static GENERATORS: std::sync::OnceLock<[Mat9; 3]> = std::sync::OnceLock::new();
    GENERATORS.get_or_init(|| {
        let mut gz = [[0.0; 9]; 9];
        for m in 1..=4usize {
            gz[4 + m][4 - m] = -(m as f64);
            gz[4 - m][4 + m] = m as f64;
        }
        let x_neg = transpose(&X_POS);
        // R_Y(θ) = R_X(−π/2) R_Z(θ) R_X(π/2)
        let gy = mat_mul(&x_neg, &mat_mul(&gz, &X_POS));
        // R_X(θ) = R_Y(π/2) R_Z(θ) R_Y(−π/2)
        let y_half = mat_mul(&x_neg, &mat_mul(&rotation_matrix_z(std::f64::consts::FRAC_PI_2), &X_POS));
        let gx = mat_mul(&y_half, &mat_mul(&gz, &transpose(&y_half)));
        [gx, gy, gz]
    })
}

fn rotation_matrix_z(theta: f64) -> Mat9 {
    let mut m = [[0.0; 9]; 9];
    for j in 0..9 {
        let mut e = [0.0; 9];
        e[j] = 1.0;
        let col = rotate_z(theta, &e);
        for i in 0..9 {
            m[i][j] = col[i];
        }
    }
    m
}

/// `mᵀ`.
pub fn transpose(m: &Mat9) -> Mat9 {
    let mut t = [[0.0; 9]; 9];
    for i in 0..9 {
        for j in 0..9 {
            t[j][i] = m[i][j];
        }
    }
    t
}

/// `√(Σ v²)`.
pub fn norm(v: &Sh9) -> f64 {
    dot(v, v).sqrt()
}
