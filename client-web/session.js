// session.js: one viewer's connection to canopy-server (protocol canopy.v1, protocol/SPEC.md).
// Owns the WebSocket, hello/welcome, camera seq numbers, acks, settings, ping, the decode
// pipeline (createImageBitmap; one decode at a time, only the newest waiting frame kept) and
// reconnects with exponential backoff. Emits events; draws nothing and reads no input.
//
//   const s = new Session({ url, token, size: () => [w, h] });
//   s.addEventListener('frame', (e) => draw(e.detail.bitmap));   // caller closes the bitmap
//   s.connect(); s.sendCamera(pose); s.applySettings({ target_fps: 30 });
//
// Events (CustomEvent.detail): state {state, detail}, welcome {welcome}, stats {stats},
// servererror {error}, frame {bitmap, header, bytes}, bye {bye}.
// States: idle, connecting, live, server_full, disconnected, failed (no retry).
// Main thread only (createImageBitmap decodes off it).

import * as cp from '/protocol/canopy-protocol.mjs';
import { Rolling } from './rolling.js';

const RETRY_BASE_MS = 500;
const RETRY_CAP_MS = 4000;
const CONNECT_TIMEOUT_MS = 5000;
const SILENCE_TIMEOUT_MS = 6000;   // stats come about once a second
const PING_EVERY_MS = 2000;
const HELLO_MAX = [1280, 800];     // before welcome the limits are unknown: ask modestly
const CLOSE_TEXT = {
  shutdown: 'the server shut down', idle_timeout: 'closed after being idle',
  error_limit: 'closed after too many errors', unauthorized: 'not authorized (token or origin)',
  hello_timeout: 'no hello in time', internal: 'server error',
};

export class Session extends EventTarget {
  constructor({ url, token = '', size = () => [800, 600], client = 'canopy-web/0.1' } = {}) {
    super();
    this.url = url;
    this.token = token;
    this.size = size;
    this.client = client;
    this.state = 'idle';
    this.stateDetail = '';
    this.ws = null;
    this.welcome = null;
    this.stats = null;            // last server stats message
    this.effective = null;        // effective settings: welcome.settings updated by stats / ours
    this.wanted = {};             // settings the user chose; re-sent after every welcome
    this.attempt = 0;
    this.retryAt = 0;
    this.retryTimer = 0;
    this.connects = 0;            // welcomes received, all connections
    this.errors = [];             // server errors, newest last (at most 50)
    this.lastBye = null;
    this.lastClose = null;
    this.resetCounters();
    this.recvWindow = new Rolling(2000);     // frames received
    this.drawWindow = new Rolling(2000);     // frames drawn
    this.bytesWindow = new Rolling(2000);    // bytes received (all messages)
    this.latencyWindow = new Rolling(2000);  // camera sent -> frame drawn, ms
  }

  resetCounters() {
    this.seq = 0;
    this.sentAt = new Map();      // camera seq -> performance.now() when sent
    this.decoding = false;
    this.pending = null;          // newest frame waiting for the decoder
    this.framesReceived = 0;
    this.framesDrawn = 0;
    this.framesSkipped = 0;       // replaced by a newer frame before decoding
    this.badFrames = 0;
    this.lastHeader = null;
    this.lastLatencyMs = NaN;
    this.rttMs = NaN;
    this.pingId = 0;
    this.lastMessageAt = 0;
  }

  setState(state, detail = '') {
    if (state === this.state && detail === this.stateDetail) return;
    this.state = state;
    this.stateDetail = detail;
    this.dispatchEvent(new CustomEvent('state', { detail: { state, detail } }));
  }

  emit(type, detail) { this.dispatchEvent(new CustomEvent(type, { detail })); }

  // ------------------------------------------------------------------ connection lifecycle

  connect() {
    clearTimeout(this.retryTimer);
    this.retryTimer = 0;
    this.closeSocket();
    this.resetCounters();
    this.welcome = null;
    this.setState('connecting', this.attempt ? `attempt ${this.attempt + 1}` : '');
    let ws;
    try {
      ws = new WebSocket(this.url, cp.SUBPROTOCOL);
    } catch (e) {
      this.setState('failed', `bad server address: ${e.message}`);
      return;
    }
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    const connectTimer = setTimeout(() => { if (this.ws === ws && !this.welcome) ws.close(); }, CONNECT_TIMEOUT_MS);
    ws.onopen = () => {
      if (this.ws !== ws) return;
      const [w, h] = fitInside(this.size(), HELLO_MAX[0], HELLO_MAX[1], 16, 16);
      this.safeSend(() => cp.hello({ width: w, height: h, token: this.token || undefined, client: this.client }));
      this.lastMessageAt = performance.now();
    };
    ws.onmessage = (ev) => { if (this.ws === ws) this.onMessage(ev.data); };
    ws.onclose = (ev) => {
      clearTimeout(connectTimer);
      if (this.ws === ws) this.onClose(ev);
    };
    ws.onerror = () => {};  // a close event always follows
    this.startTimers();
  }

