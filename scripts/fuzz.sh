#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang, ASan + UBSan) in build-fuzz/ and runs each for RUNS
# executions (default 1,000,000) from a copy of its committed seed corpus, with a fixed seed; inputs that
# crash are kept in runs/fuzz/<target>/ and make the script fail. CI runs it with a short count.
# FUZZ_JOBS=N splits each target's RUNS over N processes that share one corpus (seeds 2024, 2025, ...).
# Usage: [FUZZ_JOBS=N] scripts/fuzz.sh [RUNS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-1000000}
jobs=${FUZZ_JOBS:-1}
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "fuzz: FUZZ_JOBS must be a positive integer, not '$jobs'" >&2; exit 2; }
shift || true
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=(draco_frame_fuzzer ply_fuzzer pcd_fuzzer json_fuzzer yaml_options_fuzzer service_handlers_fuzzer)
build=build-fuzz
CC=clang CXX=clang++ bash scripts/configure-sanitized.sh "$build" -DSMNET_SANITIZE=address,undefined -DSMNET_FUZZ=ON \
  -DSMNET_BUILD_TESTS=OFF
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"
status=0
for target in "${targets[@]}"; do
  work=runs/fuzz/$target
  rm -rf "$work/corpus" "$work"/log*.txt
  mkdir -p "$work/corpus"
  cp fuzz/corpus/"$target"/* "$work/corpus/"
  start=$(date +%s)
  pids=()
  for ((job = 0; job < jobs; ++job)); do
    # Each process runs its share of RUNS; the first takes the remainder.
    share=$(( runs / jobs + (job == 0 ? runs % jobs : 0) ))
    "$build/bin/$target" -runs="$share" -seed=$(( 2024 + job )) -max_len=65536 -rss_limit_mb=2048 -timeout=20 \
      -artifact_prefix="$work/" -print_final_stats=1 "$work/corpus" > "$work/log$job.txt" 2>&1 &
    pids+=($!)
  done
  failed=0
  for pid in "${pids[@]}"; do wait "$pid" || failed=1; done
  if [[ $failed == 0 ]]; then
    executed=$(grep -h 'stat::number_of_executed_units' "$work"/log*.txt | awk '{n += $2} END {print n}')
    echo "fuzz: $target: $executed runs in $jobs process(es) in $(( $(date +%s) - start )) s," \
      "$(grep -ho 'cov: [0-9]*' "$work"/log*.txt | sort -t' ' -k2 -n | tail -n 1), no crash"
  else
    echo "fuzz: $target FAILED after $(( $(date +%s) - start )) s; its logs: $work/log*.txt, inputs: $work/crash-*"
    grep -h -m 5 -E "ERROR|SUMMARY|terminate|what\(\)" "$work"/log*.txt || tail -n 5 "$work"/log*.txt
    status=1
  fi
done
exit "$status"
