// `npm run bench:web`: the native benchmark's solves in headless Chromium, in the benchmark page's worker
// (www/bench-worker.js), on one thread and on one per core (`--threads 1,2,…` for other counts; more than one uses
// the threaded build, served cross-origin isolated).
// Meshes default to ../shared/meshes/tets/{sphere_19k,sphere_101k,sphere_196k}.mesh.gz and fandisk_20k.mesh.
import { chromium } from 'playwright-core';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import os from 'node:os';

// With --hexdom: the hex-dominant mesher (parameterization + mesher, in the page's wasm) on the native `bench hexdom`
// suite at cells of half a mean edge (`--cell F` for another factor): the shared tet meshes, the built-in models and
// the shared CAD surfaces at 20k tets.
// With --tetra: the tetrahedralizer on ../shared/meshes/surfaces/{sphere,fandisk,bunny,rockerarm}.obj at 20k and 100k.
const shared = path.resolve('..', 'shared', 'meshes', 'tets');
const surfaces = path.resolve('..', 'shared', 'meshes', 'surfaces');
const args = process.argv.slice(2);
const solver = args.includes('--paper') ? 'paper' : 'default';
const tetra = args.includes('--tetra');
const hexdom = args.includes('--hexdom');
// --out FILE.md: the tables also written as a page that says where, when and how they were made.
const outAt = args.indexOf('--out');
const outFile = outAt >= 0 ? args[outAt + 1] : null;
if (outAt >= 0 && !(outFile && outFile.endsWith('.md'))) {
  console.error('--out takes a Markdown file name (FILE.md)');
  process.exit(2);
}
const unknown = args.filter((a) => a.startsWith('--') && !['--paper', '--tetra', '--cold', '--hexdom', '--cell', '--out', '--threads'].includes(a));
if (unknown.length) {
  console.error(`unknown option ${unknown[0]} (options: --paper, --tetra, --cold, --hexdom, --cell F, --threads N,M, --out FILE.md)`);
  process.exit(2);
}
// --threads 1,2: the thread counts to run (default: 1 and the machine's cores; the tetrahedralizer and the mesher run
// on the first only).
const threadsAt = args.indexOf('--threads');
const threadCounts = threadsAt >= 0 ? String(args[threadsAt + 1]).split(',').map(Number)
  : [...new Set([1, Math.min(16, os.cpus().length)])];
if (!threadCounts.every((t) => Number.isInteger(t) && t >= 1 && t <= 16)) {
  console.error(`--threads takes thread counts from 1 to 16 separated by commas, not ${args[threadsAt + 1]}`);
  process.exit(2);
}
const printed = [];
const log = (line) => {
  console.log(line);
  printed.push(line);
};
const cellAt = args.indexOf('--cell');
const cell = cellAt >= 0 ? Number(args[cellAt + 1]) : 0.5;
if (!(cell >= 0.25 && cell <= 8)) {
  console.error(`--cell takes a number of mean edge lengths from 0.25 to 8, not ${args[cellAt + 1]}`);
  process.exit(2);
}
// Without --cold, an untimed solve of the built-in ball runs first (see www/bench-worker.js `warmUp`).
const cold = args.includes('--cold');
const optionValues = new Set([cellAt, outAt, threadsAt].filter((i) => i >= 0).map((i) => i + 1));
let meshes = args.filter((a, i) => !a.startsWith('--') && !optionValues.has(i));
if (meshes.length === 0 && hexdom) {
  meshes = ['fandisk_20k.mesh', 'sphere_19k.mesh.gz', 'bunny_20k.mesh', 'rockerarm_20k.mesh']
    .map((m) => path.join(shared, m))
    .concat(['mambo_m1.obj', 'mambo_s5.obj', 'cube_cyl.obj', 'box_min_pcyls.obj'].map((m) => path.join(surfaces, m)))
    .filter((m) => fs.existsSync(m))
    // The built-in surfaces, as shipped in assets/ (the generator's output, checked by a test).
    .concat(['cad-part.obj', 'block-with-hole.obj', 'rounded-box.obj'].map((m) => path.resolve('assets', m)));
} else if (meshes.length === 0 && tetra) {
  meshes = ['sphere.obj', 'fandisk.obj', 'bunny.obj', 'rockerarm.obj']
    .map((m) => path.join(surfaces, m)).filter((m) => fs.existsSync(m));
} else if (meshes.length === 0) {
  meshes = ['sphere_19k.mesh.gz', 'sphere_101k.mesh.gz', 'sphere_196k.mesh.gz', 'fandisk_20k.mesh']
    .map((m) => path.join(shared, m)).filter((m) => fs.existsSync(m));
}
if (meshes.length === 0) {
  console.error('no meshes given and ../shared/meshes/tets is not there');
  process.exit(1);
}

