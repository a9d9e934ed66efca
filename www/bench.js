// The benchmark page: its worker (bench-worker.js) runs the solves; `window.benchmark(url, preset)`,
// `benchmarkTetra(url, tets)`, `benchmarkHexdom(url, cell)` and `warmUp(preset)` call it and resolve to its results.
// `?threads=N` on the page's address is passed on (the threaded build needs the page cross-origin isolated).
const url = new URL('./bench-worker.js', import.meta.url);
const threads = new URL(window.location.href).searchParams.get('threads');
if (threads) url.searchParams.set('threads', threads);
const worker = new Worker(url, { type: 'module' });
const waiting = new Map();
let next = 1;

function call(name, ...args) {
  return new Promise((resolve, reject) => {
    const id = next++;
    waiting.set(id, { resolve, reject });
    worker.postMessage({ id, call: name, args });
  });
}

worker.onerror = (e) => {
  for (const w of waiting.values()) w.reject(new Error(e.message || 'the benchmark worker stopped'));
  waiting.clear();
};
worker.onmessage = ({ data }) => {
  if (data.ready) {
    window.benchmarkThreads = data.error ? { count: 0, note: data.error } : { count: data.threads, note: data.note };
    window.benchmarkReady = true;
    return;
  }
  const w = waiting.get(data.id);
  waiting.delete(data.id);
  if (data.error !== undefined) {
    w.reject(new Error(data.error));
  } else {
    document.getElementById('out').textContent += JSON.stringify(data.result) + '\n';
    w.resolve(data.result);
  }
};

// A model file for the worker, fetched here (where the benchmark script's routes apply).
async function file(url) {
  return { name: url.split('/').pop(), bytes: new Uint8Array(await (await fetch(url)).arrayBuffer()) };
}

window.benchmark = async (url, preset) => call('benchmark', await file(url), preset);
window.benchmarkTetra = async (url, tets) => call('benchmarkTetra', await file(url), tets);
window.benchmarkHexdom = async (url, cell) => call('benchmarkHexdom', await file(url), cell);
window.warmUp = (preset) => call('warmUp', preset);
