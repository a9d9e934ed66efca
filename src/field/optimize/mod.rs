//! The non-linear optimization (Algorithm 1, the loop): L-BFGS (`Lbfgs`) over per-node rotation variables with a
//! strong-Wolfe line search, stopped when `−ΔE_f/E_f < tol` (default 1e−5) or at an iteration cap — in rotation
//! mode by default with the Laplacian start matrix of [`crate::field::preconditioner`] (`H₀ = γB`, two-loop recursion;
//! a deviation from the paper's `γI` that takes fewer iterations: docs/method.md), otherwise `H₀ = γI` in the compact
//! representation; and the resumable [`Solver`] that runs initialization ([`crate::field::init`], per vertex by default:
//! [`InitSpace`]), projection and optimization in budgeted steps. After the per-vertex initialization the
//! projection searches the vertex values globally and seeds each face node from its three vertices' cross-frames
//! ([`crate::field::frame::project_to_cross_frame_near`]); after a face-node one it searches every node globally.
//!
//! # Parameterizations ([`SolverKind`])
//! * `Paper`: `f̂_i = R̂(α_i, β_i, γ_i) ĥ`, exactly the paper's variables.
//! * `Offset`: `f̂_i = R̂(Φ_i) R̂0_i ĥ` with a per-node reference rotation `R0_i` chosen so that every node starts at
//!   `Φ_i = (0, π/2, 0)`, away from the gimbal lock of ZYZ angles at `β ∈ {0, π}` (where ∂/∂α and ∂/∂γ coincide and
//!   L-BFGS crawls). When some `β_i` comes within 0.25 rad of a lock, all nodes are re-based and the L-BFGS memory
//!   is reset.
//! * `Rotation` (default): the frame is `exp(ω_i)·R_i` with `ω_i` a rotation vector about the world axes and `R_i`
//!   a unit quaternion; an accepted step `s` moves every frame to `exp(s_i)·R_i` (computed as its evaluation did)
//!   and resets the increments to zero. The SH come straight from the axes
//!   (`f̂ = κ Σ_a Y_4(r_a)`, no trigonometry; eight nodes at a time, `sh::frame_sh_from_quaternion_lanes` and
//!   `energy::increment_rotation_lanes`, vectorized with the same bits) and the derivatives are `G_k f̂` (exact
//!   along each line search's path, since the path `exp(α d_i) R_i` is a one-parameter subgroup). L-BFGS pairs
//!   from successive iterations are combined as they are (left-trivialized, identity transport) — standard for
//!   Riemannian L-BFGS on rotations.
//!
//! All three minimize the same E_f; they differ in the path, so they may reach different local minima.
//!
//! # Memory
//! L-BFGS keeps `2m + 1` vectors of `[3 n_f]` (`m` = [`SolverParams::lbfgs_memory`]): the gradient and the `m`
//! pairs. Trial points are never stored — the evaluation reads `x + α d` per node
//! ([`crate::field::energy::VariablePoint`]) and returns `g·d` from its gradient pass — and rotation increments, zero at
//! every iteration's start, store no `x` at all. The direction is formed in the `s` slot the next pair takes and
//! the trial gradient in its `y` slot (free, or the oldest pair's, which the direction no longer needs once
//! formed), so an accepted step becomes `s` in place; the preconditioned recursion's `q` and `B q` live in the
//! field's SH buffer, dead from the accepted point's evaluation to the next trial's. An accepted step's frames are
//! recomputed from `s` rather than kept from its evaluation, what only the projection and the optimization use (the
//! projected frames, the angles, the field's SH) is allocated when they start, and `B`'s hierarchy is built without
//! keeping its level matrices. With the field's SH (`[n_f] Sh9`), the frames (`[n_f]` quaternions), the per-tet
//! stiffness ([`crate::field::energy::Stiffness`]) and the mesh, the default solver (m = [`DEFAULT_LBFGS_MEMORY`] = 2:
//! five vectors) needs well under a kilobyte per tet at its peak (docs/benchmarks.md has the measured figures).
//!
//! # Boundary ([`BoundaryMode`])
//! `Aligned` (default) holds every boundary face node exactly aligned with its normal, `R_b = B_b R_Z(θ_b)` with one
//! angle (see [`crate::field::energy::AlignedBoundary`]), so `E_a = 0`. `Penalty` is the paper's: only `w_a E_a/A` pulls
//! boundary frames towards the normals, and since that term is quartic in the tilt, they settle a few degrees off
//! where it buys smoothness.

