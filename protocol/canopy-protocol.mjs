// canopy-protocol.mjs: Canopy wire protocol v1 (WebSocket subprotocol "canopy.v1") for browsers
// and Node 18+. No dependencies. The twin of the C++ library protocol/protocol.hpp; the contract
// is protocol/SPEC.md and both sides are checked against protocol/vectors/.
//
// USAGE
//   import * as cp from './canopy-protocol.mjs';
//   const ws = new WebSocket(url, cp.SUBPROTOCOL); ws.binaryType = 'arraybuffer';
//   ws.send(cp.hello({ width: 800, height: 600 }));
//   ws.send(cp.camera({ seq: 1, t: performance.now(), pos: [0, 1.7, 0], yaw: 0, pitch: 0, fov: 60 }));
//   onmessage: typeof data === 'string' ? cp.parseServerMessage(data)   // {ok, type, value}
//                                       : cp.decodeFrameHeader(data);   // {ok, header, payloadOffset}
//
// WHAT IT DOES NOT DO
//   No sockets, timers or state: reconnects, acks and pacing belong to the client. Builders validate
//   what they build and throw ProtocolError; parsers never throw, they return {ok:false, code, ...}.
//   Nothing is clamped; yaw is normalised to [-180, 180) by definition.
//
// THREADING
//   Pure functions; safe in any worker.

export const VERSION = 1;
export const SUBPROTOCOL = 'canopy.v1';

export const LIMITS = Object.freeze({
  maxTextBytes: 65536,
  maxDepth: 16,
  minSize: 16,
  maxSize: 4096,
  minFov: 1,
  maxFov: 179,
  maxPitch: 89.9,
  maxCoord: 1e6,
  minTargetFps: 1,
  maxTargetFps: 240,
  minQuality: 1,
  maxQuality: 100,
  maxTokenBytes: 1024,
  maxShortStringBytes: 256,
  maxClientTimeMs: Number.MAX_SAFE_INTEGER,
  maxJsonInteger: Number.MAX_SAFE_INTEGER,
  errorBudget: 10,
  errorWindowSeconds: 10,
});

export const ERROR_CODES = Object.freeze([
  'bad_json', 'unknown_type', 'missing_field', 'bad_type', 'out_of_range', 'not_finite',
  'too_large', 'hello_required', 'duplicate_hello', 'version_unsupported', 'rate_limited',
  'server_full', 'unauthorized', 'binary_not_allowed', 'internal',
]);
export const ErrorCode = Object.freeze(Object.fromEntries(ERROR_CODES.map((c) => [c, c])));

export const CloseCode = Object.freeze({
  NORMAL: 1000,
  GOING_AWAY: 1001,
  UNSUPPORTED_DATA: 1003,
  POLICY: 1008,
  TOO_BIG: 1009,
  INTERNAL_ERROR: 1011,
  TRY_AGAIN_LATER: 1013,
});

const FATAL = {
  too_large: CloseCode.TOO_BIG,
  binary_not_allowed: CloseCode.UNSUPPORTED_DATA,
  version_unsupported: CloseCode.POLICY,
  unauthorized: CloseCode.POLICY,
  server_full: CloseCode.TRY_AGAIN_LATER,
  internal: CloseCode.INTERNAL_ERROR,
};

/** What the server does after an error: {fatal, close}. Non-fatal errors close with 1008 only
 *  when the error budget (LIMITS.errorBudget per errorWindowSeconds) runs out. */
export function errorPolicy(code) {
  return code in FATAL ? { fatal: true, close: FATAL[code] } : { fatal: false, close: CloseCode.POLICY };
}

/** 'hello_required' | 'duplicate_hello' | null for a message of `type`. */
export function checkSequence(helloSeen, type) {
  if (!helloSeen && type !== 'hello') return 'hello_required';
  if (helloSeen && type === 'hello') return 'duplicate_hello';
  return null;
}

export const MODES = Object.freeze(['impostor', 'true']);
export const CLIENT_TYPES = Object.freeze(['hello', 'camera', 'settings', 'ack', 'ping']);
export const SERVER_TYPES = Object.freeze(['welcome', 'stats', 'error', 'pong', 'bye']);

export class ProtocolError extends Error {
  constructor(code, field, message) {
    super(message);
    this.name = 'ProtocolError';
    this.code = code;
    this.field = field;
  }
}

