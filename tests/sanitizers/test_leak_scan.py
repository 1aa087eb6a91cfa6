#!/usr/bin/env python3
"""The asan suite's exit-time leak scan, checked where it can fail: in a GL test process.

With the options of tests/sanitizers/env.sh and the suppressions of lsan.supp:
  * a leak made in a GL test process is reported, and named (the suppressions hide only the GL
    libraries' own blocks, never a leak of ours);
  * a GL test whose driver-made dynamic TLS block lies 16 bytes past a page boundary passes.
    On that layout GCC 12's runtime misreads the block's extent and, with __tls_get_addr
    intercepted, the scan dies ("Tracer caught signal 11"); env.sh says why. The test moves
    the heap with a preloaded probe (heap_probe.c) until the block lies there and the runtime's
    default options crash on it, and checks that with the suite's the runtime records no TLS
    block (so it has none to misread) and the test passes at the same shift.

usage: test_leak_scan.py [-v]   (needs build-asan/, which ./canopy test builds before its suites)
"""
import math
import os
import re
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BIN = os.path.join(ROOT, "build-asan", "bin", "render_gltest")
# The GL test the crash was first seen in (CI, twice): it draws, so the driver's TLS is in use.
TEST = "RenderGL.ImpostorOctagonHoldsEveryCoveredTexel"
PAGE = 4096
# ASan's primary allocator (x86_64): size class c lives in [BEG + c * REGION, BEG + (c+1) * REGION).
PRIMARY_BEG, REGION = 0x600000000000, 1 << 36
MAX_TRIES = 24  # verbose runs to find the layout (about a second each; 2-3 are usual)
NEAR_TRIES = 6  # misses around one target before the next period


def suite_env():
    """The environment ctest-asan.sh gives the tests: env.sh sourced into this one."""
    out = subprocess.run(
        ["bash", "-c", '. tests/sanitizers/env.sh && env -0'],
        cwd=ROOT, env=dict(os.environ, CANOPY_ROOT=ROOT), check=True, capture_output=True).stdout
    return dict(kv.split("=", 1) for kv in out.decode().split("\0") if "=" in kv)


def with_option(env, var, option):
    env = dict(env)
    env[var] = env.get(var, "") + ":" + option
    return env


