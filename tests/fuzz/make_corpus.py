#!/usr/bin/env python3
"""Writes the fuzz seed corpora (tests/fuzz/corpus/<target>/) from protocol/vectors/ and
server/scenes/. Run from anywhere; rewrites the corpus folders. Seeds over 8 KiB or a
target's -max_len are left out."""
import json
import pathlib
import re
import shutil

ROOT = pathlib.Path(__file__).resolve().parents[2]
VEC = ROOT / "protocol" / "vectors"
OUT = ROOT / "tests" / "fuzz" / "corpus"
MAX = {"protocol_client_fuzz": 70000, "protocol_server_fuzz": 70000, "frame_header_fuzz": 256,
       "scene_fuzz": 4096, "treegen_cli_fuzz": 512}


def expand(case):
    raw = case["raw"]
    if "repeat" in case:
        raw = raw.replace("@@", case["repeat"]["unit"] * case["repeat"]["count"], 1)
    data = raw.encode("utf-8")
    if "pad_to" in case:
        data += b" " * max(0, case["pad_to"] - len(data))
    return data


SEED_MAX = 8192  # bigger seeds only slow every run; libFuzzer grows inputs up to -max_len


def write(target, name, data):
    if len(data) > min(MAX[target], SEED_MAX):
        return
    folder = OUT / target
    folder.mkdir(parents=True, exist_ok=True)
    (folder / re.sub(r"[^A-Za-z0-9_.-]", "_", name)).write_bytes(data)


def main():
    for target in MAX:
        shutil.rmtree(OUT / target, ignore_errors=True)
    for f, target in [("client-valid.json", "protocol_client_fuzz"),
                      ("client-invalid.json", "protocol_client_fuzz"),
                      ("server-valid.json", "protocol_server_fuzz"),
                      ("server-invalid.json", "protocol_server_fuzz")]:
        for case in json.loads((VEC / f).read_text())["cases"]:
            write(target, f.split(".")[0] + "-" + case["name"], expand(case))
    for f in ["header-valid.json", "header-invalid.json"]:
        for case in json.loads((VEC / f).read_text())["cases"]:
            write("frame_header_fuzz", f.split(".")[0] + "-" + case["name"], bytes.fromhex(case["hex"]))
    for scene in sorted((ROOT / "server" / "scenes").glob("*.json")):
        write("scene_fuzz", scene.name, scene.read_bytes())
    cli = [["--species", "broadleaf", "--seed", "7", "--detail", "0.8", "--stats"],
           ["--species", "conifer", "--lods", "3", "--out", "t.glb"],
           ["--help"], ["--seed", "18446744073709551615", "--species", "x"],
           ["--detail", "1e-3", "--species", "broadleaf", "--out", "a.OBJ"]]
    for i, args in enumerate(cli):
        write("treegen_cli_fuzz", "args-%d" % i, "\n".join(args).encode())


if __name__ == "__main__":
    main()
