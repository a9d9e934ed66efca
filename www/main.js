import init, {
  App, builtinModels, isSurfaceFile, encodeShareFragment, decodeShareFragment, hashFrames, solverPreset,
} from './pkg/crossframe.js';
import { fromWorker, toWorker } from './protocol.js';
import { buildPanel, readSettings } from './panel.js';
import { FIGURES } from './settings.js';
import { cores, threadsAsked, wantedThreads, PAGE_CORES, MAX_THREADS } from './wasm-loader.js';

const $ = (id) => document.getElementById(id);
const DEFAULT_MODEL = 'cad-part';
const DEFAULT_TETS = 20000;
const LAYERS = ['surface', 'glyphs', 'lines', 'crosses', 'descriptor'];
// Pixels drawn at most: software renderers (SwiftShader, llvmpipe) fill every pixel on the CPU, so the canvas's backing
// store is scaled down there to keep the view at 30 frames a second beside the solver; a GPU draws the full
// device-pixel-ratio canvas up to the second bound.
const MAX_PIXELS_SOFTWARE = 380000;
const MAX_PIXELS = 8000000;
const INTERACTION_PIXELS = 0.25;
// Streamlines seeded on the clipping plane in Fig. 5's view, and the LIC's samples (the worker's time per texture).
const FIG5_SEEDS = 9;
const LIC_SAMPLES = 160000;
// A worker whose memory passes both this and 8 × what its mesh needs is replaced after the load.
const RECYCLE_BYTES = 512 << 20;
const BYTES_PER_TET = 1024;

// Everything the page keeps between events, in one place.
const state = {
  app: null, // App: mesh, latest field, renderer (null when the 3D view is unavailable)
  models: { tetMeshes: [], surfaces: [] },
  playing: true,
  history: [], // { iteration, energy } per L-BFGS iteration, for the plot
  lastReport: null,
  lastFrames: null, // the latest field's frames, for frameHash() without a 3D view
  singularGraph: null, // analysis::SingularGraph of the converged field (null until then)
  error: '',
  info: null,
  fps: 0,
  lastFrameTime: null,
  // What is shown: { model } for a built-in, { name, bytes } for an upload, with the tets it was made with.
  current: null,
  currentArrays: null, // its tet mesh, for re-initializing without reading or meshing again
  shownId: 0, // the worker's load whose fields are shown
  loading: null, // { id, source, label, started } while the worker reads or meshes a model
  worker: null,
  nextId: 1,
  lastTetra: null, // the quality report of the last tetrahedralization
  linkProblem: '', // why the page's link could not be opened: stays shown over the default scene
  exports: new Map(), // export requests waiting for the worker
  hexdomRequests: new Map(), // hex-dominant requests waiting for the worker
  hexdom: null, // the hex-dominant mesh shown: its summary
  hexdomOnDone: false, // a share link asked for the hex-dominant mesh once the field converges
  longestDrawMs: 0,
  draws: 0, // frames actually drawn (an animation frame draws only when something shown changed)
  interactionTimer: null,
  pendingView: null, // a view (camera) to apply once the scene from a share link is in place
  fellBack: false, // whether a failed first load already fell back to the default model
  recycled: 0, // workers replaced because their memory had grown far past the mesh's needs
  recycleBytes: null, // a test's limit instead of the rule below (RECYCLE_BYTES and 8 × the mesh's needs)
  cubes: null, // the last cubes message shown ({ iteration, count, size, flipped, gradientError, done })
  cubeUpdates: 0, // cubes messages shown since the model was loaded
  view: null, // the paper's figure shown ('fig1' … 'fig7'), or null for the page's own layers
  lic: null, // the last LIC texture shown: { iteration, level, done }
  licUpdates: 0,
  software: false, // the renderer draws in software (the canvas is then scaled down)
  pendingFigure: null, // a share link's figure view, applied once its mesh is shown
  threads: null, // the worker's solver threads: { count, note } (note: why one when more were wanted)
  fieldMessages: 0, // fields taken from the worker, and the page's time spent on them (ms), for the benchmarks
  fieldMs: 0,
  fitCanvas: null, // sizes the canvas's backing store to its box (setupView)
  glyphCount: 0, // face-node cubes placed
  cubesShownEver: 0, // parameterizations and LIC textures shown since the page opened (never reset: setView waits on them)
  licShownEver: 0,
};

// While the view is being moved, the worker yields most of its core (it steps one slice in four), so that the
// page — and, with software rendering, the GPU process — keeps its frame rate; it goes back to full speed 300 ms
// after the last move.
// With software rendering the canvas also draws fewer pixels while it moves (INTERACTION_PIXELS of the cap).
function interacting() {
  const starting = state.interactionTimer === null;
  if (starting && state.worker) state.worker.postMessage(toWorker.interacting(true));
  clearTimeout(state.interactionTimer);
  state.interactionTimer = setTimeout(() => {
    state.interactionTimer = null;
    if (state.worker) state.worker.postMessage(toWorker.interacting(false));
    if (state.software && state.fitCanvas) state.fitCanvas();
  }, 300);
  if (starting && state.software && state.fitCanvas) state.fitCanvas();
}

function message(e) {
  return String(e && e.message ? e.message : e);
}

// Text safe to show: control characters and the bidirectional controls that can make a file name read backwards
// (U+202E…) as \u{…} escapes (as the CLI prints them).
function printable(text) {
  return String(text).replace(/[\u0000-\u0008\u000b-\u001f\u007f-\u009f\u200e\u200f\u202a-\u202e\u2066-\u2069]/g,
    (c) => `\\u{${c.codePointAt(0).toString(16)}}`);
}

// `text` about the file or model `label`, named once (the worker's messages often name it already).
function about(label, text) {
  return String(text).startsWith(`${label}:`) ? String(text) : `${label}: ${text}`;
}

function showError(text) {
  state.error = printable(text);
  $('error').textContent = state.error; // text only, never HTML
  $('error-toast').hidden = !state.error;
}

function showWarnings(text) {
  $('warnings').textContent = text;
  $('warnings-toast').hidden = !text;
}

// The selected solver preset (`default`, or `paper` as `crossframe solve --solver paper` runs it) with the page's
// weights.
// A weight other than the preset's is one initialization (as `crossframe solve --init-wa W`); the preset's keeps its
// second initialization, if it has one.
function params() {
  const preset = solverPreset($('solver').value);
  const initWa = Number($('init-wa').value);
  return {
    ...preset,
    alignment_weight: Number($('wa').value),
    init_alignment_weight: initWa,
    second_init_alignment_weight: initWa === preset.init_alignment_weight ? preset.second_init_alignment_weight : null,
  };
}

// The initialization weight a solver preset starts from (10 by default, 100 for the paper's).
function presetInitWa(solver) {
  return String(solverPreset(solver).init_alignment_weight);
}

function targetTets() {
  const n = Math.round(Number($('tets').value));
  return Number.isFinite(n) ? n : DEFAULT_TETS;
}

function resetReadouts() {
  drawHexdomPlot(null);
  state.history = [];
  state.lastReport = null;
  state.singularGraph = null;
  state.cubes = null;
  state.cubeUpdates = 0;
  state.lic = null;
  state.licUpdates = 0;
  $('cubes-info').textContent = '–';
  state.hexdom = null;
  $('hexdom-info').textContent = '–';
  $('hexdom').textContent = 'Hex-dominant mesh';
  $('export-hexdom-mesh').disabled = true;
  $('export-hexdom-vtk').disabled = true;
}

// The cell of the page's hex-dominant mesh, in mean edge lengths: the command line's half an edge up to
// HEXDOM_TETS tets, coarser above so that the number of cut pieces (about tets × (edge / cell)³), and with it the
// worker's time and memory, stays that of a mesh of that size.
const HEXDOM_CELL = 0.5;
const HEXDOM_TETS = 25000;
const hexdomCell = () => HEXDOM_CELL * Math.max(1, Math.cbrt((state.info ? state.info.tets : 0) / HEXDOM_TETS));

