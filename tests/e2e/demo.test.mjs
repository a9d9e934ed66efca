// Browser smoke test of the demo page: playwright-core driving Debian's Chromium (headless) against the page
// served by scripts/serve.mjs. Run by `npm test` after scripts/build-web.sh.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { chromium } from 'playwright-core';
import zlib from 'node:zlib';
import fs from 'node:fs';
import path from 'node:path';

// A minimal PNG decoder (8-bit RGB/RGBA, not interlaced: what Chromium's screenshots are) → { width, height, rgba }.
function decodePng(buf) {
  let pos = 8;
  let width = 0, height = 0, channels = 4;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos);
    const type = buf.toString('ascii', pos + 4, pos + 8);
    const data = buf.subarray(pos + 8, pos + 8 + len);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0);
      height = data.readUInt32BE(4);
      channels = data[9] === 6 ? 4 : 3;
    } else if (type === 'IDAT') idat.push(data);
    pos += 12 + len;
  }
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const stride = width * channels;
  const out = Buffer.alloc(width * height * 4);
  const prev = Buffer.alloc(stride);
  const cur = Buffer.alloc(stride);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)];
    for (let x = 0; x < stride; x++) {
      const v = raw[y * (stride + 1) + 1 + x];
      const a = x >= channels ? cur[x - channels] : 0;
      const b = prev[x];
      const c = x >= channels ? prev[x - channels] : 0;
      let p = v;
      if (f === 1) p = v + a;
      else if (f === 2) p = v + b;
      else if (f === 3) p = v + ((a + b) >> 1);
      else if (f === 4) {
        const pa = Math.abs(b - c), pb = Math.abs(a - c), pc = Math.abs(a + b - 2 * c);
        p = v + (pa <= pb && pa <= pc ? a : pb <= pc ? b : c);
      }
      cur[x] = p & 255;
    }
    for (let x = 0; x < width; x++) {
      for (let k = 0; k < 3; k++) out[(y * width + x) * 4 + k] = cur[x * channels + k];
      out[(y * width + x) * 4 + 3] = channels === 4 ? cur[x * channels + 3] : 255;
    }
    cur.copy(prev);
  }
  return { width, height, rgba: out };
}

// Counts of glyph-coloured (red, green, blue faces), near-black (singular edges of other types) and magenta
// (valence-3 singular edges) pixels in a canvas screenshot.
function classifyPixels(png) {
  const { rgba } = decodePng(png);
  const counts = { red: 0, green: 0, blue: 0, dark: 0, magenta: 0, total: rgba.length / 4 };
  for (let i = 0; i < rgba.length; i += 4) {
    const [r, g, b] = [rgba[i], rgba[i + 1], rgba[i + 2]];
    if (r < 70 && g < 70 && b < 70) counts.dark++;
    else if (r > 150 && b > 120 && g < 90) counts.magenta++;
    else if (r > g + 40 && r > b + 40) counts.red++;
    else if (g > r + 30 && g > b + 20) counts.green++;
    else if (b > r + 40 && b > g + 20) counts.blue++;
  }
  return counts;
}

const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
// The whole file runs once per backend: `CROSSFRAME_BACKEND=webgpu` adds the flags that give headless Chromium a
// (SwiftShader) WebGPU adapter; without them the page falls back to WebGL2.
const BACKEND = process.env.CROSSFRAME_BACKEND || 'webgl2';
const WEBGPU_FLAGS = ['--enable-unsafe-webgpu', '--enable-features=Vulkan', '--use-vulkan=swiftshader',
  '--use-angle=swiftshader', '--enable-unsafe-swiftshader'];
let server;
let url;
let browser;

before(async () => {
  server = spawn(process.execPath, ['scripts/serve.mjs', 'www'], { env: { ...process.env, PORT: '18400' } });
  url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('server did not start')), 10000);
    server.stdout.on('data', (d) => {
      const m = String(d).match(/http:\/\/localhost:\d+\//);
      if (m) { clearTimeout(timer); resolve(m[0]); }
    });
    server.on('exit', (code) => reject(new Error(`server exited with ${code}`)));
  });
  browser = await chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage',
      ...(BACKEND === 'webgpu' ? WEBGPU_FLAGS : [])],
  });
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.kill();
});

async function openPage(fragment = '') {
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url + fragment);
  await page.waitForFunction(() => window.crossframe !== undefined, null, { timeout: 30000 });
  return { page, errors };
}

const converged = (page, timeout = 240000) =>
  page.waitForFunction(() => window.crossframe.state().done, null, { timeout, polling: 250 });

// An octahedron as OBJ text (a small closed surface with sharp edges).
const OCTAHEDRON = 'v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n' +
  'f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n';