  startTimers() {
    clearInterval(this.tickTimer);
    this.tickTimer = setInterval(() => this.tick(), 500);
  }

  tick() {
    const now = performance.now();
    if (this.state !== 'live' || !this.ws) return;
    if (now - this.lastMessageAt > SILENCE_TIMEOUT_MS) {
      this.closeSocket();
      this.scheduleRetry('disconnected', 'no data from the server for 6 s');
      return;
    }
    if (!this.lastPingAt || now - this.lastPingAt >= PING_EVERY_MS) {
      this.lastPingAt = now;
      this.safeSend(() => cp.ping({ id: ++this.pingId % 4294967296, t: now }));
    }
  }

  /** Stop for good (page unload, tests). */
  close() {
    clearTimeout(this.retryTimer);
    clearInterval(this.tickTimer);
    this.closeSocket(1000);
    this.setState('idle');
  }

  closeSocket(code = 1000) {
    const ws = this.ws;
    this.ws = null;
    if (ws && (ws.readyState === WebSocket.OPEN || ws.readyState === WebSocket.CONNECTING)) {
      try { ws.close(code); } catch { /* already closing */ }
    }
    if (this.pending) this.pending = null;
  }

  onClose(ev) {
    this.ws = null;
    this.lastClose = { code: ev.code, reason: ev.reason, at: Date.now() };
    const reason = (this.lastBye && this.lastBye.reason) || ev.reason || '';
    if (ev.code === cp.CloseCode.TRY_AGAIN_LATER || reason === 'server_full') {
      this.scheduleRetry('server_full', 'the server is at capacity');
    } else if (reason === 'version_unsupported') {
      this.setState('failed', 'this viewer speaks a protocol version the server does not');
    } else {
      const why = CLOSE_TEXT[reason] || (reason ? `closed: ${reason}` :
        this.welcome ? `connection lost (code ${ev.code})` : 'server unreachable');
      this.scheduleRetry('disconnected', why);
    }
    this.lastBye = null;
  }

  scheduleRetry(state, why) {
    const base = Math.min(RETRY_CAP_MS, RETRY_BASE_MS * 2 ** this.attempt);
    const delay = Math.round(base * (0.8 + 0.4 * Math.random()) + (state === 'server_full' ? 1500 : 0));
    this.attempt++;
    this.retryAt = performance.now() + delay;
    this.setState(state, why);
    clearTimeout(this.retryTimer);
    this.retryTimer = setTimeout(() => this.connect(), delay);
  }

  /** Skip the backoff wait. */
  retryNow() {
    if (this.state === 'live' || this.state === 'connecting') return;
    this.attempt = 0;
    this.connect();
  }

