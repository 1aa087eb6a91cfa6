#!/usr/bin/env python3
"""Writes the text-message vectors (client-valid/-invalid, server-valid/-invalid .json).

Each case: name, raw (the exact text frame), and either the expected message type (plus an
optional `expect`: a subset of the normalised message, wire field names) or the expected error
`code` (plus `field` where one is named). Two generators keep big inputs out of the files:
  repeat {unit, count}: the first "@@" in raw is replaced by unit * count;
  pad_to N: spaces are appended until raw is N UTF-8 bytes.
The C++ tests (tests/unit/protocol) and Node tests (protocol/tests) expand them the same way."""
import json
import math
import os

HELLO = '{"type":"hello","version":1,"width":800,"height":600}'


def cam(**kw):
    c = {"type": "camera", "seq": 1, "t": 1000, "pos": [0, 1.7, 0], "yaw": 0, "pitch": 0,
         "fov": 60}
    c.update(kw)
    return json.dumps(c, separators=(",", ":"))


def cam_without(key):
    c = json.loads(cam())
    del c[key]
    return json.dumps(c, separators=(",", ":"))


def cam_raw(field, text):
    """camera with one field's value written as raw JSON text (for 1e309, NaN, ...)."""
    return cam(**{field: "@V@"}).replace('"@V@"', text)


def hello_raw(field, text):
    h = {"type": "hello", "version": 1, "width": 800, "height": 600}
    h[field] = "@V@"
    return json.dumps(h, separators=(",", ":")).replace('"@V@"', text)


def hello_without(key):
    h = json.loads(HELLO)
    del h[key]
    return json.dumps(h, separators=(",", ":"))


def fmod_yaw(y):
    r = math.fmod(y, 360.0)
    if r >= 180.0:
        r -= 360.0
    if r < -180.0:
        r += 360.0
    return r


def ok(name, raw, type_, expect=None, **gen):
    c = {"name": name, "raw": raw, "type": type_}
    if expect is not None:
        c["expect"] = expect
    c.update(gen)
    return c


def bad(name, raw, code, field=None, **gen):
    c = {"name": name, "raw": raw, "code": code}
    if field is not None:
        c["field"] = field
    c.update(gen)
    return c