mod lbfgs;
mod line_search;
use crate::field::energy::{AlignedBoundary, Energy, EnergyModel, Parameterization, DEFAULT_ALIGNMENT_WEIGHT};
use crate::field::frame;
use crate::field::init::LinearInit;
use crate::field::preconditioner::LaplacianPreconditioner;
use crate::field::sh::Sh9;
use crate::geometry::mesh::TetMesh;
use glam::{DMat3, DQuat};
use lbfgs::{IterOutcome, Lbfgs, StartMatrix};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A monotonic clock in seconds. The core takes it from its caller so that it needs no platform API on wasm32.
/// Natively it must be `Send` (so is the [`Solver`], whose steps run on a thread of the rayon pool).
pub trait Clock: crate::parallel::MaybeSend {
    fn now_seconds(&self) -> f64;
    /// `false` for a clock that cannot measure time: then every `step` does exactly one unit of work.
    fn is_real(&self) -> bool {
        true
    }
}

/// `std::time::Instant` (native targets).
#[cfg(not(target_arch = "wasm32"))]
pub struct SystemClock(std::time::Instant);

#[cfg(not(target_arch = "wasm32"))]
impl Default for SystemClock {
    fn default() -> Self {
        SystemClock(std::time::Instant::now())
    }
}

#[cfg(not(target_arch = "wasm32"))]
impl Clock for SystemClock {
    fn now_seconds(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
}

/// No clock: each `step` runs one unit of work (one CG iteration, one projection chunk or one L-BFGS iteration).
pub struct NoClock;

impl Clock for NoClock {
    fn now_seconds(&self) -> f64 {
        0.0
    }
    fn is_real(&self) -> bool {
        false
    }
}

/// The platform's clock: [`SystemClock`] natively, [`NoClock`] on wasm32 (the web adapter installs its own).
pub fn default_clock() -> Box<dyn Clock> {
    #[cfg(not(target_arch = "wasm32"))]
    {
        Box::new(SystemClock::default())
    }
    #[cfg(target_arch = "wasm32")]
    {
        Box::new(NoClock)
    }
}

/// Which variables L-BFGS works on (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum SolverKind {
    /// The paper's ZYZ angles per node.
    Paper,
    /// ZYZ angles about a per-node reference rotation (no gimbal lock).
    Offset,
    /// Rotation vectors about the world axes, `exp(ω_i)·R_i`, re-based after every iteration: no angles and no
    /// trigonometry in the SH (`f̂ = κ Σ_a Y_4(r_a)` over the axes), derivatives `G_k f̂`.
    #[default]
    Rotation,
}

/// How boundary face nodes meet the normal-alignment condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BoundaryMode {
    /// The paper's penalty `w_a E_a/A` (eq. 13–14) only: boundary frames may tilt where that lowers E_f.
    Penalty,
    /// Boundary frames held exactly aligned with their face normal (one angle each, `E_a = 0`); the penalty still
    /// shapes the linear initialization.
    #[default]
    Aligned,
}

/// Where the linear initialization is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum InitSpace {
    /// Per vertex (P1) and averaged to the face nodes ([`LinearInit::new_on_vertices`]): ~11× fewer unknowns.
    #[default]
    Vertices,
    /// Per face node, as Algorithm 1 prints it ([`LinearInit::new`]).
    Faces,
}

/// `w_init` of [`SolverParams::paper`].
pub const PAPER_INIT_ALIGNMENT_WEIGHT: f64 = 100.0;

/// The default `w_init` (§2.5: "around 10⁻² … less/no internal singularities, around 10² … more"). With boundary
/// frames held aligned, 10 gives the reference spheres the singular structure of the paper's own solver at a lower
/// E_f; much smaller weights reach a lower E_f with more singular edges, many of them short lines hugging the
/// surface (docs/method.md, "Initialization weight 10").
pub const DEFAULT_INIT_ALIGNMENT_WEIGHT: f64 = 10.0;

/// The default L-BFGS memory (pairs kept). With the Laplacian start matrix a short memory loses nothing: over
/// several orientations of each reference mesh (`cargo run --release --example bench -- solve --solver rotation
/// --memory M --rotations 4`) m = 2 reaches the median E_f and singular structure of m = 5 in less time and memory.
pub const DEFAULT_LBFGS_MEMORY: usize = 2;

/// The paper solver's L-BFGS memory (the paper does not say; kept at the value its replication was measured with).
pub const PAPER_LBFGS_MEMORY: usize = 5;

