//! The non-linear optimization (Algorithm 1, the loop): L-BFGS (`Lbfgs`) over per-node rotation variables with a
//! strong-Wolfe line search, stopped when `−ΔE_f/E_f < tol` (default 1e−5) or at an iteration cap — in rotation
//! mode by default with the Laplacian start matrix of [`crate::preconditioner`] (`H₀ = γB`, two-loop recursion;
//! a deviation from the paper's `γI`: 1.3–3× fewer iterations), otherwise `H₀ = γI` in the compact
//! representation; and the resumable [`Solver`] that runs initialization ([`crate::init`], per vertex by default:
//! [`InitSpace`]), projection and optimization in budgeted steps. After the per-vertex initialization the
//! projection searches the vertex values globally and seeds each face node from its three vertices' cross-frames
//! ([`crate::frame::project_to_cross_frame_near`]); after a face-node one it searches every node globally.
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
//! ([`crate::energy::VariablePoint`]) and returns `g·d` from its gradient pass — and rotation increments, zero at
//! every iteration's start, store no `x` at all. The direction is formed in the `s` slot the next pair takes and
//! the trial gradient in its `y` slot (free, or the oldest pair's, which the direction no longer needs once
//! formed), so an accepted step becomes `s` in place; the preconditioned recursion's `q` and `B q` live in the
//! field's SH buffer, dead from the accepted point's evaluation to the next trial's. An accepted step's frames are
//! recomputed from `s` rather than kept from its evaluation, what only the projection and the optimization use (the
//! projected frames, the angles, the field's SH) is allocated when they start, and `B`'s hierarchy is built without
//! keeping its level matrices. With the field's SH (`[n_f] Sh9`), the frames (`[n_f]` quaternions), the per-tet
//! stiffness ([`crate::energy::Stiffness`]) and the mesh, the default solver (m = [`DEFAULT_LBFGS_MEMORY`] = 2:
//! five vectors) peaks at about 0.75 kB per tet (147 MB resident for the CLI on sphere_196k's 400k face nodes).
//!
//! # Boundary ([`BoundaryMode`])
//! `Aligned` (default) holds every boundary face node exactly aligned with its normal, `R_b = B_b R_Z(θ_b)` with one
//! angle (see [`crate::energy::AlignedBoundary`]), so `E_a = 0`. `Penalty` is the paper's: only `w_a E_a/A` pulls
//! boundary frames towards the normals, and since that term is quartic in the tilt, they settle a few degrees off
//! where it buys smoothness.

use crate::energy::{AlignedBoundary, Energy, EnergyModel, Parameterization, VariablePoint, DEFAULT_ALIGNMENT_WEIGHT};
use crate::frame;
use crate::init::LinearInit;
use crate::mesh::TetMesh;
use crate::preconditioner::LaplacianPreconditioner;
use crate::sh::Sh9;
use glam::{DMat3, DQuat};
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
/// frames held aligned, 10 gives the reference spheres the singular structure of the paper's own solver (one graph
/// meeting the surface at eight points, no more singular edges in the median over five orientations: 99, 175, 241
/// against 99, 179, 257) at an E_f 3–6% below it; 0.01 reaches a 12–25% lower E_f with more singular edges, many of
/// them short lines hugging the surface (README, "The initialization weight").
pub const DEFAULT_INIT_ALIGNMENT_WEIGHT: f64 = 10.0;

/// The default L-BFGS memory (pairs kept). With the Laplacian start matrix a short memory loses nothing: over five
/// orientations of each reference mesh (`crossframe bench --solver rotation --memory M --rotations 4`, at `w_init`
/// 0.01 and again at 10) m = 2 gave the same median E_f as m = 5 within 0.3% and about as many singular edges,
/// 8–35% less time and, at 400k face nodes, 54–58 MB less memory (README, "L-BFGS memory").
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
    /// Rotation mode: L-BFGS with the Laplacian start matrix of [`crate::preconditioner`] instead of `γI`.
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
    /// The optimization has stopped (for any [`StopReason`]).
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

