// A small static file server for the demo (no dependencies). Serves www/ (or the folder given) on the first free
// port from PORT (default 8080) and prints the URL. It makes the page cross-origin isolated (COOP/COEP), which the
// threaded solver needs (shared WebAssembly memory); `--no-isolation` leaves those two headers out (the page then
// solves on one thread, or a static host's service-worker shim, www/isolation-sw.js, supplies them).
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const args = process.argv.slice(2);
const isolation = !args.includes('--no-isolation');
const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', args.find((a) => !a.startsWith('--')) || 'www');
const types = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8', '.wasm': 'application/wasm', '.json': 'application/json',
  '.png': 'image/png', '.svg': 'image/svg+xml', '.mesh': 'text/plain; charset=utf-8',
};

// The page's policy as headers too (a meta tag cannot say frame-ancestors).
// The threaded solver's workers start from blob: URLs (wasm-bindgen-rayon), hence worker-src.
const securityHeaders = {
  'content-security-policy': "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; style-src 'self'; " +
    "img-src 'self' data: blob:; worker-src 'self' blob:; frame-ancestors 'none'",
  'referrer-policy': 'no-referrer',
  'x-content-type-options': 'nosniff',
  ...(isolation ? {
    'cross-origin-opener-policy': 'same-origin',
    'cross-origin-embedder-policy': 'require-corp',
    'cross-origin-resource-policy': 'same-origin',
  } : {}),
};

function serve(req, res) {
  let rel;
  try {
    rel = decodeURIComponent(new URL(req.url, 'http://localhost').pathname);
  } catch {
    res.writeHead(400, securityHeaders).end('bad request');
    return;
  }
  // A NUL byte is no file name (and makes the file system calls throw).
  if (rel.includes('\0')) {
    res.writeHead(400, securityHeaders).end('bad request');
    return;
  }
  if (rel.endsWith('/')) rel += 'index.html';
  const file = path.resolve(root, '.' + rel);
  if (!file.startsWith(root + path.sep)) {
    res.writeHead(403, securityHeaders).end('forbidden');
    return;
  }
  fs.readFile(file, (err, data) => {
    if (err) {
      res.writeHead(404, { ...securityHeaders, 'content-type': 'text/plain' }).end('not found');
      return;
    }
    res.writeHead(200, {
      ...securityHeaders,
      'content-type': types[path.extname(file)] || 'application/octet-stream',
      'cache-control': 'no-cache',
    });
    res.end(data);
  });
}

// Whatever a request does, it gets an answer and the server stays up.
const server = http.createServer((req, res) => {
  try {
    serve(req, res);
  } catch (e) {
    if (!res.headersSent) res.writeHead(500, securityHeaders);
    res.end('server error');
    console.error(`${req.method} ${JSON.stringify(req.url)}: ${e && e.message ? e.message : e}`);
  }
});
server.on('clientError', (e, socket) => {
  if (socket.writable) socket.end('HTTP/1.1 400 Bad Request\r\n\r\n');
});

let port = Number(process.env.PORT || 8080);
server.on('error', (e) => {
  if (e.code === 'EADDRINUSE' && port < 65535) {
    port += 1;
    server.listen(port, '127.0.0.1');
  } else {
    console.error(e.message);
    process.exit(1);
  }
});
server.on('listening', () => console.log(`crossframe demo: http://localhost:${port}/`));
server.listen(port, '127.0.0.1');
