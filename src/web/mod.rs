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

/// The page's view (the renderer): the one-thread build only, which the page's thread loads.
#[cfg(not(threads))]
mod app;
#[cfg(not(threads))]
pub use app::App;

/// Starts the solver's `threads` threads (the threaded build only, in a cross-origin isolated worker; a promise):
/// rayon's pool on `2 threads − 1` Web Workers sharing this module's memory — `threads − 1` of them the chunked
/// primitives' spinning helpers (`parallel`), the other `threads` rayon's own — the calling worker being the first
/// thread. Call it once, before anything else.
#[cfg(threads)]
#[wasm_bindgen(js_name = startThreads)]
pub fn start_threads(threads: u32) -> Result<js_sys::Promise, JsValue> {
    if !(2..=64).contains(&threads) {
        return Err(error(format!("the solver's threads must be 2 to 64, not {threads}")));
    }
    crate::parallel::set_browser_threads(threads as usize);
    Ok(wasm_bindgen_rayon::init_thread_pool(2 * threads as usize - 1))
}

/// The threads the solver runs on (1 in the one-thread build; in the threaded one, those of [`start_threads`]).
#[wasm_bindgen(js_name = solverThreads)]
pub fn solver_threads() -> u32 {
    crate::parallel::threads() as u32
}

#[wasm_bindgen(start)]
fn start() {
    console_error_panic_hook::set_once();
}

#[wasm_bindgen]
extern "C" {
    /// `performance.now()` of the window or the worker this runs on (milliseconds).
    #[wasm_bindgen(js_namespace = performance, js_name = now)]
    fn performance_now() -> f64;
}

/// `performance.now()` in seconds (no JavaScript object held: `Send`, as the threaded build's solver needs).
struct PerformanceClock;

impl Clock for PerformanceClock {
    fn now_seconds(&self) -> f64 {
        performance_now() / 1e3
    }
}