client_valid = [
    ok("hello-minimal", HELLO, "hello", {"version": 1, "width": 800, "height": 600}),
    ok("hello-token-client", '{"type":"hello","version":1,"width":1920,"height":1080,'
       '"token":"s3cret","client":"canopy-web/0.1"}', "hello",
       {"token": "s3cret", "client": "canopy-web/0.1", "width": 1920}),
    ok("hello-min-size", '{"type":"hello","version":1,"width":16,"height":16}', "hello",
       {"width": 16, "height": 16}),
    ok("hello-max-size", '{"type":"hello","version":1,"width":4096,"height":4096}', "hello",
       {"width": 4096, "height": 4096}),
    ok("hello-unknown-fields-ignored", '{"type":"hello","version":1,"width":800,"height":600,'
       '"future":{"x":[1,2,{"y":null}]},"codecs":["jpeg","avif"]}', "hello", {"width": 800}),
    ok("hello-integral-float-version", '{"type":"hello","version":1.0,"width":8e2,"height":600}',
       "hello", {"version": 1, "width": 800}),
    ok("hello-pretty-printed", '{\n  "type" : "hello",\n\t"version": 1,\r\n  "width": 640,\n'
       '  "height": 480\n}\n', "hello", {"width": 640, "height": 480}),
    ok("hello-duplicate-key-last-wins", '{"type":"hello","version":1,"width":10,"width":800,'
       '"height":600}', "hello", {"width": 800}),
    ok("hello-unicode-token", '{"type":"hello","version":1,"width":800,"height":600,'
       '"token":"tr\\u00e9e-\\ud83c\\udf32"}', "hello", {"token": "tr\u00e9e-\U0001F332"}),
    ok("hello-exactly-64KiB", HELLO, "hello", {"width": 800}, pad_to=65536),
    ok("hello-token-1024-bytes", '{"type":"hello","version":1,"width":800,"height":600,'
       '"token":"@@"}', "hello", None, repeat={"unit": "k", "count": 1024}),
    ok("hello-nesting-16-in-unknown-field", '{"type":"hello","version":1,"width":800,'
       '"height":600,"x":' + "[" * 15 + "]" * 15 + "}", "hello", {"height": 600}),
    ok("camera-basic", '{"type":"camera","seq":1,"t":1234.5,"pos":[0,1.7,0],"yaw":0,'
       '"pitch":0,"fov":60}', "camera",
       {"seq": 1, "t": 1234.5, "pos": [0, 1.7, 0], "yaw": 0, "pitch": 0, "fov": 60}),
    ok("camera-t-optional-defaults-0", cam_without("t"), "camera", {"t": 0}),
    ok("camera-yaw-270-normalised", cam(yaw=270), "camera", {"yaw": -90}),
    ok("camera-yaw-180-normalised", cam(yaw=180), "camera", {"yaw": -180}),
    ok("camera-yaw-minus-540", cam(yaw=-540), "camera", {"yaw": fmod_yaw(-540)}),
    ok("camera-yaw-719.5", cam(yaw=719.5), "camera", {"yaw": fmod_yaw(719.5)}),
    ok("camera-yaw-1e20", cam_raw("yaw", "1e20"), "camera", {"yaw": fmod_yaw(1e20)}),
    ok("camera-at-limits-max", cam(pos=[1e6, -1e6, 0], pitch=89.9, fov=179), "camera",
       {"pos": [1e6, -1e6, 0], "pitch": 89.9, "fov": 179}),
    ok("camera-at-limits-min", cam(pitch=-89.9, fov=1), "camera", {"pitch": -89.9, "fov": 1}),
    ok("camera-seq-u32-max", cam(seq=4294967295), "camera", {"seq": 4294967295}),
    ok("camera-seq-zero", cam(seq=0), "camera", {"seq": 0}),
    ok("camera-exponent-and-negative-zero", cam_raw("pos", "[1E2,-2.5e-3,-0.0]"), "camera",
       {"pos": [100, -0.0025, 0]}),
    ok("camera-underflow-to-zero", cam_raw("pos", "[1e-400,0,0]"), "camera", {"pos": [0, 0, 0]}),
    ok("camera-duplicate-type-last-wins", '{"type":"hello","type":"ack","frame":3}', "ack",
       {"frame": 3}),
    ok("settings-all-fields", '{"type":"settings","target_fps":60,"mode":"true","quality":90,'
       '"width":1280,"height":720}', "settings",
       {"target_fps": 60, "mode": "true", "quality": 90, "width": 1280, "height": 720}),
    ok("settings-empty", '{"type":"settings"}', "settings", {}),
    ok("settings-fractional-fps", '{"type":"settings","target_fps":29.97}', "settings",
       {"target_fps": 29.97}),
    ok("settings-fps-limits", '{"type":"settings","target_fps":240}', "settings",
       {"target_fps": 240}),
    ok("settings-mode-impostor", '{"type":"settings","mode":"impostor"}', "settings",
       {"mode": "impostor"}),
    ok("settings-quality-limits", '{"type":"settings","quality":1}', "settings", {"quality": 1}),
    ok("ack-basic", '{"type":"ack","frame":42}', "ack", {"frame": 42}),
    ok("ack-unrelated-field-ignored", '{"type":"ack","frame":7,"seq":"not checked"}', "ack",
       {"frame": 7}),
    ok("ping-empty", '{"type":"ping"}', "ping", {}),
    ok("ping-id-and-t", '{"type":"ping","id":9,"t":123456.25}', "ping", {"id": 9, "t": 123456.25}),
]

