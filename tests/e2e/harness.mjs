// harness.mjs: what the e2e tests need around the page: a real canopy-server process on a free
// loopback port (start / stop / restart on the same port), Debian's Chromium through
// playwright-core (never a downloaded browser), screenshots under tests/artifacts/e2e/, and
// small picture statistics. Node 18+.

import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
export const repoRoot = path.resolve(here, '../..');
export const artifacts = path.join(repoRoot, 'tests/artifacts/e2e');
export const serverBinary = process.env.CANOPY_SERVER
  ? path.resolve(process.env.CANOPY_SERVER)
  : path.join(repoRoot, 'build/bin/canopy-server');
export const sceneFile = path.join(here, 'scene-40.json');
export const chromiumPath = process.env.CANOPY_CHROMIUM || '/usr/bin/chromium';

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.unref();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

/** A canopy-server child process. Output goes to tests/artifacts/e2e/server-N.log. */
export class CanopyServer {
  constructor({ port, args = [] }) {
    this.port = port;
    this.args = args;
    this.proc = null;
    this.runs = 0;
    this.exit = null;
  }

  get url() { return `http://127.0.0.1:${this.port}/`; }

  async start(timeoutMs = 90000) {
    if (!fs.existsSync(serverBinary)) throw new Error(`canopy-server not built: ${serverBinary}`);
    this.runs++;
    const logPath = path.join(artifacts, `server-${this.runs}.log`);
    const log = fs.openSync(logPath, 'w');
    const argv = ['--host', '127.0.0.1', '--port', String(this.port), '--scene', sceneFile,
      '--web-root', path.join(repoRoot, 'client-web'), ...this.args];
    this.proc = spawn(serverBinary, argv, { cwd: repoRoot, stdio: ['ignore', log, log] });
    fs.closeSync(log);
    this.exit = new Promise((resolve) => this.proc.once('exit', (code, signal) => resolve({ code, signal })));
    this.exited = null;
    this.exit.then((e) => { this.exited = e; });
    const deadline = Date.now() + timeoutMs;
    while (Date.now() < deadline) {
      if (this.exited) {
        throw new Error(`canopy-server exited early (${JSON.stringify(this.exited)}); log:\n${tail(logPath)}`);
      }
      // 200 "ok", or 503 "full" when a viewer already took the only slot (--max-sessions 1)
      this.lastProbe = await probe(this.port, '/healthz');
      if (this.lastProbe === 'ok' || this.lastProbe === 'full') return;
      await sleep(200);
    }
    await this.stop();
    throw new Error(`canopy-server did not answer /healthz within ${timeoutMs} ms (last probe: ${this.lastProbe}); log:\n${tail(logPath)}`);
  }

  /** SIGTERM (the server says bye and closes with 1001), SIGKILL after 10 s. */
  async stop() {
    if (!this.proc || this.exited) return this.exited;
    this.proc.kill('SIGTERM');
    const killer = setTimeout(() => this.proc.kill('SIGKILL'), 10000);
    const e = await this.exit;
    clearTimeout(killer);
    return e;
  }
}

/** GET /healthz on a fresh connection (no keep-alive pool): its JSON `status`, or what went wrong. */
function probe(port, urlPath, timeoutMs = 2000) {
  return new Promise((resolve) => {
    const req = http.get({ host: '127.0.0.1', port, path: urlPath, agent: false, timeout: timeoutMs }, (res) => {
      let body = '';
      res.setEncoding('utf8');
      res.on('data', (d) => { body += d; });
      res.on('end', () => {
        try { resolve(JSON.parse(body).status || `HTTP ${res.statusCode}`); } catch { resolve(`HTTP ${res.statusCode}`); }
      });
    });
    req.on('timeout', () => { req.destroy(); resolve('timeout (connected, no answer)'); });
    req.on('error', (e) => resolve(e.code || e.message));
  });
}

function tail(file, n = 30) {
  try { return fs.readFileSync(file, 'utf8').split('\n').slice(-n).join('\n'); } catch { return ''; }
}

export const CHROMIUM_ARGS = Object.freeze([
  '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-quic',
  '--no-first-run', '--disable-component-update', '--disable-sync',
]);

/** Headless Chromium with a fresh profile; returns {context, page, close()}. */
export async function launchBrowser({ width = 960, height = 600 } = {}) {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'canopy-e2e-profile-'));
  const context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: chromiumPath,
    headless: true,
    args: [...CHROMIUM_ARGS],
    viewport: { width, height },
    deviceScaleFactor: 1,
  });
  const page = context.pages()[0] || (await context.newPage());
  return {
    context,
    page,
    async close() {
      await context.close();
      fs.rmSync(userDataDir, { recursive: true, force: true });
    },
  };
}

let shotIndex = 0;
export async function screenshot(page, name) {
  const file = path.join(artifacts, `${String(++shotIndex).padStart(2, '0')}-${name}.png`);
  await page.screenshot({ path: file });
  return file;
}

export function resetArtifacts() {
  fs.rmSync(artifacts, { recursive: true, force: true });
  fs.mkdirSync(artifacts, { recursive: true });
}

/** Mean, standard deviation and number of distinct values of a grayscale snapshot. */
export function pictureStats(px) {
  const mean = px.reduce((s, v) => s + v, 0) / px.length;
  const variance = px.reduce((s, v) => s + (v - mean) ** 2, 0) / px.length;
  return { mean, std: Math.sqrt(variance), distinct: new Set(px).size };
}

/** Mean absolute difference of two equally sized grayscale snapshots (0..255). */
export function pictureDiff(a, b) {
  if (a.length !== b.length) throw new Error('snapshots differ in size');
  let d = 0;
  for (let i = 0; i < a.length; i++) d += Math.abs(a[i] - b[i]);
  return d / a.length;
}
