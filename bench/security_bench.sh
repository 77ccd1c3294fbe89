#!/usr/bin/env bash
# What DDS Security costs (deploy/README.md, "Security"), with real processes over loopback: a seeded
# 2,000,000-point room (bench/room_ply.sh) is uploaded by `smnet upload --keep-points` to a fresh
# smnet-server, ROUNDS times with security off and on in turn (a PKI of deploy/make_pki.sh). For each
# upload it prints the client's first connection (`smnet status` run to its answer: discovery, and with
# security the handshake), the upload (the client's first line to its first status of a committed tour: Draco encoding,
# transport, checks and storage, in points/s) and commit to report; then the medians and on/off ratios.
# It measures, it asserts nothing. Usage: bench/security_bench.sh [BIN_DIR] [ROUNDS]   (from the repository root)
set -euo pipefail
bin=${1:-build/bin}
rounds=${2:-2}
work=$(mktemp -d)
server_pid=
cleanup() { [ -n "$server_pid" ] && kill -9 "$server_pid" 2> /dev/null; rm -rf "$work"; }
trap cleanup EXIT
. scripts/dds-domain.sh
claim_dds_domain
bash deploy/make_pki.sh "$work/pki" bench > /dev/null
bash bench/room_ply.sh 2000000 > "$work/room.ply"
points=2000000

stamp_of() {  # PATTERN FILE: the time of FILE's first client log line matching PATTERN, milliseconds since the epoch
  local line
  line=$(grep -E "^[0-9]{4}-[0-9]{2}-[0-9]{2} [0-9:.]+$1" "$2" | head -n 1)
  [[ -n $line ]] || { echo "security_bench: no client line '$1' in $2: $(cat "$2")" >&2; exit 1; }
  date -d "${line:0:23}" +%s%3N
}
run() {  # MODE ROUND: one upload to a fresh server; appends "MODE connect_s upload_s report_s" to results
  local mode=$1 server_dds=configs/cyclonedds.xml client_dds=configs/cyclonedds.xml
  if [[ $mode == on ]]; then server_dds=$work/pki/server/cyclonedds.xml; client_dds=$work/pki/bench/cyclonedds.xml; fi
  rm -rf "$work/data"
  "$bin/smnet-server" --config configs/server.yaml --dds-config "$server_dds" --data-dir "$work/data" \
    --domain "$dds_domain" --log-level warn > "$work/server.log" 2>&1 &
  server_pid=$!
  sleep 3  # the server loads its models
  local start end
  start=$(date +%s%N)
  "$bin/smnet" status --config "$client_dds" --domain "$dds_domain" --timeout 30 > /dev/null 2>&1 ||
    { echo "security_bench: no server answered with security $mode" >&2; exit 1; }
  end=$(date +%s%N)
  "$bin/smnet" upload room "a$2" "$work/room.ply" --keep-points --config "$client_dds" --domain "$dds_domain" \
    --timeout 120 > "$work/upload.log" 2>&1 || { echo "security_bench: upload failed: $(tail -n 3 "$work/upload.log")" >&2; exit 1; }
  local first queued done_at
  first=$(stamp_of '' "$work/upload.log")
  queued=$(stamp_of ' info  (queued|detecting)' "$work/upload.log")
  done_at=$(stamp_of ' info  done$' "$work/upload.log")
  kill -TERM "$server_pid"
  wait "$server_pid" || true
  server_pid=
  awk -v m="$mode" -v c="$(( (end - start) / 1000000 ))" -v u="$(( queued - first ))" -v r="$(( done_at - queued ))" \
    'BEGIN { printf "%s %.3f %.3f %.3f\n", m, c / 1000, u / 1000, r / 1000 }' >> "$work/results"
  printf "security %-3s round %d: first connection %s s, upload %s s, commit to report %s s\n" \
    $(tail -n 1 "$work/results" | awk '{print $1}') "$2" $(tail -n 1 "$work/results" | awk '{print $2, $3, $4}')
}
for ((round = 1; round <= rounds; ++round)); do
  run off "$round"
  run on "$round"
done
median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
for column in 2 3 4; do
  for mode in off on; do
    awk -v m="$mode" -v c="$column" '$1 == m { print $c }' "$work/results" | median > "$work/median-$mode-$column"
  done
done
off_upload=$(cat "$work/median-off-3") on_upload=$(cat "$work/median-on-3")
awk -v p="$points" -v c0="$(cat "$work/median-off-2")" -v c1="$(cat "$work/median-on-2")" -v u0="$off_upload" \
  -v u1="$on_upload" -v r0="$(cat "$work/median-off-4")" -v r1="$(cat "$work/median-on-4")" 'BEGIN {
  printf "medians: first connection %.2f s off, %.2f s on (+%.2f s)\n", c0, c1, c1 - c0
  printf "         upload %.2f Mpoints/s off, %.2f on (%.0f%% of off)\n", p / u0 / 1e6, p / u1 / 1e6, 100 * u0 / u1
  printf "         commit to report %.2f s off, %.2f s on\n", r0, r1
}'
