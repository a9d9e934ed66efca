// Loads the solver's WebAssembly in a worker: the threaded build (rayon on Web Workers sharing the module's memory,
// www/pkg-threads) where the worker is cross-origin isolated and more than one thread is wanted, the one-thread
// build (www/pkg) otherwise or when the threaded one does not start. Fields are bit-identical either way (the
// solver's chunked reductions do not depend on the number of threads).

// Threads asked for at most (the machine's cores are the default).
export const MAX_THREADS = 16;

// `requested`: threads wanted (0: one per core, navigator.hardwareConcurrency). Resolves to `{ pkg, exports,
// threads, note }`: the module's JavaScript exports, its wasm exports (`memory`), the number of threads it solves
// with, and why it uses one thread when more were wanted (null otherwise).
export async function loadSolver(requested) {
  const cores = Math.max(1, Math.floor(navigator.hardwareConcurrency || 1));
  const want = Math.min(MAX_THREADS, requested > 0 ? Math.floor(requested) : cores);
  let note = null;
  if (want > 1 && self.crossOriginIsolated === true) {
    try {
      const pkg = await import('./pkg-threads/crossframe.js');
      const exports = await pkg.default();
      await pkg.startThreads(want);
      return { pkg, exports, threads: pkg.solverThreads(), note: null };
    } catch (e) {
      note = `the threaded solver did not start (${e && e.message ? e.message : e}), so it runs on one thread`;
    }
  } else if (want > 1) {
    note = 'the page is not cross-origin isolated (no COOP/COEP headers), so the solver runs on one thread';
  }
  const pkg = await import('./pkg/crossframe.js');
  const exports = await pkg.default();
  return { pkg, exports, threads: 1, note };
}