// Computes the hex-dominant mesh of the current field in the worker and shows it; resolves to its summary.
function hexDominant(cell = hexdomCell()) {
  if (!state.worker || !state.current) return Promise.reject(new Error('nothing is loaded'));
  const request = state.nextId++;
  $('hexdom-info').textContent = 'meshing…';
  return new Promise((resolve, reject) => {
    state.hexdomRequests.set(request, { resolve, reject, shownId: state.shownId });
    state.worker.postMessage(toWorker.hexDominant(request, cell));
  });
}

function hideHexDominant() {
  drawHexdomPlot(null);
  if (state.app && state.hexdom) state.app.setHexDominant(new Float64Array(), new Uint32Array(), new Uint32Array(), new Uint32Array(), new Uint32Array());
  state.hexdom = null;
  $('hexdom-info').textContent = '–';
  $('hexdom').textContent = 'Hex-dominant mesh';
  $('export-hexdom-mesh').disabled = true;
  $('export-hexdom-vtk').disabled = true;
}

function onHexDominant(m) {
  const pending = state.hexdomRequests.get(m.request);
  state.hexdomRequests.delete(m.request);
  if (!pending) return;
  if (m.error || pending.shownId !== state.shownId) {
    const e = new Error(m.error || 'the model changed while meshing');
    $('hexdom-info').textContent = '–';
    if (m.error) showError(`hex-dominant mesh: ${m.error}`);
    pending.reject(e);
    return;
  }
  try {
    if (state.app) state.app.setHexDominant(m.vertices, m.hexahedra, m.prisms, m.pyramids, m.tetrahedra);
  } catch (e) {
    showError(message(e));
    pending.reject(e);
    return;
  }
  const r = m.report;
  const valid = r.inverted === 0 && r.overshared_faces === 0 && r.nonconforming_quads === 0 && r.open_boundary_edges === 0;
  state.hexdom = {
    hexahedra: r.hexahedra, prisms: r.prisms, pyramids: r.pyramids, tetrahedra: r.tetrahedra,
    hexVolumeShare: r.hex_volume_share, minScaledJacobian: r.hex_min_scaled_jacobian, valid, size: m.size, seconds: m.seconds,
    histograms: {
      scaledJacobian: Array.from(r.hex_scaled_jacobian_histogram),
      triangleAngles: Array.from(r.triangle_angles),
      quadAngles: Array.from(r.quad_angles),
    },
  };
  $('hexdom-info').textContent = `${r.hexahedra} hexahedra, ${r.pyramids} pyramids, ${r.tetrahedra} tets` +
    `${r.prisms ? `, ${r.prisms} prisms` : ''}; ${(100 * r.hex_volume_share).toFixed(1)}% of the volume in hexahedra, ` +
    `scaled Jacobian ≥ ${r.hex_min_scaled_jacobian.toFixed(2)}; cell ${m.size.toPrecision(3)}, ${m.seconds.toFixed(1)} s` +
    `${valid ? '' : ' — the check failed'}`;
  drawHexdomPlot(state.hexdom.histograms);
  $('hexdom').textContent = 'Hide hex-dominant mesh';
  $('export-hexdom-mesh').disabled = false;
  $('export-hexdom-vtk').disabled = false;
  // The elements are the view: the boundary and the glyphs would hide them.
  if (state.view !== 'fig7') leaveView();
  for (const layer of ['surface', 'glyphs', 'crosses']) {
    $('layer-' + layer).checked = false;
    if (state.app) state.app.setLayer(layer, false);
  }
  pending.resolve(state.hexdom);
}

function cubesShown() {
  return $('glyph-mode').value === 'cubes';
}

// Whether the page shows the parameterization at all (its cubes or its checkerboard).
function parameterizationShown() {
  return cubesShown() || $('checker').checked;
}

function gridSpacing() {
  const g = Number($('grid-spacing').value);
  return Number.isFinite(g) && g >= 0.25 && g <= 16 ? g : 2;
}

// The glyph layer's mode and the checkerboard, in the view and in the worker (which then sends the
// parameterization with the fields).
function applyGlyphMode() {
  if (state.app) {
    try {
      state.app.setGlyphMode(cubesShown() ? 'cubes' : 'frames');
      state.app.setLayer('checker', $('checker').checked);
    } catch (e) { showError(message(e)); }
  }
  $('grid-spacing-value').textContent = `${gridSpacing()} × edge`;
  if (state.worker) state.worker.postMessage(toWorker.cubes(parameterizationShown(), gridSpacing()));
  if (!parameterizationShown()) $('cubes-info').textContent = '–';
}

function licShown() {
  return $('layer-lic').checked;
}

// The LIC layer in the view, and in the worker (which then sends the texture with the fields).
function applyLic() {
  if (state.app) {
    try {
      state.app.setLayer('lic', licShown());
      // Off: drop the texture too (the worker stops sending it).
      if (!licShown() && state.lic) state.app.setLic(0, new Float32Array(0), new Uint8Array(0));
    } catch (e) { showError(message(e)); }
  }
  if (!licShown()) state.lic = null;
  if (state.worker) state.worker.postMessage(toWorker.lic(licShown(), LIC_SAMPLES));
}

// Where the face-node cubes go (evenly over the volume, on the clipping plane, or all) and how many.
function applyGlyphPlacement() {
  const placement = $('glyph-placement').value;
  const count = Number($('glyph-count').value);
  $('glyph-count-value').textContent = placement === 'all' ? 'all (capped)' : String(count);
  $('glyph-count').disabled = placement === 'all';
  if (!state.app) return;
  try { state.glyphCount = state.app.setGlyphPlacement(placement, count); } catch (e) { showError(message(e)); }
}

// The paper's figures as views of the current model. Every view sets each of these; the page's own view is
// 'default'. `clip` true/false turns the clip on/off (undefined leaves it); `pick` makes sure a face node is picked
// (its descriptor shown).
const VIEW_BASE = {
  surface: true, glyphs: true, lines: true, crosses: true, descriptor: true, lic: false, glyphMode: 'frames',
  checker: false, streamlines: 'ribbons', planeSeeds: 0, plotLarge: false, clip: undefined, pick: false,
};
const VIEWS = {
  default: {},
  fig1: { crosses: false, descriptor: false, glyphMode: 'cubes' },
  fig2: { glyphs: false, lines: false, crosses: false, pick: true },
  fig3: { plotLarge: true },
  fig4: { glyphs: false, lines: false, crosses: false, lic: true, descriptor: false, clip: false },
  fig5: { glyphs: false, crosses: false, descriptor: false, streamlines: 'tubes', planeSeeds: FIG5_SEEDS, clip: false },
  fig6: { glyphs: false, crosses: false, descriptor: false, streamlines: 'hidden', clip: false },
  fig7: { glyphs: false, crosses: false, descriptor: false, streamlines: 'hidden', clip: true },
};

function markView() {
  for (const f of FIGURES) $(`view-${f.id}`).setAttribute('aria-pressed', String(state.view === f.id));
}

// Applies view `name`'s settings to the controls and the scene (no waiting).
function applyView(name) {
  const v = { ...VIEW_BASE, ...VIEWS[name] };
  for (const layer of LAYERS) {
    $('layer-' + layer).checked = v[layer];
    if (state.app) state.app.setLayer(layer, v[layer]);
  }
  $('layer-lic').checked = v.lic;
  $('glyph-mode').value = v.glyphMode;
  $('checker').checked = v.checker;
  applyGlyphMode();
  applyLic();
  if (v.clip !== undefined && $('clip').checked !== v.clip) {
    $('clip').checked = v.clip;
    applyClip();
  }
  $('overlay').classList.toggle('large', v.plotLarge);
  state.view = name === 'default' ? null : name;
  markView();
  applySceneView();
  drawPlot();
}

