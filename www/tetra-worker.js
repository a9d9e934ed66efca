// Tetrahedralizes surfaces off the main thread, so the page stays responsive. Messages in: { id, name, bytes, tets }
// (empty bytes = the built-in surface `name`); out: { id, ok, vertices, tets, quality, warnings, seconds } or
// { id, ok: false, error }. A trap (e.g. memory exhausted) is reported as an error; the page then starts a new worker.
import init, { tetrahedralizeSurface } from './pkg/crossframe.js';

const ready = init();

self.onmessage = async (event) => {
  const { id, name, bytes, tets } = event.data;
  try {
    await ready;
    const t0 = performance.now();
    const r = tetrahedralizeSurface(name, bytes, tets);
    const seconds = (performance.now() - t0) / 1e3;
    self.postMessage({ id, ok: true, vertices: r.vertices, tets: r.tets, quality: r.quality, warnings: r.warnings, seconds },
      [r.vertices.buffer, r.tets.buffer]);
  } catch (e) {
    self.postMessage({ id, ok: false, error: String(e && e.message ? e.message : e) });
  }
};
