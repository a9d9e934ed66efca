//! The WebAssembly adapter: one thin handle around [`Solver`] for JavaScript (wasm32 only).
//!
//! Every method returns `Result<_, JsValue>` with a readable message on error; JavaScript owns the handle and calls
//! `.free()` when done. Arrays cross the boundary flat (`Float64Array`).

use crate::field::optimize::{Clock, Solver, SolverParams};
use crate::generate;
use crate::io;
use crate::tetrahedralize;
use crate::viewer::share;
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

/// `performance` of the window or of the worker this runs in.
fn global_performance() -> Option<web_sys::Performance> {
    use wasm_bindgen::JsCast;
    js_sys::Reflect::get(&js_sys::global(), &JsValue::from_str("performance")).ok()?.dyn_into().ok()
}

fn error(message: impl std::fmt::Display) -> JsValue {
    JsValue::from(js_sys::Error::new(&message.to_string()))
}

/// Puts the file name in front of an error's message (once).
fn named(name: &str, e: JsValue) -> JsValue {
    use wasm_bindgen::JsCast;
    let text =
        e.dyn_ref::<js_sys::Error>().map(|x| String::from(x.message())).or_else(|| e.as_string()).unwrap_or_default();
    if text.starts_with(name) {
        e
    } else {
        error(format!("{name}: {text}"))
    }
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

/// The parameters of a named solver preset — `default`, or `paper` ([`SolverParams::paper`], what `crossframe
/// solve --solver paper` runs) — as an object the solver constructors accept, so that the page names presets rather
/// than spelling them out.
#[wasm_bindgen(js_name = solverPreset)]
pub fn solver_preset(name: &str) -> Result<JsValue, JsValue> {
    let params = match name {
        "default" => SolverParams::default(),
        "paper" => SolverParams::paper(),
        _ => return Err(error(format!("no solver preset '{}'", name.chars().take(20).collect::<String>()))),
    };
    serde_wasm_bindgen::to_value(&params).map_err(error)
}

/// The tet mesh of an uploaded file, read in the browser: a tet mesh (`.mesh`, `.msh`, gzip) as is, a surface
/// (`.obj`, `.stl`, `.off`) tetrahedralized with about `tets` tets.
fn read_any(name: &str, bytes: &[u8], tets: u32) -> Result<(crate::geometry::RawTetMesh, Vec<String>), JsValue> {
    let data = io::maybe_gunzip(bytes).map_err(|e| error(format!("{name}: {e}")))?;
    if io::detect_format(name, &data) == Some(io::MeshFormat::Surface) {
        let t = tetrahedralize::tetrahedralize_file(name, &data, &tetra_params(tets)?)
            .map_err(|e| error(format!("{name}: {e}")))?;
        Ok((t.mesh, t.warnings))
    } else {
        Ok((io::read_tet_mesh_bytes(name, &data).map_err(|e| error(format!("{name}: {e}")))?, Vec::new()))
    }
}

fn tetra_params(tets: u32) -> Result<tetrahedralize::TetraParams, JsValue> {
    let params = tetrahedralize::TetraParams {
        size: tetrahedralize::TetSize::Count(tets as usize),
        ..tetrahedralize::TetraParams::default()
    };
    params.validate().map_err(error)?;
    Ok(params)
}

/// A tet mesh from flat arrays: `vertices` `[3 n_v]`, `tets` `[4 n_t]` (0-based).
fn raw_from_arrays(vertices: &[f64], tets: &[u32]) -> Result<crate::geometry::RawTetMesh, JsValue> {
    if !vertices.len().is_multiple_of(3) || !tets.len().is_multiple_of(4) {
        return Err(error("vertices must hold 3 numbers per vertex and tets 4 indices per tet"));
    }
    Ok(crate::geometry::RawTetMesh {
        vertices: vertices.chunks_exact(3).map(|c| glam::DVec3::new(c[0], c[1], c[2])).collect(),
        tets: tets.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect(),
    })
}

/// Tetrahedralizes a surface file (`.obj`, `.stl`, `.off`, optionally gzip) or, with empty `bytes`, the built-in
/// surface `name`, into about `tets` tets. Returns `{ vertices: Float64Array [3 n_v], tets: Uint32Array [4 n_t],
/// quality, warnings, cellSize }`. Pure computation: the page runs it in a Web Worker.
#[wasm_bindgen(js_name = tetrahedralizeSurface)]
pub fn tetrahedralize_surface(name: &str, bytes: &[u8], tets: u32) -> Result<JsValue, JsValue> {
    let params = tetra_params(tets)?;
    let t = if bytes.is_empty() {
        let raw = generate::builtin_surface(name).ok_or_else(|| error(format!("no built-in surface '{name}'")))?;
        let surface = crate::geometry::surface::clean_surface(raw).map_err(error)?;
        tetrahedralize::tetrahedralize_surface(&surface, &params).map_err(|e| error(format!("{name}: {e}")))?
    } else {
        tetrahedralize::tetrahedralize_file(name, bytes, &params).map_err(|e| error(format!("{name}: {e}")))?
    };
    let out = mesh_object(&t.mesh, &t.warnings)?;
    js_sys::Reflect::set(&out, &"quality".into(), &serde_wasm_bindgen::to_value(&t.quality).map_err(error)?)?;
    js_sys::Reflect::set(&out, &"cellSize".into(), &JsValue::from(t.cell_size))?;
    Ok(out.into())
}

/// `{ vertices: Float64Array [3 n_v], tets: Uint32Array [4 n_t], warnings }` of a tet mesh.
fn mesh_object(mesh: &crate::geometry::RawTetMesh, warnings: &[String]) -> Result<js_sys::Object, JsValue> {
    let out = js_sys::Object::new();
    let vertices: Vec<f64> = mesh.vertices.iter().flat_map(|v| v.to_array()).collect();
    let tets: Vec<u32> = mesh.tets.iter().flatten().copied().collect();
    js_sys::Reflect::set(&out, &"vertices".into(), &js_sys::Float64Array::from(&vertices[..]))?;
    js_sys::Reflect::set(&out, &"tets".into(), &js_sys::Uint32Array::from(&tets[..]))?;
    js_sys::Reflect::set(&out, &"warnings".into(), &serde_wasm_bindgen::to_value(warnings).map_err(error)?)?;
    Ok(out)
}

/// The tet mesh of a built-in model (empty `bytes`) or of a file: tet meshes as read, surfaces (built-in or
/// `.obj`/`.stl`/`.off`) tetrahedralized with about `tets` tets. Returns `{ vertices: Float64Array [3 n_v], tets:
/// Uint32Array [4 n_t], warnings, quality (surfaces only), cellSize (surfaces only) }`. Pure computation: the page runs
/// it in its worker.
#[wasm_bindgen(js_name = meshArrays)]
pub fn mesh_arrays(name: &str, bytes: &[u8], tets: u32) -> Result<JsValue, JsValue> {
    let surface_like = if bytes.is_empty() { generate::builtin_surface(name).is_some() } else { is_surface_file(name) };
    if surface_like {
        return tetrahedralize_surface(name, bytes, tets);
    }
    let raw = if bytes.is_empty() {
        generate::builtin_model(name).ok_or_else(|| error(format!("no built-in model '{name}'")))?
    } else {
        io::read_tet_mesh_bytes(name, bytes).map_err(|e| error(format!("{name}: {e}")))?
    };
    Ok(mesh_object(&raw, &[])?.into())
}

/// A 64-bit FNV-1a hash of flat frames (`[9 n]`), as 16 hex digits (see [`SolverHandle::frame_hash`]).
#[wasm_bindgen(js_name = hashFrames)]
pub fn hash_frames(frames: &[f64]) -> String {
    format!("{:016x}", crate::field::frame::hash_frames(frames))
}

/// Whether a file name is a surface that needs tetrahedralizing (`.obj`, `.stl`, `.off`, optionally `.gz`).
#[wasm_bindgen(js_name = isSurfaceFile)]
pub fn is_surface_file(name: &str) -> bool {
    io::detect_format(name, &[]) == Some(io::MeshFormat::Surface)
}

/// The built-in models: `{ tetMeshes: [...], surfaces: [...] }`.
#[wasm_bindgen(js_name = builtinModels)]
pub fn builtin_models() -> Result<JsValue, JsValue> {
    let out = js_sys::Object::new();
    let set = |k: &str, v: JsValue| js_sys::Reflect::set(&out, &JsValue::from_str(k), &v).map(|_| ());
    set("tetMeshes", serde_wasm_bindgen::to_value(&generate::BUILTIN_MODELS).map_err(error)?)?;
    set("surfaces", serde_wasm_bindgen::to_value(&generate::BUILTIN_SURFACES).map_err(error)?)?;
    Ok(out.into())
}

/// Encodes a scene `{ model, name, data: Uint8Array, tets, wa, initWa, solver, camera: [yaw, pitch, distance], hidden }`
/// as a share-link fragment (without `#`); an upload too large for a link is an error with a message.
#[wasm_bindgen(js_name = encodeShareFragment)]
pub fn encode_share_fragment(scene: JsValue) -> Result<String, JsValue> {
    let s: SceneJs = serde_wasm_bindgen::from_value(scene).map_err(|e| error(format!("invalid scene: {e}")))?;
    let model = match (s.model, s.name, s.data) {
        (Some(m), _, _) => share::SharedModel::Builtin(m),
        (None, Some(name), Some(data)) => share::SharedModel::Upload { name, bytes: data.0 },
        _ => return Err(error("a scene needs a model name or an uploaded file")),
    };
    let scene = share::SharedScene {
        model,
        tets: s.tets,
        alignment_weight: s.wa,
        init_alignment_weight: s.init_wa,
        solver: s.solver,
        camera: s.camera,
        hidden_layers: s.hidden.unwrap_or_default(),
        clip: s.clip,
    };
    share::encode_share_fragment(&scene).map_err(error)
}

/// Decodes a share-link fragment into the scene object of [`encode_share_fragment`]; a bad link is an error whose
/// message says what is wrong.
#[wasm_bindgen(js_name = decodeShareFragment)]
pub fn decode_share_fragment(fragment: &str) -> Result<JsValue, JsValue> {
    let scene = share::decode_share_fragment(fragment).map_err(error)?;
    let (model, name, data) = match scene.model {
        share::SharedModel::Builtin(m) => (Some(m), None, None),
        share::SharedModel::Upload { name, bytes } => (None, Some(name), Some(ByteBuf(bytes))),
    };
    let out = SceneJs {
        model,
        name,
        data,
        tets: scene.tets,
        wa: scene.alignment_weight,
        init_wa: scene.init_alignment_weight,
        solver: scene.solver,
        camera: scene.camera,
        hidden: Some(scene.hidden_layers),
        clip: scene.clip,
    };
    let serializer = serde_wasm_bindgen::Serializer::new().serialize_maps_as_objects(true);
    serde::Serialize::serialize(&out, &serializer).map_err(error)
}

/// Bytes that cross as a `Uint8Array`.
#[derive(Debug)]
struct ByteBuf(Vec<u8>);

impl serde::Serialize for ByteBuf {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_bytes(&self.0)
    }
}