test('the default model converges in the browser and E_f decreases', async () => {
  const { page, errors } = await openPage();
  const samples = [];
  const deadline = Date.now() + 240000;
  let state;
  for (;;) {
    state = await page.evaluate(() => window.crossframe.state());
    if (state.energy && !state.done && state.phase !== 'linear_init' && state.phase !== 'projection') {
      samples.push({ candidate: state.candidate, energy: state.energy.total });
    }
    if (state.done || Date.now() > deadline) break;
    await page.waitForTimeout(250);
  }
  assert.ok(state.done, `not done: ${JSON.stringify(state)}`);
  assert.equal(state.error, '');
  // The default solves from one or two initializations and keeps one field: E_f falls within each solve.
  assert.ok(state.candidates === 1 || state.candidates === 2, JSON.stringify(state));
  assert.ok(state.candidate >= 1 && state.candidate <= state.candidates, JSON.stringify(state));
  assert.ok(samples.length >= 2, 'too few samples');
  for (let i = 1; i < samples.length; i++) {
    if (samples[i].candidate !== samples[i - 1].candidate) continue;
    assert.ok(samples[i].energy <= samples[i - 1].energy * (1 + 1e-12), 'E_f increased');
  }
  const first = samples.filter((x) => x.candidate === samples[0].candidate);
  assert.ok(first[first.length - 1].energy < first[0].energy, 'E_f did not decrease');
  assert.ok(state.tets > 1000 && state.faceNodes > state.tets, JSON.stringify(state));
  const hash = await page.evaluate(() => window.crossframe.frameHash());
  assert.match(hash, /^[0-9a-f]{16}$/);
  const singular = await page.textContent('#singular');
  assert.match(singular, /^\d+$/);
  // Beside the count, the singular graph: "none", or its pieces (at least one, at most one per edge; short ones,
  // closed loops), junctions, interior ends (none: singular lines end only on the surface), where the lines touch the
  // surface, and length.
  const graph = await page.textContent('#singular-graph');
  if (Number(singular) === 0) assert.equal(graph, 'none');
  else {
    assert.match(graph,
      /^\d+ pieces? \(\d+ short, \d+ closed loops?\), \d+ junctions?, 0 interior ends, \d+ edges? and \d+ points? on the surface, length \d+\.\d\d; valence 3 \/ 5 \/ other: \d+ \/ \d+ \/ \d+$/);
    const pieces = Number(graph.split(' ')[0]);
    assert.ok(pieces >= 1 && pieces <= Number(singular), graph);
  }
  // The exported field is the CLI's format and carries the page's energy.
  const field = JSON.parse(await page.evaluate(() => window.crossframe.exportField()));
  assert.equal(field.format, 'crossframe-field');
  assert.equal(field.version, 1);
  assert.equal(field.frames.length, state.faceNodes);
  assert.equal(field.energy.total, state.energy.total);
  // The 3D view: the plain headless Chromium has no WebGPU adapter (WebGL2 path); with the flags it has one.
  assert.equal(state.backend, BACKEND);
  await page.waitForTimeout(300);
  const pixels = classifyPixels(await page.locator('[data-testid=view]').screenshot());
  assert.ok(pixels.red > 500 && pixels.green > 500 && pixels.blue > 500, `glyph pixels: ${JSON.stringify(pixels)}`);
  if (Number(singular) > 0) {
    assert.ok(pixels.dark + pixels.magenta > 50, `no singular-edge pixels: ${JSON.stringify(pixels)}`);
  }
  // Switching the glyphs and the boundary crosses off removes their colours; the lines stay.
  await page.uncheck('#layer-glyphs');
  await page.uncheck('#layer-crosses');
  await page.waitForTimeout(300);
  const bare = classifyPixels(await page.locator('[data-testid=view]').screenshot());
  assert.ok(bare.green < pixels.green / 10, `glyphs still drawn: ${JSON.stringify(bare)}`);
  if (Number(singular) > 0) {
    assert.ok(bare.dark + bare.magenta > 50, `lines gone with the glyphs: ${JSON.stringify(bare)}`);
  }
  await page.check('#layer-glyphs');
  await page.check('#layer-crosses');
  // Converged and idle, animation frames draw nothing; moving the camera draws again.
  await page.waitForTimeout(300);
  const idle = await page.evaluate(() => window.crossframe.state().draws);
  await page.waitForTimeout(500);
  assert.equal(await page.evaluate(() => window.crossframe.state().draws), idle, 'idle frames were drawn');
  await page.evaluate(() => window.crossframe.orbit(40, 0));
  await page.waitForFunction((n) => window.crossframe.state().draws > n, idle, { timeout: 5000 });
  assert.deepEqual(errors, []);
  await page.close();
  // The same model in a new page gives the same field, bit for bit.
  const second = await openPage();
  await second.page.waitForFunction(() => window.crossframe.state().done, null, { timeout: 240000 });
  assert.equal(await second.page.evaluate(() => window.crossframe.frameHash()), hash);
  await second.page.close();
});

test('a broken upload shows a message and keeps the scene; a valid .mesh upload solves', async () => {
  const { page } = await openPage('#v=1&model=ball');
  await page.waitForFunction(() => window.crossframe.state().iteration > 0, null, { timeout: 60000 });
  const before = await page.textContent('#mesh-info');
  await page.setInputFiles('[data-testid=upload]', {
    name: 'broken.mesh', mimeType: 'text/plain',
    buffer: Buffer.from('MeshVersionFormatted 2\nDimension 3\nVertices\n999999999999\n0 0 0 0\n'),
  });
  await page.waitForFunction(() => document.querySelector('[data-testid=error]').textContent.length > 0);
  const message = await page.textContent('[data-testid=error]');
  assert.match(message, /line 4/);
  assert.equal(await page.textContent('#mesh-info'), before);

  // One unit cube as six tets (Kuhn subdivision), 1-based Medit.
  const cube = `MeshVersionFormatted 2
Dimension 3
Vertices
8
0 0 0 0
1 0 0 0
0 1 0 0
1 1 0 0
0 0 1 0
1 0 1 0
0 1 1 0
1 1 1 0
Tetrahedra
6
1 2 4 8 0
1 2 8 6 0
1 3 8 4 0
1 3 7 8 0
1 5 6 8 0
1 5 8 7 0
End
`;
  await page.setInputFiles('[data-testid=upload]', { name: 'cube.mesh', mimeType: 'text/plain', buffer: Buffer.from(cube) });
  await page.waitForFunction(() => document.querySelector('#mesh-info').textContent.startsWith('6 tets'));
  await page.waitForFunction(() => window.crossframe.state().done, null, { timeout: 60000 });
  const state = await page.evaluate(() => window.crossframe.state());
  assert.ok(state.energy.total < 1e-6, `cube E_f = ${state.energy.total}`);
  await page.close();
});

test('with the WebGPU flags the page renders through WebGPU and computes the same field', { skip: BACKEND === 'webgpu' }, async () => {
  const gpu = await chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage', '--enable-unsafe-webgpu',
      '--enable-features=Vulkan', '--use-vulkan=swiftshader', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  try {
    const hashes = [];
    for (const b of [gpu, browser]) {
      const page = await b.newPage();
      await page.goto(url + '#v=1&model=cad-part&tets=4000');
      await page.waitForFunction(() => window.crossframe && window.crossframe.state().done, null, { timeout: 240000 });
      const state = await page.evaluate(() => window.crossframe.state());
      assert.equal(state.backend, b === gpu ? 'webgpu' : 'webgl2');
      await page.waitForTimeout(300);
      const pixels = classifyPixels(await page.locator('[data-testid=view]').screenshot());
      assert.ok(pixels.red > 500 && pixels.green > 500 && pixels.blue > 500, `${state.backend}: ${JSON.stringify(pixels)}`);
      hashes.push(await page.evaluate(() => window.crossframe.frameHash()));
      await page.close();
    }
    assert.equal(hashes[0], hashes[1]);
  } finally {
    await gpu.close();
  }
});