class LeakScan(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        if not os.access(BIN, os.X_OK):
            raise unittest.SkipTest(f"{BIN} is not built (cmake --build --preset asan)")
        cls.tmp = tempfile.TemporaryDirectory(prefix="canopy-leak-scan-")
        cls.probe = os.path.join(cls.tmp.name, "heap_probe.so")
        subprocess.run([os.environ.get("CC", "cc"), "-shared", "-fPIC", "-O1",
                        "-fno-omit-frame-pointer", "-o", cls.probe,
                        os.path.join(ROOT, "tests", "sanitizers", "heap_probe.c")], check=True)
        ldd = subprocess.run(["ldd", BIN], check=True, capture_output=True, text=True).stdout
        m = re.search(r"libasan\.so\S*\s+=>\s+(\S+)", ldd)
        if not m:
            raise AssertionError(f"{BIN} is not linked with libasan:\n{ldd}")
        # libasan must come first in the initial library list, then the probe.
        cls.preload = m.group(1) + ":" + cls.probe
        cls.env = suite_env()

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def run_test(self, env, **probe):
        env = dict(env, LD_PRELOAD=self.preload)
        env.update({f"HEAP_PROBE_{k.upper()}": str(v) for k, v in probe.items()})
        p = subprocess.run([BIN, f"--gtest_filter={TEST}"], cwd=ROOT, env=env,
                           capture_output=True, text=True, timeout=300)
        return p.returncode, p.stdout + p.stderr

    def test_a_leak_in_a_gl_process_is_reported_by_name(self):
        rc, out = self.run_test(self.env, leak=1)
        self.assertIn("[  PASSED  ]", out)
        self.assertNotEqual(rc, 0, "the scan let a leak through:\n" + out[-3000:])
        self.assertRegex(out, r"Direct leak of 77 byte\(s\) in 1 object\(s\)[^\n]*\n"
                              r"(\s+#\d+[^\n]*\n)*?\s+#\d+[^\n]*heap_probe_deliberate_leak")

    def verbose_run(self, shift, size, env=None):
        """A run moved by `shift` blocks, with the runtime's log of every __tls_get_addr it
        intercepts: (malloc'd dynamic TLS blocks, whether it took one for a pre-2.25 glibc block
        with a header (the misreading), exit status, output)."""
        env = with_option(env or with_option(self.env, "ASAN_OPTIONS", "intercept_tls_get_addr=1"),
                          "ASAN_OPTIONS", "verbosity=2")
        rc, out = self.run_test(env, shift=shift, size=size)
        blocks = [int(b, 16) for b in re.findall(r"__tls_get_addr: .*tls_beg: (0x[0-9a-f]+);", out)]
        heap = [b for b in blocks if PRIMARY_BEG <= b < PRIMARY_BEG + 64 * REGION]
        return heap, "glibc >=2.19 suspected" in out, rc, out

    def test_a_driver_tls_block_at_page_plus_16_does_not_crash_the_scan(self):
        heap, misread, rc, out = self.verbose_run(0, 0)  # unmoved: the first of the tries
        if not heap:
            self.fail("no malloc'd dynamic TLS block in this GL process: the layout this test "
                      "sets up does not arise with this driver")
        cls = (heap[0] - PRIMARY_BEG) // REGION
        chunk = 16 * cls
        # A request of `size` bytes takes a chunk of `chunk` (ASan adds a 16-byte redzone to
        # requests up to 48 bytes, 32 to those up to 96).
        size = chunk - 16 if chunk <= 64 else chunk - 32 if 80 < chunk <= 128 else 0
        if size <= 0:
            self.fail(f"the block sits in size class {cls} ({chunk} bytes), which the probe "
                      "cannot fill")
        # Find a shift that puts the first block at page + 16. Each kept request moves later
        # blocks of the class about one chunk on (not exactly: the thread cache refills in
        # batches, and other threads' allocations can take the very chunk wanted), so step
        # toward it, look at the neighbours when a step lands beside it, and after a few misses
        # go one period on, where the chunk at page + 16 comes round again.
        period = PAGE // math.gcd(chunk, PAGE)
        shift, tried, near, target = 0, {0: hex(heap[0])}, 1, 0
        while not misread and len(tried) < MAX_TRIES:
            if heap:
                # The nearest shift (never below none) that would land on page + 16.
                off = (16 - heap[0]) % PAGE
                step = min((k for k in range(-shift, PAGE) if (k * chunk - off) % PAGE == 0),
                           key=abs, default=0)
                shift = target = shift + step
            if near >= NEAR_TRIES:
                shift, near = target + period, 0
            while shift in tried:
                shift = next(s for d in range(1, PAGE) for s in (shift + d, shift - d)
                             if s >= 0 and s not in tried)
            heap, misread, rc, out = self.verbose_run(shift, size)
            tried[shift] = hex(heap[0]) if heap else None
            near += 1
        self.assertTrue(misread, "no shift put the block at page + 16 in "
                        f"{MAX_TRIES} runs (shift: block) {tried}")
        print(f"\nshift {shift} x {size} bytes puts the driver's TLS block at page + 16 "
              f"({len(tried)} runs)", file=sys.stderr)

        # The runtime's default, on that layout: the test passes, then the scan dies.
        self.assertIn("[  PASSED  ]", out)
        self.assertIn("Tracer caught signal", out,
                      "the runtime's own default no longer crashes on this layout (a fixed "
                      f"runtime?): env.sh's intercept_tls_get_addr=0 may be dropped; rc {rc}")
        # The suite's options at the same shift: the runtime records no TLS block at all, so it
        # has none to misread (where the heap puts a block also varies a little from run to run,
        # as other threads take the allocator's batches, so "none recorded" is the check).
        _, _, rc, out = self.verbose_run(shift, size, self.env)
        self.assertNotIn("__tls_get_addr:", out, "the suite's options intercept __tls_get_addr")
        self.assertNotIn("Tracer caught signal", out, out[-3000:])
        self.assertIn("[  PASSED  ]", out)
        self.assertEqual(rc, 0, out[-3000:])


if __name__ == "__main__":
    unittest.main()