/// Nodes projected per unit of work (vertices, then face nodes: 0.4–3 µs each natively, split over the threads).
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
    /// than kept from it (12.8 MB less at 400k face nodes).
    rotations: Vec<DQuat>,
    offsets: Option<Vec<Sh9>>,
    aligned: Option<AlignedBoundary>,
    /// The angles `Φ_i` (`[3 n_f]`; allocated when the optimization starts; in rotation mode only until the aligned
    /// boundary nodes' angles have moved to `boundary_angles`).
    angles: Vec<f64>,
    /// Rotation mode, once optimizing: the angle about the normal of each boundary slot (`[n_b]`).
    boundary_angles: Vec<f64>,
    lbfgs: Option<Lbfgs>,
    /// Rotation mode with `params.precondition`: L-BFGS's `H₀`, built when the optimization starts.
    preconditioner: Option<LaplacianPreconditioner>,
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
            // What only the projection and the optimization use is allocated when they start (at 400k face nodes
            // 67 MB less while the initialization runs).
            references: Vec::new(),
            rotations: Vec::new(),
            offsets: None,
            aligned,
            angles: Vec::new(),
            boundary_angles: Vec::new(),
            lbfgs: None,
            preconditioner: None,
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
        self.grad_norm = self.lbfgs.as_ref().map_or(0.0, |l| l.gg.sqrt());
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
            converged: self.phase == Phase::Done,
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
                        let seed =
                            frame::Projection { rotation: DMat3::IDENTITY, sh: crate::sh::REFERENCE, residual: 0.0 };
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
                self.rotations =
                    self.references.iter().map(|r| crate::math::normalized_quaternion(DQuat::from_mat3(r))).collect();
                self.references = Vec::new();
                self.boundary_angles = self.model.boundary_faces.iter().map(|&f| self.angles[3 * f as usize]).collect();
                self.angles = Vec::new();
            }
        }
        // Rotation mode: the variables are increments from the current frames, zero at every iteration's start
        // (not stored).
        let x0 = (self.params.kind != SolverKind::Rotation).then(|| self.angles.clone());
        if self.params.kind == SolverKind::Rotation && self.params.precondition {
            self.preconditioner = Some(LaplacianPreconditioner::new(&self.model.stiffness, &self.model.boundary_faces));
        }
        // Allocated after `B`'s setup, whose transient matrices would otherwise add to the optimization's peak.
        self.field_sh = vec![crate::sh::REFERENCE; n];
        let mut lbfgs = Lbfgs::new(3 * n, x0, self.params.lbfgs_memory, self.preconditioner.is_none());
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
                offsets.push(crate::sh::REFERENCE);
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
            for (b, batch) in part.chunks_mut(crate::sh::LANES).enumerate() {
                let start = first + b * crate::sh::LANES;
                let (mut x, mut base) = ([[0.0; crate::sh::LANES]; 3], [[0.0; crate::sh::LANES]; 4]);
                for (l, rot) in batch.iter().enumerate() {
                    let i = start + l;
                    (x[0][l], x[1][l], x[2][l]) = (s[3 * i], s[3 * i + 1], s[3 * i + 2]);
                    (base[0][l], base[1][l], base[2][l], base[3][l]) = (rot.x, rot.y, rot.z, rot.w);
                }
                let (q, _) = crate::energy::increment_rotation_lanes(&x, &base);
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
        // Done is final: what only the iterations use goes (at 400k face nodes the L-BFGS vectors and `B`), so
        // that the analysis and output after a solve do not add to its peak.
        if let Some(lbfgs) = &mut self.lbfgs {
            lbfgs.release_vectors();
        }
        self.preconditioner = None;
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
            self.preconditioner.as_ref(),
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
    /// identity's, whose SH is [`crate::sh::REFERENCE`], until the projection has reached them).
    pub fn field_sh(&self) -> &[Sh9] {
        &self.field_sh
    }

    /// The current energy.
    pub fn energy(&self) -> Energy {
        self.energy
    }
}

/// The objective for [`Lbfgs`]: `f` and `g·d` at a point (its gradient into the first slice), with the scratch
/// [`Lbfgs::iterate`] was given (the second slice) for its own use.
type Evaluation<'e> = dyn FnMut(&VariablePoint, &mut [f64], &mut [f64]) -> (f64, f64) + 'e;

enum IterOutcome {
    Progress { previous: f64, current: f64 },
    ZeroGradient,
    Stalled,
}