client_invalid = [
    # not JSON / not an object
    bad("empty", "", "bad_json"),
    bad("whitespace-only", "  \n\t ", "bad_json"),
    bad("plain-text", "hello", "bad_json"),
    bad("truncated", '{"type":"hello","version":1', "bad_json"),
    bad("trailing-garbage", '{"type":"ping"} x', "bad_json"),
    bad("two-objects", '{"type":"ping"}{"type":"ping"}', "bad_json"),
    bad("trailing-comma", '{"type":"ping",}', "bad_json"),
    bad("comment", '{"type":"ping"/* hi */}', "bad_json"),
    bad("single-quotes", "{'type':'ping'}", "bad_json"),
    bad("nan-literal", cam_raw("yaw", "NaN"), "bad_json"),
    bad("infinity-literal", cam_raw("yaw", "Infinity"), "bad_json"),
    bad("hex-number", cam_raw("seq", "0x10"), "bad_json"),
    bad("leading-zero", cam_raw("seq", "012"), "bad_json"),
    bad("bad-escape", '{"type":"ping","x":"\\x41"}', "bad_json"),
    bad("raw-control-char-in-string", '{"type":"ping","x":"a\nb"}', "bad_json"),
    bad("lone-surrogate", '{"type":"hello","version":1,"width":800,"height":600,'
        '"token":"\\ud800"}', "bad_json"),
    bad("byte-order-mark", "\ufeff" + '{"type":"ping"}', "bad_json"),
    bad("nul-byte-after-object", '{"type":"ping"}\u0000{"junk":1}', "bad_json"),
    bad("nul-byte-inside-string", '{"type":"ping","x":"a\u0000b"}', "bad_json"),
    bad("form-feed-is-not-whitespace", '\f{"type":"ping"}', "bad_json"),
    bad("nbsp-is-not-whitespace", '\u00a0{"type":"ping"}', "bad_json"),
    bad("plus-sign-number", cam_raw("seq", "+1"), "bad_json"),
    bad("bare-decimal-point", cam_raw("fov", "60."), "bad_json"),
    bad("top-level-array", '[{"type":"ping"}]', "bad_json"),
    bad("top-level-number", "1", "bad_json"),
    bad("top-level-string", '"hello"', "bad_json"),
    bad("top-level-null", "null", "bad_json"),
    bad("top-level-true", "true", "bad_json"),
    bad("nesting-17", '{"type":"ping","x":' + "[" * 16 + "]" * 16 + "}", "bad_json"),
    bad("nesting-60000-brackets", "@@", "bad_json", repeat={"unit": "[", "count": 60000}),
    # size
    bad("oversized-65537", HELLO, "too_large", pad_to=65537),
    bad("oversized-10MB", HELLO, "too_large", pad_to=10 * 1024 * 1024),
    bad("oversized-token-in-big-message", '{"type":"hello","version":1,"width":800,'
        '"height":600,"token":"@@"}', "too_large", repeat={"unit": "x", "count": 70000}),
    # type
    bad("empty-object", "{}", "missing_field", "type"),
    bad("missing-type", '{"version":1,"width":800,"height":600}', "missing_field", "type"),
    bad("type-number", '{"type":5}', "bad_type", "type"),
    bad("type-null", '{"type":null}', "bad_type", "type"),
    bad("type-array", '{"type":["hello"]}', "bad_type", "type"),
    bad("unknown-type", '{"type":"teleport","pos":[0,0,0]}', "unknown_type", "type"),
    bad("type-wrong-case", '{"type":"Hello","version":1,"width":800,"height":600}',
        "unknown_type", "type"),
    bad("type-empty-string", '{"type":""}', "unknown_type", "type"),
    bad("server-type-from-client", '{"type":"welcome"}', "unknown_type", "type"),
    # hello
    bad("hello-missing-version", hello_without("version"), "missing_field", "version"),
    bad("hello-version-2", hello_raw("version", "2"), "version_unsupported", "version"),
    bad("hello-version-0", hello_raw("version", "0"), "version_unsupported", "version"),
    bad("hello-version-string", hello_raw("version", '"1"'), "bad_type", "version"),
    bad("hello-version-fraction", hello_raw("version", "1.5"), "bad_type", "version"),
    bad("hello-missing-width", hello_without("width"), "missing_field", "width"),
    bad("hello-missing-height", hello_without("height"), "missing_field", "height"),
    bad("hello-width-0", hello_raw("width", "0"), "out_of_range", "width"),
    bad("hello-width-negative", hello_raw("width", "-800"), "out_of_range", "width"),
    bad("hello-width-15", hello_raw("width", "15"), "out_of_range", "width"),
    bad("hello-width-4097", hello_raw("width", "4097"), "out_of_range", "width"),
    bad("hello-height-100000", hello_raw("height", "100000"), "out_of_range", "height"),
    bad("hello-width-1e20", hello_raw("width", "1e20"), "out_of_range", "width"),
    bad("hello-width-2^64", hello_raw("width", "18446744073709551616"), "out_of_range", "width"),
    bad("hello-width-string", hello_raw("width", '"800"'), "bad_type", "width"),
    bad("hello-width-fraction", hello_raw("width", "800.5"), "bad_type", "width"),
    bad("hello-width-null", hello_raw("width", "null"), "bad_type", "width"),
    bad("hello-width-bool", hello_raw("width", "true"), "bad_type", "width"),
    bad("hello-width-array", hello_raw("width", "[800]"), "bad_type", "width"),
    bad("hello-width-overflow-1e309", hello_raw("width", "1e309"), "not_finite"),
    bad("hello-token-number", hello_raw("token", "12345"), "bad_type", "token"),
    bad("hello-token-1025-bytes", '{"type":"hello","version":1,"width":800,"height":600,'
        '"token":"@@"}', "out_of_range", "token", repeat={"unit": "k", "count": 1025}),
    bad("hello-client-257-bytes", '{"type":"hello","version":1,"width":800,"height":600,'
        '"client":"@@"}', "out_of_range", "client", repeat={"unit": "c", "count": 257}),
    # camera
    bad("camera-missing-seq", cam_without("seq"), "missing_field", "seq"),
    bad("camera-missing-pos", cam_without("pos"), "missing_field", "pos"),
    bad("camera-missing-yaw", cam_without("yaw"), "missing_field", "yaw"),
    bad("camera-missing-pitch", cam_without("pitch"), "missing_field", "pitch"),
    bad("camera-missing-fov", cam_without("fov"), "missing_field", "fov"),
    bad("camera-seq-negative", cam(seq=-1), "out_of_range", "seq"),
    bad("camera-seq-2^32", cam(seq=4294967296), "out_of_range", "seq"),
    bad("camera-seq-2^64", cam_raw("seq", "18446744073709551616"), "out_of_range", "seq"),
    bad("camera-seq-fraction", cam(seq=1.5), "bad_type", "seq"),
    bad("camera-seq-string", cam(seq="1"), "bad_type", "seq"),
    bad("camera-pos-2-elements", cam(pos=[0, 1]), "bad_type", "pos"),
    bad("camera-pos-4-elements", cam(pos=[0, 1, 2, 3]), "bad_type", "pos"),
    bad("camera-pos-empty", cam(pos=[]), "bad_type", "pos"),
    bad("camera-pos-object", cam(pos={"x": 0, "y": 1, "z": 2}), "bad_type", "pos"),
    bad("camera-pos-number", cam(pos=5), "bad_type", "pos"),
    bad("camera-pos-string-element", cam(pos=["0", 1, 2]), "bad_type", "pos[0]"),
    bad("camera-pos-null-element", cam(pos=[0, None, 2]), "bad_type", "pos[1]"),
    bad("camera-pos-nested-array", cam(pos=[0, 1, [2]]), "bad_type", "pos[2]"),
    bad("camera-pos-too-far", cam(pos=[0, 0, 1e7]), "out_of_range", "pos[2]"),
    bad("camera-pos-1e308", cam_raw("pos", "[1e308,0,0]"), "out_of_range", "pos[0]"),
    bad("camera-pos-overflow-1e309", cam_raw("pos", "[1e309,0,0]"), "not_finite"),
    bad("camera-yaw-overflow-minus-1e309", cam_raw("yaw", "-1e309"), "not_finite"),
    bad("camera-yaw-string", cam(yaw="90"), "bad_type", "yaw"),
    bad("camera-pitch-90", cam(pitch=90), "out_of_range", "pitch"),
    bad("camera-pitch-minus-89.91", cam(pitch=-89.91), "out_of_range", "pitch"),
    bad("camera-fov-0", cam(fov=0), "out_of_range", "fov"),
    bad("camera-fov-0.5", cam(fov=0.5), "out_of_range", "fov"),
    bad("camera-fov-180", cam(fov=180), "out_of_range", "fov"),
    bad("camera-fov-bool", cam(fov=False), "bad_type", "fov"),
    bad("camera-t-negative", cam(t=-1), "out_of_range", "t"),
    bad("camera-t-string", cam(t="now"), "bad_type", "t"),
    bad("camera-overflow-in-unknown-field", '{"type":"ping","junk":1e400}', "not_finite"),
    # settings
    bad("settings-fps-0", '{"type":"settings","target_fps":0}', "out_of_range", "target_fps"),
    bad("settings-fps-241", '{"type":"settings","target_fps":241}', "out_of_range", "target_fps"),
    bad("settings-fps-negative", '{"type":"settings","target_fps":-30}', "out_of_range",
        "target_fps"),
    bad("settings-fps-1e308", '{"type":"settings","target_fps":1e308}', "out_of_range",
        "target_fps"),
    bad("settings-fps-string", '{"type":"settings","target_fps":"60"}', "bad_type", "target_fps"),
    bad("settings-mode-unknown", '{"type":"settings","mode":"fast"}', "out_of_range", "mode"),
    bad("settings-mode-bool", '{"type":"settings","mode":true}', "bad_type", "mode"),
    bad("settings-quality-0", '{"type":"settings","quality":0}', "out_of_range", "quality"),
    bad("settings-quality-101", '{"type":"settings","quality":101}', "out_of_range", "quality"),
    bad("settings-quality-fraction", '{"type":"settings","quality":50.5}', "bad_type", "quality"),
    bad("settings-width-8", '{"type":"settings","width":8}', "out_of_range", "width"),
    bad("settings-height-negative", '{"type":"settings","height":-600}', "out_of_range", "height"),
    # ack / ping
    bad("ack-missing-frame", '{"type":"ack"}', "missing_field", "frame"),
    bad("ack-frame-negative", '{"type":"ack","frame":-5}', "out_of_range", "frame"),
    bad("ack-frame-string", '{"type":"ack","frame":"1"}', "bad_type", "frame"),
    bad("ping-id-negative", '{"type":"ping","id":-1}', "out_of_range", "id"),
    bad("ping-t-string", '{"type":"ping","t":"x"}', "bad_type", "t"),
]