// ---------------------------------------------------------------- checks (mirror src/json_check.cpp)

function fail(code, field, message) {
  throw new ProtocolError(code, field, message);
}

/** UTF-8 byte length of a JS string (lone surrogates count as U+FFFD, 3 bytes). */
export function utf8Length(s) {
  let n = 0;
  for (let i = 0; i < s.length; i++) {
    const c = s.charCodeAt(i);
    if (c < 0x80) n += 1;
    else if (c < 0x800) n += 2;
    else if (c >= 0xd800 && c <= 0xdbff && i + 1 < s.length &&
             (s.charCodeAt(i + 1) & 0xfc00) === 0xdc00) { n += 4; i++; }
    else n += 3;
  }
  return n;
}

function nestingDepth(text) {
  let depth = 0, deepest = 0, inString = false, escaped = false;
  for (let i = 0; i < text.length; i++) {
    const c = text[i];
    if (inString) {
      if (escaped) escaped = false;
      else if (c === '\\') escaped = true;
      else if (c === '"') inString = false;
      continue;
    }
    if (c === '"') inString = true;
    else if (c === '[' || c === '{') {
      deepest = Math.max(deepest, ++depth);
      if (deepest > LIMITS.maxDepth) break;
    } else if (c === ']' || c === '}') depth--;
  }
  return deepest;
}

// A surrogate half without its partner cannot be encoded as UTF-8 (no regex look-behind:
// older Safari rejects it at parse time).
function hasLoneSurrogate(s) {
  for (let i = 0; i < s.length; i++) {
    const c = s.charCodeAt(i);
    if (c < 0xd800 || c > 0xdfff) continue;
    if (c <= 0xdbff && i + 1 < s.length && (s.charCodeAt(i + 1) & 0xfc00) === 0xdc00) { i++; continue; }
    return true;
  }
  return false;
}

// What the C++ parser rejects while parsing: numbers that overflow, strings that are not UTF-8.
function scanValues(v) {
  if (typeof v === 'number') {
    if (!Number.isFinite(v)) fail('not_finite', '', 'a number overflows to infinity');
  } else if (typeof v === 'string') {
    if (hasLoneSurrogate(v)) fail('bad_json', '', 'not valid JSON (UTF-8)');
  } else if (Array.isArray(v)) {
    for (const e of v) scanValues(e);
  } else if (v !== null && typeof v === 'object') {
    for (const [k, e] of Object.entries(v)) { scanValues(k); scanValues(e); }
  }
}

function parseBounded(text) {
  if (typeof text !== 'string') fail('bad_json', '', 'message must be text');
  if (text.length > LIMITS.maxTextBytes || utf8Length(text) > LIMITS.maxTextBytes) {
    fail('too_large', '', 'message is larger than 65536 bytes');
  }
  if (nestingDepth(text) > LIMITS.maxDepth) fail('bad_json', '', 'JSON nested deeper than 16 levels');
  if (text.charCodeAt(0) === 0xfeff) fail('bad_json', '', 'byte-order mark before JSON');
  let value;
  try { value = JSON.parse(text); } catch { fail('bad_json', '', 'not valid JSON (UTF-8)'); }
  scanValues(value);
  if (value === null || typeof value !== 'object' || Array.isArray(value)) {
    fail('bad_json', '', 'message must be a JSON object');
  }
  return value;
}

const join = (parent, key) => (parent ? `${parent}.${key}` : key);
const has = (o, k) => Object.prototype.hasOwnProperty.call(o, k);

function need(o, key, parent = '') {
  if (!has(o, key)) {
    const path = join(parent, key);
    fail('missing_field', path, `missing required field '${path}'`);
  }
  return o[key];
}

function number(v, path) {
  if (typeof v !== 'number') fail('bad_type', path, `'${path}' must be a number`);
  if (!Number.isFinite(v)) fail('not_finite', path, `'${path}' must be finite`);
  return v;
}

function numberIn(v, path, lo, hi) {
  const d = number(v, path);
  if (d < lo || d > hi) fail('out_of_range', path, `'${path}' is out of range`);
  return d;
}

function integerIn(v, path, lo, hi) {
  const range = `'${path}' must be an integer in ${lo}..${hi}`;
  const d = number(v, path);
  if (!Number.isInteger(d)) fail('bad_type', path, range);
  if (d < lo || d > hi) fail('out_of_range', path, range);
  return d === 0 ? 0 : d;  // no -0 in integer fields
}

