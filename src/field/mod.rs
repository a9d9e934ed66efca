//! The cross-frame field (Huang, Tong, Wei, Bao 2011): band-4 spherical harmonics, cross-frames and their
//! projection, the energy `E_f` (eq. 10–14), the linear initialization, the L-BFGS optimization and the analysis of
//! a field (singular edges, alignment, streamlines).
//!
//! Layer rule: imports `crate::parallel`, `crate::geometry` and `crate::linalg` from inside the crate (see
//! ARCHITECTURE.md).

pub mod analysis;
pub mod energy;
pub mod frame;
pub mod init;
pub mod optimize;
pub mod preconditioner;
pub mod sh;
