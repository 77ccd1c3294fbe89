#!/usr/bin/env bash
# The test suites under sanitizers, each in its own gcc build folder:
#   address  ASan + UBSan (build-asan/): builds everything, runs the unit suite
#   thread   TSan (build-tsan/): builds the service and client suites and runs them
# A sanitizer report fails the test that printed it, so the script exits non-zero on any report.
# Usage: scripts/sanitize.sh address|thread [CTEST ARGS (address) or GTEST ARGS (thread)...]
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:?usage: scripts/sanitize.sh address|thread}
shift
case $mode in
  address) build=build-asan; options=(-DSMNET_SANITIZE=address,undefined) ;;
  thread) build=build-tsan; options=(-DSMNET_SANITIZE=thread) ;;
  *) echo "sanitize: unknown mode '$mode' (address or thread)" >&2; exit 2 ;;
esac
bash scripts/configure-sanitized.sh "$build" "${options[@]}"
# Leaks are not reported: LibTorch and Cyclone DDS keep process-lifetime allocations by design.
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=0:detect_stack_use_after_return=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:report_signal_unsafe=0:suppressions=$PWD/tests/tsan.supp"
if [[ $mode == address ]]; then
  cmake --build "$build" --parallel "$(nproc)"
  status=0
  ctest --test-dir "$build" -L unit --output-on-failure --parallel "$(nproc)" --timeout 1500 "$@" \
    > "$build/ctest.log" 2>&1 || status=1
  # One line that names what failed, because the full log is long.
  echo "sanitize address: $(grep -cE 'ERROR: AddressSanitizer|runtime error:' "$build/ctest.log") reports;" \
    "$(grep -E 'tests passed|tests failed' "$build/ctest.log" | tail -1);" \
    "failed: $(grep -E '^\s+[0-9]+ - ' "$build/ctest.log" | awk '{print $3}' | tr '\n' ' ')"
  [[ $status == 0 ]] || grep -m 3 -B 2 -A 12 -E "ERROR: AddressSanitizer|runtime error:|Failure" "$build/ctest.log"
  exit "$status"
else
  # Each suite runs whole in one process, so that its tests' threads (workers, DDS) overlap as in use.
  suites=(smnet_service_test smnet_client_test)
  cmake --build "$build" --parallel "$(nproc)" --target "${suites[@]}"
  status=0
  for suite in "${suites[@]}"; do
    "$build/bin/$suite" --gtest_brief=1 "$@" > "$build/$suite.log" 2>&1 || status=1
    echo "sanitize thread: $suite: $(grep -cE 'WARNING: ThreadSanitizer' "$build/$suite.log") reports; $(grep -E '^\[  (PASSED|FAILED)' "$build/$suite.log" | tr '\n' ' ')"
  done
  [[ $status == 0 ]] || grep -m 3 -A 12 -E "WARNING: ThreadSanitizer|Failure" "$build"/*.log
  exit "$status"
fi
