//! The page's scene: a tet mesh, the latest field the solver sent, and what the user picked and clipped — and the
//! flat buffers the renderer draws of them ([`crate::viewer::views`] shapes). No GPU or browser dependency: the
//! web adapter owns one `Scene` and passes its buffers to the renderer.

use crate::field::analysis::{self, SingularEdge, SingularGraph, SingularKind};
use crate::field::sh::Sh9;
use crate::geometry::mesh::TetMesh;
use crate::viewer::camera::Viewport;
use crate::viewer::lic::{self, BoundaryLic};
use crate::viewer::placement::{self, GlyphPlacement};
use crate::viewer::views::{self, ClipPlane};
use glam::{DMat3, DVec3, Vec3};
use thiserror::Error;

/// Boundary crosses drawn at most.
pub const MAX_CROSSES: usize = 1000;
/// Streamline seeds kept (the oldest is dropped).
pub const MAX_SEEDS: usize = 12;

/// What the scene cannot take.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SceneError {
    #[error("the field has {frames} frames and {sh} coefficient vectors for {nodes} face nodes")]
    FieldSize { frames: usize, sh: usize, nodes: usize },
    #[error("{0} numbers are not whole singular edges (four each)")]
    SingularLayout(usize),
    #[error("{0} is not a singular edge type (0, 1 or 2)")]
    SingularKind(f64),
    #[error("singular edge vertex {value} is not one of the mesh's {vertices} vertices")]
    SingularVertex { value: f64, vertices: usize },
    #[error("{0} numbers are not whole cube glyphs (thirteen each)")]
    CubeLayout(usize),
    #[error("{values} parameter values for {tets} tets (twelve each)")]
    UvwLayout { values: usize, tets: usize },
    #[error("the clipping plane needs an axis 0–2 and a finite position, not {axis}, {fraction}")]
    ClipPlane { axis: u32, fraction: f64 },
    #[error("{values} LIC values at level {level} for {faces} boundary faces")]
    LicLayout { values: usize, level: u32, faces: usize },
}

/// How streamlines are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StreamlineStyle {
    /// Screen-space ribbons over everything (with the singular edges).
    #[default]
    Ribbons,
    /// Lit tubes, depth-tested (paper Fig. 5).
    Tubes,
    /// Not drawn: the singular edges alone (paper Fig. 6).
    Hidden,
}

impl StreamlineStyle {
    /// `"ribbons"`, `"tubes"` or `"hidden"`.
    pub fn from_name(name: &str) -> Option<StreamlineStyle> {
        match name {
            "ribbons" => Some(StreamlineStyle::Ribbons),
            "tubes" => Some(StreamlineStyle::Tubes),
            "hidden" => Some(StreamlineStyle::Hidden),
            _ => None,
        }
    }
}

/// What the glyph layer shows.
#[derive(Debug, Clone, PartialEq)]
pub enum Glyphs {
    /// A cube at a sample of face nodes, rotated by the node's frame (Fig. 1, first row).
    FaceNodes,
    /// Cubes at the integer points of the field's parameterization (Fig. 1, second row): the latest instances the
    /// worker sent (`[13 n]`, [`crate::viewer::views::parameterization_cubes`]; empty until the first arrives).
    Parameterization { instances: Vec<f32> },
}

