/* heap_probe: a library preloaded (after libasan) into a test binary by test_leak_scan.py.
 * Its constructor runs before the test's main():
 *   HEAP_PROBE_SHIFT=N, HEAP_PROBE_SIZE=S  allocate N blocks of S bytes and keep them, which moves
 *                                          every later block of S's size class N places on;
 *   HEAP_PROBE_LEAK=1                      allocate 77 bytes and drop the only pointer (a leak
 *                                          the exit-time scan must report, by this name).
 * Built by the test with the system C compiler; not part of any product target. */
#include <stdlib.h>

void* volatile heap_probe_sink;
void** heap_probe_kept; /* the shifted blocks stay reachable: they are not leaks */

__attribute__((noinline)) void heap_probe_deliberate_leak(void) {
  heap_probe_sink = malloc(77);
  heap_probe_sink = NULL;
}

__attribute__((constructor)) static void heap_probe_init(void) {
  const char* shift = getenv("HEAP_PROBE_SHIFT");
  const char* size = getenv("HEAP_PROBE_SIZE");
  if (shift && size) {
    const long n = atol(shift), s = atol(size);
    if (n > 0 && s > 0 && (heap_probe_kept = malloc((size_t)n * sizeof(void*))) != NULL)
      for (long i = 0; i < n; ++i) heap_probe_kept[i] = malloc((size_t)s);
  }
  if (getenv("HEAP_PROBE_LEAK")) heap_probe_deliberate_leak();
}
