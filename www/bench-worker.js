// The benchmark page's worker (driven by bench.js): whole solves in the worker's WebAssembly, without the page's
// pacing, on as many threads as the page asks for (`?threads=N`, see wasm-loader.js), timed here.
import { loadSolver, threadsAsked } from './wasm-loader.js';

const requested = threadsAsked(self.location.href);
const loaded = await loadSolver(requested, 0).catch((e) => {
  self.postMessage({ ready: true, error: String(e && e.message ? e.message : e) });
  throw e;
});
const { SolverHandle, solverPreset, tetrahedralizeSurface } = loaded.pkg;
const { exports } = loaded;

// Each model comes as `{ name, bytes }` (the file's name and contents, fetched by the page).

// Tetrahedralizes a surface file at about `tets` tets; returns the time and the quality report.
const benchmarkTetra = async ({ name, bytes }, tets) => {
  const t0 = performance.now();
  const r = tetrahedralizeSurface(name, bytes, tets);
  const seconds = (performance.now() - t0) / 1e3;
  return { seconds, quality: r.quality };
};

// `preset`: a solver preset's name (`solverPreset`), or undefined for the default.
const benchmark = async ({ name, bytes }, preset) => {
  const params = preset ? solverPreset(preset) : undefined;
  const t0 = performance.now();
  const handle = SolverHandle.fromFile(name, bytes, 20000, params);
  const t1 = performance.now();
  let report;
  let initDone = null;
  for (;;) {
    // Short steps, so that the end of the initialization is seen to within 20 ms.
    report = handle.step(20);
    if (initDone === null && (report.phase === 'optimization' || report.phase === 'done')) initDone = performance.now();
    if (report.done) break;
  }
  const t2 = performance.now();
  const info = handle.info();
  const result = {
    mesh: name,
    tets: info.tets,
    faceNodes: info.faceNodes,
    readSeconds: (t1 - t0) / 1e3,
    initSeconds: (initDone - t1) / 1e3,
    lbfgsSeconds: (t2 - initDone) / 1e3,
    totalSeconds: (t2 - t0) / 1e3,
    iterations: report.iteration,
    evaluations: report.evaluations,
    msPerEvaluation: (t2 - initDone) / Math.max(report.evaluations, 1),
    energy: report.energy.total,
    singularEdges: handle.singularEdgeCount(),
    stopReason: report.stop_reason,
  };
  // The page's parameterization of the converged field (free, cells of two mean edge lengths) with its cubes.
  const t3 = performance.now();
  const cubes = handle.parameterizationCubes(1000000, 2);
  result.parameterizeSeconds = (performance.now() - t3) / 1e3;
  result.cubes = cubes.instances.length / 13;
  handle.free();
  return result;
};

// The hex-dominant mesh of a model (a file's URL) at cells of `cell` mean edge lengths,
// as the page's worker makes it: the field solved first (untimed), then the integer parameterization and the mesher.
const benchmarkHexdom = async ({ name, bytes }, cell) => {
  const handle = SolverHandle.fromFile(name, bytes, 20000, undefined);
  while (!handle.step(200).done);
  const tets = handle.info().tets;
  const t0 = performance.now();
  const r = handle.hexDominant(cell);
  const seconds = (performance.now() - t0) / 1e3;
  handle.free();
  const { report } = r;
  return {
    tets, seconds, size: r.size, hexahedra: report.hexahedra, prisms: report.prisms, pyramids: report.pyramids,
    tetrahedra: report.tetrahedra, hexVolumeShare: report.hex_volume_share, minScaledJacobian: report.hex_min_scaled_jacobian,
    valid: report.inverted === 0 && report.overshared_faces === 0 && report.nonconforming_quads === 0 &&
      report.open_boundary_edges === 0,
    volumeError: report.volume / report.input_volume - 1,
    memoryMB: exports.memory.buffer.byteLength / 1e6,
  };
};

// One untimed solve of the built-in ball, as on the page, whose built-in model is solved before a user's file:
// V8 starts WebAssembly on its baseline compiler and moves hot functions to its optimizing one while they run, so
// the first solve after a page load is slower (`npm run bench:web -- --cold` measures that one).
const warmUp = (preset) => {
  const t0 = performance.now();
  const handle = SolverHandle.fromBuiltin('ball', preset ? solverPreset(preset) : undefined);
  while (!handle.step(50).done);
  handle.free();
  return (performance.now() - t0) / 1e3;
};

const calls = { benchmark, benchmarkTetra, benchmarkHexdom, warmUp };

self.onmessage = async ({ data: { id, call, args } }) => {
  try {
    self.postMessage({ id, result: await calls[call](...args) });
  } catch (e) {
    self.postMessage({ id, error: String(e && e.message ? e.message : e) });
  }
};
self.postMessage({ ready: true, threads: loaded.threads, note: loaded.note });