/// A tet mesh and the latest field on it, as the page shows them.
pub struct Scene {
    mesh: TetMesh,
    warnings: Vec<String>,
    /// The latest field: rotations `[9 n_f]` row-major (columns = axes), as matrices, and band-4 coefficients.
    frames: Vec<f64>,
    rotations: Vec<DMat3>,
    sh: Vec<Sh9>,
    converged: bool,
    /// Where glyphs go, and the face nodes that carry one.
    placement: GlyphPlacement,
    glyph_nodes: Vec<u32>,
    mean_edge: f64,
    /// What the glyph layer shows.
    glyphs: Glyphs,
    /// The latest parameterization's corner values, `[12 n_t]` (per tet its four corners' `(u, v, w)`), for the
    /// checkerboard; empty when none came.
    uvw: Vec<f32>,
    /// Boundary faces (indices into `boundary_faces`) that carry a cross.
    cross_faces: Vec<u32>,
    glyph_size: f32,
    center: Vec3,
    radius: f32,
    /// The converged field's singular edges (`None` until known) and their graph.
    singular: Option<Vec<SingularEdge>>,
    singular_graph: SingularGraph,
    /// Streamline seeds clicked by the user, and those spread on the clipping plane, each with the tet holding it
    /// (located once: streamlines are traced again from them with every field); the model's centre's tet.
    seeds: Vec<(DVec3, usize)>,
    plane_seeds: Vec<(DVec3, usize)>,
    centre_tet: Option<usize>,
    streamlines: StreamlineStyle,
    /// The field's line integral convolution on the boundary (paper Fig. 4), as the worker computed it.
    lic: Option<BoundaryLic>,
    /// The face node whose descriptor function is shown.
    descriptor_node: Option<usize>,
    /// The clipping plane and the tets it keeps.
    clip: Option<(ClipPlane, Vec<bool>)>,
    /// A hex-dominant mesh of the model, shown in place of the section when present.
    hex_dominant: Option<crate::geometry::mixed::MixedMesh>,
}

impl Scene {
    /// A scene of `mesh` with the identity field (the warnings are those of whatever made the mesh).
    pub fn new(mesh: TetMesh, warnings: Vec<String>) -> Scene {
        let (lo, hi) = mesh.bounds();
        let n = mesh.face_count();
        let nb = mesh.boundary_faces.len();
        let mean_edge = analysis::mean_edge_length(&mesh);
        let mut scene = Scene {
            center: ((lo + hi) * 0.5).as_vec3(),
            radius: ((hi - lo).length() * 0.5).max(1e-30) as f32,
            placement: GlyphPlacement::default(),
            glyph_nodes: Vec::new(),
            mean_edge,
            glyphs: Glyphs::FaceNodes,
            uvw: Vec::new(),
            cross_faces: (0..nb).step_by(nb.div_ceil(MAX_CROSSES).max(1)).map(|i| i as u32).collect(),
            glyph_size: (0.4 * mean_edge) as f32,
            frames: (0..n).flat_map(|_| [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]).collect(),
            rotations: vec![DMat3::IDENTITY; n],
            sh: vec![crate::field::sh::REFERENCE; n],
            converged: false,
            mesh,
            warnings,
            singular: None,
            singular_graph: SingularGraph::default(),
            seeds: Vec::new(),
            plane_seeds: Vec::new(),
            centre_tet: None,
            streamlines: StreamlineStyle::Ribbons,
            lic: None,
            descriptor_node: None,
            clip: None,
            hex_dominant: None,
        };
        scene.place_glyphs();
        scene.centre_tet = analysis::locate_point(&scene.mesh, scene.center.as_dvec3());
        scene
    }

    /// Chooses the glyph nodes of the current placement and sizes the cubes to their spacing.
    fn place_glyphs(&mut self) {
        let plane = self.clip.as_ref().map(|(p, _)| *p);
        let placed = placement::place(&self.mesh, self.placement, plane, self.mean_edge);
        self.glyph_nodes = placed.nodes;
        let size = match self.placement {
            GlyphPlacement::All => 0.4 * self.mean_edge,
            _ => (0.4 * placed.spacing).min(4.0 * self.mean_edge),
        };
        self.glyph_size = size as f32;
    }

    /// Where frame glyphs go ([`GlyphPlacement`]).
    pub fn set_glyph_placement(&mut self, placement: GlyphPlacement) {
        self.placement = placement;
        self.place_glyphs();
    }

    /// How streamlines are drawn.
    pub fn set_streamline_style(&mut self, style: StreamlineStyle) {
        self.streamlines = style;
    }

    /// Seeds about `count` streamlines on a plane — `at` = (axis 0–2, position as a fraction of the bounding box), or
    /// the clipping plane, or the mid-height plane — at interior face nodes within half a spacing of it, spread
    /// evenly; `count = 0` removes them. Returns the seeds placed.
    pub fn seed_plane(&mut self, count: usize, at: Option<(u32, f64)>) -> usize {
        self.plane_seeds.clear();
        if count > 0 {
            let plane = match at {
                Some((axis, fraction)) if axis <= 2 && fraction.is_finite() => Some(self.plane_at(axis, fraction)),
                _ => self.clip.as_ref().map(|(p, _)| *p),
            };
            let placed = placement::place(&self.mesh, GlyphPlacement::Plane { count }, plane, self.mean_edge);
            self.plane_seeds = placed
                .nodes
                .iter()
                .map(|&f| f as usize)
                .filter(|&f| !self.mesh.is_boundary_face(f))
                .map(|f| (self.mesh.face_center(f), self.mesh.face_tets[f][0] as usize))
                .collect();
        }
        self.plane_seeds.len()
    }

