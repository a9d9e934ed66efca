// The messages between the page (main.js) and its solver worker (solver-worker.js): one constructor per message,
// used by both sides, so that a field's name is written once. Typed arrays are transferred, not copied
// (`transfer` lists their buffers).

// Page → worker.
export const toWorker = {
  // A built-in model (`builtin`, `name` its name) or a file (`bytes`, however few), read or tetrahedralized in the
  // worker, then solved with `params`.
  load: (id, name, bytes, tets, params, builtin) => ({ type: 'load', id, name, bytes, tets, params, builtin }),
  // The same tet mesh again, re-initialized with `params`.
  reload: (id, vertices, tets, params) => ({ type: 'reload', id, vertices, tets, params }),
  play: () => ({ type: 'play' }),
  pause: () => ({ type: 'pause' }),
  // One step (pauses).
  step: () => ({ type: 'step' }),
  // The current field as a field file; answered by `fromWorker.exported` with the same `request`.
  exportField: (request) => ({ type: 'export', request }),
  // The view is being moved: the worker steps every other slice (leaves the page half a core).
  interacting: (on) => ({ type: 'interacting', on }),
  // Whether the page shows the parameterization (its cubes or its checkerboard), with cells of `spacing` mean edge
  // lengths: the worker then sends `fromWorker.cubes` as fields arrive.
  cubes: (on, spacing) => ({ type: 'cubes', on, spacing }),
  // A hex-dominant mesh of the current field with cells of `cell` mean edge lengths; answered by
  // `fromWorker.hexDominant` with the same `request`.
  hexDominant: (request, cell) => ({ type: 'hexdom', request, cell }),
  // Whether the page shows the field's line integral convolution on the boundary (Fig. 4), with at most `samples`
  // samples: the worker then sends `fromWorker.lic` as fields arrive.
  lic: (on, samples) => ({ type: 'lic', on, samples }),
};

// Worker → page.
export const fromWorker = {
  // Sent once the worker's WebAssembly is loaded: the threads the solver uses, and why only one when more were
  // wanted (null otherwise).
  threads: (count, note) => ({ type: 'threads', count, note }),
  // The tet mesh of a load, before solving (`quality`: the tetrahedralizer's report, or null for tet meshes), and the
  // worker's WebAssembly memory after it (it never shrinks).
  mesh: (id, vertices, tets, warnings, quality, seconds, memoryBytes) =>
    ({ type: 'mesh', id, vertices, tets, warnings, quality, seconds, memoryBytes }),
  // The field (throttled while solving; always the last one); once converged, `singular` holds its singular edges
  // ([4 k]: two vertices, an angle and a type code each: 1 valence 3, 2 valence 5, 0 other).
  field: (id, report, frames, sh, singular) => ({ type: 'field', id, report, frames, sh, singular }),
  // The parameterization of the field of iteration `iteration`: Fig. 1's cubes, `instances` [13 n] (centre, the
  // frame's three columns, edge), the corner values `uvw` [12 n_t] (the checkerboard), the grid spacing `size`,
  // whether the cap cut the cubes, its flipped tets and gradient error; `done` when the field is the converged one.
  cubes: (id, iteration, instances, uvw, size, truncated, flipped, gradientError, done) =>
    ({ type: 'cubes', id, iteration, instances, uvw, size, truncated, flipped, gradientError, done }),
  // The LIC texture of the field of iteration `iteration` (`level` lattice subdivisions per boundary face, `values`
  // [2 m n_b], the normal's frame axis per face `axes` [n_b], see viewer/lic.rs); `done` when the field is the converged one.
  lic: (id, iteration, level, values, axes, done) => ({ type: 'lic', id, iteration, level, values, axes, done }),
  // A load or a step failed: the previous scene goes on.
  error: (id, error) => ({ type: 'error', id, error: String(error && error.message ? error.message : error) }),
  // The answer to `toWorker.hexDominant`: the mesh (`vertices` [3 n_v], elements in VTK vertex orders), the grid's
  // cell `size`, the mesher's `report`, and `seconds` in the worker; or `error`.
  hexDominant: (request, id, r, seconds, error) => (r
    ? { type: 'hexdom', request, id, vertices: r.vertices, hexahedra: r.hexahedra, prisms: r.prisms, pyramids: r.pyramids,
      tetrahedra: r.tetrahedra, size: r.size, report: r.report, seconds, error: null }
    : { type: 'hexdom', request, id, error: String(error && error.message ? error.message : error) }),
  // The answer to `toWorker.exportField` (null text when nothing is loaded).
  exported: (request, text) => ({ type: 'export', request, text }),
};
