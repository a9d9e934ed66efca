//! The page's view handle: the scene, the camera and the wgpu renderer (the one-thread build, on the page's thread).

use super::{error, hash_frames, raw_from_arrays};
use crate::io;
use crate::viewer::camera::{OrbitCamera, Viewport};
use crate::viewer::scene::Scene;
use wasm_bindgen::prelude::*;

/// The browser demo's view: a [`Scene`] (the mesh and the latest field), the camera and the renderer behind one
/// handle. The solver runs in a worker (a [`SolverHandle`]) that sends fields; JavaScript passes them to
/// [`App::set_field`], calls [`App::draw_if_changed`] from `requestAnimationFrame`, and `.free()` when done.
#[wasm_bindgen]
pub struct App {
    renderer: crate::render::Renderer,
    scene: Option<Scene>,
    camera: OrbitCamera,
    width: u32,
    height: u32,
}

impl App {
    fn viewport(&self) -> Viewport {
        match &self.scene {
            Some(s) => s.viewport(self.width, self.height),
            None => Viewport { width: self.width, height: self.height, center: glam::Vec3::ZERO, radius: 1.0 },
        }
    }

    /// Glyphs, crosses, the descriptor and (when `section`) the section: whatever follows the field.
    fn upload_field_views(&mut self, section: bool) {
        let Some(scene) = &self.scene else { return };
        self.renderer.set_glyphs(&scene.glyph_instances());
        self.renderer.set_crosses(&scene.cross_segments());
        self.renderer.set_descriptor(&scene.descriptor_triangles());
        if section {
            self.renderer.set_section(&scene.section_triangles());
            self.renderer.set_checker(&scene.checker_triangles());
        }
    }

    /// The LIC texture's triangles: they follow the texture and the clip, not the field.
    fn upload_lic(&mut self) {
        let triangles = self.scene.as_ref().map(|s| s.lic_triangles()).unwrap_or_default();
        self.renderer.set_lic(&triangles);
    }

    /// Singular edges and streamlines (ribbons or tubes).
    fn upload_overlays(&mut self) {
        if let Some(scene) = &mut self.scene {
            self.renderer.set_lines(&scene.overlay_segments());
            self.renderer.set_tubes(&scene.tube_triangles());
        }
    }
}

#[wasm_bindgen]
impl App {
    /// A renderer on `canvas` (WebGPU, or WebGL2 where the browser has no WebGPU adapter).
    pub async fn create(canvas: web_sys::HtmlCanvasElement) -> Result<App, JsValue> {
        let (width, height) = (canvas.width(), canvas.height());
        let renderer = crate::render::Renderer::new(canvas).await.map_err(error)?;
        Ok(App { renderer, scene: None, camera: OrbitCamera::default(), width, height })
    }

    /// `"webgpu"` or `"webgl2"`.
    pub fn backend(&self) -> String {
        self.renderer.backend().to_string()
    }

    /// The graphics adapter: `{ name, software }` (`software` for SwiftShader, llvmpipe or a CPU device, where the
    /// page draws fewer pixels).
    pub fn adapter(&self) -> Result<JsValue, JsValue> {
        let out = js_sys::Object::new();
        js_sys::Reflect::set(&out, &"name".into(), &JsValue::from_str(self.renderer.adapter_name()))?;
        js_sys::Reflect::set(&out, &"software".into(), &JsValue::from(self.renderer.software()))?;
        Ok(out.into())
    }

    /// Where frame glyphs go: `"volume"` (about `count` spread evenly), `"plane"` (about `count` on the clipping
    /// plane) or `"all"` (every face node, up to the drawing cap); returns the glyphs placed.
    #[wasm_bindgen(js_name = setGlyphPlacement)]
    pub fn set_glyph_placement(&mut self, placement: &str, count: u32) -> Result<u32, JsValue> {
        let p = crate::viewer::placement::GlyphPlacement::from_name(placement, count as usize)
            .ok_or_else(|| error(format!("no glyph placement '{placement}' (volume, plane, all)")))?;
        let Some(scene) = &mut self.scene else { return Ok(0) };
        scene.set_glyph_placement(p);
        let placed = scene.glyph_count() as u32;
        self.upload_field_views(false);
        Ok(placed)
    }