    /// The field's LIC on the boundary as the worker computed it ([`lic::boundary_lic`]), or none; a texture that
    /// does not fit this mesh is refused and the scene is unchanged.
    pub fn set_lic(&mut self, texture: Option<BoundaryLic>) -> Result<(), SceneError> {
        if let Some(t) = &texture {
            let faces = self.mesh.boundary_faces.len();
            if t.level == 0
                || t.values.len() != 2 * lic::samples_per_face(t.level) * faces
                || t.normal_axes.len() != faces
            {
                return Err(SceneError::LicLayout { values: t.values.len(), level: t.level, faces });
            }
        }
        self.lic = texture;
        Ok(())
    }

    /// The LIC as coloured triangles `[27 n]` on the kept side of the clipping plane (empty without one).
    pub fn lic_triangles(&self) -> Vec<f32> {
        match &self.lic {
            Some(t) => lic::lic_triangles(&self.mesh, t, self.clip.as_ref().map(|(_, k)| &k[..])),
            None => Vec::new(),
        }
    }

    pub fn mesh(&self) -> &TetMesh {
        &self.mesh
    }

    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The shown frames, `[9 n_f]` row-major.
    pub fn frames(&self) -> &[f64] {
        &self.frames
    }

    pub fn glyph_count(&self) -> usize {
        self.glyph_nodes.len()
    }

    pub fn seed_count(&self) -> usize {
        self.seeds.len()
    }

    /// The converged field's singular graph (all zero before it converges).
    pub fn singular_graph(&self) -> SingularGraph {
        self.singular_graph
    }

    /// The viewport of a `width × height` canvas framing this model.
    pub fn viewport(&self, width: u32, height: u32) -> Viewport {
        Viewport { width, height, center: self.center, radius: self.radius }
    }

