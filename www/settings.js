// The page's side panel as one settings object: sections of controls and readouts, each with the element id the
// page's code (main.js), its tests (`data-testid`) and share links use. panel.js builds the panel from it;
// `window.crossframe.settings()` reads the current values back through the same list.
//
// Item kinds: select, file, number, checkbox, range, button, buttons (a row of buttons), readout (a term and its
// value), canvas, link (the share link's text field), figures (the paper's figure views), template (static help
// from index.html). `key` names a control's value in settings(); `labelHtml` is trusted markup written here.

// The paper's figures as views of the current model (setView('fig1') … setView('fig7')).
export const FIGURES = [
  { id: 'fig1', title: 'Fig. 1', text: 'streamlines and cubes spread by the parameterization' },
  { id: 'fig2', title: 'Fig. 2', text: 'the descriptor function of a picked face node' },
  { id: 'fig3', title: 'Fig. 3', text: 'E_f against L-BFGS iteration' },
  { id: 'fig4', title: 'Fig. 4', text: 'the field on the boundary as a line integral convolution' },
  { id: 'fig5', title: 'Fig. 5', text: 'streamlines seeded on the clipping plane, as lit tubes' },
  { id: 'fig6', title: 'Fig. 6', text: 'singular edges coloured by type in the translucent boundary' },
  { id: 'fig7', title: 'Fig. 7', text: 'the section: residual per tet, or the hex-dominant mesh once built' },
];