/// Parameters of the whole pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SolverParams {
    /// `w_a` of eq. 14 for the optimization (paper: 1e3).
    pub alignment_weight: f64,
    /// `w_a` of the linear initialization (paper: ~1e−2 fewer singularities, ~1e2 more).
    pub init_alignment_weight: f64,
    /// Stop when `−ΔE_f/E_f` between iterations falls below this (paper: 1e−5).
    pub tolerance: f64,
    /// L-BFGS iteration cap.
    pub max_iterations: usize,
    /// L-BFGS memory (pairs kept).
    pub lbfgs_memory: usize,
    /// Relative residual at which the initialization's CG stops.
    pub init_tolerance: f64,
    /// CG iteration cap of the initialization.
    pub init_max_iterations: usize,
    pub kind: SolverKind,
    pub boundary: BoundaryMode,
    /// With `boundary = Aligned`: confine boundary nodes to the aligned subspace already in the linear
    /// initialization (Ray et al. 2016) instead of the penalty with `init_alignment_weight`.
    pub init_constrained: bool,
    /// Where the (penalty-form) linear initialization is solved.
    pub init_space: InitSpace,
    /// Rotation mode: L-BFGS with the Laplacian start matrix of [`crate::field::preconditioner`] instead of `γI`.
    pub precondition: bool,
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            alignment_weight: DEFAULT_ALIGNMENT_WEIGHT,
            init_alignment_weight: DEFAULT_INIT_ALIGNMENT_WEIGHT,
            tolerance: 1e-5,
            max_iterations: 5000,
            lbfgs_memory: DEFAULT_LBFGS_MEMORY,
            init_tolerance: 1e-4,
            init_max_iterations: 5000,
            kind: SolverKind::Rotation,
            boundary: BoundaryMode::Aligned,
            init_constrained: false,
            init_space: InitSpace::Vertices,
            precondition: true,
        }
    }
}

impl SolverParams {
    /// The paper's method as printed: ZYZ angles per node and the alignment penalty only.
    /// Its initialization keeps the alignment-dominated weight `w_init = 100`: with the penalty-only boundary the
    /// optimization cannot recover the alignment that a weak `w_init` (such as 0.01) leaves out (boundary frames
    /// settle ~8° off their normals on sphere_3k).
    pub fn paper() -> SolverParams {
        SolverParams {
            kind: SolverKind::Paper,
            boundary: BoundaryMode::Penalty,
            init_alignment_weight: PAPER_INIT_ALIGNMENT_WEIGHT,
            init_space: InitSpace::Faces,
            lbfgs_memory: PAPER_LBFGS_MEMORY,
            ..SolverParams::default()
        }
    }
}

/// A parameter the solver cannot work with.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ParamError {
    #[error("{name} must be a finite number greater than 0 (got {value})")]
    NotPositive { name: &'static str, value: f64 },
    #[error("{name} must be between {min} and {max} (got {value})")]
    OutOfRange { name: &'static str, value: usize, min: usize, max: usize },
    #[error("expected {expected} initial frames (one per face node), got {got}")]
    FrameCount { expected: usize, got: usize },
}

impl SolverParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, value) in [
            ("the alignment weight w_a", self.alignment_weight),
            ("the initialization weight", self.init_alignment_weight),
            ("the tolerance", self.tolerance),
            ("the initialization tolerance", self.init_tolerance),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ParamError::NotPositive { name, value });
            }
        }
        if !(1..=64).contains(&self.lbfgs_memory) {
            return Err(ParamError::OutOfRange {
                name: "the L-BFGS memory",
                value: self.lbfgs_memory,
                min: 1,
                max: 64,
            });
        }
        if self.max_iterations > 10_000_000 {
            return Err(ParamError::OutOfRange {
                name: "the iteration cap",
                value: self.max_iterations,
                min: 0,
                max: 10_000_000,
            });
        }
        Ok(())
    }
}

/// Where the solver is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Conjugate gradients on the initialization's linear system.
    LinearInit,
    /// Projecting the linear solution to cross-frames.
    Projection,
    /// L-BFGS iterations.
    Optimization,
    /// Stopped (see [`StopReason`]).
    Done,
}

/// Why the optimization stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// `−ΔE_f/E_f < tol`, or E_f or its gradient is zero.
    Converged,
    /// The iteration cap was reached.
    MaxIterations,
    /// The line search found no decrease along the steepest descent (a numerical minimum).
    LineSearchStalled,
}

/// What one [`Solver::step`] call did.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct StepReport {
    pub phase: Phase,
    /// L-BFGS iterations completed so far.
    pub iteration: usize,
    /// Energy of the current frames (zero until the first frames exist, i.e. before the optimization phase).
    pub energy: Energy,
    /// `‖∂E_f/∂Φ‖₂` over all angles.
    pub grad_norm: f64,
    /// The solver has stopped, for any [`StopReason`] (no further `step` does work).
    pub done: bool,
    /// The solver has stopped because the stop rule was met ([`StopReason::Converged`]).
    pub converged: bool,
    pub stop_reason: Option<StopReason>,
    /// Seconds spent in this call.
    pub elapsed: f64,
    /// Seconds spent in all calls so far.
    pub total_elapsed: f64,
    /// Energy evaluations (with gradient) so far.
    pub evaluations: usize,
    /// CG iterations of the initialization and its relative residual.
    pub init_iterations: usize,
    pub init_residual: f64,
    /// Share of face nodes projected (0…1).
    pub projected: f64,
    /// `−ΔE_f/E_f` of the last L-BFGS iteration (the quantity the stop rule compares with the tolerance).
    pub relative_decrease: f64,
}