// The scene's part of the current view (streamline style, seeds on the plane, a pick): again after every load, since a
// new mesh starts a new scene.
function applySceneView() {
  if (!state.app) return;
  const v = { ...VIEW_BASE, ...VIEWS[state.view || 'default'] };
  try {
    state.app.setStreamlines(v.streamlines);
    // On the clipping controls' plane, whether or not the view is clipped (Fig. 5 shows the whole model).
    state.app.seedPlane(v.planeSeeds, Number($('clip-axis').value), Number($('clip-at').value));
    if (v.pick && state.app.seedCount() === 0) {
      // The descriptor of the face node under the view's centre (or near it, if the centre misses the model).
      const c = $('view');
      for (const [fx, fy] of [[0.5, 0.5], [0.45, 0.5], [0.55, 0.5], [0.5, 0.45], [0.5, 0.55], [0.4, 0.4], [0.6, 0.6]]) {
        if (state.app.click(c.width * fx, c.height * fy)) break;
      }
    }
  } catch (e) {
    showError(message(e));
  }
}

// A view chosen by hand in the panel: the figure is no longer what is shown.
function leaveView() {
  if (state.view === null) return;
  state.view = null;
  $('overlay').classList.remove('large');
  markView();
}

const nextFrame = () => new Promise((resolve) => requestAnimationFrame(() => requestAnimationFrame(resolve)));

// Shows figure view `name` ('fig1' … 'fig7', or 'default'); resolves once it is drawn — for Fig. 1 and Fig. 4 once
// the worker's cubes or LIC for the current field have arrived and been drawn (or after 30 s without them).
function setView(name) {
  if (!Object.prototype.hasOwnProperty.call(VIEWS, name)) {
    return Promise.reject(new Error(`no view '${name}' (fig1 … fig7, default)`));
  }
  const cubesBefore = state.cubesShownEver;
  const licBefore = state.licShownEver;
  applyView(name);
  const wanted = name === 'fig1' ? () => state.cubesShownEver > cubesBefore
    : name === 'fig4' ? () => state.licShownEver > licBefore : () => true;
  const started = performance.now();
  return new Promise((resolve, reject) => {
    const check = () => {
      try {
        if (!state.current || wanted() || performance.now() - started > 30000) {
          if (state.app) state.app.draw();
          // The next frames (or a second, in a hidden tab where animation frames wait).
          Promise.race([nextFrame(), new Promise((r) => setTimeout(r, 1000))])
            .then(() => resolve({ view: state.view || 'default', complete: wanted() }));
        } else {
          setTimeout(check, 50);
        }
      } catch (e) {
        reject(e);
      }
    };
    check();
  });
}

function showMeshInfo(i, warnings) {
  state.info = i;
  $('mesh-info').textContent = `${state.info.tets} tets, ${state.info.faceNodes} face nodes (${state.info.boundaryFaces} on the boundary)`;
  const all = (warnings || []).concat(state.info.warnings || []);
  showWarnings(all.length ? printable('Note: ' + all.join('; ')) : '');
}

function ensureWorker() {
  if (!state.worker) {
    // The panel's solver threads (`?threads=N` on the page's address sets them first; auto: every core but the
    // page's where the page is cross-origin isolated, see wasm-loader.js).
    const url = new URL('./solver-worker.js', import.meta.url);
    const threads = $('thread-count').value;
    if (threads !== 'auto') url.searchParams.set('threads', threads);
    const worker = new Worker(url, { type: 'module' });
    state.worker = worker;
    // An error that escapes the worker: its message ("stopped") makes onWorkerMessage replace it and reopen the scene.
    worker.onerror = (e) => {
      if (state.worker !== worker) return;
      const text = 'the solver stopped: ' + (e.message || 'unknown error');
      onWorkerMessage(fromWorker.error(state.loading ? state.loading.id : state.shownId, text));
    };
    state.worker.onmessage = (e) => onWorkerMessage(e.data);
    if (!state.playing) state.worker.postMessage(toWorker.pause());
    if (parameterizationShown()) state.worker.postMessage(toWorker.cubes(true, gridSpacing()));
    if (licShown()) state.worker.postMessage(toWorker.lic(true, LIC_SAMPLES));
  }
  return state.worker;
}

function onWorkerMessage(m) {
  if (m.type === 'threads') {
    state.threads = { count: m.count, note: m.note };
    $('solver-threads').textContent = m.count === 1 && m.note ? `1 (${m.note})` : String(m.count);
    return;
  }
  if (m.type === 'mesh') {
    if (!state.loading || m.id !== state.loading.id) return; // superseded
    const { source } = state.loading;
    state.loading = null;
    showProgress(null);
    try {
      const i = state.app ? state.app.loadMesh(m.vertices, m.tets, m.warnings)
        : { tets: m.tets.length / 4, vertices: m.vertices.length / 3, faceNodes: 0, boundaryFaces: 0, warnings: [] };
      showError(state.linkProblem);
      state.linkProblem = '';
      showMeshInfo(i, state.app ? [] : m.warnings);
      resetReadouts();
      state.current = source;
      state.currentArrays = { vertices: m.vertices, tets: m.tets, warnings: m.warnings };
      state.shownId = m.id;
      state.lastTetra = m.quality ? { quality: m.quality, seconds: m.seconds } : null;
      $('model').value = source.model || '';
      applyPendingView();
      if ($('clip').checked) applyClip();
      if (state.app && parameterizationShown()) applyGlyphMode();
      applyGlyphPlacement();
      applySceneView();
      if (state.pendingFigure) {
        const figure = state.pendingFigure;
        state.pendingFigure = null;
        setView(figure).catch((e) => showError(message(e)));
      }
      // WebAssembly memory never shrinks: a worker that grew far beyond what this mesh needs (after a large or
      // hostile load) is replaced by a fresh one that solves the same mesh.
      const limit = state.recycleBytes ?? Math.max(RECYCLE_BYTES, 8 * BYTES_PER_TET * (m.tets.length / 4));
      if (m.memoryBytes > limit && state.worker) {
        state.worker.terminate();
        state.worker = null;
        state.recycled += 1;
        restart();
      }
    } catch (e) {
      showError(about(source.model || source.name, message(e)));
    }
  } else if (m.type === 'field') {
    if (m.id !== state.shownId) return;
    const t0 = performance.now();
    state.lastFrames = m.frames;
    try {
      if (state.app) state.app.setField(m.frames, m.sh, m.report.done, m.singular);
    } catch (e) {
      showError(message(e));
    }
    if (!state.app && state.info && state.info.faceNodes === 0) state.info.faceNodes = m.frames.length / 9;
    record(m.report);
    state.fieldMessages += 1;
    state.fieldMs += performance.now() - t0;
  } else if (m.type === 'cubes') {
    if (m.id !== state.shownId || !parameterizationShown()) return;
    try {
      if (state.app) state.app.setParameterization(m.instances, m.uvw);
    } catch (e) {
      showError(message(e));
      return;
    }
    const count = m.instances.length / 13;
    // A checksum of the cube centres, so that a test can tell two placements apart.
    let checksum = 0;
    for (let i = 0; i < m.instances.length; i += 13) checksum += m.instances[i] + 2 * m.instances[i + 1] + 3 * m.instances[i + 2];
    state.cubes = {
      iteration: m.iteration, count, size: m.size, flipped: m.flipped, gradientError: m.gradientError, done: m.done, checksum,
    };
    state.cubeUpdates += 1;
    state.cubesShownEver += 1;
    $('cubes-info').textContent = `${count}${m.truncated ? '+' : ''} cubes at spacing ${m.size.toPrecision(3)} ` +
      `(field of iteration ${m.iteration}${m.done ? ', converged' : ''}); ${m.flipped} tets folded, gradient error ` +
      `${(100 * m.gradientError).toFixed(1)}%`;
  } else if (m.type === 'lic') {
    if (m.id !== state.shownId || !licShown()) return;
    try {
      if (state.app) state.app.setLic(m.level, m.values, m.axes);
    } catch (e) {
      showError(message(e));
      return;
    }
    state.lic = { iteration: m.iteration, level: m.level, done: m.done };
    state.licUpdates += 1;
    state.licShownEver += 1;
  } else if (m.type === 'hexdom') {
    onHexDominant(m);
  } else if (m.type === 'export') {
    const resolve = state.exports.get(m.request);
    state.exports.delete(m.request);
    if (resolve) resolve(m.text);
  } else if (m.type === 'error') {
    if (state.loading && m.id === state.loading.id) {
      const { label } = state.loading;
      state.loading = null;
      showProgress(null);
      showError(about(label, m.error));
      if (!state.current && !state.fellBack) {
        // Nothing is shown yet (e.g. a shared upload that does not mesh): fall back to the default model, once, with
        // the default parameters (the link's may be what failed).
        state.fellBack = true;
        state.linkProblem = state.error;
        $('solver').value = 'default';
        $('wa').value = String(solverPreset('default').alignment_weight);
        $('init-wa').value = presetInitWa('default');
        loadBuiltin(DEFAULT_MODEL);
      }
    } else {
      showError(m.error);
      if (String(m.error).startsWith('the line integral convolution')) {
        leaveView();
        $('layer-lic').checked = false;
        applyLic();
      }
    }
    if (/unreachable|out of memory|RuntimeError/i.test(m.error)) {
      showError('The solver ran out of memory (the browser gives WebAssembly at most 4 GB; this model or its ' +
        'tetrahedralization is too large here) and was restarted with the last model shown.');
    }
    if (/unreachable|memory|RuntimeError|stopped/.test(m.error) && state.worker) {
      // A trap leaves the worker's wasm unusable: start a new one, and reopen what was shown.
      state.worker.terminate();
      state.worker = null;
      if (state.current && state.currentArrays) restart();
    }
  }
}

