// main.js: the Canopy browser viewer. Wires the Session (network + decode), FlyCamera and
// Flythrough (camera), Hud (numbers + graph) and the DOM controls together.
//
// Page parameters (query string, all optional): server=ws://host:port/ws (default: this page's
// host, path /ws), token=ACCESS_TOKEN, fps=TARGET, mode=impostor|true, hud=0,
// scale=0.1..1 (render resolution relative to the window; the Resolution control sets it too).
// Camera updates go out at most CAMERA_HZ times a second while the pose changes, none while it
// is still. Test hooks: window.canopy (state, stats, metrics, camera, welcome, errors, loop,
// snapshot()).

import { Session, fitInside } from './session.js';
import { FlyCamera, MOVE_KEYS, clonePose, posesEqual } from './camera.js';
import { Flythrough } from './flythrough.js';
import { Hud } from './hud.js';
import { RateGate } from './rolling.js';

const CAMERA_HZ = 30;
const TICK_MS = 1000 / 60;
const HUD_MS = 250;
const MAX_DPR = 2;

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const wsUrl = params.get('server') ||
  `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;

const view = $('view');
const ctx = view.getContext('2d', { alpha: true });
const cam = new FlyCamera();
const hud = new Hud();
let resolutionScale = Math.min(Math.max(Number(params.get('scale')) || 1, 0.1), 1);
let userMovedCamera = false;   // keep the user's pose across reconnects
let fly = null;                // {path, start} while the fly-through plays
let lastSent = null;
const sendGate = new RateGate(1000 / CAMERA_HZ, TICK_MS / 2);
// The camera loop's own counts, so tests can judge the sender against the ticks the page really
// ran (a starved page ticks less often than TICK_MS): ticks while live with a pose that differs
// from the last one sent, and of those, the ticks that sent it.
const loop = { moving: 0, sent: 0 };
let firstFrameDrawn = false;
let lastFrameAt = 0;

// ------------------------------------------------------------------ sizing

function cssSize() {
  return [Math.max(1, view.clientWidth || innerWidth), Math.max(1, view.clientHeight || innerHeight)];
}

/** Render size to ask for: the canvas size in device pixels times the resolution scale. */
function wantedSize() {
  const dpr = Math.min(devicePixelRatio || 1, MAX_DPR);
  const [w, h] = cssSize();
  return [Math.max(16, Math.round(w * dpr * resolutionScale)), Math.max(16, Math.round(h * dpr * resolutionScale))];
}

function fitCanvas() {
  const dpr = Math.min(devicePixelRatio || 1, MAX_DPR);
  const [w, h] = cssSize();
  const bw = Math.round(w * dpr), bh = Math.round(h * dpr);
  if (view.width !== bw || view.height !== bh) { view.width = bw; view.height = bh; }
}

const session = new Session({ url: wsUrl, token: params.get('token') || '', size: wantedSize });

let resizeTimer = 0;
function requestSize() {
  clearTimeout(resizeTimer);
  resizeTimer = setTimeout(() => {
    if (!session.welcome) return;
    const L = session.welcome.limits;
    const [w, h] = fitInside(wantedSize(), L.max_width, L.max_height, L.min_width, L.min_height);
    const e = session.effective;
    if (e && e.width === w && e.height === h) return;
    session.applySettings({ width: w, height: h });
  }, 250);
}

new ResizeObserver(() => { fitCanvas(); requestSize(); }).observe(view);
fitCanvas();

// ------------------------------------------------------------------ drawing

function drawBitmap(bitmap) {
  fitCanvas();
  const cw = view.width, ch = view.height;
  const s = Math.max(cw / bitmap.width, ch / bitmap.height);  // cover: fill, crop the excess
  const dw = bitmap.width * s, dh = bitmap.height * s;
  ctx.imageSmoothingQuality = 'high';
  ctx.drawImage(bitmap, (cw - dw) / 2, (ch - dh) / 2, dw, dh);
}

session.addEventListener('frame', (e) => {
  drawBitmap(e.detail.bitmap);
  e.detail.bitmap.close();
  lastFrameAt = performance.now();
  if (!firstFrameDrawn) { firstFrameDrawn = true; showState(); }
});

// ------------------------------------------------------------------ connection state

const STATE_TEXT = {
  idle: 'Idle', connecting: 'Connecting…', live: 'Live', server_full: 'Server full',
  disconnected: 'Disconnected', failed: 'Cannot connect',
};

function retryIn() {
  const s = Math.max(0, (session.retryAt - performance.now()) / 1000);
  return s < 0.05 ? 'retrying now' : `retrying in ${s.toFixed(1)} s`;
}

function showState() {
  const st = session.state;
  const pill = $('conn');
  pill.dataset.state = st;
  let pillText = STATE_TEXT[st] || st;
  if (st === 'live' && session.welcome) pillText = `Live · ${session.welcome.scene.instances} trees`;
  $('conn-text').textContent = pillText;
  const ov = $('overlay');
  const waiting = st === 'live' && !firstFrameDrawn;
  ov.dataset.state = waiting ? 'connecting' : st;
  view.style.opacity = st === 'live' || st === 'connecting' ? '1' : '0.45';
  let title = STATE_TEXT[st] || st, detail = session.stateDetail || '';
  if (waiting) { title = 'Waiting for the first frame…'; detail = session.welcome ? session.welcome.server : ''; }
  if (st === 'connecting') detail = `${wsUrl}${detail ? ` · ${detail}` : ''}`;
  if (st === 'server_full') detail = `All viewer slots are taken · ${retryIn()}`;
  if (st === 'disconnected') detail = `${session.stateDetail} · ${retryIn()}`;
  $('ov-title').textContent = title;
  $('ov-detail').textContent = detail;
  $('ov-retry').hidden = !(st === 'disconnected' || st === 'server_full' || st === 'failed');
}

session.addEventListener('state', () => {
  if (session.state !== 'live') firstFrameDrawn = false;
  showState();
});

session.addEventListener('welcome', (e) => {
  const w = e.detail.welcome;
  cam.setBounds(w.scene.bounds);
  if (!userMovedCamera) cam.set(w.spawn);
  lastSent = userMovedCamera ? null : clonePose(cam.pose);  // re-send a user pose at once
  if (fly) fly.path = new Flythrough(w.scene.bounds, { scenic: fly.path.scenic, fov: w.spawn.fov });
  syncControls(w);
  requestSize();
  const f = Number(params.get('fps')), m = params.get('mode');
  if (session.connects === 1) {
    if (f) applyTargetFps(f);
    if (m === 'true' || m === 'impostor') applyMode(m);
  }
  showState();
});

session.addEventListener('servererror', (e) => toast(e.detail.error));
session.addEventListener('bye', (e) => {
  const b = e.detail.bye;
  if (b.reason !== 'shutdown' && b.reason !== 'server_full') {
    toast({ code: b.reason, message: b.message || `server closed the session (${b.code})` });
  }
});

function toast(err) {
  const box = $('toasts');
  const t = document.createElement('div');
  t.className = 'toast';
  const b = document.createElement('b');
  b.textContent = err.code;
  t.append(b, document.createTextNode(err.message || ''));
  if (err.field) {
    const f = document.createElement('span');
    f.className = 'field';
    f.textContent = ` (${err.field})`;
    t.append(f);
  }
  box.append(t);
  while (box.children.length > 4) box.firstChild.remove();
  setTimeout(() => { t.classList.add('out'); setTimeout(() => t.remove(), 600); }, err.fatal ? 15000 : 8000);
}

// ------------------------------------------------------------------ controls

const fpsInput = $('c-fps'), fpsOut = $('c-fps-out');
const qInput = $('c-quality'), qOut = $('c-quality-out');
const trueInput = $('c-true');

function syncControls(w) {
  const L = w.limits, eff = session.effective;
  fpsInput.min = String(Math.ceil(L.min_target_fps));
  fpsInput.max = String(Math.floor(Math.min(L.max_target_fps, 120)));
  qInput.min = String(L.min_quality);
  qInput.max = String(L.max_quality);
  const fps = session.wanted.target_fps ?? eff.target_fps;
  fpsInput.value = String(Math.round(fps));
  fpsOut.textContent = `${Math.round(fps)} fps`;
  qInput.value = String(session.wanted.quality ?? eff.quality);
  qOut.textContent = qInput.value;
  trueInput.checked = (session.wanted.mode ?? eff.mode) === 'true';
}

let fpsTimer = 0;
function applyTargetFps(v) {
  const L = session.welcome ? session.welcome.limits : { min_target_fps: 1, max_target_fps: 240 };
  v = Math.min(Math.max(Math.round(v), Math.ceil(L.min_target_fps)), Math.floor(L.max_target_fps));
  fpsInput.value = String(v);
  fpsOut.textContent = `${v} fps`;
  clearTimeout(fpsTimer);
  fpsTimer = setTimeout(() => session.applySettings({ target_fps: v }), 120);
}
function applyMode(mode) {
  trueInput.checked = mode === 'true';
  session.applySettings({ mode });
}

fpsInput.addEventListener('input', () => applyTargetFps(Number(fpsInput.value)));
let qTimer = 0;
qInput.addEventListener('input', () => {
  qOut.textContent = qInput.value;
  clearTimeout(qTimer);
  qTimer = setTimeout(() => session.applySettings({ quality: Number(qInput.value) }), 150);
});
trueInput.addEventListener('change', () => applyMode(trueInput.checked ? 'true' : 'impostor'));
$('c-res').addEventListener('change', (e) => { resolutionScale = Number(e.target.value) || 1; requestSize(); });
$('c-fly').addEventListener('click', () => toggleFly(false));
$('c-help').addEventListener('click', () => toggleHelp());
$('help-close').addEventListener('click', () => toggleHelp(false));
$('ov-retry').addEventListener('click', () => session.retryNow());

function toggleHelp(show) {
  const h = $('help');
  h.hidden = show === undefined ? !h.hidden : !show;
}

function toggleFly(scenic) {
  if (fly && fly.path.scenic === scenic) { stopFly(); return; }
  if (!session.welcome) return;
  const w = session.welcome;
  fly = { path: new Flythrough(w.scene.bounds, { scenic, fov: cam.pose.fov }), start: performance.now() };
  userMovedCamera = true;
  $('fly-badge').hidden = false;
  $('fly-badge').textContent = scenic ? 'Fly-through · gentle' : 'Fly-through · thesis 6.2';
  $('c-fly').classList.add('on');
  $('c-fly').textContent = '■ Stop';
}
function resetCamera() {
  if (!session.welcome) return;
  if (fly) stopFly();
  cam.set(session.welcome.spawn);
  userMovedCamera = true;
}
function stopFly() {
  fly = null;
  $('fly-badge').hidden = true;
  $('c-fly').classList.remove('on');
  $('c-fly').textContent = '▶ Fly-through';
}

// ------------------------------------------------------------------ input

const isFormControl = (t) => t instanceof HTMLElement && t.matches('input, select, textarea, button');

addEventListener('keydown', (e) => {
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  cam.shift = e.shiftKey;
  if (e.key === '?') { toggleHelp(); e.preventDefault(); return; }
  if (e.code === 'Escape') { toggleHelp(false); return; }
  if (isFormControl(e.target) && (e.code.startsWith('Arrow') || e.code === 'Space' || e.code === 'Enter')) return;
  if (e.code in MOVE_KEYS) {
    cam.held.add(e.code);
    if (fly) stopFly();
    userMovedCamera = true;
    e.preventDefault();
    return;
  }
  if (e.repeat) return;
  switch (e.code) {
    case 'KeyF': toggleFly(false); break;
    case 'KeyG': toggleFly(true); break;
    case 'KeyT': applyMode(trueInput.checked ? 'impostor' : 'true'); break;
    case 'BracketLeft': applyTargetFps(Number(fpsInput.value) - 5); break;
    case 'BracketRight': applyTargetFps(Number(fpsInput.value) + 5); break;
    case 'KeyH': document.body.classList.toggle('hud-hidden'); break;
    case 'KeyR': resetCamera(); break;
    default: return;
  }
  e.preventDefault();
});
addEventListener('keyup', (e) => { cam.held.delete(e.code); cam.shift = e.shiftKey; });
addEventListener('blur', () => { cam.held.clear(); cam.shift = false; });

const pointers = new Map();  // pointerId -> {x, y}
function degPerPixel() { return cam.pose.fov / Math.max(view.clientHeight, 1); }

view.addEventListener('pointerdown', (e) => {
  if (e.pointerType === 'mouse' && e.button !== 0) return;
  view.setPointerCapture(e.pointerId);
  pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
  view.classList.add('dragging');
  view.focus();
});
view.addEventListener('pointermove', (e) => {
  if (document.pointerLockElement === view) {
    cam.look(e.movementX * 0.15, e.movementY * 0.15);
    userMovedCamera = true;
    if (fly) stopFly();
    return;
  }
  const p = pointers.get(e.pointerId);
  if (!p) return;
  const dx = e.clientX - p.x, dy = e.clientY - p.y;
  p.x = e.clientX; p.y = e.clientY;
  if (fly) stopFly();
  userMovedCamera = true;
  if (pointers.size === 1) {
    const k = degPerPixel();
    cam.look(dx * k, dy * k);
  } else {  // two fingers: drag to move (up = forward), sideways = strafe
    const clamp1 = (v) => Math.max(-1, Math.min(1, v));
    cam.touchMove = [clamp1(cam.touchMove[0] - dy / 40), clamp1(cam.touchMove[1] + dx / 40)];
  }
});
function endPointer(e) {
  pointers.delete(e.pointerId);
  if (pointers.size < 2) cam.touchMove = [0, 0];
  if (!pointers.size) view.classList.remove('dragging');
}
view.addEventListener('pointerup', endPointer);
view.addEventListener('pointercancel', endPointer);
view.addEventListener('dblclick', () => { if (view.requestPointerLock) view.requestPointerLock(); });
view.addEventListener('wheel', (e) => {
  e.preventDefault();
  cam.wheel(Math.sign(e.deltaY));
}, { passive: false });

// ------------------------------------------------------------------ the loop

let lastTick = performance.now();
setInterval(() => {
  const now = performance.now();
  const dt = Math.min((now - lastTick) / 1000, 0.1);
  lastTick = now;
  if (fly) cam.set(fly.path.at((now - fly.start) / 1000));
  else cam.tick(dt);
  if (session.state !== 'live') return;
  if (posesEqual(cam.pose, lastSent)) return;
  loop.moving++;
  if (sendGate.open(now) && session.sendCamera(cam.pose)) {
    sendGate.pass(now);
    lastSent = clonePose(cam.pose);
    loop.sent++;
  }
}, TICK_MS);

setInterval(() => {
  hud.update({
    live: session.state === 'live', metrics: session.metrics(), stats: session.stats,
    effective: session.effective, camera: cam.pose, speed: cam.speed * (cam.shift ? cam.boost : 1),
  });
  const modeBadge = $('mode-badge');
  const mode = session.stats ? session.stats.mode : session.effective && session.effective.mode;
  modeBadge.hidden = session.state !== 'live' || !mode;
  modeBadge.textContent = mode === 'true' ? 'True geometry' : 'Impostors';
  modeBadge.classList.toggle('true', mode === 'true');
  document.body.classList.toggle('offline', session.state !== 'live');
  if (session.state !== 'live') showState();
}, HUD_MS);

setTimeout(() => $('hint').classList.add('faded'), 12000);
if (resolutionScale !== 1) {
  const sel = $('c-res');
  if (![...sel.options].some((o) => Number(o.value) === resolutionScale)) {
    sel.add(new Option(`${Math.round(resolutionScale * 100)} %`, String(resolutionScale)));
  }
  sel.value = String(resolutionScale);
}
if (params.get('hud') === '0') document.body.classList.add('hud-hidden');
addEventListener('pagehide', () => session.close());

// ------------------------------------------------------------------ test hooks

/** A small grayscale copy of the view (w x h, 0..255) for picture comparisons in tests. */
function snapshot(w = 32, h = 24) {
  const c = document.createElement('canvas');
  c.width = w; c.height = h;
  const g = c.getContext('2d', { willReadFrequently: true });
  g.drawImage(view, 0, 0, w, h);
  const d = g.getImageData(0, 0, w, h).data;
  const out = new Array(w * h);
  for (let i = 0; i < w * h; i++) out[i] = Math.round(0.2126 * d[4 * i] + 0.7152 * d[4 * i + 1] + 0.0722 * d[4 * i + 2]);
  return out;
}

window.canopy = {
  get state() { return session.state; },
  get stateDetail() { return session.stateDetail; },
  get stats() { return session.stats; },
  get metrics() { return session.metrics(); },
  get camera() { return clonePose(cam.pose); },
  get welcome() { return session.welcome; },
  get effective() { return session.effective ? { ...session.effective } : null; },
  get errors() { return session.errors.slice(); },
  get connects() { return session.connects; },
  get flying() { return !!fly; },
  get lastFrameAt() { return lastFrameAt; },
  get loop() {
    return { ...loop, pending: !posesEqual(cam.pose, lastSent), now: performance.now() };
  },
  snapshot,
  setTargetFps: applyTargetFps,
  setMode: applyMode,
  retryNow: () => session.retryNow(),
  session,
};

session.connect();
