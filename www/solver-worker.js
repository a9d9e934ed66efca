// The page's worker: reads or tetrahedralizes the model and runs the solver, so that the page only draws and stays
// responsive whatever the mesh size. It solves on several threads where the page is cross-origin isolated
// (wasm-loader.js). The messages both ways are in protocol.js. A trap (e.g. memory exhausted) is
// reported as an error; the page then starts a new worker.
import { loadSolver, threadsAsked, PAGE_CORES } from './wasm-loader.js';
import { fromWorker } from './protocol.js';

// The worker's URL says how many threads the page wants (`?threads=N`; none: one per core but one, left to the page).
const requested = threadsAsked(self.location.href);
let SolverHandle = null;
let meshArrays = null;
const ready = loadSolver(requested, PAGE_CORES).then((loaded) => {
  ({ SolverHandle, meshArrays } = loaded.pkg);
  self.postMessage(fromWorker.threads(loaded.threads, loaded.note));
  return loaded.exports;
});
let handle = null;
let current = 0; // id of the load being solved
let playing = true;
let scheduled = false;
let lastPost = 0;
let interval = 50; // ms between field messages while solving
let yieldMs = 0; // pause between slices (3 STEP_MS while the page's view is being moved: a quarter of a core)
const STEP_MS = 25;
// Fig. 1's cubes: whether the page shows them, when they were last computed, and how long that took (the next
// waits four times as long, so that the parameterization takes at most a fifth of the worker's time).
const MAX_CUBES = 6000;
let cubesOn = false;
let cubesAt = -Infinity;
let cubesWait = 0;
let cubesIteration = -1;
let cubesSpacing = 2;

function postCubes(report) {
  if (!handle || report.iteration === cubesIteration && !report.done) return;
  const t0 = performance.now();
  const c = handle.parameterizationCubes(MAX_CUBES, cubesSpacing);
  cubesAt = performance.now();
  cubesWait = 4 * (cubesAt - t0);
  cubesIteration = report.done ? -1 : report.iteration;
  self.postMessage(fromWorker.cubes(current, report.iteration, c.instances, c.uvw, c.size, c.truncated, c.flipped,
    c.gradientError, report.done), [c.instances.buffer, c.uvw.buffer]);
}

// A parameterization that fails stops the cubes, not the solver.
function maybePostCubes(report) {
  if (!cubesOn || !(report.done || performance.now() - cubesAt >= cubesWait)) return;
  try {
    postCubes(report);
  } catch (e) {
    cubesOn = false;
    self.postMessage(fromWorker.error(current, `the parameterization's cubes: ${e && e.message ? e.message : e}`));
  }
}

// Fig. 4's LIC: the same rule as the cubes (at most a fifth of the worker's time while the field changes).
let licOn = false;
let licSamples = 120000;
let licAt = -Infinity;
let licWait = 0;
let licIteration = -1;

function maybePostLic(report) {
  if (!licOn || !handle || !(report.done || performance.now() - licAt >= licWait)) return;
  if (report.iteration === licIteration && !report.done) return;
  try {
    const t0 = performance.now();
    const l = handle.boundaryLic(licSamples);
    licAt = performance.now();
    licWait = 4 * (licAt - t0);
    licIteration = report.done ? -1 : report.iteration;
    self.postMessage(fromWorker.lic(current, report.iteration, l.level, l.values, l.axes, report.done),
      [l.values.buffer, l.axes.buffer]);
  } catch (e) {
    licOn = false;
    self.postMessage(fromWorker.error(current, `the line integral convolution: ${e && e.message ? e.message : e}`));
  }
}

function postField(report) {
  const frames = handle.frames();
  const sh = handle.fieldSh();
  // The converged field's singular edges are found here, off the page's thread (0.3 s and more on big meshes).
  const singular = report.done ? handle.singularEdges() : undefined;
  const transfer = singular ? [frames.buffer, sh.buffer, singular.buffer] : [frames.buffer, sh.buffer];
  self.postMessage(fromWorker.field(current, report, frames, sh, singular), transfer);
  lastPost = performance.now();
  maybePostCubes(report);
  maybePostLic(report);
}

