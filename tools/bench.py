#!/usr/bin/env python3
"""./canopy bench: the standard benchmark runs, as tables (and plots) of canopy-bench reports.

  ./canopy bench                 short standard set: thesis scenes, true vs impostored
  ./canopy bench --trade         target-FPS sweep on one scene: achieved FPS vs failure rate
                                 and PSNR, true rendering alongside (table + PNG plot)
  ./canopy bench --planners      gremm vs threshold vs roundrobin on one scene, and gremm at
                                 each baseline's achieved frame rate between two runs of it
  ./canopy bench --thesis        the thesis's result tables (GREMM.md section 11) re-run

Options: --duration S (impostored runs; true runs use min(S, 10)), --scene FILE, --out DIR
(reports, tables, plots; default build/bench), --width/--height, --reference-every N.
Every number comes from a canopy-bench report written in this run. CANOPY_BENCH=PATH picks
another canopy-bench binary.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.environ.get("CANOPY_BENCH") or os.path.join(ROOT, "build", "bin", "canopy-bench")
SCENES = os.path.join(ROOT, "server", "scenes")
HOSTS = []  # every report's "host" (the machine's CPU shares during that run)
TIGHT_THRESHOLD = 0.1  # --planners: threshold's error for its second, stronger run
SHIFTS = []  # every report's "reference.shifted_true" (true geometry against itself, shifted)


def run(args, scene, mode, target, duration, extra=(), again=False):
    tag = "-".join([os.path.basename(scene).replace(".json", ""), mode, "%gfps" % target] +
                   [e.lstrip("-") for e in extra] + (["again"] if again else []))
    report = os.path.join(args.out, tag + ".json")
    cmd = [BENCH, "--scene", scene, "--mode", mode, "--target-fps", str(target),
           "--duration", str(duration), "--width", str(args.width), "--height", str(args.height),
           "--report", report, "--quiet"]
    if mode == "impostor" and args.reference_every:
        cmd += ["--reference-every", str(args.reference_every)]
    cmd += list(extra)
    print("  $ " + " ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd),
          file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(report) as f:
        j = json.load(f)
    if j.get("host"):
        HOSTS.append(j["host"])
    if (j.get("reference") or {}).get("shifted_true"):
        SHIFTS.append(j["reference"]["shifted_true"])
    return j


def host_summary():
    """One line on the machine's load over the runs: a slow run is explained, not guessed at."""
    if not HOSTS:
        return "host load: not measured (no /proc/stat)"
    span = lambda k: "%.0f-%.0f %%" % (100 * min(h[k] for h in HOSTS), 100 * max(h[k] for h in HOSTS))
    return ("host load over the %d runs: steal (CPU the hypervisor gave other guests) %s, other "
            "processes %s of the CPU" % (len(HOSTS), span("steal_fraction"), span("other_cpu_fraction")))


def shift_summary():
    """The PSNR two correct renderings a sub-pixel apart score: a yardstick for the PSNR columns
    where impostors make most of the picture (they never put samples where the true ones fall)."""
    if not SHIFTS:
        return ""
    span = lambda k: "%.1f-%.1f dB" % (min(s[k] for s in SHIFTS), max(s[k] for s in SHIFTS))
    px = sorted({s["pixels"] for s in SHIFTS})
    return ("\nPSNR yardstick: true geometry against itself turned %s px right and down scores %s "
            "(4x4: %s) over the %d impostored runs" % (
                "/".join("%g" % p for p in px), span("psnr_db_mean"), span("psnr_box4_db_mean"),
                len(SHIFTS)))


def footer():
    return host_summary() + shift_summary()


def fmt(v, spec="%.1f"):
    return "-" if v is None else spec % v


def row_pair(scene, target, t, i):
    ref = i.get("reference") or {}
    ratio = i["fps"]["mean"] / t["fps"]["mean"] if t["fps"]["mean"] else float("nan")
    shifted = ref.get("shifted_true") or {}
    yardstick = ("%.1f / %.1f" % (shifted["psnr_db_mean"], shifted["psnr_box4_db_mean"])
               if shifted else "-")
    median = ("%s / %s" % (fmt(ref.get("psnr_db_median")), fmt(ref.get("psnr_box4_db_median")))
              if ref else "-")
    exact = ("%d / %d" % (ref["exact_frames"], ref["frames_compared"])
             if "exact_frames" in ref else "-")
    return ("| %s | %d | %g | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
        os.path.basename(scene).replace(".json", ""), i["instances"], target,
        fmt(t["fps"]["mean"], "%.2f"), fmt(i["fps"]["mean"], "%.2f"),
        fmt(i["fps"].get("after_warmup"), "%.2f"), fmt(ratio, "%.1fx"),
        fmt(100 * i["failure_rate"], "%.2f %%"), fmt(ref.get("psnr_db_mean")),
        fmt(ref.get("psnr_box4_db_mean")), median, exact, fmt(i["mean_scene_quality"], "%.2f"),
        fmt(pct(i.get("floor_bound_fraction")), "%.0f %%"), yardstick))