    /// How streamlines are drawn: `"ribbons"`, `"tubes"` (lit, Fig. 5) or `"hidden"` (singular edges alone, Fig. 6).
    #[wasm_bindgen(js_name = setStreamlines)]
    pub fn set_streamlines(&mut self, style: &str) -> Result<(), JsValue> {
        let s = crate::viewer::scene::StreamlineStyle::from_name(style)
            .ok_or_else(|| error(format!("no streamline style '{style}' (ribbons, tubes, hidden)")))?;
        if let Some(scene) = &mut self.scene {
            scene.set_streamline_style(s);
        }
        self.upload_overlays();
        Ok(())
    }

    /// Seeds about `count` streamlines on the plane at `fraction` ∈ [0, 1] of the bounding box along `axis` (0–2;
    /// whether or not the view is clipped there; 0 seeds removes them); returns the seeds placed.
    #[wasm_bindgen(js_name = seedPlane)]
    pub fn seed_plane(&mut self, count: u32, axis: u32, fraction: f64) -> u32 {
        let placed = self.scene.as_mut().map_or(0, |s| s.seed_plane(count as usize, Some((axis, fraction))) as u32);
        self.upload_overlays();
        placed
    }

    /// The LIC texture of [`SolverHandle::boundary_lic`] (`level`, `values` `[2 m n_b]`, `axes` `[n_b]`), shown with
    /// the `"lic"` layer; empty `values` removes it.
    #[wasm_bindgen(js_name = setLic)]
    pub fn set_lic(&mut self, level: u32, values: Vec<f32>, axes: Vec<u8>) -> Result<(), JsValue> {
        let Some(scene) = &mut self.scene else { return Err(error("no mesh is loaded")) };
        let texture =
            (!values.is_empty()).then_some(crate::viewer::lic::BoundaryLic { level, values, normal_axes: axes });
        scene.set_lic(texture).map_err(error)?;
        self.upload_lic();
        Ok(())
    }

    /// Replaces the scene by a tet mesh given as flat arrays (`vertices` `[3 n_v]`, `tets` `[4 n_t]`) with the
    /// warnings of whatever made it; the field is the identity until [`App::set_field`]. On error the previous
    /// scene stays. Returns `{ tets, vertices, faceNodes, boundaryFaces, glyphs, warnings, backend }`.
    #[wasm_bindgen(js_name = loadMesh)]
    pub fn load_mesh(&mut self, vertices: &[f64], tets: &[u32], mut warnings: Vec<String>) -> Result<JsValue, JsValue> {
        let (mesh, report) = raw_from_arrays(vertices, tets)?.build().map_err(error)?;
        warnings.extend(report.warnings());
        self.renderer.set_surface(&crate::viewer::views::boundary_triangles(&mesh));
        self.renderer.set_lines(&[]);
        self.renderer.set_tubes(&[]);
        self.renderer.set_lic(&[]);
        self.renderer.clipping = false;
        self.scene = Some(Scene::new(mesh, warnings));
        self.camera = OrbitCamera::default();
        self.upload_field_views(true);
        self.info()
    }

    /// The latest field from the solver: `frames` `[9 n_f]` (row-major rotations), `sh` `[9 n_f]` (band-4
    /// coefficients), and whether the solver has converged (then singular edges and streamlines are shown). With a
    /// converged field, `singular` may carry its singular edges as [`SolverHandle::singular_edges`] gives them
    /// (`[4 k]`: two vertex indices, an angle and a type code each), computed where the solver runs; otherwise they are found
    /// here.
    #[wasm_bindgen(js_name = setField)]
    pub fn set_field(
        &mut self,
        frames: Vec<f64>,
        sh: &[f64],
        converged: bool,
        singular: Option<Vec<f64>>,
    ) -> Result<(), JsValue> {
        let Some(scene) = &mut self.scene else { return Err(error("no mesh is loaded")) };
        let overlays = scene.set_field(frames, sh, converged, singular.as_deref()).map_err(error)?;
        self.upload_field_views(true);
        if overlays {
            self.upload_overlays();
        }
        Ok(())
    }