# ---- server -> client ----
WELCOME = {
    "type": "welcome", "version": 1, "session": "s-0001", "server": "canopy/0.1.0",
    "server_us": 1234567, "epoch": "server_start",
    "scene": {"bounds": {"min": [-200, 0, -200], "max": [200, 31.5, 200]}, "instances": 160},
    "spawn": {"pos": [0, 1.7, 150], "yaw": 0, "pitch": -5, "fov": 60},
    "limits": {"min_width": 16, "min_height": 16, "max_width": 1920, "max_height": 1080,
               "min_target_fps": 1, "max_target_fps": 120, "min_quality": 30, "max_quality": 95,
               "max_message_bytes": 65536, "max_frames_in_flight": 2, "max_camera_rate": 240},
    "settings": {"width": 800, "height": 600, "target_fps": 30, "mode": "impostor",
                 "quality": 80},
}
STATS = {
    "type": "stats", "server_us": 9000000, "fps": 29.8, "target_fps": 30, "width": 800,
    "height": 600, "mode": "impostor", "frame_ms": 12.5, "render_ms": 8.25, "encode_ms": 2.5,
    "latency_ms": 21.75, "frames_sent": 268, "frames_dropped": 3, "bytes_sent": 14500000,
    "impostors_displayed": 142, "impostors_rendered": 17, "scene_quality": 0.93,
    "failure_rate": 0.012,
}


