//! The WebAssembly adapter: one thin handle around [`Solver`] for JavaScript (wasm32 only).
//!
//! Every method returns `Result<_, JsValue>` with a readable message on error; JavaScript owns the handle and calls
//! `.free()` when done. Arrays cross the boundary flat (`Float64Array`).

use crate::generate;
use crate::io;
use crate::optimize::{Clock, Solver, SolverParams};
use wasm_bindgen::prelude::*;

#[wasm_bindgen(start)]
fn start() {
    console_error_panic_hook::set_once();
}

/// `performance.now()` in seconds (falls back to `Date.now()` where there is no window).
struct PerformanceClock(Option<web_sys::Performance>);

impl Clock for PerformanceClock {
    fn now_seconds(&self) -> f64 {
        match &self.0 {
            Some(p) => p.now() / 1e3,
            None => js_sys::Date::now() / 1e3,
        }
    }
}

fn error(message: impl std::fmt::Display) -> JsValue {
    JsValue::from(js_sys::Error::new(&message.to_string()))
}

fn params_from(value: JsValue) -> Result<SolverParams, JsValue> {
    if value.is_undefined() || value.is_null() {
        return Ok(SolverParams::default());
    }
    let params: SolverParams =
        serde_wasm_bindgen::from_value(value).map_err(|e| error(format!("invalid parameters: {e}")))?;
    params.validate().map_err(error)?;
    Ok(params)
}

/// Checks the mesh and parameters and makes a solver that keeps time with `performance.now()`.
fn new_solver(raw: io::RawTetMesh, params: JsValue) -> Result<(Solver, Vec<String>), JsValue> {
    let params = params_from(params)?;
    let (mesh, report) = raw.build().map_err(error)?;
    let mut solver = Solver::new(mesh, params).map_err(error)?;
    let performance = web_sys::window().and_then(|w| w.performance());
    solver.set_clock(Box::new(PerformanceClock(performance)));
    Ok((solver, report.warnings()))
}

/// A solver stepping in the browser.
#[wasm_bindgen]
pub struct SolverHandle {
    solver: Solver,
    warnings: Vec<String>,
}

#[wasm_bindgen]
impl SolverHandle {
    /// A solver on a built-in model (`ball`, `box`, `slab`); `params` is a partial `SolverParams` or undefined.
    #[wasm_bindgen(js_name = fromBuiltin)]
    pub fn from_builtin(name: &str, params: JsValue) -> Result<SolverHandle, JsValue> {
        let raw = generate::builtin_model(name).ok_or_else(|| error(format!("no built-in model '{name}'")))?;
        Self::from_raw(raw, params)
    }

    /// A solver on an uploaded tet mesh (`.mesh`, `.msh`, optionally gzip-compressed).
    #[wasm_bindgen(js_name = fromFile)]
    pub fn from_file(name: &str, bytes: &[u8], params: JsValue) -> Result<SolverHandle, JsValue> {
        let raw = io::read_tet_mesh_bytes(name, bytes).map_err(|e| error(format!("{name}: {e}")))?;
        Self::from_raw(raw, params)
    }

    fn from_raw(raw: io::RawTetMesh, params: JsValue) -> Result<SolverHandle, JsValue> {
        let (solver, warnings) = new_solver(raw, params)?;
        Ok(SolverHandle { solver, warnings })
    }

    /// Runs whole units of work for about `budget_ms` milliseconds; returns the `StepReport` as an object.
    pub fn step(&mut self, budget_ms: f64) -> Result<JsValue, JsValue> {
        if !(budget_ms.is_finite() && budget_ms >= 0.0) {
            return Err(error(format!("the step budget must be a number of milliseconds ≥ 0, not {budget_ms}")));
        }
        let report = self.solver.step(budget_ms / 1e3);
        serde_wasm_bindgen::to_value(&report).map_err(error)
    }

    /// The current frames, `[9 n_f]`, row-major rotations (columns = the frame's axes).
    pub fn frames(&self) -> Vec<f64> {
        self.solver.frames()
    }

    /// Mesh sizes and warnings: `{ tets, vertices, faceNodes, boundaryFaces, warnings }`.
    pub fn info(&self) -> Result<JsValue, JsValue> {
        let mesh = self.solver.mesh();
        let info = js_sys::Object::new();
        let set = |k: &str, v: JsValue| js_sys::Reflect::set(&info, &JsValue::from_str(k), &v).map(|_| ());
        set("tets", JsValue::from(mesh.tets.len() as u32))?;
        set("vertices", JsValue::from(mesh.vertices.len() as u32))?;
        set("faceNodes", JsValue::from(mesh.face_count() as u32))?;
        set("boundaryFaces", JsValue::from(mesh.boundary_faces.len() as u32))?;
        set("warnings", serde_wasm_bindgen::to_value(&self.warnings).map_err(error)?)?;
        Ok(info.into())
    }