    /// The glyph layer: `"frames"` (a sample of face nodes, Fig. 1 first row) or `"cubes"` (the parameterization's
    /// cubes, Fig. 1 second row, given by [`App::set_parameterization_cubes`]).
    #[wasm_bindgen(js_name = setGlyphMode)]
    pub fn set_glyph_mode(&mut self, mode: &str) -> Result<(), JsValue> {
        let Some(scene) = &mut self.scene else {
            return match mode {
                "frames" | "cubes" => Ok(()), // applied again when a mesh comes
                other => Err(error(format!("no glyph mode '{other}' (frames, cubes)"))),
            };
        };
        match mode {
            "frames" => scene.set_glyph_mode(false),
            "cubes" => scene.set_glyph_mode(true),
            other => return Err(error(format!("no glyph mode '{other}' (frames, cubes)"))),
        }
        self.upload_field_views(false);
        Ok(())
    }

    /// The latest parameterization as [`SolverHandle::parameterization_cubes`] gives it: the cubes (`[13 n]`, shown
    /// in the glyph layer's cube mode) and the corner values (`[12 n_t]`, the checkerboard layer).
    #[wasm_bindgen(js_name = setParameterization)]
    pub fn set_parameterization(&mut self, instances: Vec<f32>, uvw: Vec<f32>) -> Result<(), JsValue> {
        let Some(scene) = &mut self.scene else { return Err(error("no mesh is loaded")) };
        scene.set_parameterization(instances, uvw).map_err(error)?;
        self.upload_field_views(true);
        Ok(())
    }

    /// Shows a hex-dominant mesh as [`SolverHandle::hex_dominant`] gives it — its elements shrunk slightly and
    /// coloured by type, whole elements on the kept side of the clipping plane — in place of the section; empty
    /// `vertices` removes it.
    #[wasm_bindgen(js_name = setHexDominant)]
    pub fn set_hex_dominant(
        &mut self,
        vertices: &[f64],
        hexahedra: &[u32],
        prisms: &[u32],
        pyramids: &[u32],
        tetrahedra: &[u32],
    ) -> Result<(), JsValue> {
        let Some(scene) = &mut self.scene else { return Err(error("no mesh is loaded")) };
        if vertices.is_empty() {
            scene.set_hex_dominant(None);
        } else {
            fn elements<const N: usize>(flat: &[u32], n: u32, what: &str) -> Result<Vec<[u32; N]>, JsValue> {
                if !flat.len().is_multiple_of(N) || flat.iter().any(|&v| v >= n) {
                    return Err(error(format!("{what}: not {N} vertex indices each below {n}")));
                }
                Ok(flat.chunks_exact(N).map(|c| std::array::from_fn(|k| c[k])).collect())
            }
            if !vertices.len().is_multiple_of(3) || vertices.iter().any(|v| !v.is_finite()) {
                return Err(error("vertices: not finite triples"));
            }
            let n = (vertices.len() / 3) as u32;
            let mesh = crate::geometry::mixed::MixedMesh {
                vertices: vertices.chunks_exact(3).map(|c| glam::DVec3::new(c[0], c[1], c[2])).collect(),
                hexahedra: elements(hexahedra, n, "hexahedra")?,
                prisms: elements(prisms, n, "prisms")?,
                pyramids: elements(pyramids, n, "pyramids")?,
                tetrahedra: elements(tetrahedra, n, "tetrahedra")?,
            };
            scene.set_hex_dominant(Some(mesh));
        }
        self.upload_field_views(true);
        self.draw()
    }

    /// The hex-dominant mesh shown, as Medit `.mesh` (`"mesh"`) or legacy VTK (`"vtk"`) text.
    #[wasm_bindgen(js_name = exportHexDominant)]
    pub fn export_hex_dominant(&self, format: &str) -> Result<String, JsValue> {
        let mesh =
            self.scene.as_ref().and_then(|s| s.hex_dominant()).ok_or_else(|| error("no hex-dominant mesh is shown"))?;
        match format {
            "mesh" => Ok(io::write_medit_mixed(mesh)),
            "vtk" => Ok(io::write_vtk(mesh, "crossframe hex-dominant mesh")),
            other => Err(error(format!("no format '{other}' (mesh, vtk)"))),
        }
    }

    /// Draws the scene (right before reading the canvas for a screenshot; animation frames call
    /// [`App::draw_if_changed`]).
    pub fn draw(&mut self) -> Result<(), JsValue> {
        let (vp, light) = (self.camera.view_proj(&self.viewport()), self.camera.light());
        self.renderer.render(&vp.to_cols_array(), light.to_array()).map_err(error)
    }