/// Nodes projected per unit of work (vertices, then face nodes; split over the threads), so that a unit stays short.
#[cfg(not(target_arch = "wasm32"))]
const PROJECTION_CHUNK: usize = 8192;
#[cfg(target_arch = "wasm32")]
const PROJECTION_CHUNK: usize = 1024;
const GIMBAL_MARGIN: f64 = 0.25;

/// The resumable pipeline: linear initialization → projection → L-BFGS.
pub struct Solver {
    mesh: TetMesh,
    model: EnergyModel,
    params: SolverParams,
    clock: Box<dyn Clock>,
    phase: Phase,
    init: Option<LinearInit>,
    projected: usize,
    /// The vertex initialization's values projected per vertex (`[n_v]`, during the projection phase only).
    vertex_projections: Vec<frame::Projection>,
    /// Per node the projected frame, then `R0_i` (offset mode) (`[n_f]`; allocated when the projection of the face
    /// nodes starts, released in rotation mode when the optimization starts). Empty reads as the identity.
    references: Vec<DMat3>,
    /// Rotation mode, once optimizing: every node's frame as a unit quaternion (`references` is then released);
    /// an accepted step `s` moves them to `exp(s_i)·R_i`, recomputed with the evaluation's own arithmetic rather
    /// than kept from it (one vector fewer).
    rotations: Vec<DQuat>,
    offsets: Option<Vec<Sh9>>,
    aligned: Option<AlignedBoundary>,
    /// The angles `Φ_i` (`[3 n_f]`; allocated when the optimization starts; in rotation mode only until the aligned
    /// boundary nodes' angles have moved to `boundary_angles`).
    angles: Vec<f64>,
    /// Rotation mode, once optimizing: the angle about the normal of each boundary slot (`[n_b]`).
    boundary_angles: Vec<f64>,
    /// The optimizer, from the start of the optimization until it stops (its `H₀` is built when it starts).
    lbfgs: Option<Lbfgs>,
    /// The field's SH (`[n_f]`, allocated when the optimization starts).
    field_sh: Vec<Sh9>,
    energy: Energy,
    iteration: usize,
    evaluations: usize,
    stop_reason: Option<StopReason>,
    total_elapsed: f64,
    relative_decrease: f64,
    /// `‖g‖₂` of the current L-BFGS point, refreshed after each `step` (so `report` is O(1)).
    grad_norm: f64,
}

impl Solver {
    /// A solver that starts with the paper's initialization.
    pub fn new(mesh: TetMesh, params: SolverParams) -> Result<Solver, ParamError> {
        Solver::build(mesh, params, true)
    }

    /// [`Solver::new`], with the linear initialization set up only when `with_init` (else the phase is skipped).
    fn build(mesh: TetMesh, params: SolverParams, with_init: bool) -> Result<Solver, ParamError> {
        params.validate()?;
        let model = EnergyModel::new(&mesh, params.alignment_weight);
        let aligned = (params.boundary == BoundaryMode::Aligned).then(|| AlignedBoundary::new(&mesh));
        let init = with_init.then(|| match (&aligned, params.init_constrained) {
            (Some(a), true) => LinearInit::new_aligned(&model, a, params.init_tolerance, params.init_max_iterations),
            _ if params.init_space == InitSpace::Vertices => LinearInit::new_on_vertices(
                &model,
                &mesh,
                params.init_alignment_weight,
                params.init_tolerance,
                params.init_max_iterations,
            ),
            _ => {
                LinearInit::new(&model, params.init_alignment_weight, params.init_tolerance, params.init_max_iterations)
            }
        });
        Ok(Solver {
            mesh,
            model,
            params,
            clock: default_clock(),
            phase: Phase::LinearInit,
            init,
            projected: 0,
            vertex_projections: Vec::new(),
            // What only the projection and the optimization use is allocated when they start, so that it does not
            // add to the initialization's memory.
            references: Vec::new(),
            rotations: Vec::new(),
            offsets: None,
            aligned,
            angles: Vec::new(),
            boundary_angles: Vec::new(),
            lbfgs: None,
            field_sh: Vec::new(),
            energy: Energy::default(),
            iteration: 0,
            evaluations: 0,
            stop_reason: None,
            total_elapsed: 0.0,
            relative_decrease: f64::INFINITY,
            grad_norm: 0.0,
        })
    }

    /// A solver that skips the initialization and optimizes from the given frames (one per face node).
    pub fn with_initial_frames(mesh: TetMesh, params: SolverParams, frames: &[DMat3]) -> Result<Solver, ParamError> {
        if frames.len() != mesh.face_count() {
            return Err(ParamError::FrameCount { expected: mesh.face_count(), got: frames.len() });
        }
        // No linear initialization to set up (at 400k face nodes ~0.5 s and its matrices).
        let mut s = Solver::build(mesh, params, false)?;
        s.references = frames.to_vec();
        s.start_optimization();
        s.refresh_grad_norm();
        Ok(s)
    }