    /// Takes the latest field: `frames` `[9 n_f]` (row-major rotations), `sh` `[9 n_f]`, whether the solver has
    /// converged, and, for a converged field, optionally its singular edges as `[4 k]` ([`singular_edges_from_flat`]:
    /// what the solver's worker computed; otherwise [`Scene::overlay_segments`] finds them). Returns
    /// whether the overlays (singular edges, streamlines) changed. On error the scene is unchanged.
    pub fn set_field(
        &mut self,
        frames: Vec<f64>,
        sh: &[f64],
        converged: bool,
        singular: Option<&[f64]>,
    ) -> Result<bool, SceneError> {
        let n = self.mesh.face_count();
        if frames.len() != 9 * n || sh.len() != 9 * n {
            return Err(SceneError::FieldSize { frames: frames.len() / 9, sh: sh.len() / 9, nodes: n });
        }
        let given = match (converged, singular) {
            (true, Some(flat)) => Some(singular_edges_from_flat(flat, self.mesh.vertices.len())?),
            _ => None,
        };
        self.rotations = frames
            .chunks_exact(9)
            .map(|r| DMat3::from_cols_array(&[r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]]))
            .collect();
        self.sh = sh.chunks_exact(9).map(|c| std::array::from_fn(|k| c[k])).collect();
        self.frames = frames;
        let newly_converged = converged && !self.converged;
        self.converged = converged;
        if newly_converged || !converged {
            self.singular = given;
        }
        Ok(newly_converged || !self.seeds.is_empty() || !self.plane_seeds.is_empty())
    }

    /// Face nodes on the kept side of the clipping plane (all without one).
    fn face_kept(&self) -> Option<Vec<bool>> {
        self.clip.as_ref().map(|(_, kept)| views::face_kept(&self.mesh, kept))
    }

    /// Shows frames at face nodes or the parameterization's cubes (keeping the last cubes given).
    pub fn set_glyph_mode(&mut self, cubes: bool) {
        match (&self.glyphs, cubes) {
            (Glyphs::FaceNodes, true) => self.glyphs = Glyphs::Parameterization { instances: Vec::new() },
            (Glyphs::Parameterization { .. }, false) => self.glyphs = Glyphs::FaceNodes,
            _ => {}
        }
    }

    /// The latest parameterization: its cubes (`[13 n]`; shown when the glyph layer shows cubes) and its corner values
    /// (`[12 n_t]`, for [`Scene::checker_triangles`]; or empty). On a bad layout the scene is unchanged.
    pub fn set_parameterization(&mut self, instances: Vec<f32>, uvw: Vec<f32>) -> Result<(), SceneError> {
        if !instances.len().is_multiple_of(13) {
            return Err(SceneError::CubeLayout(instances.len()));
        }
        if !uvw.is_empty() && uvw.len() != 12 * self.mesh.tets.len() {
            return Err(SceneError::UvwLayout { values: uvw.len(), tets: self.mesh.tets.len() });
        }
        if let Glyphs::Parameterization { instances: shown } = &mut self.glyphs {
            *shown = instances;
        }
        self.uvw = uvw;
        Ok(())
    }

    /// The parameterization's checkerboard (paper Fig. 1's map seen on the surface): the boundary faces of the kept
    /// tets and, with a clipping plane, the faces between kept and removed tets, each with its tet's corner values —
    /// triangles `[27 n]` (per corner: position, outward normal, `(u, v, w)`) for a shader that draws
    /// `cos(πu)·cos(πv)·cos(πw)`. Empty before a parameterization came.
    pub fn checker_triangles(&self) -> Vec<f32> {
        if self.uvw.is_empty() {
            return Vec::new();
        }
        let kept = |t: u32| t != crate::geometry::mesh::NO_TET && self.clip.as_ref().is_none_or(|(_, k)| k[t as usize]);
        let mut out = Vec::new();
        for (f, &[a, b]) in self.mesh.face_tets.iter().enumerate() {
            let tet = match (kept(a), kept(b)) {
                (true, false) => a,
                (false, true) => b,
                _ => continue,
            };
            let t = tet as usize;
            let corners = self.mesh.tets[t];
            let centroid = corners.iter().map(|&v| self.mesh.vertices[v as usize]).sum::<DVec3>() / 4.0;
            let face = self.mesh.faces[f];
            let [p, q, r] = face.map(|v| self.mesh.vertices[v as usize]);
            let mut n = (q - p).cross(r - p).normalize_or_zero();
            let order = if n.dot(p - centroid) < 0.0 {
                n = -n;
                [0, 2, 1]
            } else {
                [0, 1, 2]
            };
            for k in order {
                let v = face[k];
                let local = corners.iter().position(|&w| w == v).unwrap_or(0);
                out.extend_from_slice(&self.mesh.vertices[v as usize].as_vec3().to_array());
                out.extend_from_slice(&n.as_vec3().to_array());
                out.extend_from_slice(&self.uvw[12 * t + 3 * local..12 * t + 3 * local + 3]);
            }
        }
        out
    }

    pub fn glyphs(&self) -> &Glyphs {
        &self.glyphs
    }

    /// Glyph instances `[13 n]`: per glyph its centre, its three axes (columns of the frame) and its size; on the
    /// kept side of the clipping plane only.
    pub fn glyph_instances(&self) -> Vec<f32> {
        if let Glyphs::Parameterization { instances } = &self.glyphs {
            return match &self.clip {
                None => instances.clone(),
                Some((plane, _)) => instances
                    .chunks_exact(13)
                    .filter(|g| plane.keeps(DVec3::new(g[0] as f64, g[1] as f64, g[2] as f64)))
                    .flatten()
                    .copied()
                    .collect(),
            };
        }
        let kept = self.face_kept();
        let mut data = Vec::with_capacity(13 * self.glyph_nodes.len());
        for &i in &self.glyph_nodes {
            let i = i as usize;
            if kept.as_ref().is_some_and(|k| !k[i]) {
                continue;
            }
            data.extend_from_slice(&self.mesh.face_center(i).as_vec3().to_array());
            let r = self.rotations[i];
            for axis in [r.x_axis, r.y_axis, r.z_axis] {
                data.extend_from_slice(&axis.as_vec3().to_array());
            }
            data.push(self.glyph_size);
        }
        data
    }

    /// The field on the boundary as crosses (segments `[12 n]`, paper Fig. 4), on the kept side only.
    pub fn cross_segments(&self) -> Vec<f32> {
        let kept = self.face_kept();
        let faces: Vec<u32> = self
            .cross_faces
            .iter()
            .copied()
            .filter(|&b| kept.as_ref().is_none_or(|k| k[self.mesh.boundary_faces[b as usize] as usize]))
            .collect();
        let size = 1.5 * self.glyph_size as f64;
        views::boundary_crosses(&self.mesh, &faces, |f| self.rotations[f], size, 0.002 * self.radius as f64)
    }

    /// The picked node's descriptor function (coloured triangles `[27 n]`, paper Fig. 2; empty without a pick).
    pub fn descriptor_triangles(&self) -> Vec<f32> {
        match self.descriptor_node {
            Some(node) => {
                views::descriptor_glyph(self.mesh.face_center(node), &self.sh[node], 4.0 * self.glyph_size as f64, 24)
            }
            None => Vec::new(),
        }
    }

    /// Shows a hex-dominant mesh of the model (its elements in place of the section), or none.
    pub fn set_hex_dominant(&mut self, mesh: Option<crate::geometry::mixed::MixedMesh>) {
        self.hex_dominant = mesh;
    }

    pub fn hex_dominant(&self) -> Option<&crate::geometry::mixed::MixedMesh> {
        self.hex_dominant.as_ref()
    }

    /// The section by the clipping plane coloured by the residual `E_s(T)` (coloured triangles `[27 n]`; empty
    /// without a plane); with a hex-dominant mesh, its elements (all, or those the plane keeps), shrunk slightly and
    /// coloured by type.
    pub fn section_triangles(&self) -> Vec<f32> {
        if let Some(h) = &self.hex_dominant {
            return views::mixed_elements(h, self.clip.as_ref().map(|c| c.0), 0.85);
        }
        match &self.clip {
            Some((plane, _)) => {
                let residuals = crate::field::energy::tet_smoothness_residuals(&self.mesh, &self.sh);
                views::section(&self.mesh, &residuals, *plane).0
            }
            None => Vec::new(),
        }
    }

    /// Singular edges (once converged; found here unless the field brought them) and streamlines (from the centre
    /// once converged, and from every clicked seed), as segments `[12 n]`.
    pub fn overlay_segments(&mut self) -> Vec<f32> {
        let mut segments = Vec::new();
        let mesh = &self.mesh;
        if self.converged {
            let rotations = &self.rotations;
            let singular = self.singular.get_or_insert_with(|| analysis::find_singular_edges(mesh, rotations));
            self.singular_graph = analysis::summarize_singular_graph(mesh, singular);
            views::singular_segments(mesh, singular, &mut segments);
        }
        if self.streamlines == StreamlineStyle::Ribbons {
            for (seed, tet) in self.streamline_seeds() {
                let lines = analysis::trace_streamlines_from(mesh, &self.rotations, seed, tet, &Default::default());
                views::streamline_segments(&lines, &mut segments);
            }
        }
        segments
    }

    /// Where streamlines start, with their tets: the centre once converged (when it lies inside the model), the
    /// plane's seeds and every clicked seed.
    fn streamline_seeds(&self) -> Vec<(DVec3, usize)> {
        let centre = match (self.converged && self.plane_seeds.is_empty(), self.centre_tet) {
            (true, Some(t)) => Some((self.center.as_dvec3(), t)),
            _ => None,
        };
        centre.into_iter().chain(self.plane_seeds.iter().copied()).chain(self.seeds.iter().copied()).collect()
    }

    /// The streamlines as lit tubes (coloured triangles `[27 n]`, paper Fig. 5) when they are drawn as tubes; empty
    /// otherwise.
    pub fn tube_triangles(&self) -> Vec<f32> {
        let mut out = Vec::new();
        if self.streamlines == StreamlineStyle::Tubes {
            for (seed, tet) in self.streamline_seeds() {
                let lines =
                    analysis::trace_streamlines_from(&self.mesh, &self.rotations, seed, tet, &Default::default());
                views::streamline_tubes(&lines, 0.12 * self.mean_edge, 6, 2, &mut out);
            }
        }
        out
    }

    /// A pick along the segment `near → far` (a pixel's ray): the first shown boundary or section face it crosses
    /// becomes the descriptor's node and a point just inside it a streamline seed. Returns the face node and the
    /// hit point, or `None` when the ray misses the model (nothing changes then).
    pub fn pick(&mut self, near: DVec3, far: DVec3) -> Option<(usize, DVec3)> {
        let kept = self.clip.as_ref().map(|(_, k)| &k[..]);
        let (t, face) = views::pick(&self.mesh, near, far - near, kept)?;
        let hit = near.lerp(far, t);
        let tet = views::tet_behind(&self.mesh, face, kept);
        self.seeds.push((views::inside_point(&self.mesh, tet, hit), tet));
        if self.seeds.len() > MAX_SEEDS {
            self.seeds.remove(0);
        }
        self.descriptor_node = Some(face);
        Some((face, hit))
    }

    /// Removes the clicked seeds and the descriptor.
    pub fn clear_picks(&mut self) {
        self.seeds.clear();
        self.descriptor_node = None;
    }

    /// Clips the view: keeps the tets whose centroid lies below `fraction` ∈ [0, 1] of the bounding box along
    /// `axis` (0, 1, 2 = x, y, z); `None` shows the whole model again.
    pub fn set_clip(&mut self, plane: Option<(u32, f64)>) -> Result<(), SceneError> {
        self.clip = match plane {
            Some((axis, fraction)) if axis > 2 || !fraction.is_finite() => {
                return Err(SceneError::ClipPlane { axis, fraction })
            }
            Some((axis, fraction)) => {
                let plane = self.plane_at(axis, fraction);
                let (_, kept) = views::section(&self.mesh, &[], plane);
                Some((plane, kept))
            }
            None => None,
        };
        if matches!(self.placement, GlyphPlacement::Plane { .. }) {
            self.place_glyphs();
        }
        Ok(())
    }

    /// The plane at `fraction` ∈ [0, 1] of the bounding box along `axis` (0, 1, 2 = x, y, z).
    fn plane_at(&self, axis: u32, fraction: f64) -> ClipPlane {
        let (lo, hi) = self.mesh.bounds();
        let a = axis.min(2) as usize;
        ClipPlane { axis: a, offset: lo[a] + fraction.clamp(0.0, 1.0) * (hi[a] - lo[a]) }
    }

    /// Whether a clipping plane is set.
    pub fn is_clipped(&self) -> bool {
        self.clip.is_some()
    }
}

