//! Geometry: portable transcendental functions, tet meshes (as read, and checked with their face nodes and
//! boundary), meshes of mixed elements and their validity, triangle surfaces and a bounding-volume hierarchy over
//! them.
//!
//! Layer rule: imports only `crate::parallel` from inside the crate (see ARCHITECTURE.md).

pub mod bvh;
pub mod hash;
pub mod math;
pub mod mesh;
pub mod mixed;
pub mod raw;
pub mod surface;

pub use mesh::TetMesh;
pub use raw::{boundary_faces, RawTetMesh};