    /// Replaces the clock (the web adapter passes `performance.now()`).
    pub fn set_clock(&mut self, clock: Box<dyn Clock>) {
        self.clock = clock;
    }

    pub fn mesh(&self) -> &TetMesh {
        &self.mesh
    }

    pub fn params(&self) -> &SolverParams {
        &self.params
    }

    pub fn model(&self) -> &EnergyModel {
        &self.model
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Whether the optimization has stopped.
    pub fn is_done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// Runs whole units of work (CG iterations, projection chunks, L-BFGS iterations) until `budget_seconds` have
    /// passed or the solver is done; returns at most one unit after the budget.
    ///
    /// Natively the work runs on a thread of rayon's pool ([`crate::parallel::run_on_worker`]: rayon's regions then
    /// start from a worker; the chunked regions of an iteration run on `parallel`'s own team either way), whatever
    /// thread calls.
    pub fn step(&mut self, budget_seconds: f64) -> StepReport {
        crate::parallel::run_on_worker(|| self.step_here(budget_seconds))
    }

    fn step_here(&mut self, budget_seconds: f64) -> StepReport {
        let start = self.clock.now_seconds();
        loop {
            self.unit_of_work();
            if self.phase == Phase::Done || !self.clock.is_real() {
                break;
            }
            if self.clock.now_seconds() - start >= budget_seconds {
                break;
            }
        }
        let elapsed = (self.clock.now_seconds() - start).max(0.0);
        self.total_elapsed += elapsed;
        self.refresh_grad_norm();
        self.report(elapsed)
    }

    /// Steps until done (no budget).
    pub fn run_to_completion(&mut self) -> StepReport {
        let mut r = self.step(f64::INFINITY);
        while !self.is_done() {
            r = self.step(f64::INFINITY);
        }
        r
    }

    fn refresh_grad_norm(&mut self) {
        if let Some(l) = &self.lbfgs {
            self.grad_norm = l.gg.sqrt();
        }
    }

    /// The report of the current state without doing work.
    pub fn report(&self, elapsed: f64) -> StepReport {
        let (init_iterations, init_residual) = match &self.init {
            Some(i) => (i.iterations(), i.relative_residual()),
            None => (0, 0.0),
        };
        StepReport {
            phase: self.phase,
            iteration: self.iteration,
            energy: self.energy,
            grad_norm: self.grad_norm,
            done: self.phase == Phase::Done,
            converged: self.stop_reason == Some(StopReason::Converged),
            stop_reason: self.stop_reason,
            elapsed,
            total_elapsed: self.total_elapsed,
            evaluations: self.evaluations,
            init_iterations,
            init_residual,
            projected: if self.mesh.face_count() == 0 {
                1.0
            } else {
                self.projected as f64 / self.mesh.face_count() as f64
            },
            relative_decrease: if self.relative_decrease.is_finite() { self.relative_decrease } else { 1.0 },
        }
    }

    fn unit_of_work(&mut self) {
        match self.phase {
            Phase::LinearInit => {
                if let Some(init) = self.init.as_mut() {
                    init.iterate(&self.model);
                    if init.is_done() {
                        self.phase = Phase::Projection;
                    }
                } else {
                    self.phase = Phase::Projection;
                }
            }
            Phase::Projection => {
                let n = self.mesh.face_count();
                if let Some(xv) = self.init.as_ref().and_then(|init| init.vertex_solution()) {
                    let start = self.vertex_projections.len();
                    if start < xv.len() {
                        // Vertices first (about a tenth as many): their cross-frames seed the face nodes'.
                        let end = (start + PROJECTION_CHUNK).min(xv.len());
                        let seed = frame::Projection {
                            rotation: DMat3::IDENTITY,
                            sh: crate::field::sh::REFERENCE,
                            residual: 0.0,
                        };
                        self.vertex_projections.resize(end, seed);
                        crate::parallel::for_each_chunk(&mut self.vertex_projections[start..end], 1, |first, part| {
                            for (k, out) in part.iter_mut().enumerate() {
                                *out = frame::project_to_cross_frame(&xv[start + first + k]);
                            }
                        });
                        return;
                    }
                }
                let end = (self.projected + PROJECTION_CHUNK).min(n);
                if self.references.is_empty() {
                    self.references = vec![DMat3::IDENTITY; n];
                }
                if let Some(init) = &self.init {
                    let x = init.solution();
                    let (aligned, model, start) = (&self.aligned, &self.model, self.projected);
                    let (faces, vertex_projections) = (&self.mesh.faces, &self.vertex_projections);
                    crate::parallel::for_each_chunk(&mut self.references[start..end], 1, |first, part| {
                        for (k, out) in part.iter_mut().enumerate() {
                            let i = start + first + k;
                            *out = match (aligned, model.boundary_slot[i]) {
                                // The nearest aligned frame, in closed form.
                                (Some(a), b) if b != u32::MAX => {
                                    a.rotation(b as usize, a.nearest_angle(b as usize, &x[i]))
                                }
                                _ if vertex_projections.is_empty() => frame::project_to_cross_frame(&x[i]).rotation,
                                // The P1 value at the centroid, near its vertices' cross-frames where they agree.
                                _ => {
                                    let near = faces[i].map(|v| vertex_projections[v as usize]);
                                    frame::project_to_cross_frame_near(&x[i], &near).rotation
                                }
                            };
                        }
                    });
                }
                self.projected = end;
                if end == n {
                    self.init = None;
                    self.vertex_projections = Vec::new();
                    self.start_optimization();
                }
            }
            Phase::Optimization => self.iterate(),
            Phase::Done => {}
        }
    }

    /// The current map from variables to SH (borrows the solver's state).
    fn parameterization<'a>(
        kind: SolverKind,
        offsets: &'a Option<Vec<Sh9>>,
        rotations: &'a [DQuat],
        aligned: &'a Option<AlignedBoundary>,
        boundary_angles: &'a [f64],
    ) -> Parameterization<'a> {
        match kind {
            SolverKind::Rotation => Parameterization {
                offsets: None,
                bases: Some(rotations),
                aligned: aligned.as_ref(),
                base_angles: Some(boundary_angles),
            },
            _ => Parameterization {
                offsets: offsets.as_deref(),
                bases: None,
                aligned: aligned.as_ref(),
                base_angles: None,
            },
        }
    }

    /// The boundary slot of node `i` when boundary nodes are held aligned.
    fn aligned_slot(&self, i: usize) -> Option<usize> {
        let slot = self.model.boundary_slot[i];
        (self.aligned.is_some() && slot != u32::MAX).then_some(slot as usize)
    }

    /// Sets angles (and offsets) from `self.references` and evaluates the start point.
    fn start_optimization(&mut self) {
        let n = self.mesh.face_count();
        self.projected = n;
        self.references.resize(n, DMat3::IDENTITY);
        self.angles = vec![0.0; 3 * n];
        if let Some(a) = &self.aligned {
            for (b, &face) in self.model.boundary_faces.iter().enumerate() {
                let i = face as usize;
                let theta = a.nearest_angle(b, &frame::frame_sh_of_rotation(&self.references[i]));
                self.angles[3 * i..3 * i + 3].copy_from_slice(&[theta, std::f64::consts::FRAC_PI_2, 0.0]);
                self.references[i] = a.rotation(b, theta);
            }
        }
        match self.params.kind {
            SolverKind::Paper => {
                for i in 0..n {
                    if self.aligned_slot(i).is_some() {
                        continue;
                    }
                    let a = frame::euler_from_rotation(&self.references[i]);
                    self.angles[3 * i..3 * i + 3].copy_from_slice(&a);
                }
                self.offsets = None;
            }
            SolverKind::Offset => self.rebase_offsets(),
            SolverKind::Rotation => {
                self.rotations = self
                    .references
                    .iter()
                    .map(|r| crate::geometry::math::normalized_quaternion(DQuat::from_mat3(r)))
                    .collect();
                self.references = Vec::new();
                self.boundary_angles = self.model.boundary_faces.iter().map(|&f| self.angles[3 * f as usize]).collect();
                self.angles = Vec::new();
            }
        }
        // Rotation mode: the variables are increments from the current frames, zero at every iteration's start
        // (not stored).
        let x0 = (self.params.kind != SolverKind::Rotation).then(|| self.angles.clone());
        let start = if self.params.kind == SolverKind::Rotation && self.params.precondition {
            StartMatrix::Preconditioned(LaplacianPreconditioner::new(&self.model.stiffness, &self.model.boundary_faces))
        } else {
            StartMatrix::ScaledIdentity
        };
        // Allocated after `B`'s setup, whose transient matrices would otherwise add to the optimization's peak.
        self.field_sh = vec![crate::field::sh::REFERENCE; n];
        let mut lbfgs = Lbfgs::new(3 * n, x0, self.params.lbfgs_memory, start);
        let param = Self::parameterization(
            self.params.kind,
            &self.offsets,
            &self.rotations,
            &self.aligned,
            &self.boundary_angles,
        );
        let e = self.model.evaluate_along(&Lbfgs::point(&lbfgs.x), &param, &mut self.field_sh, None, &mut lbfgs.g).0;
        lbfgs.gradient_changed();
        lbfgs.f = e.total;
        self.evaluations += 1;
        self.energy = e;
        self.lbfgs = Some(lbfgs);
        self.phase = Phase::Optimization;
        if self.params.max_iterations == 0 {
            self.finish(StopReason::MaxIterations);
        } else if e.total == 0.0 {
            self.finish(StopReason::Converged);
        }
    }

    /// Offset mode: fold the current angles into the references so that every node sits at `(0, π/2, 0)`.
    fn rebase_offsets(&mut self) {
        let n = self.mesh.face_count();
        let start = [0.0, std::f64::consts::FRAC_PI_2, 0.0];
        let r_start_inv = frame::rotation_from_euler(start).transpose();
        // Reuse the old buffer.
        let mut offsets = self.offsets.take().unwrap_or_default();
        let had_offsets = !offsets.is_empty();
        offsets.clear();
        offsets.reserve_exact(n);
        for i in 0..n {
            if self.aligned_slot(i).is_some() {
                // One angle about the normal; no offset.
                offsets.push(crate::field::sh::REFERENCE);
                continue;
            }
            let a = [self.angles[3 * i], self.angles[3 * i + 1], self.angles[3 * i + 2]];
            let current =
                if had_offsets { frame::rotation_from_euler(a) * self.references[i] } else { self.references[i] };
            let r0 = frame::orthonormalize(&(r_start_inv * current));
            self.references[i] = r0;
            offsets.push(frame::frame_sh_of_rotation(&r0));
            self.angles[3 * i..3 * i + 3].copy_from_slice(&start);
        }
        self.offsets = Some(offsets);
    }

    fn current_rotation(&self, i: usize) -> DMat3 {
        let optimizing = self.phase == Phase::Optimization || self.phase == Phase::Done;
        if let (Some(b), Some(aligned)) = (self.aligned_slot(i), &self.aligned) {
            if optimizing {
                let theta =
                    if self.params.kind == SolverKind::Rotation { self.boundary_angles[b] } else { self.angles[3 * i] };
                return aligned.rotation(b, theta);
            }
        }
        let a = || [self.angles[3 * i], self.angles[3 * i + 1], self.angles[3 * i + 2]];
        let reference = || self.references.get(i).copied().unwrap_or(DMat3::IDENTITY);
        match (self.params.kind, &self.offsets) {
            (SolverKind::Offset, Some(_)) => frame::rotation_from_euler(a()) * reference(),
            (SolverKind::Rotation, _) if !self.rotations.is_empty() => DMat3::from_quat(self.rotations[i]),
            (SolverKind::Offset, None) | (SolverKind::Rotation, _) => reference(),
            (SolverKind::Paper, _) => {
                if optimizing {
                    frame::rotation_from_euler(a())
                } else {
                    reference()
                }
            }
        }
    }

    /// Rotation mode: takes the accepted step `s`'s frames (computed by its evaluation) and boundary angles; the
    /// increments are zero again.
    fn fold_increments(&mut self, s: &[f64]) {
        if self.aligned.is_some() {
            // Aligned boundary nodes: one angle each, added.
            for (angle, &face) in self.boundary_angles.iter_mut().zip(&self.model.boundary_faces) {
                *angle += s[3 * face as usize];
            }
        }
        // The frames of the accepted point, exactly as its evaluation computed them (`VariablePoint::node` is
        // `0 + step·d_i`, which is how the accepted `s` was formed); aligned boundary nodes keep theirs.
        let (aligned, model) = (self.aligned.is_some(), &self.model);
        crate::parallel::for_each_chunk(&mut self.rotations, 1, |first, part| {
            // In batches of `sh::LANES`, as the evaluation computes them (`increment_rotation_lanes`).
            for (b, batch) in part.chunks_mut(crate::field::sh::LANES).enumerate() {
                let start = first + b * crate::field::sh::LANES;
                let (mut x, mut base) = ([[0.0; crate::field::sh::LANES]; 3], [[0.0; crate::field::sh::LANES]; 4]);
                for (l, rot) in batch.iter().enumerate() {
                    let i = start + l;
                    (x[0][l], x[1][l], x[2][l]) = (s[3 * i], s[3 * i + 1], s[3 * i + 2]);
                    (base[0][l], base[1][l], base[2][l], base[3][l]) = (rot.x, rot.y, rot.z, rot.w);
                }
                let (q, _) = crate::field::energy::increment_rotation_lanes(&x, &base);
                for (l, rot) in batch.iter_mut().enumerate() {
                    if !(aligned && model.boundary_slot[start + l] != u32::MAX) {
                        *rot = DQuat::from_xyzw(q[0][l], q[1][l], q[2][l], q[3][l]);
                    }
                }
            }
        });
    }

    fn finish(&mut self, reason: StopReason) {
        self.stop_reason = Some(reason);
        self.phase = Phase::Done;
        // Done is final: what only the iterations use goes (the L-BFGS vectors and `B`), so that the analysis and
        // output after a solve do not add to its peak.
        self.refresh_grad_norm();
        self.lbfgs = None;
    }

    fn iterate(&mut self) {
        let Some(mut lbfgs) = self.lbfgs.take() else {
            self.finish(StopReason::Converged);
            return;
        };
        let model = &self.model;
        let param = Self::parameterization(
            self.params.kind,
            &self.offsets,
            &self.rotations,
            &self.aligned,
            &self.boundary_angles,
        );
        let mut evaluations = 0usize;
        let mut last_energy = self.energy;
        let rotation_mode = self.params.kind == SolverKind::Rotation;
        // The field's SH doubles as the preconditioned direction's scratch (it is dead between the accepted
        // point's evaluation and the next trial's, and 3× larger than needed): one vector of `[3 n_f]` fewer.
        let outcome = lbfgs.iterate(
            &mut |point, g, scratch| {
                evaluations += 1;
                let (field, _) = scratch.as_chunks_mut::<9>();
                let (e, gd) = model.evaluate_along(point, &param, field, None, g);
                last_energy = e;
                (e.total, gd)
            },
            self.field_sh.as_flattened_mut(),
        );
        self.evaluations += evaluations;
        if !rotation_mode {
            self.angles.copy_from_slice(&lbfgs.x);
        } else if matches!(outcome, IterOutcome::Progress { .. }) {
            // The last evaluation was at the accepted point.
            self.fold_increments(lbfgs.last_step());
        }
        match outcome {
            IterOutcome::Progress { previous, current } => {
                self.iteration += 1;
                // The field scratch holds the last evaluated point, which is the accepted one.
                self.energy = last_energy;
                let relative = (previous - current) / current.abs().max(f64::MIN_POSITIVE);
                self.relative_decrease = relative;
                if current == 0.0 || relative < self.params.tolerance {
                    self.lbfgs = Some(lbfgs);
                    self.finish(StopReason::Converged);
                    return;
                }
                if self.iteration >= self.params.max_iterations {
                    self.lbfgs = Some(lbfgs);
                    self.finish(StopReason::MaxIterations);
                    return;
                }
            }
            IterOutcome::ZeroGradient => {
                self.lbfgs = Some(lbfgs);
                self.finish(StopReason::Converged);
                return;
            }
            IterOutcome::Stalled => {
                // The last evaluation was a rejected trial: restore the field at the accepted point.
                let mut g = vec![0.0; lbfgs.g.len()];
                let param = Self::parameterization(
                    self.params.kind,
                    &self.offsets,
                    &self.rotations,
                    &self.aligned,
                    &self.boundary_angles,
                );
                self.energy =
                    self.model.evaluate_along(&Lbfgs::point(&lbfgs.x), &param, &mut self.field_sh, None, &mut g).0;
                self.evaluations += 1;
                // No decrease at round-off level of a zero field (e.g. the exact solution) is convergence.
                let reason = if self.energy.total.abs() <= 1e-12 * (1.0 + self.energy.raw_smooth.abs()) {
                    StopReason::Converged
                } else {
                    StopReason::LineSearchStalled
                };
                self.lbfgs = Some(lbfgs);
                self.finish(reason);
                return;
            }
        }
        let near_lock = self.params.kind == SolverKind::Offset
            && self.angles.chunks_exact(3).any(|a| a[1] < GIMBAL_MARGIN || a[1] > std::f64::consts::PI - GIMBAL_MARGIN);
        if near_lock {
            self.rebase_offsets();
            // Same buffers, no history: the variables changed meaning.
            lbfgs.x.copy_from_slice(&self.angles);
            lbfgs.len = 0;
            lbfgs.head = 0;
            let param = Self::parameterization(
                self.params.kind,
                &self.offsets,
                &self.rotations,
                &self.aligned,
                &self.boundary_angles,
            );
            let e =
                self.model.evaluate_along(&Lbfgs::point(&lbfgs.x), &param, &mut self.field_sh, None, &mut lbfgs.g).0;
            lbfgs.gradient_changed();
            lbfgs.f = e.total;
            self.energy = e;
            self.evaluations += 1;
        }
        self.lbfgs = Some(lbfgs);
    }

    /// The current frames, `[9 n_f]`: per face node the rotation matrix row-major, columns = the frame's axes.
    pub fn frames(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(9 * self.mesh.face_count());
        for r in self.frame_rotations() {
            for i in 0..3 {
                for j in 0..3 {
                    out.push(r.col(j)[i]);
                }
            }
        }
        out
    }

    /// The current frame of face node `i` (columns = axes).
    pub fn frame_rotation(&self, i: usize) -> DMat3 {
        self.current_rotation(i)
    }

    /// The current frames as matrices (columns = axes).
    pub fn frame_rotations(&self) -> Vec<DMat3> {
        (0..self.mesh.face_count()).map(|i| self.current_rotation(i)).collect()
    }

    /// The SH of the current frames (`[n_f] Sh9`; empty until the optimization starts — the frames are the
    /// identity's, whose SH is [`crate::field::sh::REFERENCE`], until the projection has reached them).
    pub fn field_sh(&self) -> &[Sh9] {
        &self.field_sh
    }

    /// The current energy.
    pub fn energy(&self) -> Energy {
        self.energy
    }
}