impl<'de> serde::Deserialize<'de> for ByteBuf {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<ByteBuf, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = ByteBuf;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("bytes")
            }
            fn visit_bytes<E: serde::de::Error>(self, v: &[u8]) -> Result<ByteBuf, E> {
                Ok(ByteBuf(v.to_vec()))
            }
            fn visit_byte_buf<E: serde::de::Error>(self, v: Vec<u8>) -> Result<ByteBuf, E> {
                Ok(ByteBuf(v))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<ByteBuf, A::Error> {
                let mut out = Vec::new();
                while let Some(b) = seq.next_element::<u8>()? {
                    out.push(b);
                }
                Ok(ByteBuf(out))
            }
        }
        deserializer.deserialize_bytes(Visitor)
    }
}

/// The scene object of the share-link functions.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "camelCase")]
struct SceneJs {
    #[serde(default)]
    model: Option<String>,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    data: Option<ByteBuf>,
    #[serde(default)]
    tets: Option<u32>,
    #[serde(default)]
    wa: Option<f64>,
    #[serde(default)]
    init_wa: Option<f64>,
    #[serde(default)]
    solver: Option<String>,
    #[serde(default)]
    camera: Option<[f64; 3]>,
    #[serde(default)]
    hidden: Option<Vec<String>>,
    #[serde(default)]
    clip: Option<(u8, f64)>,
}

