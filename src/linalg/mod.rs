//! Sparse linear algebra: CSR matrices, stepped preconditioned conjugate gradients, smoothed-aggregation multigrid
//! and its additive (BPX-like) form.
//!
//! Layer rule: imports only `crate::parallel` and `crate::geometry` from inside the crate (see ARCHITECTURE.md).

pub mod cg;
pub mod csr;
pub mod multigrid;

pub use csr::Csr;