function applyPendingView() {
  if (!state.pendingView || !state.app) { state.pendingView = null; return; }
  const { camera } = state.pendingView;
  if (camera) state.app.setCamera(camera[0], camera[1], camera[2]);
  state.pendingView = null;
}

// The clipping controls changed (by hand or through the hook): a clip switched against the figure's leaves it, a
// moved plane moves Fig. 5's seeds.
function clipChanged() {
  const v = VIEWS[state.view || 'default'];
  const left = v.clip !== undefined && v.clip !== $('clip').checked;
  if (left) leaveView();
  applyClip();
  if (left || v.planeSeeds) applySceneView();
}

// Applies the clipping controls to the scene.
function applyClip() {
  $('clip-at-value').textContent = $('clip-at').value;
  if (!state.app) return;
  try {
    state.app.setClip($('clip').checked, Number($('clip-axis').value), Number($('clip-at').value));
  } catch (e) {
    showError(message(e));
  }
}

// Sends a model to the worker; the scene changes when its mesh comes back. A load still being read or meshed is
// superseded: its worker is stopped (the work cannot be interrupted inside WebAssembly) and a new one takes this.
function load(source, label) {
  const id = state.nextId++;
  if (state.loading && state.worker) {
    state.worker.terminate();
    state.worker = null;
  }
  state.loading = { id, source, label, started: performance.now() };
  const bytes = source.bytes || new Uint8Array(0);
  ensureWorker().postMessage(toWorker.load(id, source.model || source.name, bytes, source.tets, params(), Boolean(source.model)));
}

function loadBuiltin(name, tets) {
  load({ model: name, tets: tets || targetTets() }, name);
}

function loadBytes(name, bytes, tets) {
  load({ name, bytes, tets: tets || targetTets() }, name);
}

// The panel's thread choices (auto, then 1 … the cores, at most MAX_THREADS), set from `?threads=N`; a change starts
// a new worker on that many threads and solves what was being solved (or loaded) again.
function setUpThreadCount() {
  const select = $('thread-count');
  const asked = threadsAsked(window.location.href);
  const counts = new Set(Array.from({ length: Math.min(MAX_THREADS, cores()) }, (_, k) => k + 1));
  if (asked >= 1 && asked <= MAX_THREADS) counts.add(Math.floor(asked));
  for (const n of [...counts].sort((a, b) => a - b)) select.append(new Option(String(n), String(n)));
  if (counts.has(asked)) select.value = String(asked);
  select.addEventListener('change', () => {
    if (!state.worker) return;
    state.worker.terminate();
    state.worker = null;
    if (state.loading) load(state.loading.source, state.loading.label);
    else restart();
  });
}

// Re-initializes the current scene with the current parameters (the same tet mesh).
function restart() {
  if (!state.current || !state.currentArrays) return loadBuiltin(DEFAULT_MODEL);
  const id = state.nextId++;
  state.shownId = id;
  resetReadouts();
  const { vertices, tets, warnings } = state.currentArrays;
  if (state.app) {
    // A fresh view of the same mesh (no overlays of the old field), seen from the same camera.
    const camera = Array.from(state.app.camera());
    try {
      state.app.loadMesh(vertices, tets, warnings);
      state.app.setCamera(camera[0], camera[1], camera[2]);
      if ($('clip').checked) applyClip();
      applyGlyphMode();
      applyGlyphPlacement();
      applySceneView();
    } catch (e) {
      showError(message(e));
    }
  }
  ensureWorker().postMessage(toWorker.reload(id, vertices, tets, params()));
  if (state.playing) state.worker.postMessage(toWorker.play());
}

function setPlaying(p) {
  state.playing = p;
  $('play').textContent = state.playing ? 'Pause' : 'Play';
  if (state.worker) state.worker.postMessage(state.playing ? toWorker.play() : toWorker.pause());
}

function exportField() {
  if (!state.worker) return Promise.resolve(null);
  const request = state.nextId++;
  return new Promise((resolve) => {
    state.exports.set(request, resolve);
    state.worker.postMessage(toWorker.exportField(request));
  });
}

function hiddenLayers() {
  return LAYERS.filter((l) => !$('layer-' + l).checked);
}

// The share link of what is shown; an upload too large for a link gives a message and a link without it.
function shareLink() {
  const base = location.href.split('#')[0];
  const scene = {
    tets: state.current ? state.current.tets : targetTets(),
    wa: Number($('wa').value),
    initWa: Number($('init-wa').value),
    solver: $('solver').value === 'default' ? undefined : $('solver').value,
    camera: state.app ? Array.from(state.app.camera()) : undefined,
    hidden: hiddenLayers(),
    // Fig. 5 seeds on the clip controls' plane with the clip off: its link carries the plane (the figure turns the
    // clip off again when the link reopens it).
    clip: $('clip').checked || (state.view && VIEWS[state.view].planeSeeds)
      ? [Number($('clip-axis').value), Number($('clip-at').value)] : undefined,
    cubes: cubesShown(),
    checker: $('checker').checked,
    grid: gridSpacing() === 2 ? undefined : gridSpacing(),
    hexdom: state.hexdom !== null,
    view: state.view || undefined,
    place: $('glyph-placement').value === 'volume' && Number($('glyph-count').value) === 600
      ? undefined : [$('glyph-placement').value, Number($('glyph-count').value)],
  };
  if (!state.current || state.current.model) {
    scene.model = state.current ? state.current.model : DEFAULT_MODEL;
    return base + '#' + encodeShareFragment(scene);
  }
  try {
    return base + '#' + encodeShareFragment({ ...scene, name: state.current.name, data: state.current.bytes });
  } catch (e) {
    showError(`${message(e)}: the link below opens the default model with these settings instead.`);
    return base + '#' + encodeShareFragment({ ...scene, model: DEFAULT_MODEL });
  }
}