pub(super) fn error(message: impl std::fmt::Display) -> JsValue {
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
pub(super) fn raw_from_arrays(vertices: &[f64], tets: &[u32]) -> Result<crate::geometry::RawTetMesh, JsValue> {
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

/// The tet mesh of a built-in model (`builtin`: `name` is its name) or of a file (`bytes`; an empty file is an error,
/// whatever its name): tet meshes as read, surfaces (built-in or `.obj`/`.stl`/`.off`) tetrahedralized with about
/// `tets` tets. Returns `{ vertices: Float64Array [3 n_v], tets: Uint32Array [4 n_t], warnings, quality (surfaces
/// only), cellSize (surfaces only) }`. Pure computation: the page runs it in its worker.
#[wasm_bindgen(js_name = meshArrays)]
pub fn mesh_arrays(name: &str, bytes: &[u8], tets: u32, builtin: bool) -> Result<JsValue, JsValue> {
    if builtin {
        if generate::builtin_surface(name).is_some() {
            return tetrahedralize_surface(name, &[], tets);
        }
        let raw = generate::builtin_model(name).ok_or_else(|| error(format!("no built-in model '{name}'")))?;
        return Ok(mesh_object(&raw, &[])?.into());
    }
    if bytes.is_empty() {
        return Err(error(format!("{name}: the file is empty")));
    }
    if is_surface_file(name) {
        return tetrahedralize_surface(name, bytes, tets);
    }
    let raw = io::read_tet_mesh_bytes(name, bytes).map_err(|e| error(format!("{name}: {e}")))?;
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

/// Encodes a scene `{ model, name, data: Uint8Array, tets, wa, initWa, solver, camera: [yaw, pitch, distance], hidden,
/// clip: [axis, fraction], cubes, checker, grid, hexdom, view: "fig1"…"fig7", place: [placement, count] }`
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
        cubes: s.cubes.unwrap_or(false),
        checker: s.checker.unwrap_or(false),
        grid: s.grid,
        hexdom: s.hexdom.unwrap_or(false),
        view: s.view,
        placement: match s.place {
            Some((name, count)) => Some(
                crate::viewer::placement::GlyphPlacement::from_name(&name, count as usize)
                    .ok_or_else(|| error(format!("no glyph placement '{name}'")))?,
            ),
            None => None,
        },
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
        cubes: Some(scene.cubes),
        checker: Some(scene.checker),
        grid: scene.grid,
        hexdom: Some(scene.hexdom),
        view: scene.view,
        place: scene.placement.map(|p| {
            let count = match p {
                crate::viewer::placement::GlyphPlacement::Volume { count }
                | crate::viewer::placement::GlyphPlacement::Plane { count } => count as u32,
                crate::viewer::placement::GlyphPlacement::All => 0,
            };
            (p.name().to_string(), count)
        }),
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
    #[serde(default)]
    cubes: Option<bool>,
    #[serde(default)]
    checker: Option<bool>,
    #[serde(default)]
    grid: Option<f64>,
    #[serde(default)]
    hexdom: Option<bool>,
    /// `fig1` … `fig7`.
    #[serde(default)]
    view: Option<String>,
    /// `[placement, count]`: `volume`, `plane` or `all` (count ignored).
    #[serde(default)]
    place: Option<(String, u32)>,
}

/// Checks the mesh and parameters and makes a solver that keeps time with `performance.now()`.
fn new_solver(raw: crate::geometry::RawTetMesh, params: JsValue) -> Result<(Solver, Vec<String>), JsValue> {
    let params = params_from(params)?;
    let (mesh, report) = raw.build().map_err(error)?;
    let mut solver = Solver::new(mesh, params).map_err(error)?;
    solver.set_clock(Box::new(PerformanceClock));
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
        self.solver.singular_edges().len() as u32
    }

    /// Fig. 1's cubes for the current field: its free parameterization with cells of `spacing` × the mean edge
    /// length and a cube at each integer point inside the volume (at most `max_cubes`), rotated by the local frame —
    /// computed here, in the worker. Returns `{ instances: Float32Array [13 n], uvw: Float32Array [12 n_t] (per tet
    /// its corners' values, for the checkerboard), size, truncated, flipped, gradientError }`.
    #[wasm_bindgen(js_name = parameterizationCubes)]
    pub fn parameterization_cubes(&self, max_cubes: u32, spacing: f64) -> Result<JsValue, JsValue> {
        if !(spacing.is_finite() && (0.25..=16.0).contains(&spacing)) {
            return Err(error(format!("the grid spacing is 0.25 to 16 mean edge lengths, not {spacing}")));
        }
        let cubes = crate::viewer::views::parameterization_cubes(
            self.solver.mesh(),
            &self.solver.frame_rotations(),
            spacing,
            max_cubes as usize,
        )
        .map_err(error)?;
        let out = js_sys::Object::new();
        let set = |k: &str, v: JsValue| js_sys::Reflect::set(&out, &JsValue::from_str(k), &v).map(|_| ());
        set("instances", js_sys::Float32Array::from(&cubes.instances[..]).into())?;
        set("uvw", js_sys::Float32Array::from(&cubes.uvw[..]).into())?;
        set("size", JsValue::from(cubes.size))?;
        set("truncated", JsValue::from(cubes.truncated))?;
        set("flipped", JsValue::from(cubes.quality.flipped_tets as u32))?;
        set("gradientError", JsValue::from(cubes.quality.gradient_error))?;
        Ok(out.into())
    }

    /// A hex-dominant mesh of the current field (paper §3.2, Fig. 7), computed here, in the worker: the integer
    /// parameterization with cells of `size_factor` × the mean edge length, then [`crate::hexdom::hex_dominant`].
    /// Returns `{ vertices: Float64Array [3 n_v], hexahedra: Uint32Array [8 n], prisms [6 n], pyramids [5 n],
    /// tetrahedra [4 n] (VTK vertex orders), size, report }` with `report` the mesher's figures
    /// ([`crate::hexdom::HexDominantReport`]'s fields, snake_case).
    #[wasm_bindgen(js_name = hexDominant)]
    pub fn hex_dominant(&self, size_factor: f64) -> Result<JsValue, JsValue> {
        use crate::parameterization::{Mode, ParameterizationParams, Parameterizer};
        if !(size_factor.is_finite() && (0.25..=8.0).contains(&size_factor)) {
            return Err(error(format!("the cell is 0.25 to 8 mean edge lengths, not {size_factor}")));
        }
        let mesh = self.solver.mesh();
        let size = size_factor * crate::field::analysis::mean_edge_length(mesh);
        let params =
            ParameterizationParams { size: Some(size), mode: Mode::Integer, ..ParameterizationParams::default() };
        let mut p = Parameterizer::new(mesh.clone(), &self.solver.frame_rotations(), params).map_err(error)?;
        let uvw = p.run_to_completion().uvw.clone();
        drop(p);
        let made =
            crate::hexdom::hex_dominant(mesh, &uvw, &crate::hexdom::HexDominantParams::default()).map_err(error)?;
        let m = &made.mesh;
        let out = js_sys::Object::new();
        let set = |k: &str, v: JsValue| js_sys::Reflect::set(&out, &JsValue::from_str(k), &v).map(|_| ());
        let flat = |v: &[glam::DVec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f64>>();
        set("vertices", js_sys::Float64Array::from(&flat(&m.vertices)[..]).into())?;
        set("hexahedra", js_sys::Uint32Array::from(m.hexahedra.as_flattened()).into())?;
        set("prisms", js_sys::Uint32Array::from(m.prisms.as_flattened()).into())?;
        set("pyramids", js_sys::Uint32Array::from(m.pyramids.as_flattened()).into())?;
        set("tetrahedra", js_sys::Uint32Array::from(m.tetrahedra.as_flattened()).into())?;
        set("size", JsValue::from(size))?;
        // The report flattens its assembly counts, which serde sees as a map: serialized as a plain object.
        let serializer = serde_wasm_bindgen::Serializer::new().serialize_maps_as_objects(true);
        set("report", serde::Serialize::serialize(&made.report, &serializer).map_err(error)?)?;
        Ok(out.into())
    }

    /// Fig. 4's line integral convolution of the current field on the boundary ([`crate::viewer::lic`]), computed
    /// here, in the worker, with at most `max_samples` samples: `{ level, values: Float32Array [2 m n_b], axes:
    /// Uint8Array [n_b] }` for [`App::set_lic`].
    #[wasm_bindgen(js_name = boundaryLic)]
    pub fn boundary_lic(&self, max_samples: u32) -> Result<JsValue, JsValue> {
        let rotations = self.solver.frame_rotations();
        let lic = crate::viewer::lic::boundary_lic(self.solver.mesh(), &|f| rotations[f], max_samples as usize);
        let out = js_sys::Object::new();
        js_sys::Reflect::set(&out, &"level".into(), &JsValue::from(lic.level))?;
        js_sys::Reflect::set(&out, &"values".into(), &js_sys::Float32Array::from(&lic.values[..]).into())?;
        js_sys::Reflect::set(&out, &"axes".into(), &js_sys::Uint8Array::from(&lic.normal_axes[..]).into())?;
        Ok(out.into())
    }

    /// The singular edges of the current field, `[4 k]`: per edge its two vertex indices, the angle (radians) of
    /// the transition around it and its type (`SingularKind::code`: 1 valence 3, 2 valence 5, 0 other) — computed
    /// here, in the worker, so that the page's `App.setField` need not.
    #[wasm_bindgen(js_name = singularEdges)]
    pub fn singular_edges(&self) -> Vec<f64> {
        crate::viewer::scene::singular_edges_to_flat(&self.solver.singular_edges())
    }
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