/// Limited-memory BFGS with a strong-Wolfe line search (Alg. 3.5–3.6). With `H_0 = γI` (`γ = sᵀy/yᵀy` of the newest
/// pair) the direction comes from the compact representation of Byrd, Nocedal and Schnabel (1994) — the same `H_k`
/// as the two-loop recursion (Nocedal & Wright, Alg. 7.4–7.5, eq. 7.24); with a preconditioner `H_0 = γB` from the
/// two-loop recursion ([`Lbfgs::direction_preconditioned`]).
///
/// `H g = γ g + S q₁ + γ Y q₂` with `q₂ = −R⁻¹ Sᵀg`, `q₁ = R⁻ᵀ((D + γ YᵀY) R⁻¹ Sᵀg − γ Yᵀg)`, `R` the upper
/// triangle of `SᵀY` (pairs oldest first) and `D` its diagonal. The small matrices `SᵀY`, `YᵀY` and the products
/// `Sᵀg`, `Yᵀg` are kept up to date by one fused pass when a pair is added, and the direction is one more pass: two
/// passes over the history per iteration instead of the two-loop recursion's `2m + 2` (the vectors are large —
/// 3 values per face node — so the passes' memory traffic and, on small meshes, their fork–join cost dominate).
struct Lbfgs {
    /// The current point; empty for rotation increments, which are zero at every iteration's start.
    x: Vec<f64>,
    g: Vec<f64>,
    /// `g·g`, kept up to date with `g`.
    gg: f64,
    f: f64,
    /// The step of the last evaluated trial point `x + step·d` (never stored as a vector). The direction `d` is in
    /// `s[head]` and the trial gradient goes to `y[head]`: the slot the next pair takes (free, or the oldest pair,
    /// which the direction no longer needs once formed), so that accepting the step turns `d` into `s` in place.
    step: f64,
    /// The slot of the last accepted step `s` (valid after a step even when the pair was refused).
    last_slot: usize,
    /// Whether `YᵀY` and `Yᵀg` are kept (the compact representation, `H₀ = γI`); the preconditioned direction
    /// needs neither.
    compact: bool,
    /// History slots (a ring: the newest pair is in slot `head − 1`).
    s: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    /// `sy[a][b] = s_a·y_b`, `yy[a][b] = y_a·y_b` over slots.
    sy: Vec<Vec<f64>>,
    yy: Vec<Vec<f64>>,
    /// `s_a·g`, `y_a·g` for the current gradient.
    sg: Vec<f64>,
    yg: Vec<f64>,
    head: usize,
    len: usize,
}

const C1: f64 = 1e-4;
const C2: f64 = 0.9;
const MAX_LINE_SEARCH: usize = 30;
/// Largest angle change (radians) of the first, unscaled step.
const FIRST_STEP: f64 = 0.1;
/// Elements per block of the fused inner products (`2m + 3` slices of 2 kB stay in L1).
const DOT_BLOCK: usize = 256;

impl Lbfgs {
    /// Drops the vectors (point, gradient, direction, history), keeping the scalars (`f`, `gg`): for a finished
    /// optimization, whose point the solver keeps itself.
    fn release_vectors(&mut self) {
        for v in [&mut self.x, &mut self.g] {
            *v = Vec::new();
        }
        self.s = Vec::new();
        self.y = Vec::new();
        self.len = 0;
        self.head = 0;
    }

    /// The optimizer over `n` variables starting at `x` (`None`: at zero, rotation increments); `compact` for
    /// `H₀ = γI` (see [`Lbfgs::iterate`]).
    fn new(n: usize, x: Option<Vec<f64>>, memory: usize, compact: bool) -> Lbfgs {
        let x = x.unwrap_or_default();
        debug_assert!(x.is_empty() || x.len() == n);
        Lbfgs {
            g: vec![0.0; n],
            gg: 0.0,
            f: 0.0,
            step: 0.0,
            last_slot: 0,
            compact,
            s: vec![vec![0.0; n]; memory],
            y: vec![vec![0.0; n]; memory],
            sy: vec![vec![0.0; memory]; memory],
            yy: vec![vec![0.0; memory]; memory],
            sg: vec![0.0; memory],
            yg: vec![0.0; memory],
            head: 0,
            len: 0,
            x,
        }
    }

