// The demo page: loads the wasm solver, steps it from requestAnimationFrame, shows progress.
import init, { App, SolverHandle } from './pkg/crossframe.js';

const $ = (id) => document.getElementById(id);
const STEP_BUDGET_MS = 12;

let handle = null; // SolverHandle, when the 3D view is unavailable
let app = null; // App: solver + renderer
let playing = true;
let history = [];
let lastReport = null;
let singularCount = null;
let error = '';
let info = null;
let fps = 0;
let lastFrameTime = null;

function showError(message) {
  error = message;
  $('error').textContent = message; // text only, never HTML
}

function params() {
  const wa = Number($('wa').value);
  const initWa = Number($('init-wa').value);
  return { alignment_weight: wa, init_alignment_weight: initWa };
}

function showInfo(newInfo) {
  info = newInfo;
  history = [];
  lastReport = null;
  singularCount = null;
  $('mesh-info').textContent = `${info.tets} tets, ${info.faceNodes} face nodes (${info.boundaryFaces} on the boundary)`;
  if (info.warnings.length) showError('Warning: ' + info.warnings.join('; '));
}

// `fromApp(app)` loads into the renderer's scene; `fromHandle()` makes a solver-only handle.
function load(fromApp, fromHandle) {
  try {
    showError('');
    if (app) {
      showInfo(fromApp(app));
    } else {
      const h = fromHandle();
      if (handle) handle.free();
      handle = h;
      showInfo(handle.info());
    }
  } catch (e) {
    // The previous scene stays.
    showError(String(e && e.message ? e.message : e));
  }
}

function loadBuiltin(name) {
  load((a) => a.loadBuiltin(name, params()), () => SolverHandle.fromBuiltin(name, params()));
}

function loadBytes(name, bytes) {
  load((a) => a.loadFile(name, bytes, params()), () => SolverHandle.fromFile(name, bytes, params()));
}

function fmt(x) {
  return Number.isFinite(x) ? x.toExponential(6) : '–';
}

function render(report) {
  $('phase').textContent = {
    linear_init: `linear initialization (CG iteration ${report.init_iterations}, residual ${report.init_residual.toExponential(1)})`,
    projection: `projecting to cross-frames (${(100 * report.projected).toFixed(0)}%)`,
    optimization: 'L-BFGS over Euler angles',
    done: `done (${report.stop_reason})`,
  }[report.phase];
  $('iteration').textContent = String(report.iteration);
  const started = report.phase === 'optimization' || report.phase === 'done';
  $('energy').textContent = started ? fmt(report.energy.total) : '–';
  $('smooth').textContent = started ? fmt(report.energy.smooth) : '–';
  $('align').textContent = started ? fmt(report.energy.align) : '–';
  $('time').textContent = `${report.total_elapsed.toFixed(2)} s, ${report.evaluations} evaluations`;
  $('singular').textContent = singularCount === null ? '–' : String(singularCount);
  drawPlot();
}

function drawPlot() {
  const c = $('plot');
  const g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  if (history.length < 1) return;
  const series = [['total', '#111'], ['smooth', '#1f6fd1'], ['align', '#e07b00']];
  // Terms below 1e-9 of the largest total are round-off (e.g. the alignment term of an exactly aligned boundary).
  const floor = 1e-9 * Math.max(...history.map((h) => h.energy.total));
  const shown = (v) => v > floor;
  let lo = Infinity, hi = -Infinity;
  for (const h of history) for (const [k] of series) {
    const v = h.energy[k];
    if (shown(v)) { lo = Math.min(lo, Math.log10(v)); hi = Math.max(hi, Math.log10(v)); }
  }
  if (!Number.isFinite(lo)) return;
  if (hi - lo < 1e-9) { hi += 0.5; lo -= 0.5; }
  const n = Math.max(history[history.length - 1].iteration, 1);
  const pad = 36;
  const x = (it) => pad + (c.width - pad - 8) * it / n;
  const y = (v) => 8 + (c.height - pad) * (hi - Math.log10(v)) / (hi - lo);
  g.strokeStyle = '#ccc'; g.fillStyle = '#555'; g.font = '11px sans-serif';
  for (let e = Math.ceil(lo); e <= Math.floor(hi); e++) {
    g.beginPath(); g.moveTo(pad, y(10 ** e)); g.lineTo(c.width - 8, y(10 ** e)); g.stroke();
    g.fillText(`1e${e}`, 2, y(10 ** e) + 4);
  }
  g.fillText(`iteration ${n}`, c.width - 90, c.height - 6);
  for (const [k, color] of series) {
    g.strokeStyle = color; g.beginPath();
    let first = true;
    for (const h of history) {
      const v = h.energy[k];
      if (!shown(v)) continue;
      if (first) { g.moveTo(x(h.iteration), y(v)); first = false; } else g.lineTo(x(h.iteration), y(v));
    }
    g.stroke();
  }
}