const server = spawn(process.execPath, ['scripts/serve.mjs', 'www'], { env: { ...process.env, PORT: '18600' } });
const base = await new Promise((resolve, reject) => {
  server.stdout.on('data', (d) => {
    const m = String(d).match(/http:\/\/localhost:\d+\//);
    if (m) resolve(m[0]);
  });
  server.on('exit', (code) => reject(new Error(`server exited with ${code}`)));
});
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
});
try {
  const page = await browser.newPage();
  await page.route('**/bench-mesh/*', (route) => {
    const wanted = decodeURIComponent(route.request().url().split('/').pop());
    const file = meshes.find((m) => path.basename(m) === wanted);
    route.fulfill({ body: fs.readFileSync(file), contentType: 'application/octet-stream' });
  });
  // The benchmark page with `threads` solver threads; resolves to the threads its worker actually uses.
  const open = async (threads) => {
    await page.goto(`${base}bench.html?threads=${threads}`);
    await page.waitForFunction(() => window.benchmarkReady === true);
    const used = await page.evaluate(() => window.benchmarkThreads);
    if (used.count !== threads) throw new Error(`asked for ${threads} threads, the page uses ${used.count}: ${used.note}`);
  };
  await open(threadCounts[0]);
  if (tetra) {
    log(`Tetrahedralizer, ${threadCounts[0]} thread(s):`);
    log('');
    log('| surface | target | tets | s (wasm) | inverted | min / max dihedral | volume error | features kept |');
    log('|---|---|---|---|---|---|---|---|');
    for (const m of meshes) {
      const name = path.basename(m);
      for (const n of [20000, 100000]) {
        const r = await page.evaluate(([u, t]) => window.benchmarkTetra(u, t), [`${base}bench-mesh/${encodeURIComponent(name)}`, n]);
        const q = r.quality;
        log(`| ${name} | ${n} | ${q.tets} | ${r.seconds.toFixed(2)} | ${q.inverted_tets} | ` +
          `${q.min_dihedral_degrees.toFixed(1)}° / ${q.max_dihedral_degrees.toFixed(1)}° | ` +
          `${(100 * q.volume_error).toFixed(3)}% | ${(100 * q.feature_length_kept).toFixed(1)}% |`);
      }
    }
    process.exitCode = 0;
  }
  if (hexdom) {
    log(`Hex-dominant meshes, ${threadCounts[0]} thread(s):`);
    log('');
    log(`| model | tets | cell | s (wasm) | hexahedra | pyramids | tetrahedra | hex volume | SJ min | volume vs tets | valid |`);
    log('|---|---|---|---|---|---|---|---|---|---|---|');
    for (const m of meshes) {
      const name = path.basename(m);
      const r = await page.evaluate(([s, c]) => window.benchmarkHexdom(s, c), [`${base}bench-mesh/${encodeURIComponent(name)}`, cell]);
      log(`| ${name} | ${r.tets} | ${r.size.toPrecision(4)} | ${r.seconds.toFixed(2)} | ${r.hexahedra} | ${r.pyramids} | ` +
        `${r.tetrahedra} | ${(100 * r.hexVolumeShare).toFixed(1)}% | ${r.minScaledJacobian.toFixed(2)} | ` +
        `${(100 * r.volumeError).toFixed(2)}% | ${r.valid ? 'yes' : 'NO'} |`);
    }
    meshes = [];
  }
  // The page's solver preset (`SolverParams::paper()` under `--paper`).
  const preset = solver === 'paper' ? 'paper' : undefined;
  if (tetra) meshes = [];
  if (meshes.length) {
    log(`| mesh | solver | threads | tets | face nodes | read s | init s | L-BFGS s | total s | iterations | evaluations | ms/eval | E_f | singular edges | parameterization + cubes s |`);
    log('|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|');
  }
  const warmUps = [];
  for (const [k, threads] of (meshes.length ? threadCounts : []).entries()) {
    if (k > 0) await open(threads);
    if (!cold) warmUps.push(`${threads}: ${(await page.evaluate((p) => window.warmUp(p), preset)).toFixed(2)} s`);
    for (let i = 0; i < meshes.length; i++) {
      const name = path.basename(meshes[i]);
      const r = await page.evaluate(([url, p]) => window.benchmark(url, p), [`${base}bench-mesh/${encodeURIComponent(name)}`, preset]);
      log(`| ${name} | ${solver} | ${threads} | ${r.tets} | ${r.faceNodes} | ${r.readSeconds.toFixed(2)} | ${r.initSeconds.toFixed(2)} | ` +
        `${r.lbfgsSeconds.toFixed(2)} | ${r.totalSeconds.toFixed(2)} | ${r.iterations} | ${r.evaluations} | ` +
        `${r.msPerEvaluation.toFixed(1)} | ${r.energy.toFixed(2)} | ${r.singularEdges} | ${r.parameterizeSeconds.toFixed(2)} |`);
    }
  }
  if (warmUps.length) {
    log('');
    log(`(warm-up: the built-in ball solved untimed first, by threads: ${warmUps.join(', ')})`);
  }
  if (outFile) {
    const cpu = os.cpus();
    const doc = [
      '# Browser benchmarks',
      '',
      `Generated by \`node scripts/bench-web.mjs ${args.join(' ')}\` (after \`bash scripts/build-web.sh\`) on ` +
        `${new Date().toISOString().slice(0, 10)}: ${cpu.length} × ${cpu[0] ? cpu[0].model.trim() : 'unknown CPU'}, ` +
        `${(os.totalmem() / 2 ** 30).toFixed(0)} GiB, ${os.type()} ${os.release()}, headless Chromium ${browser.version()}, ` +
        'WebAssembly in a worker on the threads given per row (more than one: the threaded build, shared memory, the ' +
        'page cross-origin isolated). Times vary with the machine\'s load; compare runs made in the same minutes.',
      '',
      ...printed,
      '',
    ];
    fs.writeFileSync(outFile, doc.join('\n'));
    console.log(`wrote ${outFile}`);
  }
} finally {
  await browser.close();
  server.kill();
}