export const PANEL = [
  { section: 'Figures', open: true, items: [{ kind: 'figures' }] },
  {
    section: 'Model', open: true, items: [
      { kind: 'select', id: 'model', key: 'model', label: 'Model', testid: 'model' },
      {
        kind: 'file', id: 'upload', label: 'Open a file (.obj, .stl, .off surfaces; .mesh, .msh tet meshes; .gz) or drop it on the view',
        accept: '.obj,.stl,.off,.mesh,.msh,.gz', testid: 'upload',
      },
      { kind: 'number', id: 'tets', key: 'tets', label: 'tets (for surfaces)', value: 20000, min: 100, max: 1000000, step: 1000, testid: 'tets' },
      { kind: 'button', id: 'retetra', label: 'Re-mesh' },
      { kind: 'readout', id: 'mesh-info', label: 'mesh' },
      { kind: 'readout', id: 'tetra-info', label: 'tet mesh' },
    ],
  },
  {
    section: 'Solver', open: true, items: [
      {
        kind: 'select', id: 'solver', key: 'solver', label: 'solver', testid: 'solver', options: [
          ['default', 'default: rotations, preconditioned, boundary aligned'],
          ['paper', "the paper's: ZYZ angles, alignment penalty"],
        ],
      },
      { kind: 'number', id: 'wa', key: 'wa', labelHtml: 'w<sub>a</sub> (alignment weight)', value: 1000, min: 0, step: 'any' },
      { kind: 'number', id: 'init-wa', key: 'initWa', labelHtml: 'init w<sub>a</sub>', value: 10, min: 0, step: 'any' },
      { kind: 'buttons', items: [{ id: 'play', label: 'Pause' }, { id: 'single', label: 'Step' }, { id: 'restart', label: 'Re-initialize' }] },
      { kind: 'readout', id: 'phase', label: 'phase' },
      { kind: 'readout', id: 'iteration', label: 'iteration' },
      { kind: 'readout', id: 'energy', labelHtml: 'E<sub>f</sub> (eq. 14)' },
      { kind: 'readout', id: 'smooth', labelHtml: 'E<sub>s</sub>/V<sup>⅓</sup>' },
      { kind: 'readout', id: 'align', labelHtml: 'w<sub>a</sub>·E<sub>a</sub>/A' },
      { kind: 'readout', id: 'time', label: 'time' },
      {
        kind: 'select', id: 'thread-count', label: 'solver threads', testid: 'thread-count',
        title: 'threads the solver runs on (more than one needs a cross-origin isolated page); changing it restarts the solve',
        options: [['auto', 'auto: every core but one']],
      },
      { kind: 'readout', id: 'solver-threads', label: 'threads', testid: 'solver-threads' },
      { kind: 'readout', id: 'singular', label: 'singular edges' },
      {
        kind: 'readout', id: 'singular-graph', label: 'singular graph',
        title: 'connected pieces of the singular edges; where three or more meet; interior vertices where a piece stops (a detection artefact: singular lines end only on the surface); total length in mesh units',
      },
      { kind: 'canvas', id: 'plot', width: 640, height: 260, label: 'E_f against iteration, log scale' },
    ],
  },
  {
    section: 'Views', open: true, items: [
      { kind: 'checkbox', id: 'layer-surface', key: 'surface', label: 'boundary', checked: true },
      { kind: 'checkbox', id: 'layer-glyphs', key: 'glyphs', label: 'frame glyphs', checked: true },
      {
        kind: 'select', id: 'glyph-mode', key: 'glyphMode', label: 'glyphs as', testid: 'glyph-mode', options: [
          ['frames', 'cubes at face nodes'], ['cubes', 'cubes spread by the parameterization'],
        ],
      },
      {
        kind: 'select', id: 'glyph-placement', key: 'glyphPlacement', label: 'face-node cubes', testid: 'glyph-placement', options: [
          ['volume', 'spread evenly over the volume'], ['plane', 'on the clipping plane'], ['all', 'at every face node (capped)'],
        ],
      },
      { kind: 'range', id: 'glyph-count', key: 'glyphCount', label: 'how many', min: 10, max: 1000, step: 1, value: 600, testid: 'glyph-count', unit: '' },
      { kind: 'checkbox', id: 'layer-lines', key: 'lines', label: 'singular edges and streamlines', checked: true },
      { kind: 'checkbox', id: 'layer-crosses', key: 'crosses', label: 'field on the boundary (crosses)', checked: true },
      { kind: 'checkbox', id: 'layer-lic', key: 'lic', label: 'field on the boundary (line integral convolution)', checked: false, testid: 'lic' },
      { kind: 'checkbox', id: 'layer-descriptor', key: 'descriptor', label: 'descriptor', checked: true },
      { kind: 'checkbox', id: 'checker', key: 'checker', label: 'checkerboard of the parameterization', checked: false, testid: 'checker' },
      {
        kind: 'range', id: 'grid-spacing', key: 'gridSpacing', label: 'parameterization cell', min: 1, max: 6, step: 0.5, value: 2,
        testid: 'grid-spacing', unit: '× edge', title: "the parameterization's cell: this many mean tet edge lengths",
      },
      { kind: 'readout', id: 'cubes-info', label: 'parameterization', testid: 'cubes-info' },
      { kind: 'buttons', items: [{ id: 'fit', label: 'Fit view' }, { id: 'clear-picks', label: 'Clear seeds' }, { id: 'screenshot', label: 'Screenshot (.png)' }] },
    ],
  },
  {
    section: 'Clip', open: true, items: [
      { kind: 'checkbox', id: 'clip', key: 'clip', label: 'clip', checked: false, testid: 'clip' },
      { kind: 'select', id: 'clip-axis', key: 'clipAxis', label: 'axis', options: [['0', 'x'], ['1', 'y'], ['2', 'z']], value: '2' },
      { kind: 'range', id: 'clip-at', key: 'clipAt', label: 'position', min: 0, max: 1, step: 0.01, value: 0.5, unit: '' },
    ],
  },
  {
    section: 'Hex-dominant mesh', open: true, items: [
      {
        kind: 'button', id: 'hexdom', label: 'Hex-dominant mesh', testid: 'hexdom',
        title: "the field's integer parameterization, then hexahedra where its cells are whole boxes and pyramids and tets elsewhere (§3.2, Fig. 7); computed in the worker",
      },
      {
        kind: 'readout', id: 'hexdom-info', label: 'hex-dominant mesh', testid: 'hexdom-info',
        title: 'hexahedra blue, pyramids amber, tets red; the share of the volume in hexahedra and their least scaled Jacobian',
      },
      {
        kind: 'canvas', id: 'hexdom-plot', width: 640, height: 150, testid: 'hexdom-plot', hidden: true,
        label: "the hex-dominant mesh's histograms: scaled Jacobian of the hexahedra, corner angles of the triangle and of the quad faces",
      },
    ],
  },
  {
    section: 'Export / Share', open: true, items: [
      {
        kind: 'buttons', items: [
          { id: 'export-field', label: 'Field (.json)' }, { id: 'export-mesh', label: 'Tet mesh (.mesh)' },
          { id: 'export-hexdom-mesh', label: 'Hex-dominant (.mesh)', disabled: true }, { id: 'export-hexdom-vtk', label: '(.vtk)', disabled: true },
        ],
      },
      { kind: 'button', id: 'share', label: 'Share link' },
      { kind: 'link', id: 'share-link', testid: 'share-link' },
    ],
  },
  { section: 'Help', open: false, items: [{ kind: 'template', id: 'help' }] },
];