// Opens the scene of the page's fragment, or the default model; a bad link says why and opens the default.
function openFromLocation() {
  const fragment = location.hash.slice(1);
  if (!fragment) return loadBuiltin(DEFAULT_MODEL);
  let scene;
  try {
    scene = decodeShareFragment(fragment);
  } catch (e) {
    state.linkProblem = `This link cannot be opened (${message(e)}); showing the default model.`;
    showError(state.linkProblem);
    loadBuiltin(DEFAULT_MODEL);
    return;
  }
  if (scene.solver) {
    $('solver').value = scene.solver;
    $('init-wa').value = presetInitWa(scene.solver);
  }
  if (scene.wa !== undefined && scene.wa !== null) $('wa').value = String(scene.wa);
  if (scene.initWa !== undefined && scene.initWa !== null) $('init-wa').value = String(scene.initWa);
  if (scene.tets) $('tets').value = String(scene.tets);
  for (const layer of LAYERS) {
    const shown = !(scene.hidden || []).includes(layer);
    $('layer-' + layer).checked = shown;
    if (state.app) state.app.setLayer(layer, shown);
  }
  $('glyph-mode').value = scene.cubes ? 'cubes' : 'frames';
  $('checker').checked = Boolean(scene.checker);
  $('grid-spacing').value = String(scene.grid || 2);
  // Absent keys are the defaults (a link opened over another must not keep its placement or figure).
  $('glyph-placement').value = scene.place ? scene.place[0] : 'volume';
  $('glyph-count').value = String(scene.place && scene.place[0] !== 'all' ? scene.place[1] : 600);
  applyGlyphPlacement();
  // The figure view is applied once the link's mesh is in place (it may pick a face node).
  state.view = null;
  $('overlay').classList.remove('large');
  markView();
  state.pendingFigure = scene.view || null;
  // The hex-dominant mesh is made once the link's field has converged.
  state.hexdomOnDone = Boolean(scene.hexdom);
  applyGlyphMode();
  // No clip in the link: none (a link opened over another must not keep its clip); the LIC is a figure's (Fig. 4).
  $('clip').checked = Boolean(scene.clip);
  $('clip-axis').value = String(scene.clip ? scene.clip[0] : 2);
  $('clip-at').value = String(scene.clip ? scene.clip[1] : 0.5);
  applyClip();
  $('layer-lic').checked = false;
  applyLic();
  state.pendingView = { camera: scene.camera };
  if (scene.model) {
    if (!state.models.surfaces.includes(scene.model) && !state.models.tetMeshes.includes(scene.model)) {
      state.linkProblem = `This link names no built-in model '${scene.model}'; showing the default model.`;
      showError(state.linkProblem);
      loadBuiltin(DEFAULT_MODEL);
      return;
    }
    loadBuiltin(scene.model, scene.tets || DEFAULT_TETS);
  } else {
    loadBytes(scene.name, new Uint8Array(scene.data), scene.tets || DEFAULT_TETS);
  }
}

// The view as a PNG data URL: drawn and read in the same task, so the canvas still holds the frame.
function screenshot() {
  if (!state.app) return null;
  try {
    state.app.draw();
    return $('view').toDataURL('image/png');
  } catch (e) {
    showError(message(e));
    return null;
  }
}

// Keyboard shortcuts (listed on the view with h): not while typing in a field or with a modifier held.
function onKey(e) {
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  const t = e.target;
  const typing = t && (t.tagName === 'TEXTAREA' || t.tagName === 'SELECT' ||
    (t.tagName === 'INPUT' && !['checkbox', 'range', 'button', 'file'].includes(t.type)));
  if (typing) return;
  const key = e.key === ' ' ? 'space' : e.key.toLowerCase();
  const actions = {
    space: () => $('play').click(),
    s: () => $('single').click(),
    f: () => $('fit').click(),
    c: () => $('clip').click(),
    h: () => { $('shortcuts').hidden = !$('shortcuts').hidden; },
    '?': () => { $('shortcuts').hidden = !$('shortcuts').hidden; },
    escape: () => { $('shortcuts').hidden = true; },
    p: () => togglePanel(),
    0: () => setView('default'),
  };
  for (let k = 1; k <= 7; k++) actions[k] = () => setView(`fig${k}`);
  const action = actions[key];
  if (!action) return;
  // Space on a focused button would also click it.
  e.preventDefault();
  action();
}

// The progress box over the view: tetrahedralizing or reading (no fraction is known inside WebAssembly: the bar runs
// without a value), the linear initialization (its residual against the tolerance, on a log scale), the projection
// (share of nodes) and L-BFGS (the last relative decrease against the stop rule's tolerance, log scale); hidden once
// done. `report` null: the loading state, or nothing.
function showProgress(report) {
  const box = $('progress-box');
  const bar = $('progress-bar');
  const set = (text, value) => {
    box.hidden = false;
    $('progress').textContent = text;
    if (value === null) bar.removeAttribute('value');
    else bar.value = Math.min(1, Math.max(0, value));
  };
  if (state.loading) {
    const surface = state.models.surfaces.includes(state.loading.source.model) || isSurfaceFile(state.loading.source.name || '');
    set(`${surface ? 'tetrahedralizing' : 'reading'} ${state.loading.label} ` +
      `(${((performance.now() - state.loading.started) / 1e3).toFixed(1)} s)…`, null);
    return;
  }
  if (!report || report.done) {
    box.hidden = true;
    $('progress').textContent = '';
    return;
  }
  const p = params();
  const logShare = (value, tolerance) => (value > 0 && value < 1 ? Math.log(value) / Math.log(tolerance) : 0);
  if (report.phase === 'linear_init') {
    set(`initializing: CG iteration ${report.init_iterations}`, logShare(report.init_residual, p.init_tolerance));
  } else if (report.phase === 'projection') {
    set(`projecting to cross-frames: ${(100 * report.projected).toFixed(0)}%`, report.projected);
  } else {
    const of = report.candidates > 1 ? ` (initialization ${report.candidate} of ${report.candidates})` : '';
    set(`solving: L-BFGS iteration ${report.iteration}${of}`, logShare(report.relative_decrease, p.tolerance));
  }
}

function fmt(x) {
  return Number.isFinite(x) ? x.toExponential(6) : '–';
}

const OVERLAY_PHASES = { linear_init: 'initializing', projection: 'projecting', optimization: 'L-BFGS', done: 'done' };

function render(report) {
  $('phase').textContent = {
    linear_init: `linear initialization (CG iteration ${report.init_iterations}, residual ${report.init_residual.toExponential(1)})`,
    projection: `projecting to cross-frames (${(100 * report.projected).toFixed(0)}%)`,
    optimization: 'L-BFGS',
    done: `done (${report.stop_reason})`,
  }[report.phase] + (report.candidates > 1
    ? `, ${report.done ? 'kept the field of ' : ''}initialization ${report.candidate} of ${report.candidates} ` +
      `(w_init ${report.init_weight})`
    : '');
  $('iteration').textContent = String(report.iteration);
  const started = report.phase === 'optimization' || report.phase === 'done';
  // Over the view: what one watches while the field converges.
  $('overlay-text').textContent = `iteration ${report.iteration} · E_f ${started ? fmt(report.energy.total) : '–'} · ` +
    `${OVERLAY_PHASES[report.phase] || report.phase}`;
  showProgress(report);
  $('energy').textContent = started ? fmt(report.energy.total) : '–';
  $('smooth').textContent = started ? fmt(report.energy.smooth) : '–';
  $('align').textContent = started ? fmt(report.energy.align) : '–';
  $('time').textContent = `${report.total_elapsed.toFixed(2)} s, ${report.evaluations} evaluations`;
  $('singular').textContent = state.singularGraph === null ? '–' : String(state.singularGraph.edges);
  $('singular-graph').textContent = state.singularGraph === null ? '–' : describeSingularGraph(state.singularGraph);
  if (state.lastTetra && state.current && (state.current.model ? state.models.surfaces.includes(state.current.model) : isSurfaceFile(state.current.name))) {
    const q = state.lastTetra.quality;
    $('tetra-info').textContent = `tetrahedralized in ${state.lastTetra.seconds.toFixed(2)} s: dihedral angles ` +
      `${q.min_dihedral_degrees.toFixed(1)}°–${q.max_dihedral_degrees.toFixed(1)}°, volume error ` +
      `${(100 * q.volume_error).toFixed(2)}%, ${(100 * q.feature_length_kept).toFixed(1)}% of the sharp edges kept`;
  } else {
    $('tetra-info').textContent = '–';
  }
  drawPlot();
}