test('an OBJ upload is tetrahedralized in a worker and solved; every bad corpus file gives a message', async () => {
  const { page, errors } = await openPage('#v=1&model=ball');
  await page.waitForFunction(() => window.crossframe.state().iteration > 0, null, { timeout: 60000 });
  await page.evaluate(() => window.crossframe.setParams({ tets: 2000 }));
  // The unit cube (CRLF, tabs): an axis-aligned box, so the identity field is exact (E_f = 0).
  const corpus = path.join('tests', 'corpus');
  await page.setInputFiles('[data-testid=upload]', { name: 'ok-crlf-tabs.obj', mimeType: 'text/plain',
    buffer: fs.readFileSync(path.join(corpus, 'ok-crlf-tabs.obj')) });
  await page.waitForFunction(() => window.crossframe.state().model === 'ok-crlf-tabs.obj', null, { timeout: 60000 });
  await converged(page, 120000);
  let state = await page.evaluate(() => window.crossframe.state());
  assert.ok(state.tets > 1000 && state.tets < 4000, JSON.stringify(state));
  assert.ok(state.energy.total < 1e-9, `cube E_f = ${state.energy.total}`);
  assert.equal(state.tetrahedralization.quality.inverted_tets, 0);
  assert.equal(state.error, '');
  const before = await page.textContent('#mesh-info');
  const hash = await page.evaluate(() => window.crossframe.frameHash());
  for (const file of fs.readdirSync(corpus).filter((f) => f.startsWith('bad-')).sort()) {
    await page.evaluate(() => { document.querySelector('[data-testid=error]').textContent = ''; });
    await page.setInputFiles('[data-testid=upload]', { name: file, mimeType: 'application/octet-stream',
      buffer: fs.readFileSync(path.join(corpus, file)) });
    await page.waitForFunction(() => document.querySelector('[data-testid=error]').textContent.length > 0, null,
      { timeout: 60000 });
    const message = await page.textContent('[data-testid=error]');
    assert.ok(message.includes(file), `${file}: '${message}'`);
    assert.equal(await page.textContent('#mesh-info'), before, `${file} replaced the scene`);
    assert.equal(await page.evaluate(() => window.crossframe.frameHash()), hash, `${file} changed the field`);
  }
  // A file name with markup stays text.
  const evil = '<img src=x onerror="window.pwned=1">.obj';
  await page.setInputFiles('[data-testid=upload]', { name: evil, mimeType: 'text/plain', buffer: Buffer.from('') });
  await page.waitForFunction((n) => document.querySelector('[data-testid=error]').textContent.includes(n), evil);
  assert.equal(await page.evaluate(() => document.querySelectorAll('#error img').length), 0);
  assert.equal(await page.evaluate(() => window.pwned), undefined);
  assert.deepEqual(errors, []);
  await page.close();
});