function stringMax(v, path, maxBytes) {
  if (typeof v !== 'string') fail('bad_type', path, `'${path}' must be a string`);
  if (utf8Length(v) > maxBytes) fail('out_of_range', path, `'${path}' is longer than ${maxBytes} bytes`);
  return v;
}

function boolean(v, path) {
  if (typeof v !== 'boolean') fail('bad_type', path, `'${path}' must be a boolean`);
  return v;
}

function object(v, path) {
  if (v === null || typeof v !== 'object' || Array.isArray(v)) fail('bad_type', path, `'${path}' must be an object`);
  return v;
}

function vec3(v, path, limit) {
  if (!Array.isArray(v) || v.length !== 3) fail('bad_type', path, `'${path}' must be an array of 3 numbers`);
  return v.map((e, i) => numberIn(e, `${path}[${i}]`, -limit, limit));
}

function mode(v, path) {
  const s = stringMax(v, path, LIMITS.maxShortStringBytes);
  if (s !== 'impostor' && s !== 'true') fail('out_of_range', path, `'${path}' must be "impostor" or "true"`);
  return s;
}

function messageType(o) {
  const t = need(o, 'type');
  if (typeof t !== 'string') fail('bad_type', 'type', "'type' must be a string");
  return t;
}

function guarded(fn) {
  try {
    const value = fn();
    return { ok: true, type: value.type, value };
  } catch (e) {
    if (e instanceof ProtocolError) return { ok: false, code: e.code, field: e.field, message: e.message };
    return { ok: false, code: 'internal', field: '', message: 'internal error while parsing' };
  }
}

/** Yaw folded into [-180, 180). */
export function normalizeYaw(degrees) {
  let r = degrees % 360;  // exact, like C fmod
  if (r >= 180) r -= 360;
  if (r < -180) r += 360;
  return r;
}

// ---------------------------------------------------------------- client -> server

const U32 = 4294967295;
const BIG = Number.MAX_SAFE_INTEGER;
const sizeField = (v, path) => integerIn(v, path, LIMITS.minSize, LIMITS.maxSize);

function checkVersion(o) {
  if (integerIn(need(o, 'version'), 'version', -BIG, BIG) !== VERSION) {
    fail('version_unsupported', 'version', 'only protocol version 1 is supported');
  }
}

const clientParsers = {
  hello(o) {
    checkVersion(o);
    const m = { type: 'hello', version: VERSION, width: sizeField(need(o, 'width'), 'width'),
                height: sizeField(need(o, 'height'), 'height') };
    if (has(o, 'token')) {
      const token = stringMax(o.token, 'token', LIMITS.maxTokenBytes);
      if (token) m.token = token;
    }
    if (has(o, 'client')) {
      const client = stringMax(o.client, 'client', LIMITS.maxShortStringBytes);
      if (client) m.client = client;
    }
    return m;
  },
  camera(o) {
    const seq = integerIn(need(o, 'seq'), 'seq', 0, U32);
    const t = has(o, 't') ? numberIn(o.t, 't', 0, LIMITS.maxClientTimeMs) : 0;
    const pos = vec3(need(o, 'pos'), 'pos', LIMITS.maxCoord);
    const yaw = normalizeYaw(number(need(o, 'yaw'), 'yaw'));
    const pitch = numberIn(need(o, 'pitch'), 'pitch', -LIMITS.maxPitch, LIMITS.maxPitch);
    const fov = numberIn(need(o, 'fov'), 'fov', LIMITS.minFov, LIMITS.maxFov);
    return { type: 'camera', seq, t, pos, yaw, pitch, fov };
  },
  settings(o) {
    const m = { type: 'settings' };
    if (has(o, 'target_fps')) m.target_fps = numberIn(o.target_fps, 'target_fps', LIMITS.minTargetFps, LIMITS.maxTargetFps);
    if (has(o, 'mode')) m.mode = mode(o.mode, 'mode');
    if (has(o, 'quality')) m.quality = integerIn(o.quality, 'quality', LIMITS.minQuality, LIMITS.maxQuality);
    if (has(o, 'width')) m.width = sizeField(o.width, 'width');
    if (has(o, 'height')) m.height = sizeField(o.height, 'height');
    return m;
  },
  ack(o) {
    return { type: 'ack', frame: integerIn(need(o, 'frame'), 'frame', 0, U32) };
  },
  ping(o) {
    const m = { type: 'ping' };
    if (has(o, 'id')) m.id = integerIn(o.id, 'id', 0, U32);
    if (has(o, 't')) m.t = numberIn(o.t, 't', 0, LIMITS.maxClientTimeMs);
    return m;
  },
};

