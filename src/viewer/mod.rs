//! What the page shows, as plain data with no GPU or browser dependency: the scene (mesh, latest field, picks,
//! clipping) and the buffers drawn of it, the orbit camera, views (flat f32 buffers of the boundary, glyphs,
//! segments, sections) and share links.
//!
//! Layer rule: imports every layer below it and nothing of `web` or `render` (see ARCHITECTURE.md).

pub mod camera;
pub mod lic;
pub mod placement;
pub mod scene;
pub mod share;
pub mod views;