def j(o):
    return json.dumps(o, separators=(",", ":"))


def edit(base, path, value, delete=False):
    o = json.loads(json.dumps(base))
    keys = path.split(".")
    cur = o
    for k in keys[:-1]:
        cur = cur[k]
    if delete:
        del cur[keys[-1]]
    else:
        cur[keys[-1]] = value
    return j(o)


server_valid = [
    ok("welcome-full", j(WELCOME), "welcome", WELCOME),
    ok("welcome-unknown-fields-ignored", edit(WELCOME, "scene.terrain", {"size": [400, 400]}),
       "welcome", {"session": "s-0001"}),
    ok("stats-full", j(STATS), "stats", STATS),
    ok("stats-minimal-defaults", j({"type": "stats", "server_us": 1, "fps": 0, "width": 16,
                                    "height": 16, "mode": "true"}), "stats",
       {"frames_sent": 0, "scene_quality": 0, "mode": "true"}),
    ok("error-basic", j({"type": "error", "code": "out_of_range", "message": "'fov' is out of "
                         "range", "fatal": False, "field": "fov"}), "error",
       {"code": "out_of_range", "field": "fov", "fatal": False}),
    ok("error-fatal", j({"type": "error", "code": "server_full", "message": "server full",
                         "fatal": True}), "error", {"code": "server_full", "fatal": True}),
    ok("error-fatal-defaults-false", j({"type": "error", "code": "rate_limited",
                                        "message": "slow down"}), "error", {"fatal": False}),
    ok("error-unknown-code-accepted", j({"type": "error", "code": "quota_exceeded",
                                         "message": "future code"}), "error", None),
    ok("pong-full", j({"type": "pong", "id": 3, "t": 5000.5, "server_us": 777}), "pong",
       {"id": 3, "t": 5000.5, "server_us": 777}),
    ok("pong-minimal", j({"type": "pong", "server_us": 0}), "pong", {"server_us": 0}),
    ok("bye-shutdown", j({"type": "bye", "code": 1001, "reason": "shutdown",
                          "message": "server stopping"}), "bye",
       {"code": 1001, "reason": "shutdown"}),
    ok("bye-no-message", j({"type": "bye", "code": 1000, "reason": "normal"}), "bye",
       {"code": 1000, "message": ""}),
]

