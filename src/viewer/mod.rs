//! What the page shows, as plain data with no GPU or browser dependency: views (flat f32 buffers of the boundary,
//! glyphs, segments, sections) and share links.
//!
//! Layer rule: imports every layer below it and nothing of `web` or `render` (see ARCHITECTURE.md).

pub mod share;
pub mod views;
