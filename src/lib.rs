//! # crossframe
//!
//! Boundary-aligned smooth 3D cross-frame fields after Huang, Tong, Wei, Bao, *Boundary Aligned Smooth 3D
//! Cross-Frame Field*, SIGGRAPH Asia 2011.
//!
//! The crate is layered; each layer imports only from the ones above it in this list (ARCHITECTURE.md, checked by
//! `tests/layers.rs`):
//! [`parallel`] → [`geometry`] → [`linalg`] → [`field`] → [`parameterization`] → [`hexdom`] → [`io`] → [`tetrahedralize`], [`generate`] →
//! [`viewer`] → `web`, `render` (wasm32 only). Everything up to [`viewer`] is plain Rust with no web dependency
//! and builds natively and for `wasm32-unknown-unknown`.
//!
//! ```
//! use crossframe::{generate, Solver, SolverParams};
//! let (mesh, _) = generate::builtin_model("box").unwrap().build().unwrap();
//! let mut solver = Solver::new(mesh, SolverParams::default()).unwrap();
//! let report = solver.run_to_completion();
//! assert!(report.converged && report.energy.total < 1e-6);
//! ```

pub mod field;
pub mod generate;
pub mod geometry;
pub mod hexdom;
pub mod io;
pub mod linalg;
pub mod parallel;
pub mod parameterization;
pub mod tetrahedralize;
pub mod viewer;

#[cfg(all(target_arch = "wasm32", not(threads)))]
pub mod render;
#[cfg(target_arch = "wasm32")]
pub mod web;

pub use field::optimize::{Solver, SolverParams, StepReport};
pub use geometry::{RawTetMesh, TetMesh};
