#!/usr/bin/env bash
# The test suites under sanitizers, each in its own gcc build folder:
#   address  ASan + UBSan (build-asan/): builds everything, runs the unit suite
#   thread   TSan (build-tsan/): builds the service and client suites and runs them
# A sanitizer report fails the test that printed it, so the script exits non-zero on any report.
# Usage: scripts/sanitize.sh address|thread [CTEST ARGS...]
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
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:report_signal_unsafe=0
if [[ $mode == address ]]; then
  cmake --build "$build" --parallel "$(nproc)"
  labels=(-L unit)
else
  cmake --build "$build" --parallel "$(nproc)" --target smnet_service_test smnet_client_test
  labels=(-L '^(service|client)$')
fi
ctest --test-dir "$build" "${labels[@]}" --output-on-failure --parallel "$(nproc)" --timeout 1500 "$@"
