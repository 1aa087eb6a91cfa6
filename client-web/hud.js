// hud.js: the heads-up display. Hud.update(snapshot) writes the numbers (called ~4 Hz) and
// pushes one sample into the live graph (frame rate and latency, last 30 s). DOM only; it
// computes nothing about the stream itself. Main thread.

const $ = (id) => document.getElementById(id);
const SAMPLES = 120;

export function formatBytes(bps) {
  if (!Number.isFinite(bps)) return '–';
  const bits = bps * 8;
  if (bits >= 1e6) return `${(bits / 1e6).toFixed(1)} Mbit/s`;
  if (bits >= 1e3) return `${(bits / 1e3).toFixed(0)} kbit/s`;
  return `${bits.toFixed(0)} bit/s`;
}
const fmt = (v, digits = 1, unit = '') => (Number.isFinite(v) ? `${v.toFixed(digits)}${unit}` : '–');
const pct = (v, digits = 1) => (Number.isFinite(v) ? `${(v * 100).toFixed(digits)} %` : '–');

export class Hud {
  constructor() {
    this.el = {};
    for (const id of ['h-fps', 'h-target', 'h-lat', 'h-rtt', 'h-bw', 'h-frame', 'h-frame-parts', 'h-mode',
      'h-imp', 'h-imp-r', 'h-quality', 'h-quality-bar', 'h-fail', 'h-res', 'h-cam', 'h-view']) this.el[id] = $(id);
    this.graph = $('graph');
    this.fps = [];
    this.lat = [];
    this.target = 0;
  }

  set(id, text, cls) {
    const e = this.el[id];
    if (e.textContent !== text) e.textContent = text;
    if (cls !== undefined) e.className = cls;
  }

  /** s: {live, metrics (Session.metrics()), stats (server stats or null), effective, camera, speed}. */
  update(s) {
    const m = s.metrics, st = s.stats;
    const target = st && st.target_fps ? st.target_fps : (s.effective ? s.effective.target_fps : 0);
    this.target = target || 0;
    const fpsCls = !s.live ? '' : target && m.fpsReceived < target * 0.7 ? 'warn' : 'good';
    this.set('h-fps', s.live ? fmt(m.fpsReceived, 1) : '–', fpsCls);
    this.set('h-target', target ? `target ${Number(target.toFixed(1))} fps` : '');
    const lat = Number.isFinite(m.latencyMs) ? m.latencyMs : m.lastLatencyMs;
    this.set('h-lat', fmt(lat, 0, ' ms'), !Number.isFinite(lat) ? '' : lat > 250 ? 'bad' : lat > 120 ? 'warn' : 'good');
    this.set('h-rtt', Number.isFinite(m.rttMs) ? `rtt ${m.rttMs.toFixed(0)} ms` : '');
    this.set('h-bw', s.live ? formatBytes(m.bytesPerSecond) : '–');
    const frameMs = st && st.frame_ms ? st.frame_ms : m.frameMs;
    this.set('h-frame', fmt(frameMs, 1, ' ms'));
    this.set('h-frame-parts', st && (st.render_ms || st.encode_ms) ? `${fmt(st.render_ms, 1)} + ${fmt(st.encode_ms, 1)}` : '');
    const mode = st ? st.mode : s.effective ? s.effective.mode : '';
    this.set('h-mode', mode === 'true' ? 'true geometry' : mode ? 'impostors' : '–', mode === 'true' ? 'warn' : '');
    this.set('h-imp', st ? `${st.impostors_displayed} drawn` : '–');
    this.set('h-imp-r', st ? `${st.impostors_rendered} re-rendered` : '');
    this.set('h-quality', st ? st.scene_quality.toFixed(3) : '–');
    this.el['h-quality-bar'].style.width = st ? `${(st.scene_quality * 100).toFixed(0)}%` : '0';
    const fr = st ? st.failure_rate : NaN;
    this.set('h-fail', pct(fr, 2), !Number.isFinite(fr) ? '' : fr > 0.01 ? 'bad' : fr > 0.005 ? 'warn' : 'good');
    const res = st ? `${st.width}×${st.height}` : s.effective ? `${s.effective.width}×${s.effective.height}` : '–';
    this.set('h-res', res + (m.refined ? ' · still' : ''));
    const c = s.camera;
    this.set('h-cam', c ? c.pos.map((v) => v.toFixed(1)).join(', ') : '–');
    this.set('h-view', c ? `${c.yaw.toFixed(0)}° / ${c.pitch.toFixed(0)}° · ${s.speed.toFixed(1)} m/s` : '–');
    this.push(s.live ? m.fpsReceived : 0, s.live ? lat : NaN);
  }

  push(fps, lat) {
    this.fps.push(fps);
    this.lat.push(lat);
    if (this.fps.length > SAMPLES) { this.fps.shift(); this.lat.shift(); }
    this.draw();
  }

  draw() {
    const c = this.graph, dpr = window.devicePixelRatio || 1;
    const W = c.clientWidth || 288, H = c.clientHeight || 72;
    if (c.width !== Math.round(W * dpr)) { c.width = Math.round(W * dpr); c.height = Math.round(H * dpr); }
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, W, H);
    const top = 16, h = H - top - 4;
    const fpsMax = Math.max(10, this.target * 1.25, ...this.fps) * 1.05;
    const lats = this.lat.filter(Number.isFinite);
    const latMax = Math.max(50, ...lats) * 1.15;
    const x = (i) => W - (this.fps.length - 1 - i) * (W / (SAMPLES - 1));
    const yF = (v) => top + h - (v / fpsMax) * h;
    const yL = (v) => top + h - (v / latMax) * h;
    if (this.target) {  // target line
      g.strokeStyle = 'rgba(68, 209, 122, 0.35)';
      g.setLineDash([3, 4]);
      g.beginPath(); g.moveTo(0, yF(this.target)); g.lineTo(W, yF(this.target)); g.stroke();
      g.setLineDash([]);
    }
    if (this.fps.length > 1) {
      g.beginPath();
      this.fps.forEach((v, i) => (i ? g.lineTo(x(i), yF(v)) : g.moveTo(x(i), yF(v))));
      g.lineTo(x(this.fps.length - 1), top + h); g.lineTo(x(0), top + h); g.closePath();
      g.fillStyle = 'rgba(68, 209, 122, 0.14)'; g.fill();
      g.beginPath();
      this.fps.forEach((v, i) => (i ? g.lineTo(x(i), yF(v)) : g.moveTo(x(i), yF(v))));
      g.strokeStyle = '#44d17a'; g.lineWidth = 1.5; g.stroke();
      g.beginPath();
      let pen = false;
      this.lat.forEach((v, i) => {
        if (!Number.isFinite(v)) { pen = false; return; }
        if (pen) g.lineTo(x(i), yL(v)); else g.moveTo(x(i), yL(v));
        pen = true;
      });
      g.strokeStyle = '#f2b84b'; g.lineWidth = 1.25; g.stroke();
    }
    if (W < 240) return;  // narrow: no room beside the legend
    g.fillStyle = 'rgba(143, 163, 154, 0.9)';
    g.font = '10px ui-monospace, monospace';
    g.textAlign = 'right';
    g.fillText(`${fpsMax.toFixed(0)} fps · ${latMax.toFixed(0)} ms`, W - 6, 11);
  }
}