/// Checks the mesh and parameters and makes a solver that keeps time with `performance.now()`.
fn new_solver(raw: crate::geometry::RawTetMesh, params: JsValue) -> Result<(Solver, Vec<String>), JsValue> {
    let params = params_from(params)?;
    let (mesh, report) = raw.build().map_err(error)?;
    let mut solver = Solver::new(mesh, params).map_err(error)?;
    solver.set_clock(Box::new(PerformanceClock(global_performance())));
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

    /// A solver on an uploaded file: a tet mesh (`.mesh`, `.msh`, optionally gzip-compressed), or a surface
    /// (`.obj`, `.stl`, `.off`) tetrahedralized with about `tets` tets.
    #[wasm_bindgen(js_name = fromFile)]
    pub fn from_file(name: &str, bytes: &[u8], tets: u32, params: JsValue) -> Result<SolverHandle, JsValue> {
        let (raw, mut warnings) = read_any(name, bytes, tets)?;
        let mut handle = Self::from_raw(raw, params).map_err(|e| named(name, e))?;
        warnings.append(&mut handle.warnings);
        handle.warnings = warnings;
        Ok(handle)
    }

    /// A solver on a tet mesh given as flat arrays (`vertices` `[3 n_v]`, `tets` `[4 n_t]`), e.g. from
    /// [`tetrahedralize_surface`] in a worker.
    #[wasm_bindgen(js_name = fromArrays)]
    pub fn from_arrays(vertices: &[f64], tets: &[u32], params: JsValue) -> Result<SolverHandle, JsValue> {
        Self::from_raw(raw_from_arrays(vertices, tets)?, params)
    }

    fn from_raw(raw: crate::geometry::RawTetMesh, params: JsValue) -> Result<SolverHandle, JsValue> {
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

    /// The current band-4 coefficients, `[9 n_f]` (index `4 + m` per node; the reference frame's until the
    /// optimization starts).
    #[wasm_bindgen(js_name = fieldSh)]
    pub fn field_sh(&self) -> Vec<f64> {
        let sh = self.solver.field_sh();
        if sh.is_empty() {
            return crate::field::sh::REFERENCE.repeat(self.solver.mesh().face_count());
        }
        sh.iter().flatten().copied().collect()
    }

    /// The current `StepReport` without stepping.
    pub fn report(&self) -> Result<JsValue, JsValue> {
        serde_wasm_bindgen::to_value(&self.solver.report(0.0)).map_err(error)
    }

    /// Whether the solver has stopped.
    #[wasm_bindgen(js_name = isDone)]
    pub fn is_done(&self) -> bool {
        self.solver.is_done()
    }

    /// The current field as a `crossframe-field` JSON file (the CLI's format).
    #[wasm_bindgen(js_name = exportField)]
    pub fn export_field(&self) -> String {
        field_file_json(&self.solver)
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
        hash_frames(&self.solver.frames())
    }

    /// Number of singular interior edges of the current field (§3.1).
    #[wasm_bindgen(js_name = singularEdgeCount)]
    pub fn singular_edge_count(&self) -> u32 {
        crate::field::analysis::find_singular_edges(self.solver.mesh(), &self.solver.frame_rotations()).len() as u32
    }

    /// The singular edges of the current field, `[3 k]`: per edge its two vertex indices and the angle (radians) of
    /// the transition around it — computed here, in the worker, so that the page's `App.setField` need not.
    #[wasm_bindgen(js_name = singularEdges)]
    pub fn singular_edges(&self) -> Vec<f64> {
        let edges = crate::field::analysis::find_singular_edges(self.solver.mesh(), &self.solver.frame_rotations());
        edges.iter().flat_map(|e| [f64::from(e.edge[0]), f64::from(e.edge[1]), e.angle]).collect()
    }
}

/// Singular edges from [`SolverHandle::singular_edges`]'s `[3 k]` layout, checked against the mesh's vertex count.
fn singular_edges_from_flat(
    flat: &[f64],
    vertices: usize,
) -> Result<Vec<crate::field::analysis::SingularEdge>, JsValue> {
    if !flat.len().is_multiple_of(3) {
        return Err(error(format!("{} numbers are not whole singular edges (three each)", flat.len())));
    }
    let vertex = |x: f64| {
        (x >= 0.0 && x.fract() == 0.0 && x < vertices as f64)
            .then_some(x as u32)
            .ok_or_else(|| error(format!("singular edge vertex {x} is not one of the mesh's {vertices} vertices")))
    };
    flat.chunks_exact(3)
        .map(|c| Ok(crate::field::analysis::SingularEdge { edge: [vertex(c[0])?, vertex(c[1])?], angle: c[2] }))
        .collect()
}

/// The field file of a solver's current state.
fn field_file_json(solver: &Solver) -> String {
    let r = solver.report(0.0);
    let mut file = io::FieldFile::new(solver.mesh(), &solver.frames(), r.energy, solver.params().alignment_weight);
    file.iterations = r.iteration;
    file.converged = r.stop_reason == Some(crate::field::optimize::StopReason::Converged);
    file.elapsed_s = r.total_elapsed;
    file.solver = Some(format!("{:?}", solver.params().kind).to_lowercase());
    file.stop_reason = r.stop_reason.map(|s| format!("{s:?}"));
    file.to_json()
}

/// The demo's scene: the tet mesh, the latest field the solver (in the page's worker) sent, and what the renderer
/// is given of them.
struct Scene {
    mesh: crate::geometry::mesh::TetMesh,
    warnings: Vec<String>,
    /// The latest field: rotations `[9 n_f]` row-major (columns = axes), as matrices, and band-4 coefficients.
    frames: Vec<f64>,
    rotations: Vec<glam::DMat3>,
    sh: Vec<crate::field::sh::Sh9>,
    converged: bool,
    /// Face nodes that carry a glyph (a deterministic subsample).
    glyph_nodes: Vec<u32>,
    /// Boundary faces (indices into `boundary_faces`) that carry a cross (a deterministic subsample).
    cross_faces: Vec<u32>,
    glyph_size: f32,
    center: glam::Vec3,
    radius: f32,
    /// The converged field's singular edges (`None` until known) and their graph.
    singular: Option<Vec<crate::field::analysis::SingularEdge>>,
    singular_graph: crate::field::analysis::SingularGraph,
    /// Streamline seeds clicked by the user.
    seeds: Vec<glam::DVec3>,
    /// The face node whose descriptor function is shown.
    descriptor_node: Option<usize>,
    /// The clipping plane and the tets it keeps.
    clip: Option<(crate::viewer::views::ClipPlane, Vec<bool>)>,
}

/// Glyphs and crosses drawn at most.
const MAX_GLYPHS: usize = 700;
const MAX_CROSSES: usize = 1000;

/// The browser demo's view: the mesh, the latest field and the renderer behind one handle. The solver runs in a
/// worker (a [`SolverHandle`]) that sends fields; JavaScript passes them to [`App::set_field`], calls
/// [`App::draw`] from `requestAnimationFrame`, and `.free()` when done.
#[wasm_bindgen]
pub struct App {
    renderer: crate::render::Renderer,
    scene: Option<Scene>,
    yaw: f32,
    pitch: f32,
    distance: f32,
    /// Pan offset of the orbit target from the model centre (world units).
    target_offset: glam::Vec3,
    width: u32,
    height: u32,
}

#[wasm_bindgen]
impl App {
    /// A renderer on `canvas` (WebGPU, or WebGL2 where the browser has no WebGPU adapter).
    pub async fn create(canvas: web_sys::HtmlCanvasElement) -> Result<App, JsValue> {
        let (width, height) = (canvas.width(), canvas.height());
        let renderer = crate::render::Renderer::new(canvas).await.map_err(error)?;
        let mut app = App {
            renderer,
            scene: None,
            yaw: 0.0,
            pitch: 0.0,
            distance: 0.0,
            target_offset: glam::Vec3::ZERO,
            width,
            height,
        };
        app.fit_view();
        Ok(app)
    }

    /// `"webgpu"` or `"webgl2"`.
    pub fn backend(&self) -> String {
        self.renderer.backend().to_string()
    }

    /// Replaces the scene by a tet mesh given as flat arrays (`vertices` `[3 n_v]`, `tets` `[4 n_t]`) with the
    /// warnings of whatever made it; the field is the identity until [`App::set_field`]. On error the previous
    /// scene stays. Returns `{ tets, vertices, faceNodes, boundaryFaces, glyphs, warnings, backend }`.
    #[wasm_bindgen(js_name = loadMesh)]
    pub fn load_mesh(&mut self, vertices: &[f64], tets: &[u32], mut warnings: Vec<String>) -> Result<JsValue, JsValue> {
        let (mesh, report) = raw_from_arrays(vertices, tets)?.build().map_err(error)?;
        warnings.extend(report.warnings());
        let (lo, hi) = mesh.bounds();
        let center = ((lo + hi) * 0.5).as_vec3();
        let radius = ((hi - lo).length() * 0.5).max(1e-30) as f32;
        let n = mesh.face_count();
        let stride = n.div_ceil(MAX_GLYPHS).max(1);
        let glyph_nodes: Vec<u32> = (0..n).step_by(stride).map(|i| i as u32).collect();
        let nb = mesh.boundary_faces.len();
        let cross_faces: Vec<u32> = (0..nb).step_by(nb.div_ceil(MAX_CROSSES).max(1)).map(|i| i as u32).collect();
        let glyph_size = (0.4 * crate::field::analysis::mean_edge_length(&mesh)) as f32;
        self.renderer.set_surface(&crate::viewer::views::boundary_triangles(&mesh));
        self.renderer.set_lines(&[]);
        self.renderer.set_section(&[]);
        self.renderer.set_descriptor(&[]);
        self.renderer.clipping = false;
        let identity: Vec<f64> = (0..n).flat_map(|_| [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]).collect();
        self.scene = Some(Scene {
            rotations: vec![glam::DMat3::IDENTITY; n],
            sh: vec![crate::field::sh::REFERENCE; n],
            frames: identity,
            converged: false,
            mesh,
            warnings,
            glyph_nodes,
            cross_faces,
            glyph_size,
            center,
            radius,
            singular: None,
            singular_graph: Default::default(),
            seeds: Vec::new(),
            descriptor_node: None,
            clip: None,
        });
        self.target_offset = glam::Vec3::ZERO;
        self.fit_view();
        self.upload_field_views(true);
        self.info()
    }

    /// The latest field from the solver: `frames` `[9 n_f]` (row-major rotations), `sh` `[9 n_f]` (band-4
    /// coefficients), and whether the solver has converged (then singular edges and streamlines are shown). With a
    /// converged field, `singular` may carry its singular edges as [`SolverHandle::singular_edges`] gives them
    /// (`[3 k]`: two vertex indices and an angle each), computed where the solver runs; otherwise they are found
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
        let n = scene.mesh.face_count();
        if frames.len() != 9 * n || sh.len() != 9 * n {
            return Err(error(format!(
                "the field has {} frames and {} coefficient vectors for {n} face nodes",
                frames.len() / 9,
                sh.len() / 9
            )));
        }
        let given = match (converged, singular) {
            (true, Some(flat)) => Some(singular_edges_from_flat(&flat, scene.mesh.vertices.len())?),
            _ => None,
        };
        scene.rotations = frames
            .chunks_exact(9)
            .map(|r| glam::DMat3::from_cols_array(&[r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]]))
            .collect();
        scene.sh = sh.chunks_exact(9).map(|c| std::array::from_fn(|k| c[k])).collect();
        scene.frames = frames;
        let newly_converged = converged && !scene.converged;
        scene.converged = converged;
        if newly_converged || !converged {
            scene.singular = given;
        }
        self.upload_field_views(true);
        let has_seeds = self.scene.as_ref().is_some_and(|s| !s.seeds.is_empty());
        if newly_converged || has_seeds {
            self.upload_overlays();
        }
        Ok(())
    }

    /// Glyphs, crosses, the descriptor and (when `section`) the section: whatever follows the field.
    fn upload_field_views(&mut self, section: bool) {
        let Some(scene) = &mut self.scene else { return };
        let mesh = &scene.mesh;
        let face_kept = scene.clip.as_ref().map(|(_, kept)| crate::viewer::views::face_kept(mesh, kept));
        let shown = |f: usize| face_kept.as_ref().is_none_or(|k| k[f]);
        let mut data = Vec::with_capacity(13 * scene.glyph_nodes.len());
        for &i in &scene.glyph_nodes {
            if !shown(i as usize) {
                continue;
            }
            let c = mesh.face_center(i as usize).as_vec3();
            let r = scene.rotations[i as usize];
            data.extend_from_slice(&c.to_array());
            for axis in [r.x_axis, r.y_axis, r.z_axis] {
                data.extend_from_slice(&axis.as_vec3().to_array());
            }
            data.push(scene.glyph_size);
        }
        self.renderer.set_glyphs(&data);
        let faces: Vec<u32> =
            scene.cross_faces.iter().copied().filter(|&b| shown(mesh.boundary_faces[b as usize] as usize)).collect();
        let size = 1.5 * scene.glyph_size as f64;
        let rotations = &scene.rotations;
        let crosses =
            crate::viewer::views::boundary_crosses(mesh, &faces, |f| rotations[f], size, 0.002 * scene.radius as f64);
        self.renderer.set_crosses(&crosses);
        if let Some(node) = scene.descriptor_node {
            let glyph = crate::viewer::views::descriptor_glyph(
                mesh.face_center(node),
                &scene.sh[node],
                4.0 * scene.glyph_size as f64,
                24,
            );
            self.renderer.set_descriptor(&glyph);
        }
        if let (Some((plane, _)), true) = (&scene.clip, section) {
            let residuals = crate::field::energy::tet_smoothness_residuals(mesh, &scene.sh);
            let (triangles, _) = crate::viewer::views::section(mesh, &residuals, *plane);
            self.renderer.set_section(&triangles);
        }
    }

    /// Singular edges (once converged) and the streamlines (from the centre once converged, and from every
    /// clicked seed) of the current field.
    fn upload_overlays(&mut self) {
        let Some(scene) = &mut self.scene else { return };
        let mesh = &scene.mesh;
        let mut segments = Vec::new();
        if scene.converged {
            let singular = scene
                .singular
                .get_or_insert_with(|| crate::field::analysis::find_singular_edges(mesh, &scene.rotations));
            scene.singular_graph = crate::field::analysis::summarize_singular_graph(mesh, singular);
            crate::viewer::views::singular_segments(mesh, singular, &mut segments);
        }
        let mut seeds = scene.seeds.clone();
        if scene.converged {
            seeds.insert(0, scene.center.as_dvec3());
        }
        for seed in seeds {
            let lines = crate::field::analysis::trace_streamlines(mesh, &scene.rotations, seed, &Default::default());
            crate::viewer::views::streamline_segments(&lines, &mut segments);
        }
        self.renderer.set_lines(&segments);
    }

    fn view_proj(&self) -> glam::Mat4 {
        let (center, radius) = self.scene.as_ref().map_or((glam::Vec3::ZERO, 1.0), |s| (s.center, s.radius));
        let target = center + self.target_offset;
        let dir = self.view_direction();
        let eye = target + dir * radius * self.distance;
        let aspect = self.width.max(1) as f32 / self.height.max(1) as f32;
        let proj = crate::render::perspective(0.7, aspect, radius * 0.02, radius * 40.0);
        let view = crate::render::look_at(eye, target, glam::Vec3::Y);
        proj * view
    }

    /// The light direction: from the camera, tilted up.
    fn light(&self) -> glam::Vec3 {
        (self.view_direction() + glam::Vec3::new(0.3, 0.6, 0.2)).normalize()
    }

    fn view_direction(&self) -> glam::Vec3 {
        glam::Vec3::new(self.pitch.cos() * self.yaw.cos(), self.pitch.sin(), self.pitch.cos() * self.yaw.sin())
    }

    /// Draws the scene (right before reading the canvas for a screenshot; animation frames call
    /// [`App::draw_if_changed`]).
    pub fn draw(&mut self) -> Result<(), JsValue> {
        let (vp, light) = (self.view_proj(), self.light());
        self.renderer.render(&vp.to_cols_array(), light.to_array()).map_err(error)
    }

    /// Draws the scene if anything shown changed since the last draw (a new field, the camera, a layer, the clip,
    /// picks, the size), and returns whether it drew: an unchanged canvas keeps its last frame, so idle frames
    /// cost nothing and leave the CPU to the solver's worker. Call once per animation frame.
    #[wasm_bindgen(js_name = drawIfChanged)]
    pub fn draw_if_changed(&mut self) -> Result<bool, JsValue> {
        let (vp, light) = (self.view_proj(), self.light());
        self.renderer.render_if_changed(&vp.to_cols_array(), light.to_array()).map_err(error)
    }

    /// A click on the canvas at pixel `(x, y)`: the boundary (or section) point under it seeds six streamlines and
    /// shows the descriptor function of the nearest face node. Returns `{ faceNode, point: [x, y, z] }` or `null`
    /// when the click misses the model.
    pub fn click(&mut self, x: f64, y: f64) -> Result<JsValue, JsValue> {
        let inverse = self.view_proj().inverse().as_dmat4();
        let Some(scene) = &mut self.scene else { return Ok(JsValue::NULL) };
        let ndc_x = 2.0 * x / self.width.max(1) as f64 - 1.0;
        let ndc_y = 1.0 - 2.0 * y / self.height.max(1) as f64;
        let unproject = |z: f64| {
            let p = inverse * glam::DVec4::new(ndc_x, ndc_y, z, 1.0);
            p.truncate() / p.w
        };
        let (near, far) = (unproject(0.0), unproject(1.0));
        let mesh = &scene.mesh;
        let kept = scene.clip.as_ref().map(|(_, k)| &k[..]);
        let Some((t, face)) = crate::viewer::views::pick(mesh, near, far - near, kept) else {
            return Ok(JsValue::NULL);
        };
        let hit = near.lerp(far, t);
        let tet = crate::viewer::views::tet_behind(mesh, face, kept);
        let seed = crate::viewer::views::inside_point(mesh, tet, hit);
        scene.seeds.push(seed);
        if scene.seeds.len() > 12 {
            scene.seeds.remove(0);
        }
        scene.descriptor_node = Some(face);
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
            scene.seeds.clear();
            scene.descriptor_node = None;
        }
        self.renderer.set_descriptor(&[]);
        self.upload_overlays();
        self.draw()
    }

    /// Number of clicked streamline seeds.
    #[wasm_bindgen(js_name = seedCount)]
    pub fn seed_count(&self) -> u32 {
        self.scene.as_ref().map_or(0, |s| s.seeds.len() as u32)
    }

    /// Clips the view: keeps the tets whose centroid lies below `fraction` ∈ [0, 1] of the bounding box along
    /// `axis` (0, 1, 2 = x, y, z) and shows their section coloured by the residual `E_s(T)` (Fig. 7); `enabled =
    /// false` shows the whole model again.
    #[wasm_bindgen(js_name = setClip)]
    pub fn set_clip(&mut self, enabled: bool, axis: u32, fraction: f64) -> Result<(), JsValue> {
        if axis > 2 || !fraction.is_finite() {
            return Err(error(format!(
                "the clipping plane needs an axis 0–2 and a finite position, not {axis}, {fraction}"
            )));
        }
        let Some(scene) = &mut self.scene else { return Ok(()) };
        let mesh = &scene.mesh;
        if enabled {
            let (lo, hi) = mesh.bounds();
            let a = axis as usize;
            let plane =
                crate::viewer::views::ClipPlane { axis: a, offset: lo[a] + fraction.clamp(0.0, 1.0) * (hi[a] - lo[a]) };
            let (_, kept) = crate::viewer::views::section(mesh, &[], plane);
            scene.clip = Some((plane, kept));
            self.renderer.clipping = true;
        } else {
            scene.clip = None;
            self.renderer.set_section(&[]);
            self.renderer.clipping = false;
        }
        self.upload_field_views(true);
        self.draw()
    }

    /// The tet mesh as Medit `.mesh` text.
    #[wasm_bindgen(js_name = exportMesh)]
    pub fn export_mesh(&self) -> Result<String, JsValue> {
        let scene = self.scene.as_ref().ok_or_else(|| error("nothing is loaded"))?;
        Ok(io::write_medit(&scene.mesh))
    }

    /// Shows or hides a layer: `"surface"`, `"glyphs"`, `"lines"` (singular edges and streamlines), `"crosses"`
    /// (the field on the boundary), `"section"`, `"descriptor"`.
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
            other => {
                return Err(error(format!("no layer '{other}' (surface, glyphs, lines, crosses, section, descriptor)")))
            }
        }
        Ok(())
    }

    /// Rotates the camera by a mouse drag (pixels).
    pub fn orbit(&mut self, dx: f64, dy: f64) {
        if dx.is_finite() && dy.is_finite() {
            self.yaw += dx as f32 * 0.01;
            self.pitch = (self.pitch + dy as f32 * 0.01).clamp(-1.5, 1.5);
        }
    }

    /// Moves the orbit target by a drag (pixels) in the view plane.
    pub fn pan(&mut self, dx: f64, dy: f64) {
        let Some(scene) = &self.scene else { return };
        if !(dx.is_finite() && dy.is_finite()) {
            return;
        }
        let dir = self.view_direction();
        let right = dir.cross(glam::Vec3::Y).normalize_or_zero();
        let up = right.cross(dir).normalize_or_zero();
        // Pixels to world units at the target's distance (field of view 0.7 rad).
        let scale = 2.0 * scene.radius * self.distance * (0.35f32).tan() / self.height.max(1) as f32;
        self.target_offset += (right * dx as f32 - up * dy as f32) * scale;
    }

    /// Resets the camera to frame the whole model.
    #[wasm_bindgen(js_name = fitView)]
    pub fn fit_view(&mut self) {
        self.yaw = 0.7;
        self.pitch = 0.45;
        self.distance = 2.6;
        self.target_offset = glam::Vec3::ZERO;
    }

    /// The camera: `[yaw, pitch, distance]` (radians, radians, model radii).
    pub fn camera(&self) -> Vec<f64> {
        vec![self.yaw as f64, self.pitch as f64, self.distance as f64]
    }

    /// Sets the camera (see [`App::camera`]); values out of range are clamped, non-finite ones ignored.
    #[wasm_bindgen(js_name = setCamera)]
    pub fn set_camera(&mut self, yaw: f64, pitch: f64, distance: f64) {
        if yaw.is_finite() {
            self.yaw = yaw as f32;
        }
        if pitch.is_finite() {
            self.pitch = (pitch as f32).clamp(-1.5, 1.5);
        }
        if distance.is_finite() {
            self.distance = (distance as f32).clamp(0.3, 20.0);
        }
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
            let mesh = &scene.mesh;
            set("tets", JsValue::from(mesh.tets.len() as u32))?;
            set("vertices", JsValue::from(mesh.vertices.len() as u32))?;
            set("faceNodes", JsValue::from(mesh.face_count() as u32))?;
            set("boundaryFaces", JsValue::from(mesh.boundary_faces.len() as u32))?;
            set("glyphs", JsValue::from(scene.glyph_nodes.len() as u32))?;
            set("warnings", serde_wasm_bindgen::to_value(&scene.warnings).map_err(error)?)?;
        }
        Ok(info.into())
    }

    /// A hash of the shown frames (see [`SolverHandle::frame_hash`]).
    #[wasm_bindgen(js_name = frameHash)]
    pub fn frame_hash(&self) -> Option<String> {
        self.scene.as_ref().map(|s| hash_frames(&s.frames))
    }

    /// Singular edges of the converged field (computed when it converges; 0 before).
    #[wasm_bindgen(js_name = singularEdgeCount)]
    pub fn singular_edge_count(&self) -> u32 {
        self.scene.as_ref().map_or(0, |s| s.singular_graph.edges as u32)
    }

    /// The converged field's singular graph (`analysis::SingularGraph`: `edges`, `components`, `junctions`,
    /// `interior_ends`, `boundary_vertices`, `length` in mesh units; all 0 before it converges).
    #[wasm_bindgen(js_name = singularGraph)]
    pub fn singular_graph(&self) -> Result<JsValue, JsValue> {
        let graph = self.scene.as_ref().map(|s| s.singular_graph).unwrap_or_default();
        serde_wasm_bindgen::to_value(&graph).map_err(error)
    }
}
