// Browser smoke test of the demo page: playwright-core driving Debian's Chromium (headless) against the page
// served by scripts/serve.mjs. Run by `npm test` after scripts/build-web.sh.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { chromium } from 'playwright-core';

const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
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
      '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
  });
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.kill();
});

async function openPage() {
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url);
  await page.waitForFunction(() => window.crossframe !== undefined, null, { timeout: 30000 });
  return { page, errors };
}

test('the default model converges in the browser and E_f decreases', async () => {
  const { page, errors } = await openPage();
  const samples = [];
  const deadline = Date.now() + 240000;
  let state;
  for (;;) {
    state = await page.evaluate(() => window.crossframe.state());
    if (state.energy && state.phase !== 'linear_init' && state.phase !== 'projection') samples.push(state.energy.total);
    if (state.converged || Date.now() > deadline) break;
    await page.waitForTimeout(250);
  }
  assert.ok(state.converged, `not converged: ${JSON.stringify(state)}`);
  assert.equal(state.error, '');
  assert.ok(samples.length >= 2, 'too few samples');
  for (let i = 1; i < samples.length; i++) assert.ok(samples[i] <= samples[i - 1] * (1 + 1e-12), 'E_f increased');
  assert.ok(samples[samples.length - 1] < samples[0], 'E_f did not decrease');
  assert.ok(state.tets > 1000 && state.faceNodes > state.tets, JSON.stringify(state));
  const hash = await page.evaluate(() => window.crossframe.frameHash());
  assert.match(hash, /^[0-9a-f]{16}$/);
  const singular = await page.textContent('#singular');
  assert.match(singular, /^\d+$/);
  assert.deepEqual(errors, []);
  await page.close();
  // The same model in a new page gives the same field, bit for bit.
  const second = await openPage();
  await second.page.waitForFunction(() => window.crossframe.state().converged, null, { timeout: 240000 });
  assert.equal(await second.page.evaluate(() => window.crossframe.frameHash()), hash);
  await second.page.close();
});

test('a broken upload shows a message and keeps the scene; a valid .mesh upload solves', async () => {
  const { page } = await openPage();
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
  await page.waitForFunction(() => window.crossframe.state().converged, null, { timeout: 60000 });
  const state = await page.evaluate(() => window.crossframe.state());
  assert.ok(state.energy.total < 1e-6, `cube E_f = ${state.energy.total}`);
  await page.close();
});
