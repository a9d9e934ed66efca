// Loads the solver's WebAssembly in a worker: the threaded build (rayon on Web Workers sharing the module's memory,
// www/pkg-threads) where the worker is cross-origin isolated and more than one thread is wanted, the one-thread
// build (www/pkg) otherwise or when the threaded one does not start. Fields are bit-identical either way (the
// solver's chunked reductions do not depend on the number of threads).

// Threads asked for at most.
export const MAX_THREADS = 16;
// Cores the demo page keeps for itself (see wantedThreads).
export const PAGE_CORES = 1;

// The threads to solve on: `requested` if given (`?threads=N`), else one per core but `reserve` — the cores left to
// the page's own thread and the browser's drawing (the page keeps one: on a machine without a GPU the browser
// draws on the CPU, and a solver on every core starves it; the benchmark page keeps none).
export function wantedThreads(requested, reserve) {
  return Math.max(1, Math.min(MAX_THREADS, requested > 0 ? Math.floor(requested) : cores() - reserve));
}

// The machine's logical cores, as the browser reports them (at least 1).
export function cores() {
  return Math.max(1, Math.floor(navigator.hardwareConcurrency || 1));
}

// The threads `?threads=N` on `href` asks for (0: none asked).
export function threadsAsked(href) {
  return Number(new URL(href).searchParams.get('threads')) || 0;
}
// How long the threaded build's Web Workers may take to start before the one-thread build is used instead (a worker
// that cannot start, e.g. under a host's stricter CSP, never says so).
const START_MS = 20000;

// `requested`, `reserve`: as for wantedThreads. Resolves to `{ pkg, exports, threads, note }`: the module's
// JavaScript exports, its wasm exports (`memory`), the number of threads it solves with, and why it uses one thread
// (null when one is what was asked for).
export async function loadSolver(requested, reserve) {
  const want = wantedThreads(requested, reserve);
  let note = want === 1 && !(requested > 0) && cores() > 1
    ? `one core of ${cores()} is left to the page for drawing (?threads=N sets the threads)` : null;
  if (want > 1 && self.crossOriginIsolated === true) {
    try {
      const pkg = await import('./pkg-threads/crossframe.js');
      const exports = await pkg.default();
      let timer;
      const late = new Promise((_, reject) => {
        timer = setTimeout(() => reject(new Error(`its workers did not start within ${START_MS / 1000} s`)), START_MS);
      });
      await Promise.race([pkg.startThreads(want), late]).finally(() => clearTimeout(timer));
      return { pkg, exports, threads: pkg.solverThreads(), note: null };
    } catch (e) {
      note = `the threaded solver did not start (${e && e.message ? e.message : e}), so it runs on one thread`;
    }
  } else if (want > 1) {
    note = self.isSecureContext === false
      ? 'the page is not served over HTTPS or from localhost, so the solver runs on one thread'
      : 'the page is not cross-origin isolated (no COOP/COEP headers), so the solver runs on one thread';
  }
  const pkg = await import('./pkg/crossframe.js');
  const exports = await pkg.default();
  return { pkg, exports, threads: 1, note };
}