    /// A 64-bit FNV-1a hash of the current frames' bits, as 16 hex digits: equal for bit-identical fields.
    #[wasm_bindgen(js_name = frameHash)]
    pub fn frame_hash(&self) -> String {
        format!("{:016x}", crate::frame::hash_frames(&self.solver.frames()))
    }

    /// Number of singular interior edges of the current field (§3.1).
    #[wasm_bindgen(js_name = singularEdgeCount)]
    pub fn singular_edge_count(&self) -> u32 {
        crate::analysis::find_singular_edges(self.solver.mesh(), &self.solver.frame_rotations()).len() as u32
    }

    /// The names of the built-in models.
    #[wasm_bindgen(js_name = builtinModels)]
    pub fn builtin_models() -> Vec<String> {
        generate::BUILTIN_MODELS.iter().map(|s| s.to_string()).collect()
    }
}

/// The demo's scene: the solver and what the renderer is given of it.
struct Scene {
    solver: Solver,
    warnings: Vec<String>,
    /// Face nodes that carry a glyph (a deterministic subsample).
    glyph_nodes: Vec<u32>,
    glyph_size: f32,
    center: glam::Vec3,
    radius: f32,
    /// Whether the overlays (singular edges, streamlines) were computed for the converged field.
    overlays_done: bool,
    singular_edges: usize,
}

/// Glyphs drawn at most.
const MAX_GLYPHS: usize = 700;

/// The browser demo: solver, renderer and camera behind one handle. JavaScript calls `frame()` from
/// `requestAnimationFrame` and `.free()` when done.
#[wasm_bindgen]
pub struct App {
    renderer: crate::render::Renderer,
    scene: Option<Scene>,
    yaw: f32,
    pitch: f32,
    distance: f32,
    width: u32,
    height: u32,
}

#[wasm_bindgen]
impl App {
    /// A renderer on `canvas` (WebGPU, or WebGL2 where the browser has no WebGPU adapter).
    pub async fn create(canvas: web_sys::HtmlCanvasElement) -> Result<App, JsValue> {
        let (width, height) = (canvas.width(), canvas.height());
        let renderer = crate::render::Renderer::new(canvas).await.map_err(error)?;
        let mut app = App { renderer, scene: None, yaw: 0.0, pitch: 0.0, distance: 0.0, width, height };
        app.fit_view();
        Ok(app)
    }

    /// `"webgpu"` or `"webgl2"`.
    pub fn backend(&self) -> String {
        self.renderer.backend().to_string()
    }

    /// Replaces the scene by a built-in model; on error the previous scene stays.
    #[wasm_bindgen(js_name = loadBuiltin)]
    pub fn load_builtin(&mut self, name: &str, params: JsValue) -> Result<JsValue, JsValue> {
        let raw = generate::builtin_model(name).ok_or_else(|| error(format!("no built-in model '{name}'")))?;
        self.load_raw(raw, params)
    }

    /// Replaces the scene by an uploaded tet mesh; on error the previous scene stays.
    #[wasm_bindgen(js_name = loadFile)]
    pub fn load_file(&mut self, name: &str, bytes: &[u8], params: JsValue) -> Result<JsValue, JsValue> {
        let raw = io::read_tet_mesh_bytes(name, bytes).map_err(|e| error(format!("{name}: {e}")))?;
        self.load_raw(raw, params)
    }

    fn load_raw(&mut self, raw: io::RawTetMesh, params: JsValue) -> Result<JsValue, JsValue> {
        let (solver, warnings) = new_solver(raw, params)?;
        let mesh = solver.mesh();
        let (lo, hi) = mesh.bounds();
        let center = ((lo + hi) * 0.5).as_vec3();
        let radius = ((hi - lo).length() * 0.5).max(1e-30) as f32;
        let n = mesh.face_count();
        let stride = n.div_ceil(MAX_GLYPHS).max(1);
        let glyph_nodes: Vec<u32> = (0..n).step_by(stride).map(|i| i as u32).collect();
        let glyph_size = (0.4 * crate::analysis::mean_edge_length(mesh)) as f32;
        let mut triangles = Vec::with_capacity(9 * mesh.boundary_faces.len());
        for &f in &mesh.boundary_faces {
            for v in mesh.faces[f as usize] {
                triangles.extend_from_slice(&mesh.vertices[v as usize].as_vec3().to_array());
            }
        }
        self.renderer.set_surface(&triangles);
        self.renderer.set_lines(&[]);
        self.scene = Some(Scene {
            solver,
            warnings,
            glyph_nodes,
            glyph_size,
            center,
            radius,
            overlays_done: false,
            singular_edges: 0,
        });
        self.fit_view();
        self.upload_glyphs();
        self.info()
    }

