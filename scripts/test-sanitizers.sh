#!/usr/bin/env bash
# Builds the GoogleTest binaries under the sanitizers and runs them:
#   asan: address + undefined behaviour (UB aborts the test), every test not labelled slow;
#   tsan: thread sanitizer, the tests whose code runs worker threads (flow cache, batch loader);
#   asan-core: address + UB on the folders without libtorch (common, sim, render, tasks, flow),
#     the physics, rendering, dataset and flow-kernel code; the run CI does (it fits CI's time,
#     where the whole asan build beside the release build does not).
# Usage: bash scripts/test-sanitizers.sh [asan|asan-core|tsan|all]   (default all)
set -euo pipefail
cd "$(dirname "$0")/.."
which="${1:-all}"
case "$which" in asan | asan-core | tsan | all) ;; *)
  echo "test-sanitizers: unknown run '$which' (use asan, asan-core, tsan or all)" >&2
  exit 2
  ;;
esac
jobs="$(nproc)"
supp="$PWD/tests/sanitizers"

# Leaks are checked; the suppressions name only third-party libraries (Mesa, libtorch).
# intercept_tls_get_addr=0: GCC 12's sanitizer runtime guesses that a dynamic TLS block (Mesa's
# driver threads have them) starts with a pre-glibc-2.25 header whenever its address is 16 bytes
# past a 4 KiB boundary, and reads the two words before it as the block's range; when a block
# lands there by chance (about 1 in 256), LeakSanitizer's tracer segfaults scanning that range at
# exit ("Tracer caught signal 11") after the test has passed. Not intercepting __tls_get_addr
# skips the guess; the cost is that dynamic TLS is not scanned for leak roots. GCC 14 replaced
# the guess with an allocator lookup.
asan_ctest() {
  ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:intercept_tls_get_addr=0" \
    LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0" \
    UBSAN_OPTIONS="print_stacktrace=1" \
    ctest --preset asan -j"$jobs" --timeout 900 -LE slow "$@"
}

if [[ $which == asan || $which == all ]]; then
  cmake --preset asan -DMTP_BUILD_BENCH=OFF >/dev/null
  cmake --build --preset asan -j"$jobs" --target mtp_gtests
  asan_ctest
elif [[ $which == asan-core ]]; then
  cmake --preset asan -DMTP_BUILD_BENCH=OFF >/dev/null
  cmake --build --preset asan -j"$jobs" --target mtp_gtests_common mtp_gtests_sim \
    mtp_gtests_render mtp_gtests_tasks mtp_gtests_flow
  asan_ctest -L '^(common|sim|render|tasks|flow)$'
fi

if [[ $which == tsan || $which == all ]]; then
  cmake --preset tsan -DMTP_BUILD_BENCH=OFF >/dev/null
  cmake --build --preset tsan -j"$jobs" --target cache_test policy_training_test
  TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp" \
    ctest --preset tsan -j"$jobs" --timeout 900 -R '^(FlowCacheTest|DataTest)\.'
fi
