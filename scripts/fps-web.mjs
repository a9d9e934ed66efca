// Frame rate of the demo page in headless Chromium, from requestAnimationFrame timestamps, after
// `bash scripts/build-web.sh`:
//
//   node scripts/fps-web.mjs [webgl2|webgpu] [FRAGMENT] [solving|orbiting|paused|orbiting-paused] [seconds] [FILE]
//   node scripts/fps-web.mjs --table OUT.md      (both backends × solving, orbiting, orbiting-paused; a docs page)
//
// `solving` re-initializes the default model's field ROUNDS times (default 5) and counts the frames from the click to
// convergence, so every frame counted was drawn beside the solver in its worker; `orbiting` does the same while the
// camera turns every frame (so every frame is drawn); the paused modes measure `seconds` with the solver paused.
// VIEWPORT=WxH (default 1366x768). FILE (e.g. ../shared/meshes/tets/sphere_196k.mesh.gz) is uploaded first. Also
// reports how many frames were drawn (the page draws only when something shown changed), the longest and median
// frame, the longest draw and the page's time on field messages.
import { chromium } from 'playwright-core';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const WEBGPU_FLAGS = ['--enable-unsafe-webgpu', '--enable-features=Vulkan', '--use-vulkan=swiftshader',
  '--use-angle=swiftshader', '--enable-unsafe-swiftshader'];
const [vw, vh] = (process.env.VIEWPORT || '1366x768').split('x').map(Number);

async function measure(base, backend, fragment, mode, seconds, file) {
  const args = ['--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage', ...(backend === 'webgpu' ? WEBGPU_FLAGS : [])];
  const browser = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', args });
  try {
    const page = await browser.newPage({ viewport: { width: vw, height: vh } });
    await page.goto(base + fragment);
    if (file) {
      await page.waitForFunction(() => window.crossframe && window.crossframe.state().tets > 0, null, { timeout: 300000 });
      await page.setInputFiles('[data-testid=upload]', { name: path.basename(file), mimeType: 'application/octet-stream',
        buffer: fs.readFileSync(file) });
      await page.waitForFunction((n) => window.crossframe.state().model === n, path.basename(file), { timeout: 600000 });
    }
    await page.waitForFunction(() => window.crossframe && window.crossframe.state().done, null, { timeout: 600000, polling: 100 });
    const untilDone = mode === 'solving' || mode === 'orbiting';
    if (!untilDone) await page.evaluate(() => window.crossframe.pause());
    const before = await page.evaluate(() => window.crossframe.state());
    const rounds = untilDone ? Number(process.env.ROUNDS || 5) : 1;
    const windows = [];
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
      windows.push(times);
    }
    const gaps = windows.flatMap((times) => times.slice(1).map((t, i) => t - times[i])).sort((a, b) => a - b);
    const state = await page.evaluate(() => window.crossframe.state());
    return {
      backend: state.backend, mode, tets: state.tets, canvas: state.canvas, software: state.software,
      fps: gaps.length / span, drawn: (state.draws - before.draws) / span, frames: gaps.length, span, rounds,
      longest: gaps[gaps.length - 1], median: gaps[gaps.length >> 1], longestDraw: state.longestDrawMs,
      fields: state.fieldMessages - before.fieldMessages, fieldMs: state.fieldMs - before.fieldMs,
    };
  } finally {
    await browser.close();
  }
}

const describe = (r) => `${r.backend} ${r.mode} ${r.tets} tets: ${r.fps.toFixed(1)} fps (${r.drawn.toFixed(1)} drawn/s, ` +
  `${r.frames} frames over ${r.span.toFixed(1)} s in ${r.rounds} ${r.rounds > 1 ? 'solves' : 'window'}), longest frame ` +
  `${r.longest.toFixed(0)} ms, median ${r.median.toFixed(0)} ms, longest draw ${r.longestDraw.toFixed(0)} ms; ${r.fields} ` +
  `fields taken in ${r.fieldMs.toFixed(0)} ms; canvas ${r.canvas.width}×${r.canvas.height}${r.software ? ' (software)' : ''}`;

const argv = process.argv.slice(2);
const server = spawn(process.execPath, ['scripts/serve.mjs', 'www'], { env: { ...process.env, PORT: '18650' } });
const base = await new Promise((resolve) => server.stdout.on('data', (d) => {
  const m = String(d).match(/http:\/\/localhost:\d+\//);
  if (m) resolve(m[0]);
}));
try {
  if (argv[0] === '--table') {
    const out = argv[1];
    if (!out) throw new Error('--table needs an output file');
    const rows = [];
    // The default views, and the glyphs at every face node (the placement's cap: what must still draw at 30 fps).
    const runs = [['solving', ''], ['orbiting', ''], ['orbiting-paused', ''], ['orbiting', '#v=1&model=cad-part&place=all']];
    for (const backend of ['webgl2', 'webgpu']) {
      for (const [mode, fragment] of runs) {
        const r = await measure(base, backend, fragment, mode, mode === 'orbiting-paused' ? 5 : 60);
        console.log(describe(r));
        const views = fragment ? 'glyphs at every face node (capped)' : 'default';
        rows.push(`| ${r.backend} | ${r.mode} | ${views} | ${r.fps.toFixed(1)} | ${r.drawn.toFixed(1)} | ${r.median.toFixed(0)} | ` +
          `${r.longest.toFixed(0)} | ${r.frames} over ${r.span.toFixed(1)} s (${r.rounds} ${r.rounds > 1 ? 'solves' : 'window'}) | ` +
          `${r.canvas.width}×${r.canvas.height}${r.software ? ', software' : ''} |`);
      }
    }
    const cpu = os.cpus();
    const version = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', args: ['--no-sandbox'] })
      .then(async (b) => { const v = b.version(); await b.close(); return v; });
    const doc = [
      '# Frame rate of the page',
      '',
      `Generated by \`node scripts/fps-web.mjs --table ${out}\` (after \`bash scripts/build-web.sh\`) on ` +
        `${new Date().toISOString().slice(0, 10)}: ${cpu.length} × ${cpu[0] ? cpu[0].model.trim() : 'unknown CPU'}, ` +
        `${(os.totalmem() / 2 ** 30).toFixed(0)} GiB, ${os.type()} ${os.release()}, headless Chromium ${version} ` +
        `(no GPU: WebGL2 through SwiftShader, WebGPU on SwiftShader's Vulkan), a ${vw}×${vh} window, the default model ` +
        'with the default views.',
      '',
      `\`solving\`: the field re-initialized ${process.env.ROUNDS || 5} times, frames counted from the click to ` +
        'convergence (the solver runs in ' +
        'its worker beside the page); `orbiting`: the same while the camera turns every frame; `orbiting-paused`: the ' +
        'camera turning with the solver paused (what the renderer alone sustains). Frames are requestAnimationFrame ' +
        'callbacks; the page draws only when something shown changed, so `drawn/s` is below `fps` while solving. With ' +
        'software rendering the canvas draws at most 380,000 pixels, a quarter of that while the view moves (the ' +
        'canvas column gives the size at the end of the run).',
      '',
      '| backend | mode | views | fps | drawn/s | median frame ms | longest frame ms | frames | canvas pixels |',
      '|---|---|---|---|---|---|---|---|---|',
      ...rows,
      '',
    ];
    fs.writeFileSync(out, doc.join('\n'));
    console.log(`wrote ${out}`);
  } else {
    const [backend = 'webgl2', fragment = '', mode = 'solving', secondsArg = '5', file] = argv;
    console.log(describe(await measure(base, backend, fragment, mode, Number(secondsArg), file)));
  }
} finally {
  server.kill();
}
