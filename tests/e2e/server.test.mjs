// The demo's static server (scripts/serve.mjs): hostile requests get an answer and leave it running; it serves the
// page with its security headers.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import net from 'node:net';

let server;
let port;

before(async () => {
  server = spawn(process.execPath, ['scripts/serve.mjs', 'www'], { env: { ...process.env, PORT: '18500' } });
  port = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('server did not start')), 10000);
    server.stdout.on('data', (d) => {
      const m = String(d).match(/http:\/\/localhost:(\d+)\//);
      if (m) { clearTimeout(timer); resolve(Number(m[1])); }
    });
    server.on('exit', (code) => reject(new Error(`server exited with ${code}`)));
  });
});

after(() => {
  if (server) server.kill();
});

// The status line of a raw request (the path is sent as written, not normalized by a client library).
function rawStatus(path) {
  return new Promise((resolve, reject) => {
    const socket = net.connect(port, '127.0.0.1', () => socket.write(`GET ${path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n`));
    let text = '';
    socket.on('data', (d) => { text += d; });
    socket.on('end', () => resolve(text.split('\r\n')[0]));
    socket.on('error', reject);
  });
}

test('hostile paths get an answer and the server stays up', async () => {
  for (const [path, status] of [
    ['/%00', 400], ['/index.html%00.js', 400], ['/%E0%A4%A', 400], ['/../../etc/passwd', 404],
    ['/..%2f..%2fetc%2fpasswd', 403], ['/%2e%2e/%2e%2e/etc/passwd', 404], ['/no-such-file', 404],
  ]) {
    const line = await rawStatus(path);
    assert.match(line, new RegExp(`^HTTP/1.1 ${status} `), `${path}: ${line}`);
  }
  assert.equal(server.exitCode, null, 'the server exited');
  const res = await fetch(`http://127.0.0.1:${port}/`);
  assert.equal(res.status, 200);
});

test('the page comes with its security headers', async () => {
  const res = await fetch(`http://127.0.0.1:${port}/index.html`);
  assert.equal(res.status, 200);
  assert.match(res.headers.get('content-security-policy') || '', /frame-ancestors 'none'/);
  assert.equal(res.headers.get('referrer-policy'), 'no-referrer');
  assert.equal(res.headers.get('x-content-type-options'), 'nosniff');
  assert.match(res.headers.get('content-type') || '', /^text\/html/);
  // Cross-origin isolation, for the threaded solver's shared memory (docs/page.md, "Threads").
  assert.equal(res.headers.get('cross-origin-opener-policy'), 'same-origin');
  assert.equal(res.headers.get('cross-origin-embedder-policy'), 'require-corp');
  assert.match(res.headers.get('content-security-policy') || '', /worker-src 'self' blob:/);
});

test('seeded random request targets all get an answer and never escape the served folder (scripts/fuzz-server.mjs)', async () => {
  const run = spawn(process.execPath, ['scripts/fuzz-server.mjs', '--seconds', '5', '--seed', '3']);
  let out = '';
  run.stdout.on('data', (d) => { out += d; });
  run.stderr.on('data', (d) => { out += d; });
  const code = await new Promise((resolve) => run.on('exit', resolve));
  assert.equal(code, 0, out);
  assert.match(out, /no failure/);
});
