// Runs whole solves in the page's wasm, without requestAnimationFrame pacing, and reports timings.
import init, { SolverHandle, solverPreset, tetrahedralizeSurface } from './pkg/crossframe.js';

// Tetrahedralizes a surface file at about `tets` tets; returns the time and the quality report.
window.benchmarkTetra = async (url, tets) => {
  const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
  const name = url.split('/').pop();
  const t0 = performance.now();
  const r = tetrahedralizeSurface(name, bytes, tets);
  const seconds = (performance.now() - t0) / 1e3;
  return { seconds, quality: r.quality };
};

// `preset`: a solver preset's name (`solverPreset`), or undefined for the default.
window.benchmark = async (url, preset) => {
  const params = preset ? solverPreset(preset) : undefined;
  const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
  const name = url.split('/').pop();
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
  document.getElementById('out').textContent += JSON.stringify(result) + '\n';
  return result;
};

// The hex-dominant mesh of a model (a file's URL) at cells of `cell` mean edge lengths,
// as the page's worker makes it: the field solved first (untimed), then the integer parameterization and the mesher.
window.benchmarkHexdom = async (source, cell) => {
  const bytes = new Uint8Array(await (await fetch(source)).arrayBuffer());
  const handle = SolverHandle.fromFile(source.split('/').pop(), bytes, 20000, undefined);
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
    memoryMB: (performance.memory ? performance.memory.usedJSHeapSize : 0) / 1e6,
  };
};

// One untimed solve of the built-in ball, as on the page, whose built-in model is solved before a user's file:
// V8 starts WebAssembly on its baseline compiler and moves hot functions to its optimizing one while they run, so
// the first solve after a page load is slower (`npm run bench:web -- --cold` measures that one).
window.warmUp = (preset) => {
  const t0 = performance.now();
  const handle = SolverHandle.fromBuiltin('ball', preset ? solverPreset(preset) : undefined);
  while (!handle.step(50).done);
  handle.free();
  return (performance.now() - t0) / 1e3;
};

await init();
window.benchmarkReady = true;
