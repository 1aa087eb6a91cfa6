// flythrough.js: a client-side version of the thesis test drive (GREMM thesis 6.2): a closed,
// seeded loop around the scene centre flown in 60 s at constant speed, tied to the clock, a few
// metres above the lowest ground; rotation independent of motion, its rate easing between random
// levels of 10..270 deg/s. The "scenic" variant looks along the path instead (kinder to people).
// The ground height is not known to the client (the welcome only gives bounds), so the altitude
// is relative to scene.bounds.min.y. Pure computation; build one per welcome.

const TAU = Math.PI * 2;

function mulberry32(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

// Centripetal Catmull-Rom point between p1 and p2 (2-D, [x, z]).
function catmullRom(p0, p1, p2, p3, u) {
  const d = (a, b) => Math.max(Math.sqrt(Math.hypot(b[0] - a[0], b[1] - a[1])), 1e-6);
  const t0 = 0, t1 = t0 + d(p0, p1), t2 = t1 + d(p1, p2), t3 = t2 + d(p2, p3);
  const t = t1 + (t2 - t1) * u;
  const lerp = (a, b, ta, tb) => {
    const w = (t - ta) / (tb - ta);
    return [a[0] + (b[0] - a[0]) * w, a[1] + (b[1] - a[1]) * w];
  };
  const a1 = lerp(p0, p1, t0, t1), a2 = lerp(p1, p2, t1, t2), a3 = lerp(p2, p3, t2, t3);
  const b1 = lerp(a1, a2, t0, t2), b2 = lerp(a2, a3, t1, t3);
  return lerp(b1, b2, t1, t2);
}

export class Flythrough {
  /** bounds: welcome.scene.bounds; options: {seed, duration (s), scenic (bool), fov}. */
  constructor(bounds, { seed = 2003, duration = 60, scenic = false, fov = 60 } = {}) {
    this.duration = duration;
    this.scenic = scenic;
    this.fov = fov;
    const rnd = mulberry32(seed);
    const cx = (bounds.min[0] + bounds.max[0]) / 2, cz = (bounds.min[2] + bounds.max[2]) / 2;
    const rx = Math.min(150, 0.75 * (bounds.max[0] - bounds.min[0]) / 2);
    const rz = Math.min(150, 0.75 * (bounds.max[2] - bounds.min[2]) / 2);
    const n = 9, ctrl = [];
    for (let i = 0; i < n; i++) {
      const a = (TAU * (i + (rnd() - 0.5) * 0.5)) / n, r = 0.55 + 0.45 * rnd();
      ctrl.push([cx + Math.cos(a) * rx * r, cz + Math.sin(a) * rz * r]);
    }
    this.samples = [];
    const per = 48;
    for (let i = 0; i < n; i++) {
      const q = (k) => ctrl[(i + k + n) % n];
      for (let s = 0; s < per; s++) this.samples.push(catmullRom(q(-1), q(0), q(1), q(2), s / per));
    }
    this.samples.push(this.samples[0]);
    this.cum = [0];
    for (let i = 1; i < this.samples.length; i++) {
      const a = this.samples[i - 1], b = this.samples[i];
      this.cum.push(this.cum[i - 1] + Math.hypot(b[0] - a[0], b[1] - a[1]));
    }
    const height = bounds.max[1] - bounds.min[1];
    this.baseY = bounds.min[1] + Math.min(Math.max(0.3 * height, 3), 20);
    this.buildYaw(rnd);
  }

  // Yaw rate levels, log-uniform in [12.5, 248] deg/s, eased every 1.5..5 s; integrated into a
  // table at 100 Hz for one loop (later loops continue from the end value).
  buildYaw(rnd) {
    const lo = Math.log(12.5), hi = Math.log(248), sign = rnd() < 0.5 ? -1 : 1;
    const dt = 0.01, steps = Math.ceil(this.duration / dt);
    let level0 = Math.exp(lo + (hi - lo) * rnd()), level1 = Math.exp(lo + (hi - lo) * rnd());
    let segStart = 0, segLen = 1.5 + 3.5 * rnd(), yaw = 360 * rnd() - 180;
    this.yawTable = new Float64Array(steps + 1);
    for (let i = 0; i <= steps; i++) {
      const t = i * dt;
      if (t - segStart > segLen) {
        segStart = t; segLen = 1.5 + 3.5 * rnd();
        level0 = level1; level1 = Math.exp(lo + (hi - lo) * rnd());
      }
      const u = (t - segStart) / segLen, e = u * u * (3 - 2 * u);
      this.yawTable[i] = yaw;
      yaw += sign * (level0 + (level1 - level0) * e) * dt;
    }
    this.yawStep = dt;
  }

  positionAt(t) {
    const len = this.cum[this.cum.length - 1];
    const s = (((t / this.duration) % 1 + 1) % 1) * len;
    let lo = 0, hi = this.cum.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (this.cum[mid] <= s) lo = mid; else hi = mid; }
    const w = (s - this.cum[lo]) / Math.max(this.cum[hi] - this.cum[lo], 1e-9);
    const a = this.samples[lo], b = this.samples[hi];
    const y = this.baseY + 2.5 + 2.5 * Math.sin((TAU * t) / 13);  // 3..8 m band analogue
    return [a[0] + (b[0] - a[0]) * w, y, a[1] + (b[1] - a[1]) * w];
  }

  yawAt(t) {
    if (this.scenic) {
      const a = this.positionAt(t), b = this.positionAt(t + 0.25);
      return (Math.atan2(-(b[0] - a[0]), -(b[2] - a[2])) * 180) / Math.PI;
    }
    const loops = Math.floor(t / this.duration), tl = t - loops * this.duration;
    const last = this.yawTable[this.yawTable.length - 1] - this.yawTable[0];
    const i = Math.min(Math.floor(tl / this.yawStep), this.yawTable.length - 2);
    const w = tl / this.yawStep - i;
    return this.yawTable[i] + (this.yawTable[i + 1] - this.yawTable[i]) * w + loops * last;
  }

  /** Camera pose at t seconds since the start. */
  at(t) {
    const pitch = -6 + 8 * Math.sin((TAU * t) / 17) + 3 * Math.sin((TAU * t) / 7.3);
    let yaw = this.yawAt(t) % 360;
    if (yaw >= 180) yaw -= 360;
    if (yaw < -180) yaw += 360;
    return { pos: this.positionAt(t), yaw, pitch: this.scenic ? -4 : pitch, fov: this.fov };
  }
}