def pct(v):
    return None if v is None else 100 * v


# "after 2 s": the impostored rate without the start-up (canopy-bench's fps.after_warmup).
# "PSNR 4x4": both frames averaged over 4x4 blocks first (no pixel-level foliage aliasing).
# "median", "exact": the median PSNR (plain / 4x4) and the compared frames that equal their
# reference (the whole view drawn true: 99 dB, the cap, which lifts the mean of the dB values).
# "floor-bound": frames whose planned draws exceed the frame budget itself (the target is
# then out of the planner's reach; canopy-bench's floor_bound_fraction).
# "truth 1/4 px off": true geometry against itself turned a quarter pixel, plain / 4x4: what
# two correct renderings of the scene score (canopy-bench's reference.shifted_true).
HEADER = ("| scene | instances | target FPS | true FPS | impostored FPS | after 2 s | ratio |"
          " failure rate | PSNR mean (dB) | PSNR 4x4 (dB) | median (dB) | exact | scene quality |"
          " floor-bound | truth 1/4 px off (dB) |\n"
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
          " --- |")


def machine():
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return "%s, %d cores, %s" % (cpu, os.cpu_count() or 0, platform.platform())


def pairs(args, runs):
    lines = [HEADER]
    true_cache = {}
    for scene, target in runs:
        if scene not in true_cache:
            true_cache[scene] = run(args, scene, "true", target, min(args.duration, 10))
        imp = run(args, scene, "impostor", target, args.duration)
        lines.append(row_pair(scene, target, true_cache[scene], imp))
        print(lines[-1], flush=True)
    renderer = next(iter(true_cache.values()))["renderer"] if true_cache else "?"
    return lines, renderer


def standard(args):
    runs = [(os.path.join(SCENES, "thesis-23k-160.json"), 20),
            (os.path.join(SCENES, "thesis-4k-1280.json"), 20)]
    lines, renderer = pairs(args, runs)
    print("\n" + "\n".join(lines) + "\n\nrenderer: %s; machine: %s\n%s" % (renderer, machine(),
                                                                       footer()))


def thesis(args):
    s = lambda n: os.path.join(SCENES, n + ".json")
    runs = [(s("thesis-23k-%d" % n), 20) for n in (20, 40, 80, 160)]
    runs += [(s("thesis-23k-160"), 10), (s("thesis-23k-320"), 10)]
    runs += [(s("thesis-23k-80"), 40), (s("thesis-23k-160"), 40)]
    runs += [(s("thesis-4k-%d" % n), 20) for n in (160, 640, 1280)]
    runs += [(s("thesis-4k-1280"), 10), (s("thesis-4k-2560"), 10)]
    runs += [(s("thesis-mix-%d" % n), 15) for n in (1, 8, 16)]
    lines, renderer = pairs(args, runs)
    out = os.path.join(args.out, "thesis-tables.md")
    with open(out, "w") as f:
        f.write("Renderer: %s\n\nMachine: %s\n\n%s\n\n%s\n" % (renderer, machine(), "\n".join(lines),
                                                         footer()))
    print("\n".join(lines) + "\n\n" + footer() + "\nwritten: " + os.path.relpath(out, ROOT))


def trade(args):
    scene = args.scene or os.path.join(SCENES, "thesis-23k-160.json")
    targets = [5, 10, 20, 30, 40, 60]
    t = run(args, scene, "true", 20, min(args.duration, 10))
    rows = []
    for target in targets:
        i = run(args, scene, "impostor", target, args.duration)
        ref = i.get("reference") or {}
        rows.append((target, i["fps"]["mean"], 100 * i["failure_rate"], ref.get("psnr_db_mean"),
                     i["mean_scene_quality"], ref.get("psnr_box4_db_mean")))
    table = ["| target FPS | achieved FPS | failure rate (%) | PSNR mean (dB) | PSNR 4x4 (dB) |"
             " scene quality |", "| --- | --- | --- | --- | --- | --- |"]
    table += ["| %g | %.2f | %.2f | %s | %s | %.2f |" % (r[0], r[1], r[2], fmt(r[3]), fmt(r[5]), r[4])
              for r in rows]
    table.append("| true geometry | %.2f | 0 | (reference) | (reference) | 1.00 |" % t["fps"]["mean"])
    base = os.path.join(args.out, "trade")
    with open(base + ".dat", "w") as f:
        f.write("# target achieved_fps failure_pct psnr_db\n")
        for r in rows:
            f.write("%g %.4f %.4f %s\n" % (r[0], r[1], r[2], "NaN" if r[3] is None else "%.3f" % r[3]))
    with open(base + ".md", "w") as f:
        f.write("Scene: %s, %dx%d, renderer %s\n\n%s\n\n%s\n" % (
            os.path.relpath(scene, ROOT), args.width, args.height, t["renderer"], "\n".join(table),
            footer()))
    gp = """set terminal pngcairo size 900,540 font ',11'
set output '%s.png'
set title 'Speed/accuracy trade: %s (true geometry: %.2f FPS)'
set xlabel 'achieved frame rate (FPS)'
set ylabel 'failure rate (%%)'
set yrange [0:%g]
set y2label 'PSNR vs true geometry (dB)'
set ytics nomirror
set y2tics
set grid
set key top left
plot '%s.dat' using 2:3 with linespoints lw 2 pt 7 title 'failure rate', \\
     '' using 2:4 axes x1y2 with linespoints lw 2 pt 5 title 'PSNR', \\
     '' using 2:3:(sprintf('%%g', $1)) with labels offset 0,1 notitle
""" % (base, os.path.basename(scene), t["fps"]["mean"],
       # From 0 and at least to the thesis's "hardly noticeable" 0.5 %: an all-zero column
       # would otherwise be an empty range.
       max(0.5, 1.15 * max(r[2] for r in rows)), base)
    subprocess.run(["gnuplot"], input=gp.encode(), check=True)
    print("\n".join(table) + "\n\n%s\nwritten: %s.md, %s.png" % (
        footer(), os.path.relpath(base, ROOT), os.path.relpath(base, ROOT)))