function schedule() {
  if (!scheduled && handle && playing && !handle.isDone()) {
    scheduled = true;
    setTimeout(run, yieldMs);
  }
}

function run() {
  scheduled = false;
  if (!handle || !playing || handle.isDone()) return;
  try {
    const report = handle.step(STEP_MS);
    if (report.done || performance.now() - lastPost >= (yieldMs ? 4 : 1) * interval) postField(report);
  } catch (e) {
    self.postMessage(fromWorker.error(current, e));
    handle = null;
    return;
  }
  schedule();
}

function install(id, h) {
  if (handle) handle.free();
  handle = h;
  current = id;
  cubesAt = -Infinity;
  cubesIteration = -1;
  licAt = -Infinity;
  licIteration = -1;
  const info = handle.info();
  // Bigger fields take longer to copy: fewer messages for them.
  interval = Math.max(50, info.faceNodes / 2000);
  postField(handle.report());
  schedule();
}

self.onmessage = async (event) => {
  const m = event.data;
  await ready;
  try {
    if (m.type === 'load') {
      const t0 = performance.now();
      const r = meshArrays(m.name, m.bytes, m.tets, m.builtin);
      const seconds = (performance.now() - t0) / 1e3;
      // Copies for the page; the worker keeps its own for the solver.
      // The solver first: if it refuses the mesh or the parameters, the page keeps its scene.
      const h = SolverHandle.fromArrays(r.vertices, r.tets, m.params);
      const warnings = r.warnings;
      const vertices = new Float64Array(r.vertices);
      const tets = new Uint32Array(r.tets);
      const memoryBytes = (await ready).memory.buffer.byteLength;
      self.postMessage(fromWorker.mesh(m.id, vertices, tets, warnings, r.quality || null, seconds, memoryBytes),
        [vertices.buffer, tets.buffer]);
      install(m.id, h);
    } else if (m.type === 'reload') {
      install(m.id, SolverHandle.fromArrays(m.vertices, m.tets, m.params));
    } else if (m.type === 'play') {
      playing = true;
      schedule();
    } else if (m.type === 'pause') {
      playing = false;
    } else if (m.type === 'interacting') {
      yieldMs = m.on ? 3 * STEP_MS : 0;
    } else if (m.type === 'step') {
      playing = false;
      if (handle) postField(handle.step(0));
    } else if (m.type === 'cubes') {
      cubesOn = m.on;
      cubesSpacing = m.spacing;
      cubesAt = -Infinity;
      cubesIteration = -1;
      if (handle) maybePostCubes(handle.report());
    } else if (m.type === 'lic') {
      licOn = m.on;
      licSamples = m.samples;
      licAt = -Infinity;
      licIteration = -1;
      if (handle) maybePostLic(handle.report());
    } else if (m.type === 'hexdom') {
      if (!handle) {
        self.postMessage(fromWorker.hexDominant(m.request, current, null, 0, 'nothing is loaded'));
      } else {
        const t0 = performance.now();
        let r;
        try {
          r = handle.hexDominant(m.cell);
        } catch (e) {
          self.postMessage(fromWorker.hexDominant(m.request, current, null, 0, e));
          return;
        }
        const seconds = (performance.now() - t0) / 1e3;
        self.postMessage(fromWorker.hexDominant(m.request, current, r, seconds),
          [r.vertices.buffer, r.hexahedra.buffer, r.prisms.buffer, r.pyramids.buffer, r.tetrahedra.buffer]);
      }
    } else if (m.type === 'export') {
      self.postMessage(fromWorker.exported(m.request, handle ? handle.exportField() : null));
    }
  } catch (e) {
    self.postMessage(fromWorker.error(m.id, e));
  }
};