    /// The current point `x` as the evaluation reads it (empty: zero).
    fn point(x: &[f64]) -> VariablePoint<'_> {
        VariablePoint { base: (!x.is_empty()).then_some(x), direction: None, step: 0.0 }
    }

    /// The last trial point `x + step·d`.
    fn trial_point(&self) -> VariablePoint<'_> {
        VariablePoint { direction: Some(self.direction_vector()), step: self.step, ..Lbfgs::point(&self.x) }
    }

    /// Refreshes `gg` after `g` was set from outside.
    fn gradient_changed(&mut self) {
        self.gg = crate::parallel::dot(&self.g, &self.g);
    }

    /// The valid slots, oldest first.
    fn slots(&self) -> Vec<usize> {
        let m = self.s.len();
        (0..self.len).map(|k| (self.head + m - self.len + k) % m).collect()
    }

    /// The direction `d` (`s[head]`, see [`Lbfgs::step`]).
    fn direction_vector(&self) -> &[f64] {
        &self.s[self.head]
    }

    /// `d = −H g` (one pass, into `s[head]`), returning `d·g`.
    fn direction(&mut self) -> f64 {
        let slots = self.slots();
        let k = slots.len();
        let mut coef_s = vec![0.0; k];
        let mut coef_y = vec![0.0; k];
        let mut gamma = 1.0;
        if k > 0 {
            let newest = slots[k - 1];
            gamma = self.sy[newest][newest] / self.yy[newest][newest];
            let p1: Vec<f64> = slots.iter().map(|&a| self.sg[a]).collect();
            let p2: Vec<f64> = slots.iter().map(|&a| gamma * self.yg[a]).collect();
            let r = |i: usize, j: usize| self.sy[slots[i]][slots[j]];
            // u = R⁻¹ p₁ (R upper triangular, R_ij = s_i·y_j for i ≤ j).
            let mut u = vec![0.0; k];
            for i in (0..k).rev() {
                let mut t = p1[i];
                for j in i + 1..k {
                    t -= r(i, j) * u[j];
                }
                u[i] = t / r(i, i);
            }
            // w = (D + γ YᵀY) u − p₂, then q₁ = R⁻ᵀ w.
            let mut w = vec![0.0; k];
            for i in 0..k {
                let mut t = r(i, i) * u[i];
                for j in 0..k {
                    t += gamma * self.yy[slots[i]][slots[j]] * u[j];
                }
                w[i] = t - p2[i];
            }
            let mut q1 = vec![0.0; k];
            for i in 0..k {
                let mut t = w[i];
                for j in 0..i {
                    t -= r(j, i) * q1[j];
                }
                q1[i] = t / r(i, i);
            }
            // d = −H g: the coefficients negated (exact, so the same bits as negating the sum).
            for i in 0..k {
                coef_s[i] = -q1[i];
                coef_y[i] = gamma * u[i];
            }
        }
        let head = self.head;
        let mut d = std::mem::take(&mut self.s[head]);
        let (g, s, y) = (&self.g, &self.s, &self.y);
        let parts = crate::parallel::map_chunks(&mut d, 3, |first, part| {
            let off = 3 * first;
            // In blocks, `s[head]`'s old values (the oldest pair's, when the ring is full) read from a copy before
            // the block is overwritten; each element's operations in the same order.
            let mut own = [0.0; DOT_BLOCK];
            for (b, block) in part.chunks_mut(DOT_BLOCK).enumerate() {
                let start = off + b * DOT_BLOCK;
                let range = start..start + block.len();
                let own = &mut own[..block.len()];
                own.copy_from_slice(block);
                for (v, gv) in block.iter_mut().zip(&g[range.clone()]) {
                    *v = -gamma * gv;
                }
                for (i, &a) in slots.iter().enumerate() {
                    let (cs, cy) = (coef_s[i], coef_y[i]);
                    let sa = if a == head { &own[..] } else { &s[a][range.clone()] };
                    for ((v, sv), yv) in block.iter_mut().zip(sa).zip(&y[a][range.clone()]) {
                        *v += cs * sv + cy * yv;
                    }
                }
            }
            crate::parallel::dot_serial(part, &g[off..off + part.len()])
        });
        self.s[head] = d;
        parts.iter().sum()
    }

    /// `d = −H g` with `H₀ = γ B` ([`LaplacianPreconditioner`]; `γ = sᵀy/yᵀBy` of the newest pair, 1 without
    /// pairs), returning `d·g`. The two-loop recursion (Nocedal & Wright, Alg. 7.4) with its inner products taken
    /// from the small matrices: `α_i = ρ_i (s_i·g − Σ_{j newer} α_j s_i·y_j)`, `q = g − Σ α_j y_j`, `r₀ = γ B q`,
    /// `β_i = ρ_i (y_i·r₀ + Σ_{j older} (α_j − β_j) s_j·y_i)`, `d = −(r₀ + Σ (α_j − β_j) s_j)` — three passes over
    /// the vectors and two applications of `B`; `q` and `B q` in `scratch` (`[≥ n]`, overwritten), `d` into
    /// `s[head]`.
    fn direction_preconditioned(&mut self, m: &LaplacianPreconditioner, scratch: &mut [f64]) -> f64 {
        let n = self.g.len();
        let work = &mut scratch[..n];
        let slots = self.slots();
        let k = slots.len();
        let rho: Vec<f64> = slots.iter().map(|&a| 1.0 / self.sy[a][a]).collect();
        let mut alpha = vec![0.0; k];
        for i in (0..k).rev() {
            let mut t = self.sg[slots[i]];
            for j in i + 1..k {
                t -= alpha[j] * self.sy[slots[i]][slots[j]];
            }
            alpha[i] = rho[i] * t;
        }
        // γ = sᵀy / yᵀBy of the newest pair.
        let gamma = match slots.last() {
            Some(&newest) => {
                let yby = m.quadratic_form(&self.y[newest]);
                if yby > 0.0 {
                    self.sy[newest][newest] / yby
                } else {
                    1.0
                }
            }
            None => 1.0,
        };
        // q (in the scratch).
        let (g, y) = (&self.g, &self.y);
        crate::parallel::for_each_chunk(work, 3, |first, part| {
            // In L1-sized blocks, each element's operations in the same order.
            for (b, block) in part.chunks_mut(DOT_BLOCK).enumerate() {
                let start = 3 * first + b * DOT_BLOCK;
                let range = start..start + block.len();
                block.copy_from_slice(&g[range.clone()]);
                for (i, &a) in slots.iter().enumerate() {
                    for (v, yv) in block.iter_mut().zip(&y[a][range.clone()]) {
                        *v -= alpha[i] * yv;
                    }
                }
            }
        });
        // z = B q in place; r₀ = γ z is folded into the next two passes.
        m.apply_in_place(work);
        let parts = crate::parallel::map_chunks(work, 3, |first, part| {
            let range = 3 * first..3 * first + part.len();
            slots.iter().map(|&a| crate::parallel::dot_serial(&y[a][range.clone()], part)).collect::<Vec<_>>()
        });
        let mut coef = vec![0.0; k];
        for i in 0..k {
            let mut t: f64 = gamma * parts.iter().map(|p| p[i]).sum::<f64>();
            for j in 0..i {
                t += coef[j] * self.sy[slots[j]][slots[i]];
            }
            coef[i] = alpha[i] - rho[i] * t;
        }
        let head = self.head;
        let mut d = std::mem::take(&mut self.s[head]);
        let s = &self.s;
        let parts = crate::parallel::map_chunks_pair(work, &mut d, 3, |first, part, out| {
            let range = 3 * first..3 * first + part.len();
            for (b, (block, out)) in part.chunks_mut(DOT_BLOCK).zip(out.chunks_mut(DOT_BLOCK)).enumerate() {
                let at = range.start + b * DOT_BLOCK..range.start + b * DOT_BLOCK + block.len();
                for v in block.iter_mut() {
                    *v *= gamma;
                }
                for (i, &a) in slots.iter().enumerate() {
                    // `s[head]`'s own (old) values are still in `out` until the block is written below.
                    let sa = if a == head { &out[..] } else { &s[a][at.clone()] };
                    for (v, sv) in block.iter_mut().zip(sa) {
                        *v += coef[i] * sv;
                    }
                }
                for v in block.iter_mut() {
                    *v = -*v;
                }
                out.copy_from_slice(block);
            }
            crate::parallel::dot_serial(part, &g[range])
        });
        self.s[head] = d;
        parts.iter().sum()
    }

    /// Moves to the accepted trial point `x + step·d`: stores the pair `(s, g_trial − g)` in slot `head` (where the
    /// direction and the trial gradient already are; `d` becomes `s` in place) and, in the same pass, every product
    /// the small matrices and the next direction need, updates `x` (if stored) and `g`. A pair without positive
    /// curvature (`sᵀy ≤ 0`, which the strong-Wolfe conditions rule out) clears the memory instead.
    fn accept_trial(&mut self) {
        let m = self.s.len();
        let new = self.head;
        self.last_slot = new;
        let others: Vec<usize> = self.slots().into_iter().filter(|&a| a != new).collect();
        let mut s_new = std::mem::take(&mut self.s[new]);
        let mut y_new = std::mem::take(&mut self.y[new]);
        let step = self.step;
        let stored_x = !self.x.is_empty();
        if stored_x {
            // x ← x + step·d and s = (x + step·d) − x: the bits of the evaluated trial point.
            crate::parallel::for_each_chunk_pair(&mut self.x, &mut s_new, 1, |_, xp, sp| {
                for (xv, sv) in xp.iter_mut().zip(sp.iter_mut()) {
                    let t = *xv + step * *sv;
                    *sv = t - *xv;
                    *xv = t;
                }
            });
        }
        let (s, y, compact) = (&self.s, &self.y, self.compact);
        let width = 5 * others.len() + 5;
        let parts = crate::parallel::map_chunks_triple(&mut s_new, &mut y_new, &mut self.g, 3, |first, sp, yp, gp| {
            let range = 3 * first..3 * first + sp.len();
            for ((sv, yv), gv) in sp.iter_mut().zip(yp.iter_mut()).zip(gp.iter_mut()) {
                if !stored_x {
                    // Rotation increments: s is the trial point itself, 0 + step·d.
                    *sv = 0.0 + step * *sv;
                }
                let gt = *yv;
                *yv = gt - *gv;
                *gv = gt;
            }
            let (sp, yp, gt) = (&*sp, &*yp, &*gp);
            let mut out = vec![0.0; width];
            // Blocks small enough that the 2m + 1 vectors' slices stay in L1 across the products.
            for start in (0..sp.len()).step_by(DOT_BLOCK) {
                let block = start..(start + DOT_BLOCK).min(sp.len());
                let at = range.start + block.start..range.start + block.end;
                let (sp, yp, gt) = (&sp[block.clone()], &yp[block.clone()], &gt[block]);
                let dot = crate::parallel::dot_serial;
                for (i, &b) in others.iter().enumerate() {
                    let (sb, yb) = (&s[b][at.clone()], &y[b][at.clone()]);
                    let o = &mut out[5 * i..5 * i + 5];
                    o[0] += dot(sp, yb);
                    o[1] += dot(sb, yp);
                    o[3] += dot(sb, gt);
                    if compact {
                        // YᵀY and Yᵀg only for the compact representation (zero otherwise, never read).
                        o[2] += dot(yp, yb);
                        o[4] += dot(yb, gt);
                    }
                }
                let o = &mut out[5 * others.len()..];
                o[0] += dot(sp, yp);
                o[2] += dot(sp, gt);
                o[4] += dot(gt, gt);
                if compact {
                    o[1] += dot(yp, yp);
                    o[3] += dot(yp, gt);
                }
            }
            out
        });
        self.s[new] = s_new;
        self.y[new] = y_new;
        let mut sum = vec![0.0; width];
        for p in &parts {
            for (t, v) in sum.iter_mut().zip(p) {
                *t += v;
            }
        }
        let base = 5 * others.len();
        self.gg = sum[base + 4];
        if !(sum[base] > 1e-300) {
            self.len = 0;
            return;
        }
        for (i, &b) in others.iter().enumerate() {
            let v = &sum[5 * i..5 * i + 5];
            self.sy[new][b] = v[0];
            self.sy[b][new] = v[1];
            self.yy[new][b] = v[2];
            self.yy[b][new] = v[2];
            self.sg[b] = v[3];
            self.yg[b] = v[4];
        }
        self.sy[new][new] = sum[base];
        self.yy[new][new] = sum[base + 1];
        self.sg[new] = sum[base + 2];
        self.yg[new] = sum[base + 3];
        self.head = (self.head + 1) % m;
        self.len = (self.len + 1).min(m);
    }

    /// The last accepted step `s` (`[n]`).
    fn last_step(&self) -> &[f64] {
        &self.s[self.last_slot]
    }

    /// One iteration; `h0` replaces `H₀ = γI` by the preconditioner when given (without it, the optimizer must
    /// have been made `compact`).
    /// `scratch` (`[≥ n]`, the field's SH buffer in the solver) is the preconditioned direction's work space, handed
    /// on to `eval` for its own use (which need not keep it: the direction overwrites it).
    fn iterate(
        &mut self,
        eval: &mut Evaluation,
        h0: Option<&LaplacianPreconditioner>,
        scratch: &mut [f64],
    ) -> IterOutcome {
        let gnorm = self.gg.sqrt();
        if gnorm == 0.0 || !gnorm.is_finite() {
            return IterOutcome::ZeroGradient;
        }
        for attempt in 0..2 {
            if attempt == 1 {
                if self.len == 0 {
                    return IterOutcome::Stalled;
                }
                self.len = 0;
            }
            debug_assert!(h0.is_some() || self.compact);
            let direction = |l: &mut Lbfgs, scratch: &mut [f64]| match h0 {
                Some(m) => l.direction_preconditioned(m, scratch),
                None => l.direction(),
            };
            let mut dg = direction(self, scratch);
            if !(dg < 0.0) {
                self.len = 0;
                dg = direction(self, scratch);
            }
            let alpha0 = if self.len == 0 {
                let dmax = self.direction_vector().iter().fold(0.0f64, |m, v| m.max(v.abs()));
                (FIRST_STEP / dmax).min(1.0)
            } else {
                1.0
            };
            if let Some(f_new) = self.line_search(eval, scratch, alpha0, dg) {
                // step and y[head] hold the accepted point.
                self.accept_trial();
                let previous = self.f;
                self.f = f_new;
                return IterOutcome::Progress { previous, current: f_new };
            }
        }
        IterOutcome::Stalled
    }

    /// `f` and `g·d` at `x + alpha·d` (the gradient in `y[head]`).
    fn eval_at(&mut self, eval: &mut Evaluation, scratch: &mut [f64], alpha: f64) -> (f64, f64) {
        self.step = alpha;
        let mut g_trial = std::mem::take(&mut self.y[self.head]);
        let out = eval(&self.trial_point(), &mut g_trial, scratch);
        self.y[self.head] = g_trial;
        out
    }

    /// Strong-Wolfe line search; on success the accepted point is `x + step·d`, its gradient in `y[head]`.
    fn line_search(&mut self, eval: &mut Evaluation, scratch: &mut [f64], alpha0: f64, dg0: f64) -> Option<f64> {
        let f0 = self.f;
        let mut evals = 0;
        let (mut a_prev, mut f_prev, mut d_prev) = (0.0, f0, dg0);
        let mut a = alpha0;
        let mut first = true;
        loop {
            let (f, d) = self.eval_at(eval, scratch, a);
            evals += 1;
            if !f.is_finite() {
                // Too far: shrink.
                a = 0.5 * (a_prev + a);
                if evals >= MAX_LINE_SEARCH {
                    return None;
                }
                continue;
            }
            if f > f0 + C1 * a * dg0 || (!first && f >= f_prev) {
                return self.zoom(eval, scratch, (a_prev, f_prev, d_prev), (a, f, d), f0, dg0, evals);
            }
            if d.abs() <= -C2 * dg0 {
                return Some(f);
            }
            if d >= 0.0 {
                return self.zoom(eval, scratch, (a, f, d), (a_prev, f_prev, d_prev), f0, dg0, evals);
            }
            if evals >= MAX_LINE_SEARCH {
                // Armijo holds here: accept.
                return Some(f);
            }
            first = false;
            (a_prev, f_prev, d_prev) = (a, f, d);
            a *= 2.0;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn zoom(
        &mut self,
        eval: &mut Evaluation,
        scratch: &mut [f64],
        mut lo: (f64, f64, f64),
        mut hi: (f64, f64, f64),
        f0: f64,
        dg0: f64,
        mut evals: usize,
    ) -> Option<f64> {
        loop {
            if evals >= MAX_LINE_SEARCH {
                // Fall back to the best Armijo point seen, if it moved at all.
                if lo.0 > 0.0 && lo.1 < f0 {
                    let (f, _) = self.eval_at(eval, scratch, lo.0);
                    return Some(f);
                }
                return None;
            }
            let a = cubic_minimizer(lo, hi);
            let (f, d) = self.eval_at(eval, scratch, a);
            evals += 1;
            if !f.is_finite() || f > f0 + C1 * a * dg0 || f >= lo.1 {
                hi = (a, f, d);
            } else {
                if d.abs() <= -C2 * dg0 {
                    return Some(f);
                }
                if d * (hi.0 - lo.0) >= 0.0 {
                    hi = lo;
                }
                lo = (a, f, d);
            }
            if (hi.0 - lo.0).abs() < 1e-16 * lo.0.abs().max(1e-300) {
                if lo.0 > 0.0 && lo.1 < f0 {
                    let (f, _) = self.eval_at(eval, scratch, lo.0);
                    return Some(f);
                }
                return None;
            }
        }
    }
}

/// Minimizer of the cubic through two points with slopes, safeguarded to the middle 80% of the bracket.
fn cubic_minimizer(lo: (f64, f64, f64), hi: (f64, f64, f64)) -> f64 {
    let (a0, f0, d0) = lo;
    let (a1, f1, d1) = hi;
    let (left, right) = (a0.min(a1), a0.max(a1));
    let width = right - left;
    let fallback = 0.5 * (a0 + a1);
    if !(f1.is_finite() && d1.is_finite()) || width <= 0.0 {
        return fallback;
    }
    let d1_ = d0 + d1 - 3.0 * (f0 - f1) / (a0 - a1);
    let disc = d1_ * d1_ - d0 * d1;
    if disc < 0.0 {
        return fallback;
    }
    let d2 = (a1 - a0).signum() * disc.sqrt();
    let a = a1 - (a1 - a0) * (d1 + d2 - d1_) / (d1 - d0 + 2.0 * d2);
    if !a.is_finite() {
        return fallback;
    }
    a.clamp(left + 0.1 * width, right - 0.1 * width)
}

#[cfg(test)]
mod tests {
    use super::{LaplacianPreconditioner, Lbfgs};

    type Operator<'a> = &'a dyn Fn(&[f64]) -> Vec<f64>;

    /// The two-loop recursion (Nocedal & Wright, Alg. 7.4), pairs oldest first, with `H₀ = γI` (`h0 = None`) or
    /// `H₀ = γB` (`γ = sᵀy/yᵀBy` of the newest pair): the reference.
    fn two_loop(s: &[Vec<f64>], y: &[Vec<f64>], g: &[f64], h0: Option<Operator>) -> Vec<f64> {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let k = s.len();
        let mut q: Vec<f64> = g.iter().map(|v| -v).collect();
        let mut alpha = vec![0.0; k];
        for i in (0..k).rev() {
            alpha[i] = dot(&s[i], &q) / dot(&s[i], &y[i]);
            for (qv, yv) in q.iter_mut().zip(&y[i]) {
                *qv -= alpha[i] * yv;
            }
        }
        let apply = |v: &[f64]| h0.map_or_else(|| v.to_vec(), |b| b(v));
        let gamma = dot(&s[k - 1], &y[k - 1]) / dot(&y[k - 1], &apply(&y[k - 1]));
        let mut q: Vec<f64> = apply(&q).iter().map(|v| gamma * v).collect();
        for i in 0..k {
            let beta = dot(&y[i], &q) / dot(&s[i], &y[i]);
            for (qv, sv) in q.iter_mut().zip(&s[i]) {
                *qv += (alpha[i] - beta) * sv;
            }
        }
        q
    }

    /// The compact representation (`H₀ = γI`) and the preconditioned recursion (`H₀ = γB`, inner products from the
    /// small matrices) give the two-loop directions, also once the ring has wrapped around.
    #[test]
    fn the_directions_equal_the_two_loop_recursion() {
        let (mesh, _) = crate::generate::ball_mesh(8, 1.0).build().expect("ball");
        let model = crate::energy::EnergyModel::new(&mesh, 1e3);
        let pc = LaplacianPreconditioner::new(&model.stiffness, &model.boundary_faces);
        let n = 3 * mesh.face_count(); // more than one parallel chunk
        assert!(n > 3 * crate::parallel::CHUNK, "{n}");
        let b = |v: &[f64]| {
            let mut out = vec![0.0; v.len()];
            pc.apply(v, &mut out);
            out
        };
        let memory = 4;
        for preconditioned in [false, true] {
            let mut seed = 7u64;
            let mut rnd = move || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            // A convex quadratic's gradient, g = A x with A diagonal and positive: every pair has sᵀy > 0.
            let a: Vec<f64> = (0..n).map(|i| 1.0 + (i % 17) as f64).collect();
            let grad = |x: &[f64]| x.iter().zip(&a).map(|(v, d)| v * d).collect::<Vec<f64>>();
            let mut lbfgs = Lbfgs::new(n, Some((0..n).map(|_| rnd()).collect()), memory, !preconditioned);
            lbfgs.g = grad(&lbfgs.x);
            lbfgs.gradient_changed();
            let (mut ss, mut ys) = (Vec::new(), Vec::new());
            let mut scratch = vec![f64::NAN; n];
            for step in 0..7 {
                let head = lbfgs.head;
                lbfgs.s[head] = (0..n).map(|_| rnd()).collect();
                lbfgs.step = 0.3;
                let x_trial: Vec<f64> = lbfgs.x.iter().zip(&lbfgs.s[head]).map(|(x, d)| x + 0.3 * d).collect();
                let g_trial = grad(&x_trial);
                ss.push(x_trial.iter().zip(&lbfgs.x).map(|(a, b)| a - b).collect::<Vec<f64>>());
                ys.push(g_trial.iter().zip(&lbfgs.g).map(|(a, b)| a - b).collect::<Vec<f64>>());
                // Where the line search leaves the trial gradient.
                lbfgs.y[lbfgs.head] = g_trial.clone();
                lbfgs.accept_trial();
                assert_eq!(lbfgs.g, g_trial);
                assert_eq!(lbfgs.last_step(), &ss[ss.len() - 1][..]);
                assert_eq!(lbfgs.x, x_trial);
                let gg: f64 = lbfgs.g.iter().map(|v| v * v).sum();
                assert!((lbfgs.gg - gg).abs() <= 1e-12 * gg);
                assert_eq!(lbfgs.len, (step + 1).min(memory));
                let dg =
                    if preconditioned { lbfgs.direction_preconditioned(&pc, &mut scratch) } else { lbfgs.direction() };
                let first = ss.len().saturating_sub(memory);
                let h0: Option<Operator> = if preconditioned { Some(&b) } else { None };
                let reference = two_loop(&ss[first..], &ys[first..], &lbfgs.g, h0);
                let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (d, r) in lbfgs.direction_vector().iter().zip(&reference) {
                    assert!((d - r).abs() <= 1e-10 * scale, "preconditioned {preconditioned}, step {step}: {d} vs {r}");
                }
                let dg_ref: f64 = reference.iter().zip(&lbfgs.g).map(|(a, b)| a * b).sum();
                assert!((dg - dg_ref).abs() <= 1e-10 * dg_ref.abs() && dg < 0.0);
            }
        }
    }
}
