// End-to-end test of the browser viewer (client-web/) against the real canopy-server, in
// Debian's headless Chromium (playwright-core). One server on a free loopback port with a small
// scene (scene-40.json: 40 trees of preset thesis-4k), one page; the steps run in order and each
// leaves a screenshot in tests/artifacts/e2e/. Run: tests/suites/e2e.sh (or `./canopy test`).

import assert from 'node:assert/strict';
import { after, before, describe, test } from 'node:test';
import {
  CanopyServer, freePort, launchBrowser, pictureDiff, pictureStats, resetArtifacts, screenshot,
} from './harness.mjs';

const VIEW = { width: 960, height: 600 };
const SCALE = 1 / 3;  // render 320x200: cheap on llvmpipe
const STEP_MS = 45000;

let server, browser, page;
const pageErrors = [];

const hook = (fn, arg) => page.evaluate(fn, arg);
/** page.waitForFunction that, on a timeout, says what the viewer was doing. */
async function waitFor(fn, arg, timeout = 15000) {
  try {
    await page.waitForFunction(fn, arg, { timeout, polling: 50 });
  } catch (e) {
    const where = await page.evaluate(() => window.canopy && JSON.stringify({
      state: window.canopy.state, detail: window.canopy.stateDetail, connects: window.canopy.connects,
      metrics: window.canopy.metrics, stats: window.canopy.stats, errors: window.canopy.errors,
    })).catch(() => 'page gone');
    throw new Error(`${e.message}\n  waiting for: ${fn}\n  viewer: ${where}`);
  }
}
const camera = () => hook(() => window.canopy.camera);
const metrics = () => hook(() => window.canopy.metrics);
const loop = () => hook(() => window.canopy.loop);
const snapshot = () => hook(() => window.canopy.snapshot(48, 30));
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const forward = (yaw, pitch) => {
  const y = (yaw * Math.PI) / 180, p = (pitch * Math.PI) / 180;
  return [-Math.sin(y) * Math.cos(p), Math.sin(p), -Math.cos(y) * Math.cos(p)];
};
const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

/** Wait until the page has sent its camera pose and drawn a frame rendered for it (echoed seq). */
async function settle() {
  await waitFor(() => {
    const m = window.canopy.metrics;
    return !window.canopy.loop.pending && m.lastSeq === m.seq;
  });
  await sleep(300);  // the refined still frame
}

