//! Hex-dominant meshes from an integer parameterization (paper §3.2, Fig. 7).
//!
//! The paper meshes the integer grid points of the parameterization through an intermediate tet mesh whose tets are
//! merged into hexahedra. This module takes the grid's cells directly: the tet mesh is cut by the integer grid
//! planes of each tet's chart ([`cut`], exact arithmetic), the pieces of one cell are joined across tet faces
//! ([`cells`]), a cell that is one whole box with a good scaled Jacobian becomes a hexahedron (its eight grid points),
//! and the rest is filled by cones from one apex per cell or per piece, with pyramids where they meet hexahedra
//! ([`assemble`]). The mesh covers the tet mesh's volume, conforms by construction (checked independently by
//! [`MixedMesh::check`]), and every element is positive. See docs/method.md, "Hex-dominant meshes".

mod assemble;
mod cells;
mod cut;

pub use assemble::AssemblyStats;

use crate::geometry::mesh::TetMesh;
use crate::geometry::mixed::MixedMesh;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The default cell size of the integer grid for meshing, times the tet mesh's mean edge length: chosen on the
/// benchmark suite (docs/benchmarks.md), where half the mean edge gives the largest share of hexahedra at a
/// minimum scaled Jacobian above 0.3 (cells smaller than a tet are whole boxes wherever the map is smooth; coarser
/// cells meet the boundary and the singular edges in more places).
pub const DEFAULT_SIZE_FACTOR: f64 = 0.5;

/// [`DEFAULT_SIZE_FACTOR`] × the mesh's mean edge length.
pub fn default_size(mesh: &TetMesh) -> f64 {
    DEFAULT_SIZE_FACTOR * crate::field::analysis::mean_edge_length(mesh)
}

/// Options of [`hex_dominant`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HexDominantParams {
    /// A whole cell becomes a hexahedron only if its scaled Jacobian is at least this.
    pub min_scaled_jacobian: f64,
    /// Parameter values within this of an integer are set to it before cutting (fewer slivers at the grid planes).
    pub snap: f64,
}

/// The default [`HexDominantParams::snap`], 1/16 of a cell: chosen on the benchmark suite (docs/benchmarks.md, eleven
/// models), where it gives a larger share of the volume in hexahedra than 1/64 on nine of them — most on the CAD
/// parts, where thin slices of cells between the grid planes and nearby values fail to be boxes — and a smaller one
/// on two (fandisk_20k, cube_cyl); coarser snaps stop gaining. The scaled Jacobian is still checked per hexahedron.
pub const DEFAULT_SNAP: f64 = 1.0 / 16.0;

impl Default for HexDominantParams {
    fn default() -> Self {
        HexDominantParams { min_scaled_jacobian: 0.3, snap: DEFAULT_SNAP }
    }
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum HexDominantError {
    #[error("the parameterization has {found} tets' values for a mesh of {expected} tets")]
    WrongLength { found: usize, expected: usize },
    #[error("parameter values beyond ±4096 cells or not finite: use a larger --size")]
    OutOfRange,
    #[error("the integer grid could not be cut through tet {0} (an inconsistent parameterization)")]
    Cut(u32),
    #[error("{0}")]
    Inconsistent(String),
}

/// Histogram of angles in degrees, 18 bins of 10° from 0° to 180°.
pub type AngleHistogram = [u64; 18];

/// What [`hex_dominant`] made (Fig. 7's figures and the validity check).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HexDominantReport {
    pub hexahedra: usize,
    pub prisms: usize,
    pub pyramids: usize,
    pub tetrahedra: usize,
    pub vertices: usize,
    /// Share of the mesh's volume in hexahedra.
    pub hex_volume_share: f64,
    /// The mesh's volume and the tet mesh's.
    pub volume: f64,
    pub input_volume: f64,
    pub hex_min_scaled_jacobian: f64,
    pub hex_median_scaled_jacobian: f64,
    /// Scaled Jacobian of the hexahedra: 10 bins of 0.1 from 0 to 1 (values below 0 in the first).
    pub hex_scaled_jacobian_histogram: [u64; 10],
    /// Corner angles of the triangle faces and of the quad faces (each face once).
    pub triangle_angles: AngleHistogram,
    pub quad_angles: AngleHistogram,
    /// The independent check ([`MixedMesh::check`]).
    pub inverted: usize,
    pub overshared_faces: usize,
    pub nonconforming_quads: usize,
    pub open_boundary_edges: usize,
    /// Cells met by the cut.
    pub cells: usize,
    /// How the cells went: whole boxes offered as hexahedra, those turned into cones and why, cells filled by cones
    /// and by pieces, cones, joins, rounds ([`AssemblyStats`]; its keys sit beside these in JSON).
    #[serde(flatten)]
    pub assembly: AssemblyStats,
    /// Interior faces whose two tets' values differ by no exact cube rotation and integer translation.
    pub inconsistent_faces: usize,
    /// Where the volume that is not in hexahedra lies, by cause.
    pub volume_loss: VolumeLoss,
}