function dispatch(parsers, o) {
  const type = messageType(o);
  if (!has(parsers, type)) fail('unknown_type', 'type', 'unknown message type');
  return parsers[type](o);
}

/** Strict parse of a client text frame: {ok:true, type, value} | {ok:false, code, field, message}. */
export function parseClientMessage(text) {
  return guarded(() => dispatch(clientParsers, parseBounded(text)));
}

function build(object) {
  const text = JSON.stringify(object);
  const r = parseClientMessage(text);
  if (!r.ok) throw new ProtocolError(r.code, r.field, r.message);
  return text;
}

const defined = (o) => Object.fromEntries(Object.entries(o).filter(([, v]) => v !== undefined));

/** JSON text of a hello; throws ProtocolError when a field is invalid. */
export function hello({ width, height, token, client } = {}) {
  return build(defined({ type: 'hello', version: VERSION, width, height, token, client }));
}
/** JSON text of a camera update (t = client clock in ms, optional). */
export function camera({ seq, t, pos, yaw, pitch, fov } = {}) {
  return build(defined({ type: 'camera', seq, t, pos, yaw, pitch, fov }));
}
/** JSON text of a settings change: any subset of target_fps, mode, quality, width, height. */
export function settings({ target_fps, mode: m, quality, width, height } = {}) {
  return build(defined({ type: 'settings', target_fps, mode: m, quality, width, height }));
}
export function ack(frame) {
  return build({ type: 'ack', frame });
}
export function ping({ id, t } = {}) {
  return build(defined({ type: 'ping', id, t }));
}

// ---------------------------------------------------------------- server -> client

const HUGE = 1e300;
const u53 = (o, key, parent = '') => integerIn(need(o, key, parent), join(parent, key), 0, BIG);
const intIn = (o, key, parent, lo, hi) => integerIn(need(o, key, parent), join(parent, key), lo, hi);
const num = (o, key, parent, lo, hi) => numberIn(need(o, key, parent), join(parent, key), lo, hi);
const sub = (o, key, parent = '') => object(need(o, key, parent), join(parent, key));
const str = (o, key, max, parent = '') => stringMax(need(o, key, parent), join(parent, key), max);

function pose(o, path) {
  return {
    pos: vec3(need(o, 'pos', path), join(path, 'pos'), LIMITS.maxCoord),
    yaw: normalizeYaw(num(o, 'yaw', path, -HUGE, HUGE)),
    pitch: num(o, 'pitch', path, -LIMITS.maxPitch, LIMITS.maxPitch),
    fov: num(o, 'fov', path, LIMITS.minFov, LIMITS.maxFov),
  };
}

function limits(o) {
  const p = 'limits', L = LIMITS;
  const l = {};
  l.min_width = intIn(o, 'min_width', p, L.minSize, L.maxSize);
  l.min_height = intIn(o, 'min_height', p, L.minSize, L.maxSize);
  l.max_width = intIn(o, 'max_width', p, l.min_width, L.maxSize);
  l.max_height = intIn(o, 'max_height', p, l.min_height, L.maxSize);
  l.min_target_fps = num(o, 'min_target_fps', p, L.minTargetFps, L.maxTargetFps);
  l.max_target_fps = num(o, 'max_target_fps', p, l.min_target_fps, L.maxTargetFps);
  l.min_quality = intIn(o, 'min_quality', p, L.minQuality, L.maxQuality);
  l.max_quality = intIn(o, 'max_quality', p, l.min_quality, L.maxQuality);
  l.max_message_bytes = intIn(o, 'max_message_bytes', p, 1024, L.maxTextBytes);
  l.max_frames_in_flight = intIn(o, 'max_frames_in_flight', p, 1, 64);
  l.max_camera_rate = intIn(o, 'max_camera_rate', p, 1, 10000);
  return l;
}

function effective(o) {
  const p = 'settings', L = LIMITS;
  return {
    width: intIn(o, 'width', p, L.minSize, L.maxSize),
    height: intIn(o, 'height', p, L.minSize, L.maxSize),
    target_fps: num(o, 'target_fps', p, L.minTargetFps, L.maxTargetFps),
    mode: mode(need(o, 'mode', p), 'settings.mode'),
    quality: intIn(o, 'quality', p, L.minQuality, L.maxQuality),
  };
}

