#!/usr/bin/env bash
# Quick start, command 2: builds (if needed) and runs the whole test suite with CTest.
# The last line printed is CTest's count of tests run and failed; the exit status is non-zero on any failure.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh || { echo "test: build failed"; exit 1; }
log=build/ctest.log
ctest --test-dir build --output-on-failure --parallel "$(nproc)" --timeout 1500 "$@" 2>&1 | tee "$log"
status=${PIPESTATUS[0]}
summary=$(grep -E 'tests passed, [0-9]+ tests? failed out of [0-9]+' "$log" | tail -n 1)
echo "${summary:-test: ctest printed no summary (status $status)}"
exit "$status"