// The E_f plot (Fig. 3) in the panel, and over the view: small, or large in Fig. 3's view.
function drawPlot() {
  drawPlotOn($('plot'), false);
  const o = $('overlay-plot');
  const large = $('overlay').classList.contains('large');
  // The overlay's canvas follows its CSS size (small, or Fig. 3's large plot).
  const w = Math.max(1, Math.round(o.clientWidth * (window.devicePixelRatio || 1)));
  const h = Math.max(1, Math.round(o.clientHeight * (window.devicePixelRatio || 1)));
  if (o.width !== w || o.height !== h) { o.width = w; o.height = h; }
  drawPlotOn(o, !large);
}

// `compact`: E_f alone, no labels (the overlay's small plot).
function drawPlotOn(c, compact) {
  const g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  if (state.history.length < 1) return;
  const series = compact ? [['total', '#111']] : [['total', '#111'], ['smooth', '#1f6fd1'], ['align', '#e07b00']];
  // Terms below 1e-9 of the largest total are round-off (e.g. the alignment term of an exactly aligned boundary).
  const floor = 1e-9 * Math.max(...state.history.map((h) => h.energy.total));
  const shown = (v) => v > floor;
  let lo = Infinity, hi = -Infinity;
  for (const h of state.history) for (const [k] of series) {
    const v = h.energy[k];
    if (shown(v)) { lo = Math.min(lo, Math.log10(v)); hi = Math.max(hi, Math.log10(v)); }
  }
  if (!Number.isFinite(lo)) return;
  if (hi - lo < 1e-9) { hi += 0.5; lo -= 0.5; }
  const n = Math.max(state.history[state.history.length - 1].iteration, 1);
  const pad = compact ? 3 : 36;
  const x = (it) => pad + (c.width - 2 * pad - (compact ? 0 : 8 - pad)) * it / n;
  const y = (v) => (compact ? 3 : 8) + (c.height - (compact ? 6 : pad)) * (hi - Math.log10(v)) / (hi - lo);
  g.strokeStyle = '#ccc'; g.fillStyle = '#555'; g.font = '11px sans-serif';
  g.lineWidth = compact ? 1.5 : 1;
  if (!compact) {
    for (let e = Math.ceil(lo); e <= Math.floor(hi); e++) {
      g.beginPath(); g.moveTo(pad, y(10 ** e)); g.lineTo(c.width - 8, y(10 ** e)); g.stroke();
      g.fillText(`1e${e}`, 2, y(10 ** e) + 4);
    }
    g.fillText(`iteration ${n}`, c.width - 90, c.height - 6);
  }
  for (const [k, color] of series) {
    g.strokeStyle = color; g.beginPath();
    let first = true;
    for (const h of state.history) {
      const v = h.energy[k];
      if (!shown(v)) continue;
      if (first) { g.moveTo(x(h.iteration), y(v)); first = false; } else g.lineTo(x(h.iteration), y(v));
    }
    g.stroke();
  }
}

// Fig. 7's distributions beside the counts: the scaled Jacobian of the hexahedra (10 bins from 0 to 1) and the
// corner angles of the triangle and of the quad faces (18 bins of 10° from 0° to 180°), each scaled to its largest
// bin; hidden without a mesh.
function drawHexdomPlot(h) {
  const c = $('hexdom-plot');
  c.hidden = !h;
  const g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  if (!h) return;
  const panels = [
    ['hexahedra: scaled Jacobian', h.scaledJacobian, '0', '1', '#1f6fd1'],
    ['triangle corner angles', h.triangleAngles, '0°', '180°', '#c0392b'],
    ['quad corner angles', h.quadAngles, '0°', '180°', '#1f6fd1'],
  ];
  const w = c.width / panels.length;
  g.font = '11px sans-serif';
  panels.forEach(([title, bins, lo, hi, color], k) => {
    const x0 = k * w + 8, width = w - 16, top = 18, bottom = c.height - 18;
    const most = Math.max(1, ...bins);
    const total = bins.reduce((a, b) => a + b, 0);
    g.fillStyle = '#555';
    g.fillText(`${title} (${total})`, x0, 12);
    g.fillText(lo, x0, c.height - 4);
    g.fillText(hi, x0 + width - g.measureText(hi).width, c.height - 4);
    g.strokeStyle = '#ccc';
    g.beginPath(); g.moveTo(x0, bottom + 0.5); g.lineTo(x0 + width, bottom + 0.5); g.stroke();
    g.fillStyle = color;
    const bw = width / bins.length;
    bins.forEach((n, b) => {
      const bh = (bottom - top) * n / most;
      if (n > 0) g.fillRect(x0 + b * bw + 1, bottom - bh, Math.max(1, bw - 2), Math.max(1, bh));
    });
  });
}

// "4 pieces (0 short, 4 closed loops), 0 junctions, 0 interior ends, 0 edges and 0 points on the surface, length
// 8.00; valence 3 / 5 / other: 40 / 0 / 0" (the figures `crossframe solve` prints).
function describeSingularGraph(g) {
  if (g.edges === 0) return 'none';
  const n = (k, one, many) => `${k} ${k === 1 ? one : many}`;
  return `${n(g.components, 'piece', 'pieces')} (${g.short_components} short, ` +
    `${n(g.closed_loops, 'closed loop', 'closed loops')}), ${n(g.junctions, 'junction', 'junctions')}, ` +
    `${n(g.interior_ends, 'interior end', 'interior ends')}, ${n(g.touching_edges, 'edge', 'edges')} and ` +
    `${n(g.boundary_vertices, 'point', 'points')} on the surface, length ${g.length.toFixed(2)}; ` +
    `valence 3 / 5 / other: ${g.valence3_edges} / ${g.valence5_edges} / ${g.other_edges}`;
}

function record(r) {
  const last = state.lastReport;
  // The second initialization's solve starts a new curve; so does the kept field, once done.
  if (last && (last.candidate !== r.candidate || last.init_weight !== r.init_weight)) state.history = [];
  if ((r.phase === 'optimization' || r.phase === 'done') &&
      (state.history.length === 0 || state.history[state.history.length - 1].iteration !== r.iteration)) {
    state.history.push({ iteration: r.iteration, energy: r.energy });
  }
  if (r.done && state.singularGraph === null && state.app) state.singularGraph = state.app.singularGraph();
  if (r.done && state.hexdomOnDone && !state.hexdom) {
    state.hexdomOnDone = false;
    hexDominant().catch(() => {});
  }
  state.lastReport = r;
  render(r);
}