/// The volume of the cells that did not become hexahedra, by cause, as shares of all cells' volume (world units):
/// where a study of the hex share starts. Each cell counts once: a cell holding part of an inverted tet under
/// `flipped`, any other by how it started (not a box, at the boundary or inside; a box of too low a scaled Jacobian)
/// or why it was demoted.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VolumeLoss {
    /// Cells holding part of a tet that the parameterization inverts (negative parameter volume once its values are
    /// snapped, as the cut sees it).
    pub flipped: f64,
    /// Other cells that are not whole boxes, touching the boundary and inside.
    pub boundary_not_box: f64,
    pub interior_not_box: f64,
    /// Whole boxes whose scaled Jacobian is below the threshold.
    pub low_jacobian: f64,
    /// Hexahedron candidates turned into cones, by the first reason: beside a cell of pieces, a face not reaching
    /// the other side as one quad, a vertex of a neighbouring cone left on an edge (a crack), joined to a
    /// neighbouring cone that is not star-shaped.
    pub demoted_beside_pieces: f64,
    pub demoted_face_not_quad: f64,
    pub demoted_crack: f64,
    pub demoted_joined: f64,
}

/// A hex-dominant mesh and its report.
#[derive(Debug, Clone)]
pub struct HexDominant {
    pub mesh: MixedMesh,
    pub report: HexDominantReport,
}

/// The hex-dominant mesh of `mesh` from an integer parameterization's corner values `uvw` (`[n_t]`, per tet its four
/// corners' `(u, v, w)` in the tet's vertex order, in cells: the grid's integer planes are the hexahedra's faces).
pub fn hex_dominant(
    mesh: &TetMesh,
    uvw: &[[DVec3; 4]],
    params: &HexDominantParams,
) -> Result<HexDominant, HexDominantError> {
    if uvw.len() != mesh.tets.len() {
        return Err(HexDominantError::WrongLength { found: uvw.len(), expected: mesh.tets.len() });
    }
    let fixed = cut::quantize(uvw, params.snap.clamp(0.0, 0.25)).ok_or(HexDominantError::OutOfRange)?;
    let pieces = cut::cut_mesh(mesh, &fixed).map_err(|f| HexDominantError::Cut(f.tet))?;
    let charts = cells::face_charts(mesh, &fixed);
    let inconsistent_faces =
        (0..mesh.face_count()).filter(|&f| !mesh.is_boundary_face(f) && charts[f].is_none()).count();
    let polys = cells::polygons(&pieces).map_err(HexDominantError::Inconsistent)?;
    let cells = cells::cells(mesh, &pieces, &polys, &charts);
    let probe = MixedMesh { vertices: pieces.positions.clone(), ..MixedMesh::default() };
    const PART: u32 = 1024;
    let n = cells.pieces.len() as u32;
    let parts: Vec<std::ops::Range<u32>> = (0..n.div_ceil(PART)).map(|k| k * PART..((k + 1) * PART).min(n)).collect();
    // Per cell its first kind, and whether it is a whole box (whatever its scaled Jacobian).
    let starts: Vec<(assemble::Kind, bool)> = crate::parallel::map_parts(parts, |_, range| {
        range
            .map(|c| match cells::box_corners(&pieces, &polys, &cells, c) {
                Some(h) if probe.hex_scaled_jacobian(&h) >= params.min_scaled_jacobian => {
                    (assemble::Kind::Hex(h), true)
                }
                Some(_) => (assemble::Kind::Cone, true),
                None => (assemble::Kind::Cone, false),
            })
            .collect::<Vec<_>>()
    })
    .into_iter()
    .flatten()
    .collect();
    let boxes: Vec<bool> = starts.iter().map(|s| s.1).collect();
    let input = assemble::Input { cut: &pieces, polys: &polys, cells: &cells };
    let (out, stats, fates) = assemble::assemble(&input, starts.into_iter().map(|s| s.0).collect());
    let loss = volume_loss(&pieces, &polys, &cells, &boxes, &fates);
    let mut report = report(&out, mesh.total_volume, cells.pieces.len(), stats, inconsistent_faces);
    report.volume_loss = loss;
    Ok(HexDominant { mesh: out, report })
}