const optNum = (o, key, lo, hi) => (has(o, key) ? numberIn(o[key], key, lo, hi) : 0);
const optU53 = (o, key) => (has(o, key) ? integerIn(o[key], key, 0, BIG) : 0);

const serverParsers = {
  welcome(o) {
    checkVersion(o);
    const m = { type: 'welcome', version: VERSION };
    m.session = str(o, 'session', LIMITS.maxShortStringBytes);
    m.server = str(o, 'server', LIMITS.maxShortStringBytes);
    m.server_us = u53(o, 'server_us');
    m.epoch = str(o, 'epoch', LIMITS.maxShortStringBytes);
    const scene = sub(o, 'scene');
    const bounds = sub(scene, 'bounds', 'scene');
    m.scene = {
      bounds: {
        min: vec3(need(bounds, 'min', 'scene.bounds'), 'scene.bounds.min', LIMITS.maxCoord),
        max: vec3(need(bounds, 'max', 'scene.bounds'), 'scene.bounds.max', LIMITS.maxCoord),
      },
      instances: intIn(scene, 'instances', 'scene', 0, U32),
    };
    m.spawn = pose(sub(o, 'spawn'), 'spawn');
    m.limits = limits(sub(o, 'limits'));
    m.settings = effective(sub(o, 'settings'));
    return m;
  },
  stats(o) {
    const m = { type: 'stats' };
    m.server_us = u53(o, 'server_us');
    m.fps = num(o, 'fps', '', 0, HUGE);
    m.width = intIn(o, 'width', '', LIMITS.minSize, LIMITS.maxSize);
    m.height = intIn(o, 'height', '', LIMITS.minSize, LIMITS.maxSize);
    m.mode = mode(need(o, 'mode'), 'mode');
    m.target_fps = optNum(o, 'target_fps', 0, LIMITS.maxTargetFps);
    for (const k of ['frame_ms', 'render_ms', 'encode_ms', 'latency_ms']) m[k] = optNum(o, k, 0, HUGE);
    for (const k of ['frames_sent', 'frames_dropped', 'bytes_sent']) m[k] = optU53(o, k);
    for (const k of ['impostors_displayed', 'impostors_rendered']) m[k] = Math.min(optU53(o, k), U32);
    m.scene_quality = optNum(o, 'scene_quality', 0, 1);
    m.failure_rate = optNum(o, 'failure_rate', 0, 1);
    return m;
  },
  error(o) {
    const m = { type: 'error' };
    m.code = str(o, 'code', LIMITS.maxShortStringBytes);  // unknown codes are kept as received
    m.message = str(o, 'message', LIMITS.maxTokenBytes);
    m.fatal = has(o, 'fatal') ? boolean(o.fatal, 'fatal') : false;
    if (has(o, 'field')) {
      const field = stringMax(o.field, 'field', LIMITS.maxShortStringBytes);
      if (field) m.field = field;
    }
    return m;
  },
  pong(o) {
    const m = { type: 'pong', server_us: u53(o, 'server_us') };
    if (has(o, 'id')) m.id = integerIn(o.id, 'id', 0, U32);
    if (has(o, 't')) m.t = numberIn(o.t, 't', 0, LIMITS.maxClientTimeMs);
    return m;
  },
  bye(o) {
    return {
      type: 'bye',
      code: intIn(o, 'code', '', 1000, 4999),
      reason: str(o, 'reason', LIMITS.maxShortStringBytes),
      message: has(o, 'message') ? stringMax(o.message, 'message', LIMITS.maxTokenBytes) : '',
    };
  },
};

/** Validating parse of a server text frame: {ok:true, type, value} | {ok:false, code, field, message}. */
export function parseServerMessage(text) {
  return guarded(() => dispatch(serverParsers, parseBounded(text)));
}

// ---------------------------------------------------------------- binary frames

export const FRAME_MAGIC = Object.freeze([0x43, 0x4e, 0x50, 0x59]);  // "CNPY"
export const FRAME_HEADER_SIZE = 48;
export const Codec = Object.freeze({ JPEG: 1 });
export const FrameFlags = Object.freeze({ REFINED: 0x01, TRUE_GEOMETRY: 0x02 });
export const HEADER_ERRORS = Object.freeze([
  'too_short', 'bad_magic', 'bad_version', 'bad_header_length', 'truncated', 'bad_codec', 'bad_size',
]);

