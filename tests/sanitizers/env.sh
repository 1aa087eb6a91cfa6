# Sanitizer options for the GCC address+undefined build (build-asan), sourced by ctest-asan.sh and
# test_leak_scan.py; the servers the tests start inherit them. Leak checks on, the first report
# fatal. (The fuzz suite's clang build sets its own.)
#
# intercept_tls_get_addr=0: GCC 12's runtime (Debian bookworm; google/sanitizers#1322, fixed
# upstream after GCC 13 and LLVM 16) intercepts __tls_get_addr to record each dynamic TLS block,
# and takes a block whose address is 16 bytes past a page boundary for a pre-2.25 glibc block with
# a header in front. With glibc 2.36 there is no header: it reads the two words before the block
# (ASan's own chunk header) as the block's start and size, and the exit-time leak scan then faults
# on that range ("Tracer caught signal 11: addr=0x3820"). Mesa's driver allocates such a block
# with malloc, so whether a GL test crashes depends on where the heap puts it, nearly the same
# place run after run: on one build and machine the same test crashes again and again (CI: twice
# in a row), and elsewhere never. Off, the block is still scanned as what it is (a heap block
# reachable from the thread's DTV), so leaks are still found; test_leak_scan.py checks both.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:intercept_tls_get_addr=0
export LSAN_OPTIONS="suppressions=${CANOPY_ROOT:?}/tests/sanitizers/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
