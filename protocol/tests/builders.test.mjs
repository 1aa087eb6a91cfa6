// Builders, policies and robustness of canopy-protocol.mjs.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as cp from '../canopy-protocol.mjs';

test('builders produce messages that parse back to the same values', () => {
  const h = cp.parseClientMessage(cp.hello({ width: 800, height: 600, token: 'abc' }));
  assert.deepEqual(h.value, { type: 'hello', version: 1, width: 800, height: 600, token: 'abc' });
  const c = cp.parseClientMessage(cp.camera({ seq: 5, t: 12.5, pos: [1, 2, 3], yaw: 450, pitch: -10, fov: 75 }));
  assert.deepEqual(c.value, { type: 'camera', seq: 5, t: 12.5, pos: [1, 2, 3], yaw: 90, pitch: -10, fov: 75 });
  const s = cp.parseClientMessage(cp.settings({ target_fps: 60, mode: 'true' }));
  assert.deepEqual(s.value, { type: 'settings', target_fps: 60, mode: 'true' });
  assert.deepEqual(cp.parseClientMessage(cp.ack(17)).value, { type: 'ack', frame: 17 });
  assert.deepEqual(cp.parseClientMessage(cp.ping({ id: 2 })).value, { type: 'ping', id: 2 });
});

test('builders put type first and omit undefined fields', () => {
  assert.equal(cp.hello({ width: 640, height: 480 }), '{"type":"hello","version":1,"width":640,"height":480}');
  assert.equal(cp.settings({ quality: 50 }), '{"type":"settings","quality":50}');
  assert.equal(cp.ping(), '{"type":"ping"}');
});

test('builders throw ProtocolError with the code and field of the first bad field', () => {
  const cases = [
    [() => cp.hello({ width: 8, height: 600 }), 'out_of_range', 'width'],
    [() => cp.hello({ width: 800 }), 'missing_field', 'height'],
    [() => cp.camera({ seq: 1, pos: [0, 0], yaw: 0, pitch: 0, fov: 60 }), 'bad_type', 'pos'],
    [() => cp.camera({ seq: 1, pos: [0, 0, 0], yaw: 0, pitch: 95, fov: 60 }), 'out_of_range', 'pitch'],
    [() => cp.settings({ mode: 'fast' }), 'out_of_range', 'mode'],
    [() => cp.ack(-1), 'out_of_range', 'frame'],
    [() => cp.ack(1.5), 'bad_type', 'frame'],
  ];
  for (const [fn, code, field] of cases) {
    assert.throws(fn, (e) => e instanceof cp.ProtocolError && e.code === code && e.field === field,
                  `${code} ${field}`);
  }
});

test('NaN and Infinity in a builder are caught (JSON.stringify turns them into null)', () => {
  assert.throws(() => cp.camera({ seq: 1, pos: [NaN, 0, 0], yaw: 0, pitch: 0, fov: 60 }),
                (e) => e.code === 'bad_type' && e.field === 'pos[0]');
  assert.throws(() => cp.settings({ target_fps: Infinity }), (e) => e.code === 'bad_type');
});

test('normalizeYaw folds into [-180, 180) and keeps the direction', () => {
  for (const y of [-1e12, -725.25, -360, -180, -179.5, 0, 0.1, 179.9, 180, 359, 360, 1080.5, 1e15]) {
    const n = cp.normalizeYaw(y);
    assert.ok(n >= -180 && n < 180, `${y} -> ${n}`);
    const turns = (y - n) / 360;
    assert.ok(Math.abs(turns - Math.round(turns)) < 1e-9 || Math.abs(y) > 1e9, `${y} -> ${n}`);
  }
});

test('errorPolicy: fatal codes close with their WebSocket code, others count toward 1008', () => {
  assert.deepEqual(cp.errorPolicy('too_large'), { fatal: true, close: cp.CloseCode.TOO_BIG });
  assert.deepEqual(cp.errorPolicy('server_full'), { fatal: true, close: 1013 });
  assert.deepEqual(cp.errorPolicy('binary_not_allowed'), { fatal: true, close: 1003 });
  assert.deepEqual(cp.errorPolicy('bad_json'), { fatal: false, close: 1008 });
});

test('checkSequence: hello first, exactly once', () => {
  assert.equal(cp.checkSequence(false, 'camera'), 'hello_required');
  assert.equal(cp.checkSequence(false, 'hello'), null);
  assert.equal(cp.checkSequence(true, 'hello'), 'duplicate_hello');
  assert.equal(cp.checkSequence(true, 'ack'), null);
});

