#!/usr/bin/env bash
# End-to-end test of the smnet-sim command line: generate (parallel, resumable, deterministic), stats, topdown, bad input.
set -euo pipefail
sim=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$sim" generate --split test --episodes 2 --seed 5 --preset small --out "$work/two" --threads 2 2>"$work/log"
"$sim" generate --split test --episodes 2 --seed 5 --preset small --out "$work/one" --threads 1 2>>"$work/log"
for f in test-00000/episode.json test-00000/a.drc test-00001/b.drc manifest.json; do
  cmp -s "$work/one/$f" "$work/two/$f" || fail "$f differs between 1 and 2 threads"
done

# A second run over the same episodes resumes: nothing is regenerated.
"$sim" generate --split test --episodes 2 --seed 5 --preset small --out "$work/two" 2>"$work/resume"
grep -q "2 episodes already generated, 0 to go" "$work/resume" || fail "resume did not skip finished episodes"

"$sim" stats "$work/two" >"$work/stats"
grep -qE '^test +2 ' "$work/stats" || fail "stats has no test row: $(cat "$work/stats")"
"$sim" topdown "$work/two/test-00001" --out "$work/changes.png" 2>/dev/null
[ "$(head -c 4 "$work/changes.png" | od -An -c | tr -d ' ')" = "211PNG" ] || fail "topdown did not write a PNG"

# Real furniture: docs/assets.md is what the assets command writes, and an episode uses catalogue models
# (instances past the 160 procedural ones); skipped without the Debian package sweethome3d-furniture.
furniture=/usr/share/sweethome3d/furniture
if [ -f "$furniture/Scopia.sh3f" ]; then
  "$sim" assets --out "$work/assets.md" 2>"$work/log"
  cmp -s "$work/assets.md" docs/assets.md || fail "docs/assets.md is stale: run smnet-sim assets --out docs/assets.md"
  "$sim" generate --split train --episodes 1 --seed 5 --preset small --out "$work/furniture" --threads 1 \
    --furniture-catalog "$furniture/Scopia.sh3f" 2>"$work/log"
  grep -qE '"instance": *(1[6-9][0-9]|[2-9][0-9][0-9])' "$work/furniture/train-00000/episode.json" ||
    fail "the episode has no catalogue furniture"
else
  echo "smnet-sim CLI: skipping the furniture checks (package sweethome3d-furniture is not installed)" >&2
fi

# Bad input: a clear message and a non-zero exit, never a crash.
expect_error() {
  local pattern=$1; shift
  if "$@" >"$work/out" 2>&1; then fail "accepted: $*"; fi
  grep -q -- "$pattern" "$work/out" || fail "no '$pattern' in: $(cat "$work/out")"
}
expect_error "unknown split 'nope'" "$sim" generate --split nope --episodes 1 --seed 1 --out "$work/bad"
expect_error "environment_huge" "$sim" generate --split test --episodes 1 --seed 1 --preset huge --out "$work/bad"
expect_error "preset 'small' seed 5" "$sim" generate --split test --episodes 1 --seed 6 --preset small --out "$work/two"
expect_error "episode.json" "$sim" topdown "$work/missing" --out "$work/x.png"
expect_error "manifest.json" "$sim" stats "$work/missing"
expect_error "cannot be opened as a ZIP archive" "$sim" assets --out "$work/x.md" --furniture-catalog configs/furniture.yaml
echo "smnet-sim CLI: all checks passed"