/// [`VolumeLoss`] of the cells' fates: each cell's world volume (its pieces', fanned from their mean vertex) under
/// its first cause.
fn volume_loss(
    pieces: &cut::Cut,
    polys: &cells::Polygons,
    cells: &cells::Cells,
    boxes: &[bool],
    fates: &assemble::Fates,
) -> VolumeLoss {
    // Inverted as the cut sees it (the snapped fixed-point values), as `cells::box_corners` judges boxes.
    let flipped_tet: Vec<bool> = pieces.orientation.iter().map(|&o| o < 0).collect();
    // A cell touches the boundary when one of its polygons has a single holder.
    let mut on_boundary = vec![false; cells.pieces.len()];
    for holders in &polys.holders {
        if let [Some(h), None] = *holders {
            on_boundary[cells.of_piece[h.0 as usize] as usize] = true;
        }
    }
    let positions = &pieces.positions;
    let mut loss = VolumeLoss::default();
    let mut total = 0.0;
    for (c, cell_pieces) in cells.pieces.iter().enumerate() {
        let mut volume = 0.0;
        let mut flipped = false;
        for &p in cell_pieces {
            let piece = pieces.piece(p);
            flipped |= flipped_tet[piece.tet as usize];
            let mean = piece.vertices.iter().map(|v| positions[v.id as usize]).sum::<DVec3>()
                / piece.vertices.len().max(1) as f64;
            let mut signed = 0.0;
            for face in piece.faces {
                let corners = piece.corners(face);
                let a = positions[piece.vertices[corners[0] as usize].id as usize] - mean;
                for w in corners[1..].windows(2) {
                    let b = positions[piece.vertices[w[0] as usize].id as usize] - mean;
                    let d = positions[piece.vertices[w[1] as usize].id as usize] - mean;
                    signed += a.dot(b.cross(d)) / 6.0;
                }
            }
            volume += signed.abs();
        }
        total += volume;
        let slot = match (fates.kinds[c], fates.demoted[c]) {
            (assemble::Kind::Hex(_), _) => continue,
            _ if flipped => &mut loss.flipped,
            (_, Some(assemble::Demotion::BesidePieces)) => &mut loss.demoted_beside_pieces,
            (_, Some(assemble::Demotion::FaceNotQuad)) => &mut loss.demoted_face_not_quad,
            (_, Some(assemble::Demotion::Crack)) => &mut loss.demoted_crack,
            (_, Some(assemble::Demotion::Joined)) => &mut loss.demoted_joined,
            _ if boxes[c] => &mut loss.low_jacobian,
            _ if on_boundary[c] => &mut loss.boundary_not_box,
            _ => &mut loss.interior_not_box,
        };
        *slot += volume;
    }
    if total > 0.0 {
        for v in [
            &mut loss.flipped,
            &mut loss.boundary_not_box,
            &mut loss.interior_not_box,
            &mut loss.low_jacobian,
            &mut loss.demoted_beside_pieces,
            &mut loss.demoted_face_not_quad,
            &mut loss.demoted_crack,
            &mut loss.demoted_joined,
        ] {
            *v /= total;
        }
    }
    loss
}

fn angle_bin(h: &mut AngleHistogram, a: DVec3, b: DVec3) {
    let (la, lb) = (a.length(), b.length());
    if la > 0.0 && lb > 0.0 {
        let c = (a.dot(b) / (la * lb)).clamp(-1.0, 1.0);
        let degrees = libm::acos(c).to_degrees();
        h[((degrees / 10.0) as usize).min(17)] += 1;
    }
}

/// The hexahedra's volume and scaled-Jacobian histogram, and the corner angles of the triangle and the quad faces.
fn distributions(mesh: &MixedMesh) -> (f64, [u64; 10], AngleHistogram, AngleHistogram) {
    let hex_volume: f64 = mesh.hexahedra.iter().map(|h| mesh.hex_volume(h)).sum();
    let mut sj = [0u64; 10];
    for h in &mesh.hexahedra {
        let s = mesh.hex_scaled_jacobian(h);
        sj[((s.max(0.0) * 10.0) as usize).min(9)] += 1;
    }
    let (mut tri, mut quad) = ([0u64; 18], [0u64; 18]);
    for f in mesh.faces() {
        let p: Vec<DVec3> = f.iter().map(|&i| mesh.vertices[i as usize]).collect();
        let n = p.len();
        let h = if n == 3 { &mut tri } else { &mut quad };
        for k in 0..n {
            angle_bin(h, p[(k + 1) % n] - p[k], p[(k + n - 1) % n] - p[k]);
        }
    }
    (hex_volume, sj, tri, quad)
}

fn report(
    mesh: &MixedMesh,
    input_volume: f64,
    cells: usize,
    stats: AssemblyStats,
    inconsistent_faces: usize,
) -> HexDominantReport {
    // The check and the distributions, side by side where there are threads.
    let (v, (hex_volume, sj, tri, quad)) = crate::parallel::join(|| mesh.check(), || distributions(mesh));
    HexDominantReport {
        hexahedra: mesh.hexahedra.len(),
        prisms: mesh.prisms.len(),
        pyramids: mesh.pyramids.len(),
        tetrahedra: mesh.tetrahedra.len(),
        vertices: mesh.vertices.len(),
        hex_volume_share: if v.volume > 0.0 { hex_volume / v.volume } else { 0.0 },
        volume: v.volume,
        input_volume,
        hex_min_scaled_jacobian: v.hex_min_scaled_jacobian,
        hex_median_scaled_jacobian: v.hex_median_scaled_jacobian,
        hex_scaled_jacobian_histogram: sj,
        triangle_angles: tri,
        quad_angles: quad,
        inverted: v.inverted,
        overshared_faces: v.overshared_faces,
        nonconforming_quads: v.nonconforming_quads,
        open_boundary_edges: v.open_boundary_edges,
        cells,
        assembly: stats,
        inconsistent_faces,
        volume_loss: VolumeLoss::default(),
    }
}