    /// Draws the scene if anything shown changed since the last draw (a new field, the camera, a layer, the clip,
    /// picks, the size), and returns whether it drew: an unchanged canvas keeps its last frame, so idle frames
    /// cost nothing and leave the CPU to the solver's worker. Call once per animation frame.
    #[wasm_bindgen(js_name = drawIfChanged)]
    pub fn draw_if_changed(&mut self) -> Result<bool, JsValue> {
        let (vp, light) = (self.camera.view_proj(&self.viewport()), self.camera.light());
        self.renderer.render_if_changed(&vp.to_cols_array(), light.to_array()).map_err(error)
    }

    /// A click on the canvas at pixel `(x, y)`: the boundary (or section) point under it seeds six streamlines and
    /// shows the descriptor function of the nearest face node. Returns `{ faceNode, point: [x, y, z] }` or `null`
    /// when the click misses the model.
    pub fn click(&mut self, x: f64, y: f64) -> Result<JsValue, JsValue> {
        let (near, far) = self.camera.pixel_ray(&self.viewport(), x, y);
        let Some(scene) = &mut self.scene else { return Ok(JsValue::NULL) };
        let Some((face, hit)) = scene.pick(near, far) else { return Ok(JsValue::NULL) };
        self.upload_field_views(false);
        self.upload_overlays();
        self.draw()?;
        let out = js_sys::Object::new();
        js_sys::Reflect::set(&out, &"faceNode".into(), &JsValue::from(face as u32))?;
        let point = js_sys::Array::of3(&hit.x.into(), &hit.y.into(), &hit.z.into());
        js_sys::Reflect::set(&out, &"point".into(), &point)?;
        Ok(out.into())
    }

    /// Removes the clicked seeds and the descriptor.
    #[wasm_bindgen(js_name = clearPicks)]
    pub fn clear_picks(&mut self) -> Result<(), JsValue> {
        if let Some(scene) = &mut self.scene {
            scene.clear_picks();
        }
        self.renderer.set_descriptor(&[]);
        self.upload_overlays();
        self.draw()
    }

    /// Number of clicked streamline seeds.
    #[wasm_bindgen(js_name = seedCount)]
    pub fn seed_count(&self) -> u32 {
        self.scene.as_ref().map_or(0, |s| s.seed_count() as u32)
    }

    /// Clips the view: keeps the tets whose centroid lies below `fraction` ∈ [0, 1] of the bounding box along
    /// `axis` (0, 1, 2 = x, y, z) and shows their section coloured by the residual `E_s(T)` (Fig. 6); `enabled =
    /// false` shows the whole model again.
    #[wasm_bindgen(js_name = setClip)]
    pub fn set_clip(&mut self, enabled: bool, axis: u32, fraction: f64) -> Result<(), JsValue> {
        if axis > 2 || !fraction.is_finite() {
            return Err(error(crate::viewer::scene::SceneError::ClipPlane { axis, fraction }));
        }
        let Some(scene) = &mut self.scene else { return Ok(()) };
        scene.set_clip(enabled.then_some((axis, fraction))).map_err(error)?;
        self.renderer.clipping = scene.is_clipped();
        self.upload_field_views(true);
        self.upload_lic();
        self.draw()
    }

    /// The tet mesh as Medit `.mesh` text.
    #[wasm_bindgen(js_name = exportMesh)]
    pub fn export_mesh(&self) -> Result<String, JsValue> {
        let scene = self.scene.as_ref().ok_or_else(|| error("nothing is loaded"))?;
        Ok(io::write_medit(scene.mesh()))
    }

    /// Shows or hides a layer: `"surface"`, `"glyphs"`, `"lines"` (singular edges and streamlines), `"crosses"`
    /// (the field on the boundary), `"section"`, `"descriptor"`, `"checker"` (the parameterization's checkerboard on
    /// the boundary and the section, in place of both; hidden by default), `"lic"` (the field's LIC on the boundary,
    /// in place of the translucent surface; hidden by default).
    #[wasm_bindgen(js_name = setLayer)]
    pub fn set_layer(&mut self, layer: &str, visible: bool) -> Result<(), JsValue> {
        let layers = &mut self.renderer.layers;
        match layer {
            "surface" => layers.surface = visible,
            "glyphs" => layers.glyphs = visible,
            "lines" => layers.lines = visible,
            "crosses" => layers.crosses = visible,
            "section" => layers.section = visible,
            "descriptor" => layers.descriptor = visible,
            "checker" => layers.checker = visible,
            "lic" => layers.lic = visible,
            other => {
                return Err(error(format!(
                    "no layer '{other}' (surface, glyphs, lines, crosses, section, descriptor, checker, lic)"
                )))
            }
        }
        Ok(())
    }

