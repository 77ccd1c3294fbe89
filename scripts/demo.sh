#!/usr/bin/env bash
# The end-to-end demo, with the shipped models: generates one paired episode of the world they were trained
# for (homes preset: Sweet Home 3D furniture, the realistic capture), starts
# smnet-server on loopback, uploads tour A then tour B with the smnet client, prints the change report
# next to the episode's ground truth, draws the change picture, asks where a moved object went, and stops
# the server. Usage: scripts/demo.sh [OUT_DIR]   (env: DEMO_SEED, DEMO_PRESET, DEMO_CAPTURE, DEMO_MIN_AGREEMENT
# to fail below it, SMNET_BIN for another build folder than build/bin)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${SMNET_BIN:-build/bin}
out=${1:-runs/demo}
seed=${DEMO_SEED:-7}
preset=${DEMO_PRESET:-homes}
capture=${DEMO_CAPTURE:-realistic}
. scripts/furniture-catalogs.sh
. scripts/dds-domain.sh
claim_dds_domain
domain=$dds_domain
for f in models/detector-homes-2026.pt models/matcher-smnet.pt; do
  [ -f "$f" ] || { echo "demo: $f is missing (the shipped models; see models/*.md)" >&2; exit 1; }
done
start=$(date +%s)
rm -rf "$out"
mkdir -p "$out"

echo "== generating a paired episode ($preset preset, $capture capture, seed $seed)"
"$bin/smnet-sim" generate --split test --episodes 1 --seed "$seed" --preset "$preset" --capture "$capture" \
  "${furniture_catalogs[@]}" --out "$out/data" 2> "$out/sim.log"
episode=$out/data/test-00000

echo "== starting smnet-server on loopback, DDS domain $domain"
"$bin/smnet-server" --config configs/server.yaml --data-dir "$out/server" --domain "$domain" > "$out/server.log" 2>&1 &
server=$!
stop_server() { kill -TERM "$server" 2>/dev/null && wait "$server" 2>/dev/null || true; }
trap stop_server EXIT
cli() { "$bin/smnet" "$@" --domain "$domain" --timeout 60; }

echo "== uploading tour a"
cli upload home a "$episode/a" > "$out/report-a.txt"
echo "== uploading tour b; the change report:"
cli upload home b "$episode/b" | tee "$out/report-b.txt"
cli watch home --json --count 1 > "$out/report.json"

echo "== the report next to the episode's ground truth"
agreement=(--min-agreement "${DEMO_MIN_AGREEMENT:-0}")
"$bin/smnet-eval" changes --episode "$episode" --report "$out/report.json" "${agreement[@]}" | tee "$out/agreement.txt"

cli report home --png "$out/changes.png" --points "$episode/b"
echo "== picture: $out/changes.png (added red, removed orange, moved green, unchanged blue, unobserved grey)"

label=$(awk '$3 == "moved" { print $2; exit }' "$out/report-b.txt")
if [ -n "$label" ]; then
  echo "== where did the $label go?"
  cli query home "$label"
fi

stop_server
trap - EXIT
echo "== demo done in $(( $(date +%s) - start )) s; outputs in $out"
