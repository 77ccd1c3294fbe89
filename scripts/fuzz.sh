#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang, ASan + UBSan) in build-fuzz/ and runs each for RUNS
# executions (default 1,000,000) from a copy of its committed seed corpus, with a fixed seed; inputs that
# crash are kept in runs/fuzz/<target>/ and make the script fail. CI runs it with a short count.
# Usage: scripts/fuzz.sh [RUNS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-1000000}
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(draco_frame_fuzzer ply_fuzzer json_fuzzer yaml_options_fuzzer service_handlers_fuzzer)
build=build-fuzz
CC=clang CXX=clang++ bash scripts/configure-sanitized.sh "$build" -DSMNET_SANITIZE=address,undefined -DSMNET_FUZZ=ON \
  -DSMNET_BUILD_TESTS=OFF
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"
status=0
for target in "${targets[@]}"; do
  work=runs/fuzz/$target
  rm -rf "$work/corpus"
  mkdir -p "$work/corpus"
  cp fuzz/corpus/"$target"/* "$work/corpus/"
  start=$(date +%s)
  if "$build/bin/$target" -runs="$runs" -seed=2024 -max_len=65536 -rss_limit_mb=2048 -timeout=20 \
       -artifact_prefix="$work/" -print_final_stats=1 "$work/corpus" > "$work/log.txt" 2>&1; then
    echo "fuzz: $target: $runs runs in $(( $(date +%s) - start )) s, $(grep -o 'cov: [0-9]*' "$work/log.txt" | tail -n 1), no crash"
  else
    echo "fuzz: $target FAILED after $(( $(date +%s) - start )) s; its log: $work/log.txt, inputs: $work/crash-*"
    grep -m 5 -E "ERROR|SUMMARY|terminate|what\(\)" "$work/log.txt" || tail -n 5 "$work/log.txt"
    status=1
  fi
done
exit "$status"