// [name, byte offset, width in bytes]; little-endian. Bytes 29..31 are reserved (zero).
const HEADER_FIELDS = Object.freeze([
  ['version', 4, 1], ['codec', 5, 1], ['header_length', 6, 2], ['frame_id', 8, 4],
  ['camera_seq', 12, 4], ['width', 16, 2], ['height', 18, 2], ['render_us', 20, 4],
  ['encode_us', 24, 4], ['flags', 28, 1], ['recv_us', 32, 8], ['send_us', 40, 8],
]);

function asView(data) {
  if (data instanceof DataView) return data;
  if (data instanceof ArrayBuffer) return new DataView(data);
  if (ArrayBuffer.isView(data)) return new DataView(data.buffer, data.byteOffset, data.byteLength);
  return null;
}

function readField(view, offset, size) {
  if (size === 1) return view.getUint8(offset);
  if (size === 2) return view.getUint16(offset, true);
  if (size === 4) return view.getUint32(offset, true);
  return Number(view.getBigUint64(offset, true));  // epoch keeps these below 2^53
}

const sizeOk = (v) => v >= LIMITS.minSize && v <= LIMITS.maxSize;

/** Decode the header of a binary frame (ArrayBuffer, DataView or typed array). Never throws:
 *  {ok:true, header, payloadOffset, payloadSize} | {ok:false, error} (error in HEADER_ERRORS). */
export function decodeFrameHeader(data) {
  const view = asView(data);
  if (!view || view.byteLength < FRAME_HEADER_SIZE) return { ok: false, error: 'too_short' };
  for (let i = 0; i < 4; i++) {
    if (view.getUint8(i) !== FRAME_MAGIC[i]) return { ok: false, error: 'bad_magic' };
  }
  const h = {};
  for (const [name, offset, size] of HEADER_FIELDS) h[name] = readField(view, offset, size);
  if (h.version !== VERSION) return { ok: false, error: 'bad_version' };
  if (h.header_length < FRAME_HEADER_SIZE) return { ok: false, error: 'bad_header_length' };
  if (h.header_length > view.byteLength) return { ok: false, error: 'truncated' };
  if (h.codec !== Codec.JPEG) return { ok: false, error: 'bad_codec' };
  if (!sizeOk(h.width) || !sizeOk(h.height)) return { ok: false, error: 'bad_size' };
  return { ok: true, header: h, payloadOffset: h.header_length, payloadSize: view.byteLength - h.header_length };
}

/** The image bytes of a frame whose header decoded ok (a view, no copy). */
export function framePayload(data, decoded) {
  const view = asView(data);
  return new Uint8Array(view.buffer, view.byteOffset + decoded.payloadOffset, decoded.payloadSize);
}

const HEADER_DEFAULTS = Object.freeze({
  version: VERSION, codec: Codec.JPEG, frame_id: 0, camera_seq: 0, width: 0, height: 0,
  render_us: 0, encode_us: 0, flags: 0, recv_us: 0, send_us: 0,
});

/** The 48 header bytes for `fields` (missing fields take HEADER_DEFAULTS; header_length is
 *  always 48). Throws RangeError on a value that does not fit its field. */
export function encodeFrameHeader(fields = {}) {
  const h = { ...HEADER_DEFAULTS, ...fields, header_length: FRAME_HEADER_SIZE };
  const out = new Uint8Array(FRAME_HEADER_SIZE);
  const view = new DataView(out.buffer);
  out.set(FRAME_MAGIC, 0);
  for (const [name, offset, size] of HEADER_FIELDS) {
    const v = h[name];
    const max = size === 8 ? 2n ** 64n - 1n : BigInt(2 ** (8 * size) - 1);
    const big = typeof v === 'bigint' ? v : (Number.isInteger(v) ? BigInt(v) : -1n);
    if (big < 0n || big > max) throw new RangeError(`frame header field ${name} out of range: ${v}`);
    if (size === 1) view.setUint8(offset, Number(big));
    else if (size === 2) view.setUint16(offset, Number(big), true);
    else if (size === 4) view.setUint32(offset, Number(big), true);
    else view.setBigUint64(offset, big, true);
  }
  return out;
}