function frame(now) {
  if (state.lastFrameTime !== null && now > state.lastFrameTime) state.fps = 0.9 * state.fps + 0.1 * (1000 / (now - state.lastFrameTime));
  state.lastFrameTime = now;
  if (state.loading) showProgress(null);
  if (state.app) {
    try {
      const t0 = performance.now();
      if (state.app.drawIfChanged()) {
        state.draws += 1;
        state.longestDrawMs = Math.max(state.longestDrawMs, performance.now() - t0);
      }
    } catch (e) {
      showError(message(e));
    }
  }
  requestAnimationFrame(frame);
}

function setupView() {
  const canvas = $('view');
  const pointers = new Map();
  let drag = null; // { x, y, startX, startY, pan }
  let pinch = null; // distance between two touches
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    if (pointers.size === 2) {
      const [a, b] = [...pointers.values()];
      pinch = Math.hypot(a[0] - b[0], a[1] - b[1]);
      drag = null;
    } else {
      drag = { x: e.clientX, y: e.clientY, startX: e.clientX, startY: e.clientY, pan: e.shiftKey || e.button === 2 };
    }
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!pointers.has(e.pointerId)) return;
    pointers.set(e.pointerId, [e.clientX, e.clientY]);
    if (!state.app) return;
    if (pointers.size === 2 && pinch) {
      const [a, b] = [...pointers.values()];
      const d = Math.hypot(a[0] - b[0], a[1] - b[1]);
      if (d > 0) state.app.zoom(pinch / d);
      interacting();
      pinch = d;
      return;
    }
    if (!drag) return;
    // Pans in the canvas's own pixels (its backing store may be smaller than its box).
    const ratio = canvas.width / Math.max(canvas.clientWidth, 1);
    if (drag.pan) state.app.pan((e.clientX - drag.x) * ratio, (e.clientY - drag.y) * ratio);
    else state.app.orbit(e.clientX - drag.x, e.clientY - drag.y);
    interacting();
    drag.x = e.clientX;
    drag.y = e.clientY;
  });
  const end = (e) => {
    pointers.delete(e.pointerId);
    if (pointers.size < 2) pinch = null;
    if (drag && state.app && e.type === 'pointerup' && !drag.pan &&
        Math.hypot(e.clientX - drag.startX, e.clientY - drag.startY) < 4) {
      // A click, not a drag: seed streamlines and show the descriptor there.
      const rect = canvas.getBoundingClientRect();
      const ratio = canvas.width / Math.max(rect.width, 1);
      try {
        state.app.click((e.clientX - rect.left) * ratio, (e.clientY - rect.top) * ratio);
      } catch (err) {
        showError(message(err));
      }
    }
    drag = null;
  };
  canvas.addEventListener('pointerup', end);
  canvas.addEventListener('pointercancel', end);
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    if (state.app) state.app.zoom(e.deltaY > 0 ? 1.1 : 1 / 1.1);
    interacting();
  }, { passive: false });
  const fit = () => {
    const ratio = window.devicePixelRatio || 1;
    const cssPixels = Math.max(1, canvas.clientWidth * canvas.clientHeight * ratio * ratio);
    const moving = state.software && state.interactionTimer !== null ? INTERACTION_PIXELS : 1;
    const scale = ratio * Math.min(1, Math.sqrt(moving * (state.software ? MAX_PIXELS_SOFTWARE : MAX_PIXELS) / cssPixels));
    // Rounded down, so that the cap holds.
    const w = Math.max(1, Math.floor(canvas.clientWidth * scale));
    const h = Math.max(1, Math.floor(canvas.clientHeight * scale));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    if (state.app) state.app.resize(w, h);
  };
  state.fitCanvas = fit;
  new ResizeObserver(() => { fit(); drawPlot(); }).observe(canvas);
  fit();
}

function togglePanel() {
  document.body.classList.toggle('panel-open');
}

function setupControls() {
  $('fit').addEventListener('click', () => { if (state.app) state.app.fitView(); });
  document.addEventListener('keydown', onKey);
  $('clear-picks').addEventListener('click', () => { if (state.app) state.app.clearPicks(); });
  for (const id of ['clip', 'clip-axis', 'clip-at']) $(id).addEventListener('input', clipChanged);
  $('screenshot').addEventListener('click', () => {
    const url = screenshot();
    if (!url) return;
    const a = document.createElement('a');
    a.href = url;
    a.download = 'crossframe.png';
    a.click();
  });
  for (const layer of LAYERS) {
    $('layer-' + layer).addEventListener('change', (e) => {
      leaveView();
      if (state.app) state.app.setLayer(layer, e.target.checked);
    });
  }
  $('layer-lic').addEventListener('change', () => { leaveView(); applyLic(); });
  $('glyph-mode').addEventListener('change', () => { leaveView(); applyGlyphMode(); });
  $('checker').addEventListener('change', () => { leaveView(); applyGlyphMode(); });
  $('glyph-placement').addEventListener('change', applyGlyphPlacement);
  $('glyph-count').addEventListener('change', applyGlyphPlacement);
  $('glyph-count').addEventListener('input', () => { $('glyph-count-value').textContent = $('glyph-count').value; });
  for (const f of FIGURES) $(`view-${f.id}`).addEventListener('click', () => setView(state.view === f.id ? 'default' : f.id));
  $('panel-toggle').addEventListener('click', togglePanel);
  $('panel-open').addEventListener('click', togglePanel);
  for (const b of document.querySelectorAll('[data-dismiss]')) {
    b.addEventListener('click', () => { $(b.dataset.dismiss).hidden = true; });
  }
  $('grid-spacing').addEventListener('change', applyGlyphMode);
  $('grid-spacing').addEventListener('input', () => { $('grid-spacing-value').textContent = `${gridSpacing()} × edge`; });
  const group = (label, names) => {
    const g = document.createElement('optgroup');
    g.label = label;
    for (const name of names) {
      const o = document.createElement('option');
      o.value = name; o.textContent = name;
      g.appendChild(o);
    }
    $('model').appendChild(g);
  };
  group('surfaces (tetrahedralized here)', state.models.surfaces);
  group('tet meshes', state.models.tetMeshes);
  $('model').addEventListener('change', () => loadBuiltin($('model').value));
  $('restart').addEventListener('click', restart);
  // Another solver restarts on the same mesh, from that solver's initialization weight.
  $('solver').addEventListener('change', () => {
    $('init-wa').value = presetInitWa($('solver').value);
    restart();
  });
  $('retetra').addEventListener('click', () => {
    if (!state.current) return;
    if (state.current.model) loadBuiltin(state.current.model, targetTets());
    else loadBytes(state.current.name, state.current.bytes, targetTets());
  });
  $('play').addEventListener('click', () => setPlaying(!state.playing));
  $('single').addEventListener('click', () => {
    setPlaying(false);
    if (state.worker) state.worker.postMessage(toWorker.step());
  });
  const download = (name, text, type) => {
    const url = URL.createObjectURL(new Blob([text], { type }));
    const a = document.createElement('a');
    a.href = url;
    a.download = name;
    a.click();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  };
  $('export-field').addEventListener('click', async () => {
    const text = await exportField();
    if (text) download('field.json', text, 'application/json');
  });
  $('hexdom').addEventListener('click', () => {
    if (state.hexdom) hideHexDominant();
    else hexDominant().catch(() => {});
  });
  for (const format of ['mesh', 'vtk']) {
    $('export-hexdom-' + format).addEventListener('click', () => {
      try { if (state.app) download(`hexdom.${format}`, state.app.exportHexDominant(format), 'text/plain'); } catch (e) { showError(message(e)); }
    });
  }
  $('export-mesh').addEventListener('click', () => {
    try { if (state.app) download('mesh.mesh', state.app.exportMesh(), 'text/plain'); } catch (e) { showError(message(e)); }
  });
  $('share').addEventListener('click', () => {
    const link = shareLink();
    $('share-link').value = link;
    $('share-link').hidden = false;
    $('share-link').select();
    if (navigator.clipboard) navigator.clipboard.writeText(link).catch(() => {});
  });
  const readFile = async (file) => {
    if (!file) return;
    try {
      loadBytes(file.name, new Uint8Array(await file.arrayBuffer()));
    } catch (e) {
      showError(about(file.name, message(e)));
    }
  };
  $('upload').addEventListener('change', (ev) => readFile(ev.target.files && ev.target.files[0]));
  const view = $('view');
  view.addEventListener('dragover', (e) => { e.preventDefault(); view.classList.add('drop'); });
  view.addEventListener('dragleave', () => view.classList.remove('drop'));
  view.addEventListener('drop', (e) => {
    e.preventDefault();
    view.classList.remove('drop');
    readFile(e.dataTransfer && e.dataTransfer.files && e.dataTransfer.files[0]);
  });
  window.addEventListener('hashchange', openFromLocation);
}