/// Singular edges from the solver's `[4 k]` layout (two vertex indices, the angle and the
/// [`crate::field::analysis::SingularKind::code`] each), checked against the mesh's vertex count.
pub fn singular_edges_from_flat(flat: &[f64], vertices: usize) -> Result<Vec<SingularEdge>, SceneError> {
    if !flat.len().is_multiple_of(4) {
        return Err(SceneError::SingularLayout(flat.len()));
    }
    let vertex = |value: f64| {
        (value >= 0.0 && value.fract() == 0.0 && value < vertices as f64)
            .then_some(value as u32)
            .ok_or(SceneError::SingularVertex { value, vertices })
    };
    let kind = |code: f64| {
        (code.fract() == 0.0 && (0.0..256.0).contains(&code))
            .then(|| SingularKind::from_code(code as u8))
            .flatten()
            .ok_or(SceneError::SingularKind(code))
    };
    flat.chunks_exact(4)
        .map(|c| Ok(SingularEdge { edge: [vertex(c[0])?, vertex(c[1])?], angle: c[2], kind: kind(c[3])? }))
        .collect()
}

/// The inverse of [`singular_edges_from_flat`].
pub fn singular_edges_to_flat(edges: &[SingularEdge]) -> Vec<f64> {
    edges.iter().flat_map(|e| [f64::from(e.edge[0]), f64::from(e.edge[1]), e.angle, f64::from(e.kind.code())]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::viewer::camera::OrbitCamera;

    fn box_scene() -> Scene {
        let raw = crate::generate::box_mesh([6, 5, 4], DVec3::ZERO, DVec3::new(1.2, 1.0, 0.8));
        Scene::new(raw.build().expect("box mesh").0, Vec::new())
    }

    fn identity_field(n: usize) -> (Vec<f64>, Vec<f64>) {
        let frames = (0..n).flat_map(|_| [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]).collect();
        (frames, crate::field::sh::REFERENCE.repeat(n))
    }

    #[test]
    fn buffers_have_their_documented_shapes_and_caps() {
        let mut scene = box_scene();
        let glyphs = scene.glyph_instances();
        assert_eq!(glyphs.len(), 13 * scene.glyph_count());
        assert!(scene.glyph_count() <= placement::MAX_DRAWN_GLYPHS && scene.glyph_count() > 0);
        let crosses = scene.cross_segments();
        assert!(!crosses.is_empty() && crosses.len().is_multiple_of(12));
        assert!(scene.descriptor_triangles().is_empty() && scene.section_triangles().is_empty());
        // Not converged, no seeds: no overlays.
        assert!(scene.overlay_segments().is_empty());
        // The identity field on a box: converged, no singular edges, streamlines from the centre.
        let (frames, sh) = identity_field(scene.mesh().face_count());
        assert!(scene.set_field(frames, &sh, true, None).expect("field fits"));
        let lines = scene.overlay_segments();
        assert!(!lines.is_empty() && lines.len().is_multiple_of(12));
        assert_eq!(scene.singular_graph().edges, 0);
    }

    #[test]
    fn a_field_of_the_wrong_size_or_bad_singular_edges_leave_the_scene_unchanged() {
        let mut scene = box_scene();
        let n = scene.mesh().face_count();
        let before = scene.frames().to_vec();
        let err = scene.set_field(vec![0.5; 9 * (n - 1)], &vec![0.0; 9 * n], false, None).unwrap_err();
        assert_eq!(err, SceneError::FieldSize { frames: n - 1, sh: n, nodes: n });
        let (frames, sh) = identity_field(n);
        let bad = [0.0, 1e9, 1.57, 1.0];
        let err = scene.set_field(frames.clone(), &sh, true, Some(&bad)).unwrap_err();
        assert!(matches!(err, SceneError::SingularVertex { .. }), "{err}");
        let bad_kind = [0.0, 1.0, 1.57, 7.0];
        assert!(matches!(
            scene.set_field(frames.clone(), &sh, true, Some(&bad_kind)),
            Err(SceneError::SingularKind(_))
        ));
        assert!(matches!(scene.set_field(frames, &sh, true, Some(&[1.0, 2.0])), Err(SceneError::SingularLayout(2))));
        assert_eq!(scene.frames(), &before[..]);
        let edges = vec![
            SingularEdge { edge: [3, 7], angle: 1.5, kind: SingularKind::Valence5 },
            SingularEdge { edge: [0, 1], angle: 3.1, kind: SingularKind::Other },
        ];
        assert_eq!(singular_edges_from_flat(&singular_edges_to_flat(&edges), 8), Ok(edges));
    }

    #[test]
    fn clipping_hides_glyphs_beyond_the_plane_and_shows_a_section() {
        let mut scene = box_scene();
        let all = scene.glyph_count();
        scene.set_clip(Some((0, 0.5))).expect("valid plane");
        assert!(scene.is_clipped());
        let kept = scene.glyph_instances().len() / 13;
        assert!(kept > 0 && kept < all, "{kept} of {all}");
        // Every kept glyph is near or below the plane (a kept face node belongs to a tet whose centroid is below).
        for g in scene.glyph_instances().chunks_exact(13) {
            assert!(g[0] <= 0.6 + 0.3, "glyph at x = {}", g[0]);
        }
        assert!(!scene.section_triangles().is_empty());
        assert!(scene.set_clip(Some((3, 0.5))).is_err() && scene.set_clip(Some((0, f64::NAN))).is_err());
        scene.set_clip(None).expect("no plane");
        assert_eq!(scene.glyph_instances().len() / 13, all);
    }

    #[test]
    fn the_parameterizations_cubes_sit_on_the_grid_and_follow_the_clipping_plane() {
        let mut scene = box_scene();
        let n = scene.mesh().face_count();
        let cubes = views::parameterization_cubes(scene.mesh(), &vec![DMat3::IDENTITY; n], 2.0, 10_000).expect("cubes");
        assert!(!cubes.truncated && !cubes.instances.is_empty());
        // The identity field: cubes on a regular grid of spacing h, axis-aligned.
        let first = DVec3::new(cubes.instances[0] as f64, cubes.instances[1] as f64, cubes.instances[2] as f64);
        for g in cubes.instances.chunks_exact(13) {
            let offset = (DVec3::new(g[0] as f64, g[1] as f64, g[2] as f64) - first) / cubes.size;
            assert!((offset - offset.round()).abs().max_element() < 1e-4, "{offset:?}");
            assert_eq!(&g[3..12], &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        }
        let all = cubes.instances.len() / 13;
        scene.set_glyph_mode(true);
        assert_eq!(scene.set_parameterization(vec![0.0; 14], Vec::new()), Err(SceneError::CubeLayout(14)));
        let tets = scene.mesh().tets.len();
        assert!(matches!(scene.set_parameterization(Vec::new(), vec![0.0; 5]), Err(SceneError::UvwLayout { .. })));
        assert!(scene.checker_triangles().is_empty());
        // Corner values u = x / h (the identity field's map, up to a translation): the checkerboard's triangles carry
        // them, each corner its tet's.
        let h = cubes.size as f32;
        let uvw: Vec<f32> = scene
            .mesh()
            .tets
            .iter()
            .flat_map(|t| t.iter().flat_map(|&v| (scene.mesh().vertices[v as usize].as_vec3() / h).to_array()))
            .collect();
        assert_eq!(uvw.len(), 12 * tets);
        scene.set_parameterization(cubes.instances, uvw).expect("whole cubes");
        let checker = scene.checker_triangles();
        assert_eq!(checker.len(), 27 * scene.mesh().boundary_faces.len());
        for corner in checker.chunks_exact(9) {
            for k in 0..3 {
                assert!((corner[6 + k] - corner[k] / h).abs() < 1e-4, "{corner:?}");
            }
        }
        assert_eq!(scene.glyph_instances().len() / 13, all);
        scene.set_clip(Some((0, 0.5))).expect("valid plane");
        let kept = scene.glyph_instances().len() / 13;
        assert!(kept > 0 && kept < all, "{kept} of {all}");
        // Clipped, the checkerboard covers the kept boundary and the section: more than the kept boundary alone.
        assert!(scene.checker_triangles().len() > 27 * scene.mesh().boundary_faces.len() / 3);
        scene.set_glyph_mode(false);
        assert_eq!(scene.glyphs(), &Glyphs::FaceNodes);
        scene.set_glyph_mode(true);
        assert!(scene.glyph_instances().is_empty(), "no cubes until the worker sends them");
    }

    #[test]
    fn a_click_at_the_centre_of_the_view_picks_the_model_and_seeds_a_streamline() {
        let mut scene = box_scene();
        let (camera, vp) = (OrbitCamera::default(), scene.viewport(800, 600));
        let (near, far) = camera.pixel_ray(&vp, 400.0, 300.0);
        let (face, hit) = scene.pick(near, far).expect("the view's centre is on the model");
        assert!(scene.mesh().face_tets[face][1] == crate::geometry::mesh::NO_TET, "a boundary face");
        let (lo, hi) = scene.mesh().bounds();
        assert!((hit - lo).min_element() > -1e-9 && (hi - hit).min_element() > -1e-9);
        assert_eq!(scene.seed_count(), 1);
        assert!(!scene.descriptor_triangles().is_empty());
        assert!(!scene.overlay_segments().is_empty(), "the seed's streamlines");
        // A ray beside the model misses and changes nothing.
        let (near, far) = camera.pixel_ray(&vp, 0.0, 0.0);
        assert!(scene.pick(near, far).is_none());
        assert_eq!(scene.seed_count(), 1);
        for _ in 0..2 * MAX_SEEDS {
            let (near, far) = camera.pixel_ray(&vp, 400.0, 300.0);
            scene.pick(near, far);
        }
        assert_eq!(scene.seed_count(), MAX_SEEDS);
        scene.clear_picks();
        assert_eq!(scene.seed_count(), 0);
        assert!(scene.descriptor_triangles().is_empty());
    }
}
