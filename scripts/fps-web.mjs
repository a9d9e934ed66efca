// Frame rate of the demo page in headless Chromium, from requestAnimationFrame timestamps over a few seconds:
// `node scripts/fps-web.mjs [webgl2|webgpu] [FRAGMENT] [solving|orbiting|paused|orbiting-paused] [seconds] [FILE]`
// (VIEWPORT=WxH, default 1366x768), after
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
  const [vw, vh] = (process.env.VIEWPORT || '1366x768').split('x').map(Number);
  const page = await browser.newPage({ viewport: { width: vw, height: vh } });
  await page.goto(base + fragment);
  if (file) {
    await page.waitForFunction(() => window.crossframe && window.crossframe.state().tets > 0, null, { timeout: 300000 });
    const { default: fs } = await import('node:fs');
    const { default: path } = await import('node:path');
    await page.setInputFiles('[data-testid=upload]', { name: path.basename(file), mimeType: 'application/octet-stream',
      buffer: fs.readFileSync(file) });
    await page.waitForFunction((n) => window.crossframe.state().model === n, path.basename(file), { timeout: 600000 });
  }
  await page.waitForFunction(() => window.crossframe && window.crossframe.state().done, null, { timeout: 300000, polling: 100 });
  // Solving modes re-initialize the field ROUNDS times and measure each solve from the click to convergence, so that
  // every frame counted was drawn beside the solver (the default model converges in a few seconds); the paused modes
  // measure `seconds`.
  const untilDone = mode === 'solving' || mode === 'orbiting';
  if (mode === 'paused' || mode === 'orbiting-paused') await page.evaluate(() => window.crossframe.pause());
  const before = await page.evaluate(() => window.crossframe.state());
  const drawsBefore = before.draws;
  const rounds = untilDone ? Number(process.env.ROUNDS || 5) : 1;
  const r = [];
  let span = 0;
  for (let round = 0; round < rounds; round++) {
    if (untilDone) await page.click('#restart');
    const times = await page.evaluate(([s, orbit, stopWhenDone]) => new Promise((resolve) => {
      const out = [];
      const t0 = performance.now();
      const tick = (t) => {
        out.push(t);
        if (orbit) window.crossframe.orbit(2, 0);
        const over = t - t0 >= s * 1000 || (stopWhenDone && t - t0 > 200 && window.crossframe.state().done);
        if (!over) requestAnimationFrame(tick);
        else resolve(out);
      };
      requestAnimationFrame(tick);
    }), [seconds, mode.startsWith('orbiting'), untilDone]);
    span += (times[times.length - 1] - times[0]) / 1000;
    r.push(times);
  }
  const gaps = r.flatMap((times) => times.slice(1).map((t, i) => t - times[i]));
  const state = await page.evaluate(() => window.crossframe.state());
  const frames = gaps.length;
  const fps = frames / span;
  const drawn = (state.draws - drawsBefore) / span;
  console.log(`${state.backend} ${mode} ${state.tets} tets, phase ${state.phase}: ${fps.toFixed(1)} fps ` +
    `(${drawn.toFixed(1)} drawn/s, ${frames} frames over ${span.toFixed(1)} s in ${rounds} ${untilDone ? 'solves' : 'window'}), ` +
    `longest frame ${Math.max(...gaps).toFixed(0)} ms, median ${gaps.sort((a, b) => a - b)[gaps.length >> 1].toFixed(0)} ms, ` +
    `longest draw ${state.longestDrawMs.toFixed(0)} ms; ${state.fieldMessages - before.fieldMessages} fields taken in ` +
    `${(state.fieldMs - before.fieldMs).toFixed(0)} ms; iteration ${state.iteration}`);
} finally {
  await browser.close();
  server.kill();
}