  safeSend(build) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) return false;
    let text;
    try {
      text = build();
    } catch (e) {
      this.recordError({ code: e.code || 'client', message: `not sent: ${e.message}`, fatal: false, local: true });
      return false;
    }
    this.ws.send(text);
    return true;
  }

  // ------------------------------------------------------------------ incoming

  onMessage(data) {
    const now = performance.now();
    this.lastMessageAt = now;
    if (typeof data === 'string') {
      this.bytesWindow.add(now, data.length);
      this.onText(data, now);
    } else {
      this.bytesWindow.add(now, data.byteLength);
      this.onBinary(data, now);
    }
  }

  onText(text, now) {
    const m = cp.parseServerMessage(text);
    if (!m.ok) {
      this.recordError({ code: 'bad_server_message', message: `${m.code}${m.field ? ` (${m.field})` : ''}: ${m.message}`, local: true });
      return;
    }
    const v = m.value;
    switch (m.type) {
      case 'welcome': this.onWelcome(v); break;
      case 'stats':
        this.stats = v;
        if (this.effective) Object.assign(this.effective, { width: v.width, height: v.height, mode: v.mode, ...(v.target_fps ? { target_fps: v.target_fps } : {}) });
        this.emit('stats', { stats: v });
        break;
      case 'error':
        this.recordError(v);
        if (v.code === 'server_full') this.setState('server_full', v.message);
        break;
      case 'pong':
        if (v.t !== undefined) this.rttMs = now - v.t;
        break;
      case 'bye':
        this.lastBye = v;
        this.emit('bye', { bye: v });
        break;
      default: break;
    }
  }

  onWelcome(w) {
    this.welcome = w;
    this.effective = { ...w.settings };
    this.attempt = 0;
    this.connects++;
    this.setState('live', w.session);
    this.emit('welcome', { welcome: w });
    this.resendWanted();
  }

  recordError(e) {
    const entry = { ...e, at: Date.now() };
    this.errors.push(entry);
    if (this.errors.length > 50) this.errors.shift();
    this.emit('servererror', { error: entry });
  }

  onBinary(buf, now) {
    const d = cp.decodeFrameHeader(buf);
    if (!d.ok) { this.badFrames++; return; }
    this.framesReceived++;
    this.recvWindow.add(now, 1);
    const frame = { buf, decoded: d, header: d.header, at: now };
    if (this.decoding) {
      if (this.pending) { this.framesSkipped++; this.ack(this.pending.header.frame_id); }
      this.pending = frame;
    } else {
      this.decode(frame);
    }
  }

  decode(frame) {
    this.decoding = true;
    const ws = this.ws;
    const blob = new Blob([cp.framePayload(frame.buf, frame.decoded)], { type: 'image/jpeg' });
    createImageBitmap(blob)
      .then((bitmap) => {
        if (this.ws !== ws) { bitmap.close(); return; }
        this.ack(frame.header.frame_id);
        this.onDrawn(frame);
        this.emit('frame', { bitmap, header: frame.header, bytes: frame.buf.byteLength });
      })
      .catch(() => {
        this.badFrames++;
        if (this.ws === ws) this.ack(frame.header.frame_id);
      })
      .finally(() => {
        this.decoding = false;
        if (this.ws !== ws) return;
        const next = this.pending;
        this.pending = null;
        if (next) this.decode(next);
      });
  }

  onDrawn(frame) {
    const now = performance.now();
    this.framesDrawn++;
    this.drawWindow.add(now, 1);
    this.lastHeader = frame.header;
    const sent = this.sentAt.get(frame.header.camera_seq);
    if (sent !== undefined) {
      this.lastLatencyMs = now - sent;
      this.latencyWindow.add(now, this.lastLatencyMs);
      for (const s of this.sentAt.keys()) if (s <= frame.header.camera_seq) this.sentAt.delete(s);
    }
  }

  ack(frameId) { this.safeSend(() => cp.ack(frameId)); }

  // ------------------------------------------------------------------ outgoing

  /** Send a camera pose; returns the seq used (0 when not connected). */
  sendCamera(pose) {
    if (this.state !== 'live') return 0;
    const seq = this.seq + 1;
    const t = performance.now();
    const ok = this.safeSend(() => cp.camera({ seq, t, pos: pose.pos, yaw: pose.yaw, pitch: pose.pitch, fov: pose.fov }));
    if (!ok) return 0;
    this.seq = seq;
    this.sentAt.set(seq, t);
    if (this.sentAt.size > 512) this.sentAt.delete(this.sentAt.keys().next().value);
    return seq;
  }

  /** Remember and send a settings change (values are fitted into welcome.limits). */
  applySettings(change) {
    Object.assign(this.wanted, change);
    this.sendSettings(change);
  }

  resendWanted() {
    const diff = {};
    for (const [k, v] of Object.entries(this.wanted)) if (this.effective[k] !== v) diff[k] = v;
    if ('width' in diff || 'height' in diff) { diff.width = this.wanted.width; diff.height = this.wanted.height; }
    if (Object.keys(diff).length) this.sendSettings(diff);
  }

  sendSettings(change) {
    if (!this.welcome || this.state !== 'live') return false;
    const fitted = fitSettings(change, this.welcome.limits);
    const ok = this.safeSend(() => cp.settings(fitted));
    if (ok) Object.assign(this.effective, fitted);
    return ok;
  }

  // ------------------------------------------------------------------ numbers for the HUD

  metrics(now = performance.now()) {
    return {
      fpsReceived: this.recvWindow.rate(now),
      fpsDrawn: this.drawWindow.rate(now),
      bytesPerSecond: this.bytesWindow.sumRate(now),
      latencyMs: this.latencyWindow.mean(now),
      lastLatencyMs: this.lastLatencyMs,
      rttMs: this.rttMs,
      framesReceived: this.framesReceived,
      framesDrawn: this.framesDrawn,
      framesSkipped: this.framesSkipped,
      badFrames: this.badFrames,
      seq: this.seq,
      lastSeq: this.lastHeader ? this.lastHeader.camera_seq : -1,
      lastFrameId: this.lastHeader ? this.lastHeader.frame_id : 0,
      frameMs: this.lastHeader ? (this.lastHeader.render_us + this.lastHeader.encode_us) / 1000 : NaN,
      refined: this.lastHeader ? !!(this.lastHeader.flags & cp.FrameFlags.REFINED) : false,
      trueGeometry: this.lastHeader ? !!(this.lastHeader.flags & cp.FrameFlags.TRUE_GEOMETRY) : false,
    };
  }
}

const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));

/** Scale [w, h] down (keeping the aspect) to fit max, then up to min; integers. */
export function fitInside([w, h], maxW, maxH, minW, minH) {
  let s = Math.min(1, maxW / w, maxH / h);
  w = Math.round(w * s); h = Math.round(h * s);
  return [clamp(w, minW, maxW), clamp(h, minH, maxH)];
}

export function fitSettings(change, limits) {
  const out = {};
  if (change.target_fps !== undefined) out.target_fps = clamp(change.target_fps, limits.min_target_fps, limits.max_target_fps);
  if (change.quality !== undefined) out.quality = Math.round(clamp(change.quality, limits.min_quality, limits.max_quality));
  if (change.mode !== undefined) out.mode = change.mode;
  if (change.width !== undefined || change.height !== undefined) {
    const [w, h] = fitInside([change.width, change.height], limits.max_width, limits.max_height, limits.min_width, limits.min_height);
    out.width = w; out.height = h;
  }
  return out;
}
