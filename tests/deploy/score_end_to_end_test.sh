#!/usr/bin/env bash
# scripts/score_end_to_end.sh on two fresh homes episodes: every episode goes through smnet-server and the
# smnet client, each gets its report, and the reports agree with the ground truth above a floor near what
# was measured (seed 4261: see tests/deploy/CMakeLists.txt). Usage: score_end_to_end_test.sh BIN_DIR
set -euo pipefail
bin=$1
cd "$(dirname "$0")/../.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "score_end_to_end_test: $*" >&2; exit 1; }
. scripts/furniture-catalogs.sh
"$bin/smnet-sim" generate --split test --episodes 2 --seed 4261 --preset homes --capture realistic \
  "${furniture_catalogs[@]}" --out "$work/data" 2> "$work/sim.log" || fail "generation failed: $(tail -3 "$work/sim.log")"
SMNET_BIN=$bin bash scripts/score_end_to_end.sh "$work/data" test "$work/out" > "$work/score.txt" 2>&1 ||
  fail "below the floor of ${MIN_AGREEMENT:-0} or failed: $(tail -30 "$work/score.txt")"
cat "$work/score.txt"
for id in test-00000 test-00001; do
  grep -q '"schema": *"smnet.change_report"' "$work/out/reports/$id.json" || fail "no report of $id"
done
grep -q "true state \\\\ reported" "$work/out/changes.md" || fail "no confusion table in changes.md"
grep -q '"format": "smnet.change_score"' "$work/out/changes.json" || fail "no changes.json"
# An episode folder with no reports is named.
mkdir -p "$work/empty"
if "$bin/smnet-eval" changes --dataset "$work/data" --split test --reports "$work/empty" > "$work/err.txt" 2>&1; then
  fail "scored a folder without reports"
fi
grep -q "no report of episode test-00000" "$work/err.txt" || fail "unclear error: $(cat "$work/err.txt")"
echo "score_end_to_end_test: passed"
