//! Where frame glyphs go: evenly over the volume, on a plane, or at every face node — the face nodes chosen, and
//! the spacing they imply (for the glyph size).
//!
//! Evenly means one node per cell of a regular grid whose cell holds `volume / count` (the node nearest its cell's
//! centre), so glyphs are spread at a distance of about one cell instead of clustering where the mesh is fine; on a
//! plane, one node per square cell of the plane within half a cell of it, on the side the clip keeps.

use crate::geometry::math::PortableMath;
use crate::geometry::mesh::TetMesh;
use crate::viewer::views::ClipPlane;
use glam::DVec3;

/// Glyphs drawn at most in any placement: more cost the software renderers of headless browsers their 30 frames a
/// second while the solver runs (each glyph is 36 lit vertices).
pub const MAX_DRAWN_GLYPHS: usize = 1000;
/// The count of an even placement unless the user picks another.
pub const DEFAULT_GLYPHS: usize = 600;
/// The fewest glyphs a placement asks for (the page's slider starts there).
pub const MIN_GLYPHS: usize = 10;

/// Where the glyph layer puts its cubes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GlyphPlacement {
    /// About `count` face nodes spread evenly over the volume.
    Volume { count: usize },
    /// About `count` face nodes on the clipping plane (the mid-height plane without a clip).
    Plane { count: usize },
    /// Every face node, up to [`MAX_DRAWN_GLYPHS`] (then an even placement of that many).
    All,
}

impl Default for GlyphPlacement {
    fn default() -> Self {
        GlyphPlacement::Volume { count: DEFAULT_GLYPHS }
    }
}

impl GlyphPlacement {
    /// `"volume"`, `"plane"` or `"all"`, as the page and share links name it.
    pub fn name(&self) -> &'static str {
        match self {
            GlyphPlacement::Volume { .. } => "volume",
            GlyphPlacement::Plane { .. } => "plane",
            GlyphPlacement::All => "all",
        }
    }

    /// The placement called `name` with `count` glyphs (clamped to [`MIN_GLYPHS`]…[`MAX_DRAWN_GLYPHS`]); `None` for
    /// another name.
    pub fn from_name(name: &str, count: usize) -> Option<GlyphPlacement> {
        let count = count.clamp(MIN_GLYPHS, MAX_DRAWN_GLYPHS);
        match name {
            "volume" => Some(GlyphPlacement::Volume { count }),
            "plane" => Some(GlyphPlacement::Plane { count }),
            "all" => Some(GlyphPlacement::All),
            _ => None,
        }
    }
}

/// The chosen face nodes (ascending) and the spacing between neighbouring glyphs (world units).
#[derive(Debug, Clone, PartialEq)]
pub struct Placed {
    pub nodes: Vec<u32>,
    pub spacing: f64,
}

/// One node per grid cell: the node nearest the centre of its cell (ties to the lower index); `key` maps a point
/// to its cell (or `None` to skip it), `centre` a cell to its centre.
fn nearest_per_cell(
    mesh: &TetMesh,
    key: impl Fn(DVec3) -> Option<[i64; 3]>,
    centre: impl Fn([i64; 3]) -> DVec3,
) -> Vec<u32> {
    let mut best: crate::geometry::hash::HashMap<[i64; 3], (f64, u32)> = Default::default();
    for f in 0..mesh.face_count() {
        let p = mesh.face_center(f);
        let Some(k) = key(p) else { continue };
        let d = (p - centre(k)).length_squared();
        let slot = best.entry(k).or_insert((f64::INFINITY, u32::MAX));
        if d < slot.0 {
            *slot = (d, f as u32);
        }
    }
    let mut nodes: Vec<u32> = best.into_values().map(|(_, f)| f).collect();
    nodes.sort_unstable();
    nodes
}

/// About `count` face nodes spread evenly over the volume.
pub fn volume_sample(mesh: &TetMesh, count: usize) -> Placed {
    let (lo, _) = mesh.bounds();
    let spacing = (mesh.total_volume / count.max(1) as f64).pcbrt().max(1e-300);
    let cell = |p: DVec3| {
        let q = (p - lo) / spacing;
        Some([q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64])
    };
    let centre = |k: [i64; 3]| lo + (DVec3::new(k[0] as f64, k[1] as f64, k[2] as f64) + 0.5) * spacing;
    Placed { nodes: nearest_per_cell(mesh, cell, centre), spacing }
}

/// About `count` face nodes within half a cell of `plane`, on the side it keeps, one per square cell of the plane.
pub fn plane_sample(mesh: &TetMesh, plane: ClipPlane, count: usize) -> Placed {
    let (lo, hi) = mesh.bounds();
    let a = plane.axis.min(2);
    let (u, v) = ((a + 1) % 3, (a + 2) % 3);
    // The section's area, estimated as the box's cross-section times the share of the box the volume fills.
    let extent = hi - lo;
    let box_volume = (extent.x * extent.y * extent.z).max(1e-300);
    let area = extent[u] * extent[v] * (mesh.total_volume / box_volume).pcbrt().powi(2);
    let spacing = (area / count.max(1) as f64).sqrt().max(1e-300);
    let cell = |p: DVec3| {
        let below = plane.offset - p[a];
        if !(0.0..=0.5 * spacing).contains(&below) {
            return None;
        }
        Some([((p[u] - lo[u]) / spacing).floor() as i64, ((p[v] - lo[v]) / spacing).floor() as i64, 0])
    };
    let centre = |k: [i64; 3]| {
        let mut c = DVec3::ZERO;
        c[a] = plane.offset;
        c[u] = lo[u] + (k[0] as f64 + 0.5) * spacing;
        c[v] = lo[v] + (k[1] as f64 + 0.5) * spacing;
        c
    };
    Placed { nodes: nearest_per_cell(mesh, cell, centre), spacing }
}

/// The face nodes of `placement` (with the clip's `plane`, or the mid-height plane for [`GlyphPlacement::Plane`]),
/// never more than [`MAX_DRAWN_GLYPHS`] (a grid of `count` cells can hold a few more nodes than `count`: the grid is
/// then coarsened).
pub fn place(mesh: &TetMesh, placement: GlyphPlacement, plane: Option<ClipPlane>, mean_edge: f64) -> Placed {
    let sample = |count: usize| match placement {
        GlyphPlacement::Plane { .. } => {
            let plane = plane.unwrap_or_else(|| {
                let (lo, hi) = mesh.bounds();
                ClipPlane { axis: 2, offset: 0.5 * (lo.z + hi.z) }
            });
            plane_sample(mesh, plane, count)
        }
        _ => volume_sample(mesh, count),
    };
    let mut count = match placement {
        GlyphPlacement::All if mesh.face_count() <= MAX_DRAWN_GLYPHS => {
            return Placed { nodes: (0..mesh.face_count() as u32).collect(), spacing: mean_edge };
        }
        GlyphPlacement::All => MAX_DRAWN_GLYPHS,
        GlyphPlacement::Volume { count } | GlyphPlacement::Plane { count } => count,
    };
    let mut placed = sample(count);
    for _ in 0..4 {
        if placed.nodes.len() <= MAX_DRAWN_GLYPHS {
            break;
        }
        count = (count as f64 * 0.95 * MAX_DRAWN_GLYPHS as f64 / placed.nodes.len() as f64) as usize;
        placed = sample(count.max(1));
    }
    placed.nodes.truncate(MAX_DRAWN_GLYPHS);
    placed
}
