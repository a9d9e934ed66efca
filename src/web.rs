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
        let params = params_from(params)?;
        let (mesh, report) = raw.build().map_err(error)?;
        let mut solver = Solver::new(mesh, params).map_err(error)?;
        let performance = web_sys::window().and_then(|w| w.performance());
        solver.set_clock(Box::new(PerformanceClock(performance)));
        Ok(SolverHandle { solver, warnings: report.warnings() })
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