test('a share link of an upload reopens the same mesh, parameters, view and field', async () => {
  const { page } = await openPage('#v=1&model=ball');
  await page.waitForFunction(() => window.crossframe.state().iteration > 0, null, { timeout: 60000 });
  await page.evaluate(() => window.crossframe.setParams({ tets: 3000, alignment_weight: 500 }));
  await page.uncheck('#layer-glyphs');
  await page.setInputFiles('[data-testid=upload]', { name: 'octahedron.obj', mimeType: 'text/plain', buffer: Buffer.from(OCTAHEDRON) });
  await page.waitForFunction(() => window.crossframe.state().model === 'octahedron.obj', null, { timeout: 60000 });
  await converged(page);
  const first = await page.evaluate(() => ({ state: window.crossframe.state(), hash: window.crossframe.frameHash(),
    link: window.crossframe.shareLink() }));
  assert.match(first.link, /#v=1&name=octahedron\.obj&data=/);
  await page.close();
  const second = await openPage(first.link.slice(first.link.indexOf('#')));
  await second.page.waitForFunction(() => window.crossframe.state().model === 'octahedron.obj', null, { timeout: 60000 });
  await converged(second.page);
  const again = await second.page.evaluate(() => ({ state: window.crossframe.state(), hash: window.crossframe.frameHash(),
    link: window.crossframe.shareLink(), wa: document.getElementById('wa').value,
    glyphs: document.getElementById('layer-glyphs').checked }));
  assert.equal(again.hash, first.hash);
  assert.equal(again.state.tets, first.state.tets);
  assert.equal(again.wa, '500');
  assert.equal(again.glyphs, false);
  assert.equal(again.link, first.link);
  await second.page.close();
  // Bad links: a message, and the default model.
  for (const bad of ['#v=9&model=ball', '#v=1&model=nosuchmodel', '#v=1&model=ball&eval=1', '#v=1&name=x.obj&data=%%%']) {
    const { page: p } = await openPage(bad);
    await p.waitForFunction(() => window.crossframe.state().model === 'cad-part', null, { timeout: 60000 });
    const message = await p.textContent('[data-testid=error]');
    assert.match(message, /link/, `${bad}: '${message}'`);
    await p.close();
  }
});

test('clicking seeds streamlines and a descriptor; clipping shows the residual section; a screenshot is a PNG', async () => {
  const { page, errors } = await openPage('#v=1&model=cad-part&tets=4000');
  await converged(page);
  const view = page.locator('[data-testid=view]');
  const box = await view.boundingBox();
  await page.mouse.click(box.x + box.width / 2, box.y + box.height / 2);
  await page.waitForFunction(() => window.crossframe.state().streamlineSeeds === 1, null, { timeout: 10000 });
  // Only the descriptor and the lines: the descriptor's blue-to-red lobes are there.
  for (const layer of ['surface', 'glyphs', 'crosses']) await page.uncheck(`#layer-${layer}`);
  await page.waitForTimeout(300);
  const withDescriptor = classifyPixels(await view.screenshot());
  await page.uncheck('#layer-descriptor');
  await page.uncheck('#layer-lines');
  await page.waitForTimeout(300);
  const empty = classifyPixels(await view.screenshot());
  assert.ok(withDescriptor.red > empty.red + 200 && withDescriptor.blue > empty.blue + 200,
    `descriptor: ${JSON.stringify(withDescriptor)} vs ${JSON.stringify(empty)}`);
  // The section replaces the boundary: coloured faces appear where there were none.
  await page.evaluate(() => window.crossframe.setClip(true, 2, 0.5));
  await page.waitForTimeout(300);
  const clipped = classifyPixels(await view.screenshot());
  assert.ok(clipped.red + clipped.blue > empty.red + empty.blue + 2000, `section: ${JSON.stringify(clipped)}`);
  // The field on the boundary: crosses on, section off.
  await page.evaluate(() => window.crossframe.setClip(false));
  await page.check('#layer-crosses');
  await page.waitForTimeout(300);
  const crosses = classifyPixels(await view.screenshot());
  assert.ok(crosses.green > empty.green + 500, `crosses: ${JSON.stringify(crosses)}`);
  const url = await page.evaluate(() => window.crossframe.screenshot());
  assert.match(url, /^data:image\/png;base64,/);
  const png = decodePng(Buffer.from(url.split(',')[1], 'base64'));
  assert.ok(png.width > 100 && png.height > 100);
  let colored = 0;
  for (let i = 0; i < png.rgba.length; i += 4) if (Math.abs(png.rgba[i] - png.rgba[i + 1]) > 40) colored++;
  assert.ok(colored > 500, `the screenshot is blank (${colored} coloured pixels)`);
  fs.mkdirSync('target/e2e-screenshots', { recursive: true });
  fs.writeFileSync(`target/e2e-screenshots/cad-part-crosses-${BACKEND}.png`, Buffer.from(url.split(',')[1], 'base64'));
  assert.deepEqual(errors, []);
  await page.close();
});

test('the page computes the same field as the native CLI, bit for bit (built-in tets and a tetrahedralized surface)', async () => {
  // Built by `cargo test --release` earlier in `npm test`.
  const cli = path.join('target', 'release', 'crossframe');
  assert.ok(fs.existsSync(cli), `${cli} is missing: run cargo build --release first`);
  const { execFileSync } = await import('node:child_process');
  for (const [fragment, args] of [['#v=1&model=ball', ['ball']], ['#v=1&model=cad-part&tets=4000', ['cad-part', '--tets', '4000']],
    // Solved from two initializations, the second one's field kept.
    ['#v=1&model=torus', ['torus']],
    // The paper's solver, chosen by the link (the select and its initialization weight follow it).
    ['#v=1&model=ball&solver=paper', ['ball', '--solver', 'paper']]]) {
    const out = execFileSync(cli, ['solve', ...args, '--out', '/dev/null', '--quiet'], { encoding: 'utf8' });
    const native = out.match(/frame hash ([0-9a-f]{16})/);
    assert.ok(native, out);
    const { page } = await openPage(fragment);
    await converged(page);
    assert.equal(await page.evaluate(() => window.crossframe.frameHash()), native[1], fragment);
    if (fragment.includes('solver=paper')) {
      const shown = await page.evaluate(() => ({ solver: document.getElementById('solver').value,
        initWa: document.getElementById('init-wa').value, link: window.crossframe.shareLink() }));
      assert.deepEqual([shown.solver, shown.initWa], ['paper', '100']);
      assert.match(shown.link, /&solver=paper/);
    }
    await page.close();
  }
});

test('the torus field’s singular lines are closed loops off the surface, drawn in the valence-3 colour', async () => {
  const { page, errors } = await openPage('#v=1&model=torus');
  await page.waitForFunction(() => window.crossframe.state().model === 'torus', null, { timeout: 120000 });
  await converged(page);
  const state = await page.evaluate(() => window.crossframe.state());
  assert.deepEqual([state.candidate, state.candidates], [2, 2], JSON.stringify(state));
  const graph = await page.textContent('#singular-graph');
  const m = graph.match(/^(\d+) pieces? \(0 short, (\d+) closed loops?\)/);
  assert.ok(m && m[1] === m[2] && Number(m[1]) > 0, graph);
  assert.match(graph, / 0 edges and 0 points on the surface/);
  assert.match(graph, /valence 3 \/ 5 \/ other: [1-9]\d* \/ /);
  // Only the lines: the surface, glyphs and crosses off.
  for (const layer of ['surface', 'glyphs', 'crosses']) await page.uncheck(`#layer-${layer}`);
  await page.waitForTimeout(300);
  const pixels = classifyPixels(await page.locator('[data-testid=view]').screenshot());
  assert.ok(pixels.magenta > 200, `no valence-3 pixels: ${JSON.stringify(pixels)}`);
  assert.deepEqual(errors, []);
  await page.close();
});

test('the cubes spread by the parameterization move as the field converges and settle; its checkerboard shows on the section; share links keep the mode', async () => {
  const { page, errors } = await openPage('#v=1&model=cad-part&tets=6000&glyphs=cubes');
  await page.waitForFunction(() => window.crossframe.state().model === 'cad-part', null, { timeout: 120000 });
  assert.equal(await page.inputValue('[data-testid=glyph-mode]'), 'cubes');
  // Placements while the solver runs, then the converged field's.
  const seen = [];
  const deadline = Date.now() + 240000;
  for (;;) {
    const s = await page.evaluate(() => window.crossframe.state());
    if (s.cubes && (seen.length === 0 || seen[seen.length - 1].checksum !== s.cubes.checksum)) seen.push(s.cubes);
    if ((s.done && s.cubes && s.cubes.done) || Date.now() > deadline) break;
    await page.waitForTimeout(100);
  }
  const last = seen[seen.length - 1];
  assert.ok(last && last.done, JSON.stringify(seen));
  assert.ok(seen.length >= 2, `the cubes never moved: ${JSON.stringify(seen)}`);
  assert.ok(last.count > 20 && last.size > 0 && last.flipped >= 0, JSON.stringify(last));
  assert.match(await page.textContent('[data-testid=cubes-info]'), /^\d+\+? cubes at spacing .*converged\); \d+ tets folded, gradient error \d+\.\d%$/);
  // Settled: no new placement after convergence.
  const updates = await page.evaluate(() => window.crossframe.state().cubeUpdates);
  await page.waitForTimeout(1500);
  assert.equal(await page.evaluate(() => window.crossframe.state().cubeUpdates), updates);
  // Drawn: the cube faces' colours, and fewer with the glyph layer off.
  await page.uncheck('#layer-crosses');
  await page.waitForTimeout(300);
  const pixels = classifyPixels(await page.locator('[data-testid=view]').screenshot());
  assert.ok(pixels.red > 200 && pixels.green > 200 && pixels.blue > 200, `cube pixels: ${JSON.stringify(pixels)}`);
  await page.uncheck('#layer-glyphs');
  await page.waitForTimeout(300);
  const bare = classifyPixels(await page.locator('[data-testid=view]').screenshot());
  assert.ok(bare.green < pixels.green / 5, `cubes still drawn: ${JSON.stringify(bare)}`);
  await page.check('#layer-glyphs');
  // The checkerboard cos(πu)·cos(πv)·cos(πw) on the boundary and the section, alone in the view: its light (warm)
  // and dark (blue-grey) cells.
  for (const layer of ['glyphs', 'lines', 'descriptor']) await page.uncheck(`#layer-${layer}`);
  await page.evaluate(() => { window.crossframe.setChecker(true); window.crossframe.setClip(true, 2, 0.5); });
  await page.waitForTimeout(500);
  const cells = (png) => {
    const { rgba } = decodePng(png);
    let light = 0, dark = 0;
    for (let i = 0; i < rgba.length; i += 4) {
      const [r, g, b] = [rgba[i], rgba[i + 1], rgba[i + 2]];
      if (r > 90 && r > b + 12 && g > b + 6) light++;
      else if (b > r + 15 && b > g + 8 && r < 110) dark++;
    }
    return { light, dark };
  };
  const section = cells(await page.locator('[data-testid=view]').screenshot());
  assert.ok(section.light > 500 && section.dark > 500, `checkerboard pixels on the section: ${JSON.stringify(section)}`);
  // On the boundary alone, and gone with the layer (the translucent grey surface is neither).
  await page.evaluate(() => window.crossframe.setClip(false));
  await page.waitForTimeout(300);
  const board = cells(await page.locator('[data-testid=view]').screenshot());
  assert.ok(board.light > 500 && board.dark > 500, `checkerboard pixels: ${JSON.stringify(board)}`);
  await page.evaluate(() => window.crossframe.setChecker(false));
  await page.waitForTimeout(300);
  const plain = cells(await page.locator('[data-testid=view]').screenshot());
  assert.ok(plain.light + plain.dark < (board.light + board.dark) / 5, `checkerboard still drawn: ${JSON.stringify(plain)}`);
  for (const layer of ['glyphs', 'lines', 'descriptor']) await page.check(`#layer-${layer}`);
  // The link carries the mode; back to frames, it does not.
  assert.match(await page.evaluate(() => window.crossframe.shareLink()), /glyphs=cubes/);
  await page.evaluate(() => window.crossframe.setGlyphMode('frames'));
  assert.doesNotMatch(await page.evaluate(() => window.crossframe.shareLink()), /glyphs=/);
  assert.equal(await page.textContent('[data-testid=cubes-info]'), '–');
  assert.deepEqual(errors, []);
  await page.close();
});