async function main() {
  buildPanel($('panel-body'));
  setUpThreadCount();
  // On a phone the panel starts as a bar at the bottom: the view first.
  if (window.matchMedia('(max-width: 700px)').matches) document.body.classList.remove('panel-open');
  await init();
  state.models = builtinModels();
  try {
    state.app = await App.create($('view'));
    const adapter = state.app.adapter();
    state.software = adapter.software;
    $('backend').textContent = `${state.app.backend() === 'webgpu' ? 'WebGPU' : 'WebGL2'}` +
      `${adapter.name ? ` (${adapter.name})` : ''}${state.software ? ', software: fewer pixels drawn' : ''}`;
  } catch (e) {
    state.app = null;
    $('backend').textContent = 'unavailable';
    showError('The 3D view is unavailable (' + message(e) + '); the solver still runs.');
  }
  setupView();
  setupControls();
  window.crossframe = {
    state: () => ({
      iteration: state.lastReport ? state.lastReport.iteration : 0,
      playing: state.playing,
      energy: state.lastReport ? state.lastReport.energy : null,
      phase: state.lastReport ? state.lastReport.phase : null,
      done: state.lastReport ? state.lastReport.done : false,
      converged: state.lastReport ? state.lastReport.converged : false,
      candidate: state.lastReport ? state.lastReport.candidate : 0,
      candidates: state.lastReport ? state.lastReport.candidates : 0,
      fps: state.fps,
      backend: state.app ? state.app.backend() : 'none',
      tets: state.info ? state.info.tets : 0,
      faceNodes: state.info ? state.info.faceNodes : 0,
      loading: state.loading !== null,
      streamlineSeeds: state.app ? state.app.seedCount() : 0,
      longestDrawMs: state.longestDrawMs,
      fieldMessages: state.fieldMessages,
      fieldMs: state.fieldMs,
      threads: state.threads,
      crossOriginIsolated: window.crossOriginIsolated === true,
      draws: state.draws,
      model: state.current ? (state.current.model || state.current.name) : null,
      tetrahedralization: state.lastTetra,
      glyphMode: $('glyph-mode').value,
      glyphPlacement: $('glyph-placement').value,
      glyphCount: state.glyphCount,
      view: state.view || 'default',
      lic: state.lic,
      licUpdates: state.licUpdates,
      software: state.software,
      canvas: { width: $('view').width, height: $('view').height },
      camera: state.app ? Array.from(state.app.camera()) : null,
      cubes: state.cubes,
      cubeUpdates: state.cubeUpdates,
      hexDominant: state.hexdom,
      recycledWorkers: state.recycled,
      loads: state.nextId - 1,
      warnings: $('warnings').textContent,
      error: state.error,
    }),
    frameHash: () => (state.app ? state.app.frameHash() : state.lastFrames ? hashFrames(state.lastFrames) : null),
    exportField,
    // The hex-dominant mesh of the current field (cells of `cell` mean edge lengths): resolves to its counts, share
    // of the volume in hexahedra, least scaled Jacobian and whether the independent check passed.
    hexDominant: (cell) => hexDominant(cell === undefined ? hexdomCell() : cell),
    // The hex-dominant mesh shown as 'mesh' (Medit) or 'vtk' text.
    exportHexDominant: (format) => state.app.exportHexDominant(format),
    shareLink,
    screenshot,
    // The paper's figure `name` ('fig1' … 'fig7', or 'default') on the current model; resolves once it is drawn.
    setView,
    // Every control's value in the panel ({ model, tets, solver, wa, initWa, surface, glyphs, …, clipAt }) and the view.
    settings: () => ({ ...readSettings(), view: state.view || 'default', panelOpen: document.body.classList.contains('panel-open') }),
    click: (x, y) => (state.app ? state.app.click(x, y) : null),
    setClip: (enabled, axis = 2, at = 0.5) => {
      $('clip').checked = enabled;
      $('clip-axis').value = String(axis);
      $('clip-at').value = String(at);
      clipChanged();
    },
    // 'frames' or 'cubes' (Fig. 1's second row: the parameterization's cubes).
    setGlyphMode: (mode) => {
      $('glyph-mode').value = mode;
      applyGlyphMode();
    },
    // The parameterization's checkerboard on or off, and its cell in mean edge lengths.
    setChecker: (on, spacing) => {
      $('checker').checked = on;
      if (spacing !== undefined) $('grid-spacing').value = String(spacing);
      applyGlyphMode();
    },
    loadModel: (name) => loadBuiltin(name),
    // Handles an error message as if the worker had sent it (what a trap inside WebAssembly looks like); for tests.
    simulateWorkerError: (text) => onWorkerMessage(fromWorker.error(state.shownId, text)),
    // The memory (bytes) past which a worker is replaced after a load, instead of the page's rule; for tests.
    recycleAbove: (bytes) => { state.recycleBytes = bytes; },
    loadFile: (name, bytes) => loadBytes(name, new Uint8Array(bytes)),
    setParams: (p) => {
      if (p.alignment_weight !== undefined) $('wa').value = String(p.alignment_weight);
      if (p.init_alignment_weight !== undefined) $('init-wa').value = String(p.init_alignment_weight);
      if (p.solver !== undefined) $('solver').value = p.solver;
      if (p.tets !== undefined) $('tets').value = String(p.tets);
    },
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    orbit: (dx, dy) => {
      if (state.app) state.app.orbit(dx, dy);
      interacting();
    },
  };
  openFromLocation();
  requestAnimationFrame(frame);
}

// Where the host does not make the page cross-origin isolated (a static host without COOP/COEP headers), the
// service worker isolation-sw.js adds the headers: registered, then the page reloads once under it. Where one thread
// is all the solver would use (one asked for, or the cores but the page's) it is skipped, as in a browser without
// service workers or a context that is not secure; the solver then runs on one thread and the panel says why.
async function isolate() {
  if (window.crossOriginIsolated || !window.isSecureContext || !('serviceWorker' in navigator)) return true;
  if (wantedThreads(threadsAsked(window.location.href), PAGE_CORES) === 1) {
    return true;
  }
  const key = 'crossframe-isolation-reload';
  // A registration that is refused, or never becomes active within 5 s (a browser policy may hold it), is given up.
  const active = Promise.race([
    navigator.serviceWorker.register(new URL('./isolation-sw.js', import.meta.url))
      .then(() => navigator.serviceWorker.ready).then(() => true),
    new Promise((resolve) => { setTimeout(() => resolve(false), 5000); }),
  ]).catch(() => false);
  if (!(await active)) return true;
  // Once: if the reloaded page is still not isolated, it goes on without threads (and where storage is blocked, it
  // does not reload at all).
  try {
    if (sessionStorage.getItem(key)) return true;
    sessionStorage.setItem(key, '1');
  } catch {
    return true;
  }
  window.location.reload();
  return false;
}

isolate().then((go) => go && main())
  .catch((e) => showError('Could not start the solver: ' + message(e)));
