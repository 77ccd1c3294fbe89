#!/usr/bin/env bash
# The change viewer end to end: smnet-server with the shipped models and its HTTP endpoint, an episode's
# two tours uploaded by the smnet CLI, then viewer/test/viewer_test.mjs in headless chromium checks the page
# against the report `smnet watch --json` prints and searches a moved object's label (an added or unchanged
# one's when none moved), which must find that object. The screenshot is kept as BIN_DIR/../viewer-screenshot.png.
# Usage: viewer_test.sh BIN_DIR   (run from the repository root)
set -euo pipefail
bin=$1
work=$(mktemp -d)
server_pid=
cleanup() { [ -n "$server_pid" ] && kill -9 "$server_pid" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v node > /dev/null || fail "node is not installed (scripts/install-deps.sh installs it)"
[ -x "${CHROMIUM:-/usr/bin/chromium}" ] || fail "chromium is not installed (scripts/install-deps.sh installs it)"
[ -d viewer/node_modules/puppeteer-core ] || fail "viewer/node_modules lacks puppeteer-core (scripts/install-deps.sh runs npm ci)"

# The demo's episode (homes preset, seed 7, realistic capture): its report has moved objects to search for.
. scripts/furniture-catalogs.sh
"$bin/smnet-sim" generate --split test --episodes 1 --seed 7 --preset homes --capture realistic "${furniture_catalogs[@]}" \
  --out "$work/data" 2> "$work/sim.log" || fail "smnet-sim: $(tail -n 5 "$work/sim.log")"
. scripts/dds-domain.sh
claim_dds_domain
port=$(( 21000 + dds_domain ))
"$bin/smnet-server" --config configs/server.yaml --data-dir "$work/server" --domain "$dds_domain" --http-port "$port" \
  > "$work/server.log" 2>&1 &
server_pid=$!
cli() { "$bin/smnet" "$@" --domain "$dds_domain" --timeout 60; }
cli upload home a "$work/data/test-00000/a" > "$work/a.txt" 2>&1 || fail "upload a: $(tail -n 3 "$work/a.txt")"
cli upload home b "$work/data/test-00000/b" > "$work/b.txt" 2>&1 || fail "upload b: $(tail -n 3 "$work/b.txt")"
cli watch home --json --count 1 > "$work/report.json" 2> "$work/watch.log" || fail "watch: $(tail -n 3 "$work/watch.log")"
# A moved object's label and state, else the first object's.
label=
read -r uid label < <(awk '$1 ~ /^[0-9]+$/ && $3 == "moved" { print $1, $2; exit }' "$work/b.txt") || true
[ -n "$label" ] ||
  read -r uid label < <(awk '$1 ~ /^[0-9]+$/ && ($3 == "added" || $3 == "unchanged") { print $1, $2; exit }' "$work/b.txt") || true
[ -n "$label" ] || fail "no object in the report to search for: $(cat "$work/b.txt")"
screenshot=$bin/../viewer-screenshot.png
echo "viewer test: searching '$label' for #$uid"
node viewer/test/viewer_test.mjs "http://127.0.0.1:$port" home "$work/report.json" "$label" "$uid" "$screenshot" ||
  fail "the browser test failed (server log: $(tail -n 3 "$work/server.log"))"
[ -s "$screenshot" ] || fail "no screenshot at $screenshot"
kill -TERM "$server_pid"
wait "$server_pid" || fail "the server's exit status after SIGTERM: $(tail -n 3 "$work/server.log")"
server_pid=
echo "viewer: ok"