test('the overlay shows iteration and E_f over the view, and the keyboard shortcuts work', async () => {
  const { page, errors } = await openPage();
  await converged(page);
  const view = await page.locator('[data-testid=view]').boundingBox();
  const overlay = await page.locator('[data-testid=overlay]').boundingBox();
  assert.ok(overlay.x >= view.x && overlay.y >= view.y && overlay.x + overlay.width <= view.x + view.width &&
    overlay.y + overlay.height <= view.y + view.height, JSON.stringify({ view, overlay }));
  const s = await page.evaluate(() => window.crossframe.state());
  assert.equal(await page.textContent('[data-testid=overlay]'), `iteration ${s.iteration} · E_f ${s.energy.total.toExponential(6)} · done`);
  // Keys act on the page, not while typing in a field.
  await page.click('body', { position: { x: 5, y: 5 } });
  assert.equal(s.playing, true);
  await page.keyboard.press(' ');
  assert.equal(await page.evaluate(() => window.crossframe.state().playing), false);
  assert.equal(await page.textContent('#play'), 'Play');
  await page.keyboard.press(' ');
  assert.equal(await page.evaluate(() => window.crossframe.state().playing), true);
  await page.keyboard.press('c');
  assert.equal(await page.isChecked('[data-testid=clip]'), true);
  await page.keyboard.press('c');
  assert.equal(await page.isChecked('[data-testid=clip]'), false);
  assert.equal(await page.isVisible('[data-testid=shortcuts]'), false);
  await page.keyboard.press('h');
  assert.equal(await page.isVisible('[data-testid=shortcuts]'), true);
  await page.keyboard.press('Escape');
  assert.equal(await page.isVisible('[data-testid=shortcuts]'), false);
  await page.keyboard.press('f');
  await page.focus('[data-testid=tets]');
  await page.keyboard.press('c');
  assert.equal(await page.isChecked('[data-testid=clip]'), false);
  assert.deepEqual(errors, []);
  await page.close();
});

