//! The WebAssembly adapter: one thin handle around [`Solver`] for JavaScript (wasm32 only).
//!
//! Every method returns `Result<_, JsValue>` with a readable message on error; JavaScript owns the handle and calls
//! `.free()` when done. Arrays cross the boundary flat (`Float64Array`).

use crate::field::optimize::{Clock, Solver, SolverParams};
use crate::generate;
use crate::io;
use crate::tetrahedralize;
use crate::viewer::camera::{OrbitCamera, Viewport};
use crate::viewer::scene::Scene;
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
