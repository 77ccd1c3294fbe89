#!/usr/bin/env bash
# The viewer's first picture of a 2M-point tour: writes a seeded 2,000,000-point room (floor and four walls,
# ascii PLY), uploads it as it is to smnet-server with its HTTP endpoint, and loads the viewer in fresh pages
# of headless chromium (viewer/test/first_picture_bench.mjs), right after the upload and again right after a
# restart of the server. Page 0 is a fresh browser's first page, which compiles three.js and starts WebGL
# (about 1 s more than the pages after it); the server decodes the tour's points in the background as soon as
# the report is published or it starts. It measures, it asserts nothing.
# Usage: bench/viewer_bench.sh [BIN_DIR] [PAGES]   (run from the repository root)
set -euo pipefail
bin=${1:-build/bin}
pages=${2:-5}
work=$(mktemp -d)
server_pid=
cleanup() { [ -n "$server_pid" ] && kill -9 "$server_pid" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
bash bench/room_ply.sh 2000000 > "$work/room.ply"
. scripts/dds-domain.sh
claim_dds_domain
port=$(( 21000 + dds_domain ))
"$bin/smnet-server" --config configs/server.yaml --data-dir "$work/server" --domain "$dds_domain" --http-port "$port" \
  --log-level warn > "$work/server.log" 2>&1 &
server_pid=$!
"$bin/smnet" upload room a "$work/room.ply" --keep-points --domain "$dds_domain" --timeout 60 > "$work/upload.txt" 2>&1 ||
  { echo "viewer_bench: the upload failed: $(tail -n 3 "$work/upload.txt")" >&2; exit 1; }
echo "after the upload:"
node viewer/test/first_picture_bench.mjs "http://127.0.0.1:$port/?env=room" "$pages"
# Restarted on the same data: the first page comes as soon as the server listens.
kill -TERM "$server_pid"
wait "$server_pid" || true
"$bin/smnet-server" --config configs/server.yaml --data-dir "$work/server" --domain "$dds_domain" --http-port "$port" \
  --log-level warn >> "$work/server.log" 2>&1 &
server_pid=$!
until (exec 3<> "/dev/tcp/127.0.0.1/$port") 2> /dev/null; do sleep 0.05; done
echo "after a restart of the server:"
node viewer/test/first_picture_bench.mjs "http://127.0.0.1:$port/?env=room" "$pages"
kill -TERM "$server_pid"
wait "$server_pid" || true
server_pid=
