// Unit tests of the viewer's pure modules (client-web/camera.js, flythrough.js, rolling.js) in
// Node, no browser: the camera convention, the fly-through's bounds and rotation rates.

import assert from 'node:assert/strict';
import { test } from 'node:test';
import { FlyCamera, forward, right, wrapYaw } from '../../client-web/camera.js';
import { Flythrough } from '../../client-web/flythrough.js';
import { RateGate, Rolling } from '../../client-web/rolling.js';

const near = (a, b, eps = 1e-9) => Math.abs(a - b) <= eps;

test('camera convention: yaw 0 looks -Z, +90 looks -X, pitch + looks up', () => {
  const f0 = forward(0, 0);
  assert.ok(near(f0[0], 0) && near(f0[1], 0) && near(f0[2], -1));
  const f90 = forward(90, 0);
  assert.ok(near(f90[0], -1) && near(f90[2], 0, 1e-12));
  assert.ok(forward(0, 30)[1] > 0.49);
  const r0 = right(0);
  assert.ok(near(r0[0], 1) && near(r0[1], 0) && near(r0[2], 0));  // right-handed, Y up
});

test('W moves along the view, A/D strafe, Shift is faster, pitch is clamped', () => {
  const c = new FlyCamera();
  c.set({ pos: [0, 10, 0], yaw: 90, pitch: 0, fov: 60 });
  c.speed = 10;
  c.held.add('KeyW');
  assert.equal(c.tick(0.5), true);
  assert.ok(near(c.pose.pos[0], -5, 1e-9) && near(c.pose.pos[2], 0, 1e-9), `pos ${c.pose.pos}`);
  c.held.clear();
  c.held.add('KeyD');
  c.shift = true;
  c.tick(0.1);  // yaw 90: right is -Z... (cos 90, 0, -sin 90) = (0, 0, -1)
  assert.ok(near(c.pose.pos[2], -4, 1e-9), `pos ${c.pose.pos}`);
  c.held.clear();
  assert.equal(c.tick(0.1), false, 'nothing held, nothing changes');
  c.look(0, -500);
  c.tick(0.01);
  assert.equal(c.pose.pitch, 89);
  assert.equal(wrapYaw(190), -170);
  assert.equal(wrapYaw(-180), -180);
});

test('wheel changes speed within limits', () => {
  const c = new FlyCamera();
  const s0 = c.speed;
  c.wheel(-1);
  assert.ok(c.speed > s0);
  for (let i = 0; i < 200; i++) c.wheel(1);
  assert.equal(c.speed, 0.5);
});

test('camera stays inside the grown scene bounds', () => {
  const c = new FlyCamera();
  c.setBounds({ min: [-10, 0, -10], max: [10, 5, 10] }, 20);
  c.set({ pos: [1000, -50, 0], yaw: 0, pitch: 0, fov: 60 });
  assert.equal(c.pose.pos[0], 30);
  assert.equal(c.pose.pos[1], -2);
});

test('fly-through: closed 60 s loop inside the bounds, rotation 10..270 deg/s, deterministic', () => {
  const bounds = { min: [-50, 0, -40], max: [50, 20, 40] };
  const a = new Flythrough(bounds), b = new Flythrough(bounds);
  const p0 = a.at(0).pos, p60 = a.at(60).pos;
  assert.ok(Math.hypot(p0[0] - p60[0], p0[2] - p60[2]) < 1e-6, 'the position loop closes');
  let minRate = Infinity, maxRate = 0;
  for (let t = 0; t < 60; t += 0.05) {
    const c = a.at(t);
    assert.deepEqual(c, b.at(t));
    assert.ok(Math.abs(c.pos[0]) <= 50 * 0.75 + 1e-9 && Math.abs(c.pos[2]) <= 40 * 0.75 + 1e-9, `pos ${c.pos}`);
    assert.ok(c.pos[1] > bounds.min[1] && c.pos[1] < bounds.max[1]);
    assert.ok(c.yaw >= -180 && c.yaw < 180 && Math.abs(c.pitch) < 89.9);
    const rate = Math.abs(a.yawAt(t + 0.05) - a.yawAt(t)) / 0.05;
    minRate = Math.min(minRate, rate);
    maxRate = Math.max(maxRate, rate);
  }
  assert.ok(minRate >= 10 && maxRate <= 270, `yaw rate ${minRate.toFixed(1)}..${maxRate.toFixed(1)} deg/s`);
  const speeds = [];
  for (let t = 0; t < 60; t += 1) {
    const q0 = a.positionAt(t), q1 = a.positionAt(t + 0.1);
    speeds.push(Math.hypot(q1[0] - q0[0], q1[2] - q0[2]) / 0.1);
  }
  const mean = speeds.reduce((s, v) => s + v, 0) / speeds.length;
  assert.ok(speeds.every((v) => Math.abs(v - mean) / mean < 0.1), 'constant horizontal speed');
});

test('scenic fly-through looks where it goes', () => {
  const f = new Flythrough({ min: [-50, 0, -50], max: [50, 20, 50] }, { scenic: true });
  const t = 10, c = f.at(t), p1 = f.positionAt(t + 0.25);
  const dir = forward(c.yaw, 0);
  const mv = [p1[0] - c.pos[0], p1[2] - c.pos[2]];
  const cos = (dir[0] * mv[0] + dir[2] * mv[1]) / Math.hypot(...mv);
  assert.ok(cos > 0.99, `cos ${cos}`);
});

test('rolling window rates', () => {
  const r = new Rolling(1000);
  r.start = 0;
  for (let i = 0; i < 30; i++) r.add(2000 + i * 33, 100);
  assert.ok(Math.abs(r.rate(3000) - 30) < 1e-9);
  assert.ok(Math.abs(r.sumRate(3000) - 3000) < 1e-9);
  assert.equal(r.mean(3000), 100);
  assert.equal(r.rate(5000), 0);
  assert.ok(Number.isNaN(r.mean(5000)));
});

test('rate gate: 30 Hz from a jittery 60 Hz loop, never faster, restarts after idle', () => {
  const period = 1000 / 30;
  const run = (ticks) => {
    const g = new RateGate(period, period / 4);
    return ticks.filter((t) => g.open(t) && (g.pass(t), true));
  };
  // Ticks 16 or 17 ms apart (a browser's timer): every second tick passes, 30 a second.
  const ticks = Array.from({ length: 600 }, (_, i) => Math.floor(i * 1000 / 60));
  const sent = run(ticks);
  assert.equal(sent.length, 300);
  assert.ok(sent.every((t, i) => i === 0 || t - sent[i - 1] >= 32 && t - sent[i - 1] <= 34));
  // Bunched ticks (a late one followed by an early one) never make it faster on average.
  const bunched = Array.from({ length: 600 }, (_, i) => i * 1000 / 60 + (i % 3 === 1 ? 15 : 0));
  const b = run(bunched);
  for (let i = 1; i < b.length; i++) assert.ok(b[i] - b[0] >= i * period - period / 4 - 1e-9);
  // A slow loop (10 Hz) sends on every tick; after an idle spell the first tick sends.
  assert.equal(run([0, 100, 200, 300]).length, 4);
  const g = new RateGate(period, period / 4);
  g.pass(0);
  assert.ok(!g.open(20) && g.open(26));
  g.pass(5000);
  assert.ok(!g.open(5020) && g.open(5026));
});
