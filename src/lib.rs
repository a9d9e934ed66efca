//! # crossframe
//!
//! Boundary-aligned smooth 3D cross-frame fields after Huang, Tong, Wei, Bao, *Boundary Aligned Smooth 3D
//! Cross-Frame Field*, SIGGRAPH Asia 2011. The solver core ([`sh`], [`frame`], [`mesh`], [`energy`], [`init`],
//! [`multigrid`], [`optimize`], [`analysis`], [`io`], [`generate`], [`surface`],
//! [`tetrahedralize`]) is plain Rust with no web dependency and builds natively and for
//! `wasm32-unknown-unknown`; `web` (wasm32 only) is the thin JavaScript handle.
//!
//! ```
//! use crossframe::{generate, optimize::{Solver, SolverParams}};
//! let (mesh, _) = generate::builtin_model("box").unwrap().build().unwrap();
//! let mut solver = Solver::new(mesh, SolverParams::default()).unwrap();
//! let report = solver.run_to_completion();
//! assert!(report.converged && report.energy.total < 1e-6);
//! ```
#![allow(clippy::needless_range_loop)]
// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod analysis;
pub mod energy;
pub mod frame;
pub mod generate;
pub mod init;
pub mod io;
pub mod math;
pub mod mesh;
pub mod multigrid;
pub mod optimize;
pub mod parallel;
pub mod preconditioner;
pub mod sh;
pub mod share;
pub mod surface;
pub mod tetrahedralize;
pub mod views;

#[cfg(target_arch = "wasm32")]
pub mod render;
#[cfg(target_arch = "wasm32")]
pub mod web;