    fn upload_glyphs(&mut self) {
        let Some(scene) = &self.scene else { return };
        let mesh = scene.solver.mesh();
        let mut data = Vec::with_capacity(13 * scene.glyph_nodes.len());
        for &i in &scene.glyph_nodes {
            let c = mesh.face_center(i as usize).as_vec3();
            let r = scene.solver.frame_rotation(i as usize);
            data.extend_from_slice(&c.to_array());
            for axis in [r.x_axis, r.y_axis, r.z_axis] {
                data.extend_from_slice(&axis.as_vec3().to_array());
            }
            data.push(scene.glyph_size);
        }
        self.renderer.set_glyphs(&data);
    }

    /// Singular edges (black) and streamlines from the center (red/green/blue by axis) of the current field.
    fn upload_overlays(&mut self) {
        let Some(scene) = &mut self.scene else { return };
        let mesh = scene.solver.mesh();
        let frames = scene.solver.frame_rotations();
        let singular = crate::analysis::find_singular_edges(mesh, &frames);
        scene.singular_edges = singular.len();
        let mut segments = Vec::new();
        for s in &singular {
            for v in s.edge {
                segments.extend_from_slice(&mesh.vertices[v as usize].as_vec3().to_array());
                segments.extend_from_slice(&[0.0, 0.0, 0.0]);
            }
        }
        let seed = scene.center.as_dvec3();
        let lines = crate::analysis::trace_streamlines(mesh, &frames, seed, &Default::default());
        for l in &lines {
            let color = match l.axis {
                0 => [0.8, 0.1, 0.1],
                1 => [0.1, 0.6, 0.15],
                _ => [0.1, 0.25, 0.85],
            };
            for w in l.points.windows(2) {
                for p in w {
                    segments.extend_from_slice(&[p[0] as f32, p[1] as f32, p[2] as f32]);
                    segments.extend_from_slice(&color);
                }
            }
        }
        self.renderer.set_lines(&segments);
        scene.overlays_done = true;
    }

    /// One animation frame: steps the solver for about `budget_ms` when `playing`, updates the glyphs and draws.
    /// Returns the `StepReport` (or `null` without a scene).
    pub fn frame(&mut self, budget_ms: f64, playing: bool) -> Result<JsValue, JsValue> {
        let mut report = JsValue::NULL;
        let mut converged_now = false;
        let mut stepped = false;
        if let Some(scene) = &mut self.scene {
            stepped = playing && !scene.solver.is_done();
            let r = if stepped {
                let budget = if budget_ms.is_finite() && budget_ms >= 0.0 { budget_ms } else { 0.0 };
                scene.solver.step(budget / 1e3)
            } else {
                scene.solver.report(0.0)
            };
            converged_now = r.converged && !scene.overlays_done;
            report = serde_wasm_bindgen::to_value(&r).map_err(error)?;
        }
        // The glyphs change only when the solver moved.
        if stepped {
            self.upload_glyphs();
        }
        if converged_now {
            self.upload_overlays();
        }
        self.draw()?;
        Ok(report)
    }

    fn draw(&mut self) -> Result<(), JsValue> {
        let (center, radius) = self.scene.as_ref().map_or((glam::Vec3::ZERO, 1.0), |s| (s.center, s.radius));
        let dir =
            glam::Vec3::new(self.pitch.cos() * self.yaw.cos(), self.pitch.sin(), self.pitch.cos() * self.yaw.sin());
        let eye = center + dir * radius * self.distance;
        let aspect = self.width.max(1) as f32 / self.height.max(1) as f32;
        let proj = crate::render::perspective(0.7, aspect, radius * 0.05, radius * 20.0);
        let view = crate::render::look_at(eye, center, glam::Vec3::Y);
        let light = (dir + glam::Vec3::new(0.3, 0.6, 0.2)).normalize();
        self.renderer.render(&(proj * view).to_cols_array(), light.to_array()).map_err(error)
    }