test('parsers never throw on hostile input', () => {
  const inputs = [undefined, null, 42, {}, [], '', '\u0000', '{"type":"hello"', '{'.repeat(70000),
                  '{"type":"camera","__proto__":{"seq":1}}', '{"type":"constructor"}',
                  '{"type":"toString"}', '{"type":"hasOwnProperty"}'];
  for (const input of inputs) {
    for (const parse of [cp.parseClientMessage, cp.parseServerMessage]) {
      const r = parse(input);
      assert.equal(r.ok, false, String(input).slice(0, 40));
      assert.ok(cp.ERROR_CODES.includes(r.code));
    }
  }
});

test('random mutations of valid messages never throw and give known codes', () => {
  const seeds = [cp.hello({ width: 800, height: 600 }),
                 cp.camera({ seq: 3, t: 1, pos: [1, 2, 3], yaw: 10, pitch: 5, fov: 60 }),
                 cp.settings({ target_fps: 30, mode: 'impostor', quality: 80 })];
  let state = 12345;
  const rand = (n) => { state = (state * 1103515245 + 12345) >>> 0; return state % n; };
  const alphabet = '{}[]":,-+.eE0123456789 tfnaluxyz\\';
  let accepted = 0;
  for (let i = 0; i < 5000; i++) {
    const chars = [...seeds[i % seeds.length]];
    for (let k = 0, n = 1 + rand(4); k < n; k++) chars[rand(chars.length)] = alphabet[rand(alphabet.length)];
    const r = cp.parseClientMessage(chars.join(''));
    if (r.ok) { accepted++; assert.ok(cp.CLIENT_TYPES.includes(r.type)); }
    else assert.ok(cp.ERROR_CODES.includes(r.code), r.code);
  }
  assert.ok(accepted > 0 && accepted < 5000, `accepted ${accepted}`);
});

test('frame header round trip, and every truncation is rejected without throwing', () => {
  const fields = { frame_id: 77, camera_seq: 12, width: 1024, height: 768, render_us: 9000,
                   encode_us: 1500, recv_us: 2 ** 40 + 3, send_us: 2 ** 40 + 9000, flags: cp.FrameFlags.REFINED };
  const head = cp.encodeFrameHeader(fields);
  assert.equal(head.length, cp.FRAME_HEADER_SIZE);
  const frame = new Uint8Array(head.length + 3);
  frame.set(head);
  frame.set([0xff, 0xd8, 0xd9], head.length);
  const r = cp.decodeFrameHeader(frame);
  assert.ok(r.ok);
  for (const [k, v] of Object.entries(fields)) assert.equal(r.header[k], v, k);
  assert.deepEqual([...cp.framePayload(frame, r)], [0xff, 0xd8, 0xd9]);
  for (let n = 0; n < cp.FRAME_HEADER_SIZE; n++) {
    assert.deepEqual(cp.decodeFrameHeader(frame.slice(0, n)), { ok: false, error: 'too_short' });
  }
  assert.equal(cp.decodeFrameHeader('not a buffer').error, 'too_short');
});

test('encodeFrameHeader rejects values that do not fit', () => {
  assert.throws(() => cp.encodeFrameHeader({ width: 65536 }), RangeError);
  assert.throws(() => cp.encodeFrameHeader({ frame_id: -1 }), RangeError);
  assert.throws(() => cp.encodeFrameHeader({ render_us: 1.5 }), RangeError);
  assert.throws(() => cp.encodeFrameHeader({ flags: 256 }), RangeError);
  const big = cp.encodeFrameHeader({ width: 16, height: 16, send_us: 2n ** 64n - 1n });
  assert.deepEqual([...big.slice(40, 48)], Array(8).fill(0xff));
});

test('random bytes never make decodeFrameHeader throw', () => {
  let state = 99;
  const rand = () => { state = (state * 1664525 + 1013904223) >>> 0; return state >>> 24; };
  const valid = cp.encodeFrameHeader({ width: 64, height: 64 });
  let ok = 0;
  for (let i = 0; i < 3000; i++) {
    const buf = new Uint8Array(i % 80);
    buf.set(valid.slice(0, Math.min(valid.length, buf.length)));
    for (let k = 0; k < 3; k++) if (buf.length) buf[rand() % buf.length] = rand();
    const r = cp.decodeFrameHeader(buf);
    if (r.ok) { ok++; assert.ok(r.payloadOffset + r.payloadSize === buf.length); }
    else assert.ok(cp.HEADER_ERRORS.includes(r.error));
  }
  assert.ok(ok > 0);
});