server_invalid = [
    bad("welcome-missing-limits", edit(WELCOME, "limits", None, delete=True), "missing_field",
        "limits"),
    bad("welcome-version-2", edit(WELCOME, "version", 2), "version_unsupported", "version"),
    bad("welcome-session-number", edit(WELCOME, "session", 5), "bad_type", "session"),
    bad("welcome-bounds-2-elements", edit(WELCOME, "scene.bounds.min", [0, 0]), "bad_type",
        "scene.bounds.min"),
    bad("welcome-limits-max-width-5000", edit(WELCOME, "limits.max_width", 5000), "out_of_range",
        "limits.max_width"),
    bad("welcome-limits-missing-max-quality", edit(WELCOME, "limits.max_quality", None,
                                                   delete=True), "missing_field",
        "limits.max_quality"),
    bad("welcome-spawn-pitch-95", edit(WELCOME, "spawn.pitch", 95), "out_of_range",
        "spawn.pitch"),
    bad("welcome-settings-mode-bad", edit(WELCOME, "settings.mode", "fast"), "out_of_range",
        "settings.mode"),
    bad("welcome-scene-not-object", edit(WELCOME, "scene", [1, 2]), "bad_type", "scene"),
    bad("stats-fps-string", edit(STATS, "fps", "30"), "bad_type", "fps"),
    bad("stats-missing-server-us", edit(STATS, "server_us", None, delete=True), "missing_field",
        "server_us"),
    bad("stats-scene-quality-1.5", edit(STATS, "scene_quality", 1.5), "out_of_range",
        "scene_quality"),
    bad("stats-frames-negative", edit(STATS, "frames_sent", -1), "out_of_range", "frames_sent"),
    bad("stats-server-us-above-2^53", edit(STATS, "server_us", 2**53), "out_of_range",
        "server_us"),
    bad("error-missing-code", j({"type": "error", "message": "x"}), "missing_field", "code"),
    bad("error-fatal-string", j({"type": "error", "code": "internal", "message": "x",
                                 "fatal": "yes"}), "bad_type", "fatal"),
    bad("pong-missing-server-us", j({"type": "pong", "id": 1}), "missing_field", "server_us"),
    bad("bye-code-999", j({"type": "bye", "code": 999, "reason": "x"}), "out_of_range", "code"),
    bad("bye-missing-reason", j({"type": "bye", "code": 1000}), "missing_field", "reason"),
    bad("unknown-server-type", j({"type": "frame"}), "unknown_type", "type"),
    bad("client-type-from-server", j({"type": "camera"}), "unknown_type", "type"),
    bad("server-not-object", "[]", "bad_json"),
]

here = os.path.dirname(os.path.abspath(__file__))
for fname, cases, what in [
        ("client-valid.json", client_valid, "valid client messages"),
        ("client-invalid.json", client_invalid, "invalid client messages"),
        ("server-valid.json", server_valid, "valid server messages"),
        ("server-invalid.json", server_invalid, "invalid server messages")]:
    names = [c["name"] for c in cases]
    assert len(names) == len(set(names)), fname
    doc = {"description": f"Canopy protocol v1 {what}; generated by gen_message_vectors.py "
                          "(see its docstring for repeat/pad_to).", "cases": cases}
    with open(os.path.join(here, fname), "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1, ensure_ascii=True)
        f.write("\n")
    print(fname, len(cases))