    /// Rotates the camera by a mouse drag (pixels).
    pub fn orbit(&mut self, dx: f64, dy: f64) {
        self.camera.orbit(dx, dy);
    }

    /// Moves the orbit target by a drag (pixels) in the view plane.
    pub fn pan(&mut self, dx: f64, dy: f64) {
        if self.scene.is_some() {
            let vp = self.viewport();
            self.camera.pan(&vp, dx, dy);
        }
    }

    /// Resets the camera to frame the whole model.
    #[wasm_bindgen(js_name = fitView)]
    pub fn fit_view(&mut self) {
        self.camera = OrbitCamera::default();
    }

    /// The camera: `[yaw, pitch, distance]` (radians, radians, model radii).
    pub fn camera(&self) -> Vec<f64> {
        vec![self.camera.yaw as f64, self.camera.pitch as f64, self.camera.distance as f64]
    }

    /// Sets the camera (see [`App::camera`]); values out of range are clamped, non-finite ones ignored.
    #[wasm_bindgen(js_name = setCamera)]
    pub fn set_camera(&mut self, yaw: f64, pitch: f64, distance: f64) {
        self.camera.set(yaw, pitch, distance);
    }

    /// Multiplies the camera distance (clamped).
    pub fn zoom(&mut self, factor: f64) {
        self.camera.zoom(factor);
    }

    /// Follows a canvas size change (pixels).
    pub fn resize(&mut self, width: u32, height: u32) {
        self.width = width.max(1);
        self.height = height.max(1);
        self.renderer.resize(self.width, self.height);
    }

    /// `{ tets, vertices, faceNodes, boundaryFaces, glyphs, warnings, backend }` of the current scene.
    pub fn info(&self) -> Result<JsValue, JsValue> {
        let info = js_sys::Object::new();
        let set = |k: &str, v: JsValue| js_sys::Reflect::set(&info, &JsValue::from_str(k), &v).map(|_| ());
        set("backend", JsValue::from_str(self.renderer.backend()))?;
        if let Some(scene) = &self.scene {
            let mesh = scene.mesh();
            set("tets", JsValue::from(mesh.tets.len() as u32))?;
            set("vertices", JsValue::from(mesh.vertices.len() as u32))?;
            set("faceNodes", JsValue::from(mesh.face_count() as u32))?;
            set("boundaryFaces", JsValue::from(mesh.boundary_faces.len() as u32))?;
            set("glyphs", JsValue::from(scene.glyph_count() as u32))?;
            set("warnings", serde_wasm_bindgen::to_value(scene.warnings()).map_err(error)?)?;
        }
        Ok(info.into())
    }

    /// A hash of the shown frames (see [`SolverHandle::frame_hash`]).
    #[wasm_bindgen(js_name = frameHash)]
    pub fn frame_hash(&self) -> Option<String> {
        self.scene.as_ref().map(|s| hash_frames(s.frames()))
    }

    /// Singular edges of the converged field (computed when it converges; 0 before).
    #[wasm_bindgen(js_name = singularEdgeCount)]
    pub fn singular_edge_count(&self) -> u32 {
        self.scene.as_ref().map_or(0, |s| s.singular_graph().edges as u32)
    }

    /// The converged field's singular graph (`analysis::SingularGraph`: `edges`, `components`, `junctions`,
    /// `interior_ends`, `boundary_vertices`, `length` in mesh units; all 0 before it converges).
    #[wasm_bindgen(js_name = singularGraph)]
    pub fn singular_graph(&self) -> Result<JsValue, JsValue> {
        let graph = self.scene.as_ref().map(|s| s.singular_graph()).unwrap_or_default();
        serde_wasm_bindgen::to_value(&graph).map_err(error)
    }
}
