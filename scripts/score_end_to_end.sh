#!/usr/bin/env bash
# Scores a dataset split the way a user sees it: one smnet-server on loopback with the shipped models and
# configs/server.yaml, each episode uploaded with the smnet client as tour a then tour b of its own
# environment (named after the episode), each change report taken with `smnet watch --json`, then every
# report scored object by object against its episode (smnet-eval changes --reports).
# Usage: scripts/score_end_to_end.sh DATASET SPLIT [OUT_DIR] [MAX_EPISODES]
#   (env: SMNET_BIN for another build folder than build/bin, SMNET_SERVER_CONFIG for another server config
#   than configs/server.yaml, MIN_AGREEMENT to fail below it)
# Writes OUT_DIR (default runs/end-to-end-SPLIT): reports/EPISODE.json, changes.md, changes.json,
# reliability.png, server.log.
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { sed -n '2,8p' "$0" >&2; exit 2; }
dataset=$1 split=$2 out=${3:-runs/end-to-end-$2} max=${4:-0}
bin=${SMNET_BIN:-build/bin}
config=${SMNET_SERVER_CONFIG:-configs/server.yaml}
[ -d "$dataset" ] || { echo "score_end_to_end: no dataset folder $dataset" >&2; exit 2; }
. scripts/dds-domain.sh
claim_dds_domain
domain=$dds_domain
episodes=()
for dir in "$dataset/$split"-*; do
  [ -f "$dir/episode.json" ] && episodes+=("$dir")
done
[ ${#episodes[@]} -gt 0 ] || { echo "score_end_to_end: no $split episodes in $dataset" >&2; exit 2; }
[ "$max" -gt 0 ] && [ ${#episodes[@]} -gt "$max" ] && episodes=("${episodes[@]:0:$max}")
rm -rf "$out"
mkdir -p "$out/reports"

"$bin/smnet-server" --config "$config" --data-dir "$out/server" --domain "$domain" > "$out/server.log" 2>&1 &
server=$!
stop_server() { kill -TERM "$server" 2>/dev/null && wait "$server" 2>/dev/null || true; }
trap stop_server EXIT
cli() { "$bin/smnet" "$@" --domain "$domain" --timeout 120 --log-level warn; }

start=$(date +%s)
for dir in "${episodes[@]}"; do
  id=$(basename "$dir")
  cli upload "$id" a "$dir/a" > /dev/null
  cli upload "$id" b "$dir/b" > /dev/null
  cli watch "$id" --json --count 1 > "$out/reports/$id.json"
  echo "$id: reported after $(( $(date +%s) - start )) s"
done
stop_server
trap - EXIT
"$bin/smnet-eval" changes --dataset "$dataset" --split "$split" --reports "$out/reports" --max-episodes "$max" \
  --out "$out" --min-agreement "${MIN_AGREEMENT:-0}"