test('the page builds the hex-dominant mesh of the default model, shows its counts and draws its elements', async () => {
  const { page, errors } = await openPage();
  await page.waitForFunction(() => window.crossframe.state().done, null, { timeout: 240000 });
  assert.equal(await page.textContent('[data-testid=hexdom-info]'), '–');
  const before = classifyPixels(await page.locator('[data-testid=view]').screenshot());
  await page.click('[data-testid=hexdom]');
  await page.waitForFunction(() => window.crossframe.state().hexDominant !== null, null, { timeout: 240000 });
  const h = await page.evaluate(() => window.crossframe.state().hexDominant);
  assert.ok(h.valid, JSON.stringify(h));
  assert.ok(h.hexahedra > 100 && h.hexVolumeShare > 0.5 && h.minScaledJacobian >= 0.3, JSON.stringify(h));
  assert.match(await page.textContent('[data-testid=hexdom-info]'),
    /^\d+ hexahedra, \d+ pyramids, \d+ tets; \d+\.\d% of the volume in hexahedra, scaled Jacobian ≥ \d\.\d\d; cell .* s$/);
  // Fig. 7's distributions: one scaled Jacobian per hexahedron, none below the threshold; three corners per triangle
  // face and four per quad; drawn beside the counts.
  const hist = h.histograms;
  const sum = (a) => a.reduce((x, y) => x + y, 0);
  assert.equal(sum(hist.scaledJacobian), h.hexahedra);
  assert.equal(sum(hist.scaledJacobian.slice(0, 3)), 0);
  assert.ok(sum(hist.triangleAngles) > 0 && sum(hist.triangleAngles) % 3 === 0, JSON.stringify(hist));
  assert.ok(sum(hist.quadAngles) >= 6 * h.hexahedra / 2 && sum(hist.quadAngles) % 4 === 0, JSON.stringify(hist));
  assert.equal(await page.isVisible('[data-testid=hexdom-plot]'), true);
  const inked = await page.evaluate(() => {
    const c = document.querySelector('[data-testid=hexdom-plot]');
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++;
    return n;
  });
  assert.ok(inked > 500, `histogram pixels: ${inked}`);
  // Drawn: the hexahedra's blue, far more of it than the field's view had; the exports are enabled.
  await page.waitForTimeout(300);
  const shown = classifyPixels(await page.locator('[data-testid=view]').screenshot());
  assert.ok(shown.blue > 2000 && shown.blue > 3 * before.blue, `hexahedra pixels: ${JSON.stringify({ before, shown })}`);
  assert.equal(await page.isDisabled('#export-hexdom-vtk'), false);
  const vtk = await page.evaluate(() => window.crossframe.exportHexDominant('vtk'));
  assert.match(vtk, /^# vtk DataFile Version/);
  // Clipped: whole elements on one side, still drawn; hidden again, the readout clears.
  await page.evaluate(() => window.crossframe.setClip(true, 2, 0.5));
  await page.waitForTimeout(300);
  const clipped = classifyPixels(await page.locator('[data-testid=view]').screenshot());
  assert.ok(clipped.blue > 1000, `clipped elements: ${JSON.stringify(clipped)}`);
  await page.evaluate(() => window.crossframe.setClip(false));
  // The link reopens it: the same counts once the same field has converged.
  const link = await page.evaluate(() => window.crossframe.shareLink());
  assert.match(link, /hexdom=1/);
  const again = await browser.newPage();
  await again.goto(link);
  await again.waitForFunction(() => window.crossframe && window.crossframe.state().hexDominant !== null, null, { timeout: 240000 });
  assert.deepEqual({ ...(await again.evaluate(() => window.crossframe.state().hexDominant)), seconds: 0 }, { ...h, seconds: 0 });
  await again.close();
  await page.click('[data-testid=hexdom]');
  assert.equal(await page.textContent('[data-testid=hexdom-info]'), '–');
  assert.equal(await page.isVisible('[data-testid=hexdom-plot]'), false);
  assert.doesNotMatch(await page.evaluate(() => window.crossframe.shareLink()), /hexdom/);
  assert.equal(await page.evaluate(() => window.crossframe.state().hexDominant), null);
  assert.deepEqual(errors, []);
  await page.close();
});

test('hardening: a link with a zero weight falls back once; superseded loads are cancelled; empty and spoofed files get a message; an outgrown worker is replaced', async () => {
  // wa=0 passes no solver: the link is refused with a message and the default model opens, once.
  let { page, errors } = await openPage('#v=1&model=torus&wa=0');
  await converged(page);
  let state = await page.evaluate(() => window.crossframe.state());
  assert.equal(state.model, 'cad-part');
  assert.match(state.error, /wa.*greater than 0/, state.error);
  await page.waitForTimeout(1000);
  assert.equal((await page.evaluate(() => window.crossframe.state())).loads, state.loads, 'the page keeps reloading');
  assert.ok(state.loads <= 2, JSON.stringify(state));
  // Five loads in a row: the first four are cancelled, the last is shown soon.
  const t0 = Date.now();
  await page.evaluate(() => {
    for (const m of ['torus', 'sphere', 'rounded-box', 'block-with-hole']) window.crossframe.loadModel(m);
    window.crossframe.loadModel('box');
  });
  await page.waitForFunction(() => window.crossframe.state().model === 'box' && !window.crossframe.state().loading,
    null, { timeout: 60000, polling: 50 });
  const waited = (Date.now() - t0) / 1000;
  assert.ok(waited < 3, `the last load waited ${waited} s`);
  await converged(page);
  // An empty file is a file, whatever its name; a name with a right-to-left override is shown escaped.
  for (const name of ['torus', 'empty.obj']) {
    await page.evaluate((n) => window.crossframe.loadFile(n, new Uint8Array(0)), name);
    await page.waitForFunction(() => !window.crossframe.state().loading, null, { timeout: 30000 });
    state = await page.evaluate(() => window.crossframe.state());
    assert.equal(state.model, 'box');
    assert.match(state.error, new RegExp(`^${name.replace('.', '\\.')}: the file is empty`), state.error);
  }
  await page.evaluate(() => window.crossframe.loadFile('a\u202ehsem.exe.mesh', new TextEncoder().encode('junk')));
  await page.waitForFunction(() => !window.crossframe.state().loading, null, { timeout: 30000 });
  state = await page.evaluate(() => window.crossframe.state());
  assert.ok(state.error.includes('a\\u{202e}hsem') && !state.error.includes('\u202e'), state.error);
  assert.ok(!(await page.textContent('[data-testid=error]')).includes('\u202e'));
  // A trap in the worker's WebAssembly (what running out of memory looks like) is named as such; the page starts a
  // new worker with the last model.
  await page.evaluate(() => window.crossframe.simulateWorkerError('RuntimeError: unreachable'));
  state = await page.evaluate(() => window.crossframe.state());
  assert.match(state.error, /ran out of memory .* restarted with the last model/, state.error);
  await converged(page);
  // A worker whose memory outgrew its mesh (here: any) is replaced after the load, and the model still solves.
  await page.evaluate(() => { window.crossframe.recycleAbove(1); window.crossframe.loadModel('ball'); });
  await page.waitForFunction(() => window.crossframe.state().model === 'ball', null, { timeout: 60000 });
  await converged(page);
  state = await page.evaluate(() => window.crossframe.state());
  assert.ok(state.recycledWorkers >= 1, JSON.stringify(state));
  assert.deepEqual(errors, []);
  await page.close();
});

// An FNV-1a hash of a screenshot's pixels, and how many differ between two screenshots of the same size.
function pixelHash(png) {
  const { rgba } = decodePng(png);
  let h = 0x811c9dc5;
  for (let i = 0; i < rgba.length; i++) h = Math.imul(h ^ rgba[i], 0x01000193) >>> 0;
  return h.toString(16);
}
function differingPixels(a, b) {
  const [x, y] = [decodePng(a).rgba, decodePng(b).rgba];
  let n = 0;
  for (let i = 0; i < Math.min(x.length, y.length); i += 4) {
    if (Math.abs(x[i] - y[i]) + Math.abs(x[i + 1] - y[i + 1]) + Math.abs(x[i + 2] - y[i + 2]) > 30) n++;
  }
  return n;
}

// The layout at a laptop's and a phone's size: the view covers most of the window and the overlay shows iteration
// and E_f without scrolling; on the phone the panel is a bottom sheet and touch orbits and pinches.
for (const device of [
  { name: 'laptop 1366×768', viewport: { width: 1366, height: 768 } },
  { name: 'phone 390×844 (touch)', viewport: { width: 390, height: 844 }, isMobile: true, hasTouch: true, deviceScaleFactor: 2 },
]) {
  test(`layout on a ${device.name}: the view fills most of the window, the overlay reads without scrolling`, async () => {
    const context = await browser.newContext(device);
    const page = await context.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(url);
    await page.waitForFunction(() => window.crossframe && ['optimization', 'done'].includes(window.crossframe.state().phase),
      null, { timeout: 240000, polling: 100 });
    const { width, height } = device.viewport;
    const view = await page.locator('[data-testid=view]').boundingBox();
    const visible = (Math.min(view.x + view.width, width) - Math.max(view.x, 0)) *
      (Math.min(view.y + view.height, height) - Math.max(view.y, 0));
    assert.ok(visible >= 0.6 * width * height, `the view covers ${(100 * visible / (width * height)).toFixed(0)}% of the window`);
    const overlay = await page.locator('[data-testid=overlay]').boundingBox();
    assert.ok(overlay.x >= 0 && overlay.y >= 0 && overlay.x + overlay.width <= width && overlay.y + overlay.height <= height,
      JSON.stringify(overlay));
    assert.match(await page.textContent('[data-testid=overlay]'), /^iteration \d+ · E_f \d\.\d{6}e[+-]\d+ · /);
    const scroll = await page.evaluate(() => ({ y: document.scrollingElement.scrollHeight, h: innerHeight }));
    assert.ok(scroll.y <= scroll.h, `the page scrolls: ${JSON.stringify(scroll)}`);
    // The canvas draws at the device's pixel ratio, capped for software rendering.
    const s = await page.evaluate(() => window.crossframe.state());
    assert.ok(s.canvas.width > 100 && s.canvas.height > 100 && s.canvas.width * s.canvas.height <= (s.software ? 380000 : 8e6),
      JSON.stringify(s.canvas));
    if (device.hasTouch) {
      // The panel starts as a bar at the bottom; a tap opens the sheet and another closes it.
      assert.equal(await page.evaluate(() => window.crossframe.settings().panelOpen), false);
      const sheet = await page.locator('[data-testid=panel]').boundingBox();
      assert.ok(sheet.y + sheet.height >= height - 1 && sheet.height < 0.15 * height, JSON.stringify(sheet));
      await page.tap('[data-testid=panel-toggle]');
      assert.equal(await page.evaluate(() => window.crossframe.settings().panelOpen), true);
      assert.ok(await page.isVisible('[data-testid=section-model]'));
      await page.tap('[data-testid=panel-toggle]');
      assert.equal(await page.evaluate(() => window.crossframe.settings().panelOpen), false);
      // One finger orbits, two fingers pinch (real touch events through the DevTools protocol).
      const cdp = await context.newCDPSession(page);
      const cx = view.x + view.width / 2, cy = view.y + view.height / 2;
      const before = (await page.evaluate(() => window.crossframe.state())).camera;
      await cdp.send('Input.dispatchTouchEvent', { type: 'touchStart', touchPoints: [{ x: cx, y: cy, id: 1 }] });
      for (let k = 1; k <= 8; k++) {
        await cdp.send('Input.dispatchTouchEvent', { type: 'touchMove', touchPoints: [{ x: cx + 10 * k, y: cy, id: 1 }] });
      }
      await cdp.send('Input.dispatchTouchEvent', { type: 'touchEnd', touchPoints: [] });
      const orbited = (await page.evaluate(() => window.crossframe.state())).camera;
      assert.notEqual(orbited[0], before[0], `a swipe did not orbit: ${before} → ${orbited}`);
      await cdp.send('Input.dispatchTouchEvent', { type: 'touchStart', touchPoints: [{ x: cx - 20, y: cy, id: 1 }, { x: cx + 20, y: cy, id: 2 }] });
      for (let k = 1; k <= 8; k++) {
        await cdp.send('Input.dispatchTouchEvent', {
          type: 'touchMove', touchPoints: [{ x: cx - 20 - 8 * k, y: cy, id: 1 }, { x: cx + 20 + 8 * k, y: cy, id: 2 }],
        });
      }
      await cdp.send('Input.dispatchTouchEvent', { type: 'touchEnd', touchPoints: [] });
      const pinched = (await page.evaluate(() => window.crossframe.state())).camera;
      assert.ok(pinched[2] < orbited[2], `spreading two fingers did not zoom in: ${orbited} → ${pinched}`);
    } else {
      // The panel sits beside the view and folds away (p), giving the view the whole window.
      const panel = await page.locator('[data-testid=panel]').boundingBox();
      assert.ok(panel.x >= view.x + view.width - 1, JSON.stringify({ panel, view }));
      await page.click('body', { position: { x: 300, y: 300 } });
      await page.keyboard.press('p');
      await page.waitForFunction((w) => document.querySelector('[data-testid=view]').getBoundingClientRect().width >= w - 1,
        width, { timeout: 5000 });
      await page.keyboard.press('p');
      assert.equal(await page.evaluate(() => window.crossframe.settings().panelOpen), true);
    }
    // A note is a toast over the view: dismissing it leaves the view where it was.
    await page.evaluate(() => window.crossframe.loadFile('empty.obj', new Uint8Array(0)));
    await page.waitForFunction(() => window.crossframe.state().error !== '', null, { timeout: 30000 });
    const still = await page.locator('[data-testid=view]').boundingBox();
    assert.deepEqual(still, view);
    assert.ok(await page.isVisible('[data-testid=error]'));
    await page.locator('#error-toast .dismiss').click();
    assert.equal(await page.isVisible('[data-testid=error]'), false);
    assert.deepEqual(errors, []);
    await context.close();
  });
}

test("the paper's figures are views: each draws distinct pixels, the LIC arrives from the worker, a share link reopens one", async () => {
  const { page, errors } = await openPage();
  await converged(page);
  const shots = {};
  for (const view of ['default', 'fig1', 'fig2', 'fig3', 'fig4', 'fig5', 'fig6', 'fig7']) {
    const r = await page.evaluate((v) => window.crossframe.setView(v), view);
    assert.equal(r.view, view);
    assert.equal(r.complete, true, `${view} did not get what it needs`);
    assert.equal((await page.evaluate(() => window.crossframe.state())).view, view);
    shots[view] = await page.locator('[data-testid=stage]').screenshot();
  }
  const names = Object.keys(shots);
  for (let i = 0; i < names.length; i++) {
    for (let j = i + 1; j < names.length; j++) {
      const d = differingPixels(shots[names[i]], shots[names[j]]);
      assert.ok(d > 2000, `${names[i]} and ${names[j]} differ in only ${d} pixels`);
    }
  }
  fs.mkdirSync('target/e2e-screenshots', { recursive: true });
  fs.writeFileSync(`target/e2e-screenshots/fig4-lic-${BACKEND}.png`, shots.fig4);
  // Fig. 4's texture came from the worker for the converged field; Fig. 1's cubes and Fig. 2's pick are in place.
  await page.evaluate(() => window.crossframe.setView('fig4'));
  const s = await page.evaluate(() => window.crossframe.state());
  assert.ok(s.lic && s.lic.done && s.lic.level >= 2, JSON.stringify(s.lic));
  const settings = await page.evaluate(() => window.crossframe.settings());
  assert.equal(settings.lic, true);
  assert.equal(settings.glyphs, false);
  assert.equal(settings.view, 'fig4');
  // Keys 1–7 and 0; a change by hand leaves the figure.
  await page.click('body', { position: { x: 300, y: 300 } });
  await page.keyboard.press('6');
  assert.equal((await page.evaluate(() => window.crossframe.state())).view, 'fig6');
  await page.check('#layer-glyphs');
  assert.equal((await page.evaluate(() => window.crossframe.state())).view, 'default');
  await page.keyboard.press('4');
  const link = await page.evaluate(() => window.crossframe.shareLink());
  assert.ok(link.includes('view=fig4'), link);
  assert.deepEqual(errors, []);
  await page.close();
  const reopened = await openPage('#' + link.split('#')[1]);
  await converged(reopened.page);
  await reopened.page.waitForFunction(() => window.crossframe.state().lic !== null, null, { timeout: 60000 });
  const t = await reopened.page.evaluate(() => window.crossframe.state());
  assert.equal(t.view, 'fig4');
  assert.equal((await reopened.page.evaluate(() => window.crossframe.settings())).lic, true);
  assert.deepEqual(reopened.errors, []);
  await reopened.page.close();
});

test('glyphs go evenly over the volume, on the clipping plane or at every face node, as the panel says', async () => {
  const { page, errors } = await openPage();
  await converged(page);
  const view = page.locator('[data-testid=view]');
  const placed = {};
  const shots = {};
  for (const [placement, count] of [['volume', 600], ['volume', 150], ['plane', 300], ['all', 600]]) {
    await page.selectOption('[data-testid=glyph-placement]', placement);
    await page.$eval('[data-testid=glyph-count]', (e, n) => { e.value = String(n); e.dispatchEvent(new Event('change')); }, count);
    await page.waitForTimeout(200);
    placed[`${placement}-${count}`] = (await page.evaluate(() => window.crossframe.state())).glyphCount;
    shots[`${placement}-${count}`] = await view.screenshot();
  }
  // About as many as asked (one per grid cell inside the model); all face nodes is capped at what draws at 30 fps.
  assert.ok(placed['volume-600'] > 400 && placed['volume-600'] < 900, JSON.stringify(placed));
  assert.ok(placed['volume-150'] > 90 && placed['volume-150'] < 250, JSON.stringify(placed));
  assert.ok(placed['plane-300'] > 100 && placed['plane-300'] < 500, JSON.stringify(placed));
  assert.ok(placed['all-600'] > 800 && placed['all-600'] <= 1000, JSON.stringify(placed));
  const keys = Object.keys(shots);
  for (let i = 1; i < keys.length; i++) {
    const d = differingPixels(shots[keys[i - 1]], shots[keys[i]]);
    assert.ok(d > 2000, `${keys[i - 1]} and ${keys[i]} look the same (${d} pixels differ)`);
  }
  assert.equal((await page.evaluate(() => window.crossframe.settings())).glyphPlacement, 'all');
  assert.ok((await page.evaluate(() => window.crossframe.shareLink())).includes('place=all'));
  assert.deepEqual(errors, []);
  await page.close();
});

test('where the page is cross-origin isolated the solver runs on the cores the page does not keep (or on ?threads=N), with the same field on any number; without the headers it falls back to one thread and says so, or a service worker supplies them', async () => {
  // The torus solves from two initializations: both solves and the choice between them are compared.
  const solve = async (query) => {
    const { page } = await openPage(query + '#v=1&model=torus');
    await converged(page);
    const s = await page.evaluate(() => window.crossframe.state());
    const shown = await page.evaluate(() => document.getElementById('solver-threads').textContent);
    const hash = await page.evaluate(() => window.crossframe.frameHash());
    const n = await page.evaluate(() => navigator.hardwareConcurrency);
    await page.close();
    assert.equal(s.crossOriginIsolated, true, 'scripts/serve.mjs makes the page cross-origin isolated');
    return { s, shown, hash, n };
  };
  // By default one core is left to the page (it draws on the CPU here): the others solve.
  const auto = await solve('');
  const cores = auto.n;
  assert.equal(auto.s.threads.count, Math.max(1, Math.min(16, cores - 1)), JSON.stringify(auto.s.threads));
  if (auto.s.threads.count === 1 && cores > 1) assert.match(auto.shown, /^1 \(one core of \d+ is left to the page/);
  else assert.equal(auto.shown, String(auto.s.threads.count));
  for (const threads of [1, 2, 3]) {
    const r = await solve(`?threads=${threads}`);
    assert.deepEqual(r.s.threads, { count: threads, note: null });
    assert.equal(r.shown, String(threads));
    assert.equal(r.hash, auto.hash, `${threads} threads`);
  }
  // The panel's choice starts a new worker on that many threads and solves again: the same field.
  if (cores > 1) {
    const { page } = await openPage('#v=1&model=torus');
    await converged(page);
    const options = await page.evaluate(() => [...document.getElementById('thread-count').options].map((o) => o.value));
    assert.deepEqual(options, ['auto', ...Array.from({ length: Math.min(16, cores) }, (_, k) => String(k + 1))]);
    await page.evaluate(() => {
      const select = document.getElementById('thread-count');
      select.value = '2';
      select.dispatchEvent(new Event('change'));
    });
    await page.waitForFunction(() => {
      const s = window.crossframe.state();
      return s.threads && s.threads.count === 2 && s.done;
    }, null, { timeout: 240000, polling: 250 });
    assert.equal(await page.evaluate(() => window.crossframe.frameHash()), auto.hash);
    await page.close();
  }
  // A server without the headers: the page registers its service worker, reloads once, and is isolated; with service
  // workers blocked it solves on one thread and the panel says why.
  const plain = spawn(process.execPath, ['scripts/serve.mjs', 'www', '--no-isolation'], { env: { ...process.env, PORT: '18450' } });
  try {
    const plainUrl = await new Promise((resolve, reject) => {
      plain.stdout.on('data', (d) => {
        const m = String(d).match(/http:\/\/localhost:\d+\//);
        if (m) resolve(m[0]);
      });
      plain.on('exit', (code) => reject(new Error(`server exited with ${code}`)));
    });
    for (const serviceWorkers of ['allow', 'block']) {
      const context = await browser.newContext({ serviceWorkers });
      const page = await context.newPage();
      await page.goto(plainUrl + '?threads=2#v=1&model=ball');
      await page.waitForFunction(() => window.crossframe !== undefined && window.crossframe.state().done, null,
        { timeout: 240000, polling: 250 });
      const s = await page.evaluate(() => window.crossframe.state());
      const shown = await page.evaluate(() => document.getElementById('solver-threads').textContent);
      if (serviceWorkers === 'allow') {
        assert.equal(s.crossOriginIsolated, true, 'the service worker supplies the headers');
        assert.deepEqual(s.threads, { count: 2, note: null });
      } else {
        assert.equal(s.crossOriginIsolated, false);
        assert.equal(s.threads.count, 1);
        assert.match(s.threads.note, /not cross-origin isolated/);
        assert.match(shown, /^1 \(.*not cross-origin isolated/);
      }
      await context.close();
    }
  } finally {
    plain.kill();
  }
});