def planners(args):
    """Side by side on one scene, then GREMM again at each baseline's achieved frame rate.

    threshold has no budget and roundrobin a fixed refresh count, so their frame rate is
    whatever their work costs; GREMM's follows its target. "At equal frame rate" therefore
    means GREMM run with its target set to the rate a baseline achieved. Each such run comes
    right after that baseline's, and the baseline runs once more right after it: a shared
    machine's speed drifts over minutes, and a baseline whose two runs differ says by how much
    the comparison between them can be off. threshold runs at its default error (0.25) and at
    TIGHT_THRESHOLD.
    """
    scene = args.scene or os.path.join(SCENES, "thesis-23k-160.json")
    table = ["| planner | target | achieved FPS | failure rate (%) | pops | PSNR mean (dB) |"
             " PSNR 4x4 (dB) | scene quality | bakes |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    drift = []

    def one(planner, target, label, on=scene, again=False):
        i = run(args, on, "impostor", target, args.duration, ["--planner", planner], again)
        ref = i.get("reference") or {}
        # The baselines are given the same --target-fps, but it does not steer them.
        shown_target = "%g" % target if planner == "gremm" else "-"
        table.append("| %s | %s | %.2f | %.2f | %d | %s | %s | %.3f | %d |" % (
            label, shown_target, i["fps"]["mean"], 100 * i["failure_rate"], i["pops"],
            fmt(ref.get("psnr_db_mean")), fmt(ref.get("psnr_box4_db_mean")),
            i["mean_scene_quality"], i["impostor_renders"]))
        print(table[-1], flush=True)
        return i["fps"]["mean"]

    one("gremm", 20, "gremm")
    # threshold at its default error (0.25) bakes almost nothing after its first frame; a
    # tighter one is the stronger baseline, so it runs too, from a copy of the scene.
    with open(scene) as f:
        tight = json.load(f)
    tight.setdefault("impostors", {})["threshold_error"] = TIGHT_THRESHOLD
    tight_scene = os.path.join(args.out, os.path.basename(scene).replace(
        ".json", "-threshold-%g.json" % TIGHT_THRESHOLD))
    with open(tight_scene, "w") as f:
        json.dump(tight, f)
    tight_label = "threshold %g" % TIGHT_THRESHOLD
    for planner, label, on in (("threshold", "threshold", scene),
                               ("threshold", tight_label, tight_scene),
                               ("roundrobin", "roundrobin", scene)):
        before = one(planner, 20, label, on)
        target = round(before, 1)
        if target > 0:
            one("gremm", target, "gremm at %s's rate" % label)
            after = one(planner, 20, label + ", again", on, True)
            drift.append("%s %.2f then %.2f FPS (%+.1f %%)" % (
                label, before, after, 100 * (after - before) / before))
    print("\n".join(table) + "\n\nbaselines before and after GREMM at their rate: " +
          "; ".join(drift) + "\n" + footer())


def main():
    ap = argparse.ArgumentParser(prog="./canopy bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--trade", action="store_true")
    g.add_argument("--planners", action="store_true")
    g.add_argument("--thesis", action="store_true")
    ap.add_argument("--duration", type=float, default=20)
    ap.add_argument("--scene")
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "bench"))
    ap.add_argument("--width", type=int, default=800)
    ap.add_argument("--height", type=int, default=600)
    ap.add_argument("--reference-every", type=int, default=10)
    args = ap.parse_args()
    if not os.access(BENCH, os.X_OK):
        sys.exit("bench: %s is not built (run ./canopy build)" % BENCH)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.time()
    (trade if args.trade else planners if args.planners else thesis if args.thesis else standard)(args)
    print("(%.0f s)" % (time.time() - t0), file=sys.stderr)


if __name__ == "__main__":
    main()
