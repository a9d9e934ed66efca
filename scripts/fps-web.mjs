// Frame rate of the demo page in headless Chromium, from requestAnimationFrame timestamps over a few seconds:
// `node scripts/fps-web.mjs [webgl2|webgpu] [FRAGMENT] [solving|orbiting|paused] [seconds] [FILE]`, after
// `bash scripts/build-web.sh`; FILE (e.g. ../shared/meshes/tets/sphere_196k.mesh.gz) is uploaded through the file
// input first. `orbiting` = solving while the camera turns every frame (every frame is drawn). Also reports how
// many frames were drawn (the page draws only when something shown changed: a new field, the camera, …), the
// longest frame and the longest draw (the solver runs in its worker).
import { chromium } from 'playwright-core';
import { spawn } from 'node:child_process';

const [backend = 'webgl2', fragment = '', mode = 'solving', secondsArg = '5', file] = process.argv.slice(2);
const seconds = Number(secondsArg);
const server = spawn(process.execPath, ['scripts/serve.mjs', 'www'], { env: { ...process.env, PORT: '18650' } });
const base = await new Promise((resolve) => server.stdout.on('data', (d) => {
  const m = String(d).match(/http:\/\/localhost:\d+\//);
  if (m) resolve(m[0]);
}));
const args = ['--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'];
if (backend === 'webgpu') {
  args.push('--enable-unsafe-webgpu', '--enable-features=Vulkan', '--use-vulkan=swiftshader', '--use-angle=swiftshader',
    '--enable-unsafe-swiftshader');
}
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', args });
try {
  const page = await browser.newPage();
  await page.goto(base + fragment);
  if (file) {
    await page.waitForFunction(() => window.crossframe && window.crossframe.state().tets > 0, null, { timeout: 300000 });
    const { default: fs } = await import('node:fs');
    const { default: path } = await import('node:path');
    await page.setInputFiles('[data-testid=upload]', { name: path.basename(file), mimeType: 'application/octet-stream',
      buffer: fs.readFileSync(file) });
    await page.waitForFunction((n) => window.crossframe.state().model === n, path.basename(file), { timeout: 600000 });
  }
  // Wait until the solver is in the L-BFGS phase (the phase the page spends most time in).
  await page.waitForFunction(() => window.crossframe && ['optimization', 'done'].includes(window.crossframe.state().phase),
    null, { timeout: 300000, polling: 100 });
  if (mode === 'paused' || mode === 'orbiting-paused') await page.evaluate(() => window.crossframe.pause());
  const drawsBefore = await page.evaluate(() => window.crossframe.state().draws);
  const r = await page.evaluate(([s, orbit]) => new Promise((resolve) => {
    const times = [];
    const t0 = performance.now();
    const tick = (t) => {
      times.push(t);
      if (orbit) window.crossframe.orbit(2, 0);
      if (t - t0 < s * 1000) requestAnimationFrame(tick);
      else resolve(times);
    };
    requestAnimationFrame(tick);
  }), [seconds, mode.startsWith('orbiting')]);
  const gaps = r.slice(1).map((t, i) => t - r[i]);
  const state = await page.evaluate(() => window.crossframe.state());
  const span = (r[r.length - 1] - r[0]) / 1000;
  const fps = (r.length - 1) / span;
  const drawn = (state.draws - drawsBefore) / span;
  console.log(`${state.backend} ${mode} ${state.tets} tets, phase ${state.phase}: ${fps.toFixed(1)} fps over ${seconds} s ` +
    `(${drawn.toFixed(1)} drawn/s), ` +
    `longest frame ${Math.max(...gaps).toFixed(0)} ms, median ${gaps.sort((a, b) => a - b)[gaps.length >> 1].toFixed(0)} ms, ` +
    `longest draw ${state.longestDrawMs.toFixed(0)} ms; iteration ${state.iteration}`);
} finally {
  await browser.close();
  server.kill();
}
