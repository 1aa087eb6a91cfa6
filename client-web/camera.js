// camera.js: the viewer's free-fly camera. Pose = {pos:[x,y,z], yaw, pitch, fov} in the Canopy
// convention (metres, Y up; yaw 0 looks toward -Z, +90 toward -X; pitch + looks up; fov vertical).
// FlyCamera integrates held keys / look deltas each tick and says whether the pose changed.
// It knows nothing about sockets or the DOM. Single-threaded (main thread).

export const MAX_PITCH = 89;
const DEG = Math.PI / 180;

export function clonePose(p) {
  return { pos: [p.pos[0], p.pos[1], p.pos[2]], yaw: p.yaw, pitch: p.pitch, fov: p.fov };
}

export function posesEqual(a, b) {
  return !!a && !!b && a.pos[0] === b.pos[0] && a.pos[1] === b.pos[1] && a.pos[2] === b.pos[2] &&
    a.yaw === b.yaw && a.pitch === b.pitch && a.fov === b.fov;
}

/** Unit view direction for yaw/pitch in degrees. */
export function forward(yaw, pitch) {
  const y = yaw * DEG, p = pitch * DEG;
  return [-Math.sin(y) * Math.cos(p), Math.sin(p), -Math.cos(y) * Math.cos(p)];
}

/** Unit right vector (horizontal) for yaw in degrees. */
export function right(yaw) {
  const y = yaw * DEG;
  return [Math.cos(y), 0, -Math.sin(y)];
}

export function wrapYaw(d) {
  let r = d % 360;
  if (r >= 180) r -= 360;
  if (r < -180) r += 360;
  return r;
}

const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));

/** Keys that move the camera: code -> [forward, right, up]. */
export const MOVE_KEYS = Object.freeze({
  KeyW: [1, 0, 0], ArrowUp: [1, 0, 0], KeyS: [-1, 0, 0], ArrowDown: [-1, 0, 0],
  KeyA: [0, -1, 0], ArrowLeft: [0, -1, 0], KeyD: [0, 1, 0], ArrowRight: [0, 1, 0],
  KeyE: [0, 0, 1], Space: [0, 0, 1], KeyQ: [0, 0, -1], KeyC: [0, 0, -1],
});

export class FlyCamera {
  constructor() {
    this.pose = { pos: [0, 10, 0], yaw: 0, pitch: 0, fov: 60 };
    this.speed = 8;          // m/s, wheel changes it
    this.boost = 4;          // Shift multiplier
    this.held = new Set();   // KeyboardEvent.code values
    this.shift = false;
    this.lookDx = 0;         // accumulated degrees since the last tick
    this.lookDy = 0;
    this.touchMove = [0, 0]; // [forward, right] in -1..1 from a two-finger drag
    this.bounds = null;      // {min, max} expanded scene bounds, or null
  }

  /** Limit the camera to the scene bounds grown by `margin` metres on each side (and above). */
  setBounds(bounds, margin = 60) {
    if (!bounds) { this.bounds = null; return; }
    const span = Math.max(bounds.max[1] - bounds.min[1], 10);
    this.bounds = {
      min: [bounds.min[0] - margin, bounds.min[1] - 2, bounds.min[2] - margin],
      max: [bounds.max[0] + margin, bounds.max[1] + Math.max(margin, span * 3), bounds.max[2] + margin],
    };
  }

  set(pose) { this.pose = clonePose(pose); this.clampPose(); }

  look(dxDeg, dyDeg) { this.lookDx += dxDeg; this.lookDy += dyDeg; }

  moving() {
    for (const k of this.held) if (k in MOVE_KEYS) return true;
    return this.touchMove[0] !== 0 || this.touchMove[1] !== 0;
  }

  /** Advance by dt seconds; true when the pose changed. */
  tick(dt) {
    const before = clonePose(this.pose);
    const p = this.pose;
    p.yaw = wrapYaw(p.yaw - this.lookDx);
    p.pitch = clamp(p.pitch - this.lookDy, -MAX_PITCH, MAX_PITCH);
    this.lookDx = this.lookDy = 0;
    let f = this.touchMove[0], r = this.touchMove[1], u = 0;
    for (const k of this.held) {
      const m = MOVE_KEYS[k];
      if (m) { f += m[0]; r += m[1]; u += m[2]; }
    }
    if (f || r || u) {
      const v = this.speed * (this.shift ? this.boost : 1) * dt;
      const fw = forward(p.yaw, p.pitch), rt = right(p.yaw);
      for (let i = 0; i < 3; i++) p.pos[i] += v * (f * fw[i] + r * rt[i] + (i === 1 ? u : 0));
    }
    this.clampPose();
    return !posesEqual(before, p);
  }

  clampPose() {
    const p = this.pose;
    for (let i = 0; i < 3; i++) {
      const lo = this.bounds ? this.bounds.min[i] : -1e5, hi = this.bounds ? this.bounds.max[i] : 1e5;
      p.pos[i] = clamp(p.pos[i], lo, hi);
    }
    p.pitch = clamp(p.pitch, -MAX_PITCH, MAX_PITCH);
    p.fov = clamp(p.fov, 10, 120);
  }

  /** Wheel: each notch multiplies the speed by 1.25 (up = faster). */
  wheel(notches) {
    this.speed = clamp(this.speed * Math.pow(1.25, -notches), 0.5, 400);
  }
}
