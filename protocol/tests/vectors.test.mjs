// The shared vectors, checked from Node (the C++ side: tests/unit/protocol/).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as cp from '../canopy-protocol.mjs';
import { loadVectors, loadVectorsFile, expandRaw, fromHex, toHex } from './vectors.mjs';

// Numbers compare by value (-0 equals 0), as nlohmann does on the C++ side.
function assertSubset(expect, actual, where) {
  for (const [k, v] of Object.entries(expect)) {
    assert.ok(Object.hasOwn(actual, k), `${where}: missing ${k}`);
    if (typeof v === 'number') assert.ok(v === actual[k], `${where}: ${k} ${actual[k]} != ${v}`);
    else if (v !== null && typeof v === 'object') assertSubset(v, actual[k], `${where}.${k}`);
    else assert.equal(actual[k], v, `${where}: ${k}`);
  }
}

function checkValid(file, parse) {
  const cases = loadVectors(file);
  assert.ok(cases.length > 10);
  for (const c of cases) {
    const r = parse(expandRaw(c));
    assert.ok(r.ok, `${c.name}: ${r.code} ${r.field} ${r.message}`);
    assert.equal(r.type, c.type, c.name);
    assert.equal(r.value.type, c.type, c.name);
    if (c.expect) assertSubset(c.expect, r.value, c.name);
    const again = parse(JSON.stringify(r.value));  // normalised value is itself valid
    assert.ok(again.ok, `${c.name}: re-parse ${again.code}`);
    assert.equal(JSON.stringify(again.value), JSON.stringify(r.value), c.name);
  }
}

function checkInvalid(file, parse) {
  const cases = loadVectors(file);
  assert.ok(cases.length > 10);
  for (const c of cases) {
    const r = parse(expandRaw(c));
    assert.equal(r.ok, false, `${c.name}: parsed as ${r.type}`);
    assert.equal(r.code, c.code, `${c.name}: ${r.message}`);
    assert.equal(r.field, c.field ?? '', c.name);
    assert.ok(r.message.length > 0, c.name);
    assert.ok(cp.ERROR_CODES.includes(r.code), c.name);
  }
}

test('client-valid vectors parse', () => checkValid('client-valid.json', cp.parseClientMessage));
test('client-invalid vectors give their error code', () =>
  checkInvalid('client-invalid.json', cp.parseClientMessage));
test('server-valid vectors parse', () => checkValid('server-valid.json', cp.parseServerMessage));
test('server-invalid vectors give their error code', () =>
  checkInvalid('server-invalid.json', cp.parseServerMessage));

test('at least 40 client cases', () => {
  const n = loadVectors('client-valid.json').length + loadVectors('client-invalid.json').length;
  assert.ok(n >= 40, `only ${n}`);
});

test('header-valid vectors decode, and encode to the same bytes', () => {
  const cases = loadVectors('header-valid.json');
  assert.ok(cases.length >= 8);
  for (const c of cases) {
    const bytes = fromHex(c.hex);
    // Decode from a view into a larger buffer, too: offsets must be honoured.
    const padded = new Uint8Array(bytes.length + 7);
    padded.set(bytes, 7);
    for (const input of [bytes.buffer, bytes, new DataView(padded.buffer, 7, bytes.length)]) {
      const r = cp.decodeFrameHeader(input);
      assert.ok(r.ok, `${c.name}: ${r.error}`);
      assert.deepEqual(r.header, c.header, c.name);
      assert.equal(r.payloadOffset, c.payload_offset, c.name);
      assert.equal(r.payloadSize, c.payload_size, c.name);
      assert.equal(toHex(cp.framePayload(input, r)), c.hex.slice(2 * c.payload_offset), c.name);
    }
    if (c.encode) assert.equal(toHex(cp.encodeFrameHeader(c.header)), c.hex.slice(0, 96), c.name);
  }
});

test('header-invalid vectors are rejected with their error', () => {
  const cases = loadVectors('header-invalid.json');
  assert.ok(cases.length >= 8);
  for (const c of cases) {
    const r = cp.decodeFrameHeader(fromHex(c.hex).buffer);
    assert.equal(r.ok, false, c.name);
    assert.equal(r.error, c.error, c.name);
    assert.ok(cp.HEADER_ERRORS.includes(r.error), c.name);
  }
});

test('constants agree with constants.json (shared with C++)', () => {
  const k = loadVectorsFile('constants.json');
  assert.equal(cp.VERSION, k.version);
  assert.equal(cp.SUBPROTOCOL, k.subprotocol);
  assert.equal(cp.FRAME_HEADER_SIZE, k.frame_header_size);
  assert.deepEqual([...cp.ERROR_CODES], k.error_codes);
  assert.deepEqual([...cp.HEADER_ERRORS], k.header_errors);
  for (const [name, v] of Object.entries(k.limits)) assert.equal(cp.LIMITS[name], v, name);
  for (const [code, p] of Object.entries(k.error_policy)) {
    assert.deepEqual(cp.errorPolicy(code), p, code);
  }
});