function frame(now) {
  if (lastFrameTime !== null && now > lastFrameTime) fps = 0.9 * fps + 0.1 * (1000 / (now - lastFrameTime));
  lastFrameTime = now;
  if (app || (handle && playing && !(lastReport && lastReport.converged))) {
    try {
      const r = app ? app.frame(STEP_BUDGET_MS, playing) : handle.step(STEP_BUDGET_MS);
      if (!r) { requestAnimationFrame(frame); return; }
      if ((r.phase === 'optimization' || r.phase === 'done') &&
          (history.length === 0 || history[history.length - 1].iteration !== r.iteration)) {
        history.push({ iteration: r.iteration, energy: r.energy });
      }
      if (r.converged && singularCount === null) singularCount = app ? app.singularEdgeCount() : handle.singularEdgeCount();
      lastReport = r;
      render(r);
    } catch (e) {
      showError(String(e && e.message ? e.message : e));
      playing = false;
    }
  }
  requestAnimationFrame(frame);
}

function setupView() {
  const canvas = $('view');
  let drag = null;
  canvas.addEventListener('pointerdown', (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag || !app) return;
    app.orbit(e.clientX - drag[0], e.clientY - drag[1]);
    drag = [e.clientX, e.clientY];
  });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('wheel', (e) => {
    e.preventDefault();
    if (app) app.zoom(e.deltaY > 0 ? 1.1 : 1 / 1.1);
  }, { passive: false });
  const fit = () => {
    const ratio = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(canvas.clientWidth * ratio));
    const h = Math.max(1, Math.round(canvas.clientHeight * ratio));
    if (canvas.width !== w || canvas.height !== h) {
      canvas.width = w;
      canvas.height = h;
    }
    if (app) app.resize(w, h);
  };
  new ResizeObserver(fit).observe(canvas);
  fit();
}

async function main() {
  await init();
  try {
    app = await App.create($('view'));
    $('backend').textContent = app.backend() === 'webgpu' ? 'WebGPU' : 'WebGL2';
  } catch (e) {
    app = null;
    $('backend').textContent = 'unavailable';
    showError('The 3D view is unavailable (' + (e && e.message ? e.message : e) + '); the solver still runs.');
  }
  setupView();
  $('fit').addEventListener('click', () => { if (app) app.fitView(); });
  for (const layer of ['surface', 'glyphs', 'lines']) {
    $('layer-' + layer).addEventListener('change', (e) => { if (app) app.setLayer(layer, e.target.checked); });
  }
  for (const name of SolverHandle.builtinModels()) {
    const o = document.createElement('option');
    o.value = name; o.textContent = name;
    $('model').appendChild(o);
  }
  $('model').addEventListener('change', () => loadBuiltin($('model').value));
  $('restart').addEventListener('click', () => loadBuiltin($('model').value));
  $('play').addEventListener('click', () => {
    playing = !playing;
    $('play').textContent = playing ? 'Pause' : 'Play';
  });
  $('single').addEventListener('click', () => {
    playing = false;
    $('play').textContent = 'Play';
    if (!app) return;
    try {
      const r = app.stepOnce();
      if (r) {
        if ((r.phase === 'optimization' || r.phase === 'done') &&
            (history.length === 0 || history[history.length - 1].iteration !== r.iteration)) {
          history.push({ iteration: r.iteration, energy: r.energy });
        }
        lastReport = r;
        render(r);
      }
    } catch (e) {
      showError(String(e && e.message ? e.message : e));
    }
  });
  const download = (name, text, type) => {
    const url = URL.createObjectURL(new Blob([text], { type }));
    const a = document.createElement('a');
    a.href = url;
    a.download = name;
    a.click();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  };
  $('export-field').addEventListener('click', () => {
    try { if (app) download('field.json', app.exportField(), 'application/json'); } catch (e) { showError(String(e.message || e)); }
  });
  $('export-mesh').addEventListener('click', () => {
    try { if (app) download('mesh.mesh', app.exportMesh(), 'text/plain'); } catch (e) { showError(String(e.message || e)); }
  });
  $('upload').addEventListener('change', async (ev) => {
    const file = ev.target.files && ev.target.files[0];
    if (!file) return;
    const bytes = new Uint8Array(await file.arrayBuffer());
    loadBytes(file.name, bytes);
  });
  loadBuiltin('ball');
  window.crossframe = {
    state: () => ({
      iteration: lastReport ? lastReport.iteration : 0,
      energy: lastReport ? lastReport.energy : null,
      phase: lastReport ? lastReport.phase : null,
      converged: lastReport ? lastReport.converged : false,
      fps,
      backend: app ? app.backend() : 'none',
      tets: info ? info.tets : 0,
      faceNodes: info ? info.faceNodes : 0,
      error,
    }),
    frameHash: () => (app ? app.frameHash() : handle ? handle.frameHash() : null),
    exportField: () => (app ? app.exportField() : null),
    loadModel: (name) => loadBuiltin(name),
    loadFile: (name, bytes) => loadBytes(name, new Uint8Array(bytes)),
    setParams: (p) => {
      if (p.alignment_weight !== undefined) $('wa').value = String(p.alignment_weight);
      if (p.init_alignment_weight !== undefined) $('init-wa').value = String(p.init_alignment_weight);
    },
    play: () => { playing = true; $('play').textContent = 'Pause'; },
    pause: () => { playing = false; $('play').textContent = 'Play'; },
  };
  requestAnimationFrame(frame);
}

main().catch((e) => showError('Could not start the solver: ' + (e && e.message ? e.message : e)));