    /// Runs exactly one unit of work (one CG iteration, projection chunk or L-BFGS iteration) and draws.
    #[wasm_bindgen(js_name = stepOnce)]
    pub fn step_once(&mut self) -> Result<JsValue, JsValue> {
        let mut report = JsValue::NULL;
        if let Some(scene) = &mut self.scene {
            // A zero budget runs one unit: step() always does at least one.
            let r = scene.solver.step(0.0);
            report = serde_wasm_bindgen::to_value(&r).map_err(error)?;
        }
        self.upload_glyphs();
        if let Some(scene) = &self.scene {
            if scene.solver.is_done() && !scene.overlays_done {
                self.upload_overlays();
            }
        }
        self.draw()?;
        Ok(report)
    }

    /// The current field as a `crossframe-field` JSON file (the CLI's format).
    #[wasm_bindgen(js_name = exportField)]
    pub fn export_field(&self) -> Result<String, JsValue> {
        let scene = self.scene.as_ref().ok_or_else(|| error("nothing is loaded"))?;
        let solver = &scene.solver;
        let r = solver.report(0.0);
        let mut file = io::FieldFile::new(solver.mesh(), &solver.frames(), r.energy, solver.params().alignment_weight);
        file.iterations = r.iteration;
        file.converged = r.stop_reason == Some(crate::optimize::StopReason::Converged);
        file.elapsed_s = r.total_elapsed;
        file.solver = Some(format!("{:?}", solver.params().kind).to_lowercase());
        file.stop_reason = r.stop_reason.map(|s| format!("{s:?}"));
        Ok(file.to_json())
    }

    /// The tet mesh as Medit `.mesh` text.
    #[wasm_bindgen(js_name = exportMesh)]
    pub fn export_mesh(&self) -> Result<String, JsValue> {
        let scene = self.scene.as_ref().ok_or_else(|| error("nothing is loaded"))?;
        Ok(io::write_medit(scene.solver.mesh()))
    }

    /// Shows or hides a layer: `"surface"`, `"glyphs"` or `"lines"` (singular edges and streamlines).
    #[wasm_bindgen(js_name = setLayer)]
    pub fn set_layer(&mut self, layer: &str, visible: bool) -> Result<(), JsValue> {
        let layers = &mut self.renderer.layers;
        match layer {
            "surface" => layers.surface = visible,
            "glyphs" => layers.glyphs = visible,
            "lines" => layers.lines = visible,
            other => return Err(error(format!("no layer '{other}' (surface, glyphs, lines)"))),
        }
        Ok(())
    }

    /// Rotates the camera by a mouse drag (pixels).
    pub fn orbit(&mut self, dx: f64, dy: f64) {
        self.yaw += dx as f32 * 0.01;
        self.pitch = (self.pitch + dy as f32 * 0.01).clamp(-1.5, 1.5);
    }

    /// Resets the camera to frame the whole model.
    #[wasm_bindgen(js_name = fitView)]
    pub fn fit_view(&mut self) {
        self.yaw = 0.7;
        self.pitch = 0.45;
        self.distance = 2.6;
    }

    /// Multiplies the camera distance (clamped).
    pub fn zoom(&mut self, factor: f64) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor as f32).clamp(0.3, 20.0);
        }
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
            let mesh = scene.solver.mesh();
            set("tets", JsValue::from(mesh.tets.len() as u32))?;
            set("vertices", JsValue::from(mesh.vertices.len() as u32))?;
            set("faceNodes", JsValue::from(mesh.face_count() as u32))?;
            set("boundaryFaces", JsValue::from(mesh.boundary_faces.len() as u32))?;
            set("glyphs", JsValue::from(scene.glyph_nodes.len() as u32))?;
            set("warnings", serde_wasm_bindgen::to_value(&scene.warnings).map_err(error)?)?;
        }
        Ok(info.into())
    }

    /// A hash of the current frames (see [`SolverHandle::frame_hash`]).
    #[wasm_bindgen(js_name = frameHash)]
    pub fn frame_hash(&self) -> Option<String> {
        self.scene.as_ref().map(|s| format!("{:016x}", crate::frame::hash_frames(&s.solver.frames())))
    }

    /// Singular edges of the converged field (computed when it converges; 0 before).
    #[wasm_bindgen(js_name = singularEdgeCount)]
    pub fn singular_edge_count(&self) -> u32 {
        self.scene.as_ref().map_or(0, |s| s.singular_edges as u32)
    }
}