describe('client-web against canopy-server', { timeout: 400000 }, () => {
  before(async () => {
    resetArtifacts();
    server = new CanopyServer({ port: await freePort(), args: ['--max-sessions', '1'] });
    await server.start();
    browser = await launchBrowser(VIEW);
    page = browser.page;
    page.on('pageerror', (e) => pageErrors.push(e.message));
  });

  after(async () => {
    if (browser) await browser.close();
    if (server) await server.stop();
  });

  test('connects and draws frames', { timeout: STEP_MS }, async () => {
    await page.goto(`${server.url}?scale=${SCALE.toFixed(4)}`);
    await waitFor(() => window.canopy && window.canopy.state === 'live', undefined, 20000);
    await waitFor(() => window.canopy.metrics.framesDrawn >= 1, undefined, 20000);
    const w = await hook(() => window.canopy.welcome);
    assert.equal(w.version, 1);
    assert.ok(w.scene.instances === 40, `scene has ${w.scene.instances} instances, want 40`);
    assert.match(await page.locator('#conn-text').innerText(), /^Live/);
    const eff = await hook(() => window.canopy.effective);
    await waitFor(() => window.canopy.stats !== null, undefined, 5000);
    const st = await hook(() => window.canopy.stats);
    assert.ok(st.width <= Math.ceil(VIEW.width * SCALE) + 1, `frame width ${st.width}`);
    assert.ok(Math.abs(st.width / st.height - VIEW.width / VIEW.height) < 0.05, `aspect ${st.width}x${st.height}`);
    assert.ok(eff.target_fps > 0);
    await screenshot(page, 'live');
  });

  test('a window resize asks the server for a matching frame size', { timeout: STEP_MS }, async () => {
    await page.setViewportSize({ width: 720, height: VIEW.height });
    await sleep(400);  // the viewer debounces resizes
    await page.locator('#view').focus();
    await page.keyboard.down('KeyD');
    await sleep(200);
    await page.keyboard.up('KeyD');
    const want = [Math.round(720 * SCALE), Math.round(VIEW.height * SCALE)];
    await waitFor((w) => window.canopy.effective.width === w[0] && window.canopy.effective.height === w[1], want, 5000);
    await waitFor((w) => window.canopy.stats.width === w[0] && window.canopy.stats.height === w[1], want, 8000);
    await settle();
    await screenshot(page, 'resized-720');
    await page.setViewportSize(VIEW);
    await sleep(400);
    await page.keyboard.down('KeyA');
    await sleep(200);
    await page.keyboard.up('KeyA');
    const back = [Math.round(VIEW.width * SCALE), Math.round(VIEW.height * SCALE)];
    await waitFor((w) => window.canopy.stats.width === w[0] && window.canopy.stats.height === w[1], back, 8000);
    await settle();
  });

  test('the picture is not a flat colour', { timeout: STEP_MS }, async () => {
    const s = pictureStats(await snapshot());
    assert.ok(s.std > 6, `picture std ${s.std.toFixed(2)} (flat?)`);
    assert.ok(s.distinct > 20, `only ${s.distinct} grey levels`);
  });

  test('W moves the camera forward and the picture follows', { timeout: STEP_MS }, async () => {
    await settle();
    const cam0 = await camera(), pic0 = await snapshot();
    const seq0 = (await metrics()).seq, loop0 = await loop();
    await page.locator('#view').focus();
    await page.keyboard.down('KeyW');
    await sleep(900);
    await page.keyboard.up('KeyW');
    await settle();
    const cam1 = await camera(), m = await metrics(), loop1 = await loop();
    const fw = forward(cam0.yaw, cam0.pitch);
    const along = [0, 1, 2].reduce((s, i) => s + (cam1.pos[i] - cam0.pos[i]) * fw[i], 0);
    assert.ok(along > 3, `moved ${along.toFixed(2)} m along the view direction`);
    // The sender is judged against the ticks the page ran, not the wall clock: a host busy with
    // the server ticks the page less often than 60 Hz. Camera updates keep to a 30 Hz schedule
    // (a tick up to half a tick early passes). Ticks keep to a 16.7 ms schedule too, so after a
    // late one the next comes early: at most four fall in one period, and at least every fourth
    // tick with a new pose sends. And never more than 30 a second of the page's clock.
    const sent = m.seq - seq0, moving = loop1.moving - loop0.moving;
    const elapsed = loop1.now - loop0.now, period = 1000 / 30;
    assert.equal(loop1.sent - loop0.sent, sent, 'every camera update is counted by the loop');
    assert.ok(sent >= 5, `only ${sent} camera updates while moving (${moving} ticks moved)`);
    assert.ok(sent >= Math.floor(moving / 4),
      `${sent} camera updates in ${moving} ticks with a new pose (want one per 30 Hz period)`);
    assert.ok(sent <= (elapsed + period / 4) / period + 1,
      `${sent} camera updates in ${elapsed.toFixed(0)} ms (want at most 30 Hz)`);
    assert.equal(m.lastSeq, m.seq, 'the newest frame echoes the newest camera');
    const diff = pictureDiff(pic0, await snapshot());
    assert.ok(diff > 2, `picture barely changed (${diff.toFixed(2)})`);
    await screenshot(page, 'after-forward');
  });

  test('no camera updates while still', { timeout: STEP_MS }, async () => {
    const seq0 = (await metrics()).seq;
    await sleep(700);
    assert.equal((await metrics()).seq, seq0);
  });

  test('mouse drag turns the camera and the picture follows', { timeout: STEP_MS }, async () => {
    const cam0 = await camera(), pic0 = await snapshot();
    await page.mouse.move(VIEW.width / 2, VIEW.height / 2);
    await page.mouse.down();
    await page.mouse.move(VIEW.width / 2 + 200, VIEW.height / 2 - 40, { steps: 12 });
    await page.mouse.up();
    await settle();
    const cam1 = await camera();
    let dyaw = cam1.yaw - cam0.yaw;
    if (dyaw > 180) dyaw -= 360;
    if (dyaw < -180) dyaw += 360;
    const expected = (-200 * cam0.fov) / VIEW.height;  // drag right = turn right = yaw down
    assert.ok(Math.abs(dyaw - expected) < 2, `yaw changed ${dyaw.toFixed(2)}, want ${expected.toFixed(2)}`);
    assert.ok(cam1.pitch > cam0.pitch, 'drag up looks up');
    const diff = pictureDiff(pic0, await snapshot());
    assert.ok(diff > 2, `picture barely changed (${diff.toFixed(2)})`);
    await screenshot(page, 'after-drag');
  });

  test('one-finger touch drag turns the camera', { timeout: STEP_MS }, async () => {
    const cdp = await browser.context.newCDPSession(page);
    const cam0 = await camera();
    const at = (x) => [{ x, y: VIEW.height / 2, id: 1 }];
    await cdp.send('Input.dispatchTouchEvent', { type: 'touchStart', touchPoints: at(400) });
    for (let x = 410; x <= 520; x += 10) {
      await cdp.send('Input.dispatchTouchEvent', { type: 'touchMove', touchPoints: at(x) });
    }
    await cdp.send('Input.dispatchTouchEvent', { type: 'touchEnd', touchPoints: [] });
    await cdp.detach();
    await settle();
    let dyaw = (await camera()).yaw - cam0.yaw;
    if (dyaw > 180) dyaw -= 360;
    if (dyaw < -180) dyaw += 360;
    assert.ok(dyaw < -5, `touch drag right turned yaw by ${dyaw.toFixed(2)}`);
  });

  test('target frame rate: the HUD shows the server taking it', { timeout: STEP_MS }, async () => {
    await page.locator('#c-fps').fill('7');
    await waitFor(() => window.canopy.stats && window.canopy.stats.target_fps === 7, undefined, 6000);
    await page.waitForFunction(() => document.getElementById('h-target').textContent === 'target 7 fps',
      undefined, { timeout: 3000 });
    assert.equal(await page.locator('#c-fps-out').innerText(), '7 fps');
    // keep the camera moving (gentle fly-through) and count what arrives
    await page.keyboard.press('KeyG');
    await sleep(3000);
    const m = await metrics();
    await screenshot(page, 'target-7fps');
    await page.keyboard.press('KeyG');
    assert.ok(m.fpsReceived > 0.5 && m.fpsReceived <= 7 * 1.3 + 1, `received ${m.fpsReceived.toFixed(2)} fps at target 7`);
    const hudFps = Number(await page.locator('#h-fps').innerText());
    assert.ok(hudFps <= 7 * 1.3 + 1.5, `HUD says ${hudFps} fps at target 7`);
    await page.locator('#c-fps').fill('20');
    await waitFor(() => window.canopy.stats.target_fps === 20, undefined, 6000);
  });

  test('true geometry toggle changes the mode the server reports', { timeout: STEP_MS }, async () => {
    await page.locator('#controls .switch').click();
    await waitFor(() => window.canopy.stats.mode === 'true', undefined, 6000);
    await page.waitForFunction(() => document.getElementById('h-mode').textContent === 'true geometry',
      undefined, { timeout: 3000 });
    await page.locator('#view').focus();
    await page.keyboard.down('KeyA');
    await sleep(300);
    await page.keyboard.up('KeyA');
    await settle();
    assert.ok((await metrics()).trueGeometry, 'frames carry the true-geometry flag');
    await screenshot(page, 'true-geometry');
    await page.locator('#controls .switch').click();
    await waitFor(() => window.canopy.stats.mode === 'impostor', undefined, 6000);
  });

  test('F plays the fly-through', { timeout: STEP_MS }, async () => {
    await page.locator('#view').focus();
    const cam0 = await camera(), m0 = await metrics();
    await page.keyboard.press('KeyF');
    await sleep(2500);
    const cam1 = await camera(), m1 = await metrics();
    assert.ok(await hook(() => window.canopy.flying));
    assert.ok(dist(cam0.pos, cam1.pos) > 1, 'the camera flies');
    assert.ok(m1.seq - m0.seq > 30, `${m1.seq - m0.seq} camera updates in 2.5 s`);
    assert.ok(m1.framesDrawn > m0.framesDrawn, 'frames keep coming');
    await screenshot(page, 'flythrough');
    await page.keyboard.press('KeyF');
    assert.equal(await hook(() => window.canopy.flying), false);
    await page.keyboard.press('KeyR');  // back to the spawn point
    const spawn = await hook(() => window.canopy.welcome.spawn);
    assert.ok(dist((await camera()).pos, spawn.pos) < 1e-3, 'R returns to the spawn camera');
  });

  test('help overlay opens with ?', { timeout: STEP_MS }, async () => {
    await page.keyboard.press('Shift+Slash');
    assert.ok(await page.locator('#help').isVisible());
    await screenshot(page, 'help');
    await page.keyboard.press('Escape');
    assert.ok(!(await page.locator('#help').isVisible()));
  });

  test('server stop shows the disconnected state', { timeout: STEP_MS }, async () => {
    await settle();
    await server.stop();
    await waitFor(() => window.canopy.state === 'disconnected', undefined, 8000);
    assert.equal(await page.locator('#conn-text').innerText(), 'Disconnected');
    assert.ok(await page.locator('#ov-title').isVisible());
    assert.equal(await page.locator('#ov-title').innerText(), 'Disconnected');
    await sleep(300);
    await screenshot(page, 'disconnected');
  });

  test('server restart on the same port: the viewer reconnects by itself', { timeout: 120000 }, async () => {
    const camBefore = await camera();
    await server.start();
    await waitFor(() => window.canopy.state === 'live' && window.canopy.connects >= 2, undefined, 25000);
    await waitFor(() => window.canopy.metrics.framesDrawn >= 2 && window.canopy.metrics.lastSeq >= 1,
      undefined, 15000);
    const camAfter = await camera();
    assert.ok(dist(camBefore.pos, camAfter.pos) < 1e-6, 'the viewer keeps its camera across the reconnect');
    await sleep(400);
    await screenshot(page, 'reconnected');
  });

  test('a viewer beyond --max-sessions 1 is told "server full"', { timeout: STEP_MS }, async () => {
    const second = await browser.context.newPage();
    try {
      await second.goto(`${server.url}?scale=${SCALE.toFixed(4)}`);
      await second.waitForFunction(() => window.canopy && window.canopy.state === 'server_full', undefined,
        { timeout: 10000, polling: 50 });
      assert.equal(await second.locator('#conn-text').innerText(), 'Server full');
      assert.equal(await second.locator('#ov-title').innerText(), 'Server full');
      await sleep(300);
      await screenshot(second, 'server-full');
    } finally {
      await second.close();
    }
    assert.equal(await hook(() => window.canopy.state), 'live', 'the first viewer keeps its slot');
  });

  test('no page errors and no protocol complaints from the server', () => {
    assert.deepEqual(pageErrors, []);
    return hook(() => window.canopy.errors).then((errors) => assert.deepEqual(errors, []));
  });

  test('an error from the server is shown, not swallowed', { timeout: STEP_MS }, async () => {
    // a settings value the protocol allows but this server's limits (max_target_fps 60) do not
    await hook(() => window.canopy.session.ws.send('{"type":"settings","target_fps":200}'));
    await waitFor(() => window.canopy.errors.some((e) => e.code === 'out_of_range'), undefined, 5000);
    const toast = page.locator('#toasts .toast', { hasText: 'out_of_range' });
    await toast.waitFor({ state: 'visible', timeout: 3000 });
    assert.match(await toast.innerText(), /target_fps/);
    assert.equal(await hook(() => window.canopy.state), 'live', 'a non-fatal error keeps the session');
    await screenshot(page, 'server-error');
  });
});
