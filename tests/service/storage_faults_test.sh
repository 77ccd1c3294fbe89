#!/usr/bin/env bash
# smnet-server when its data directory fails under it: the directory is a small tmpfs, so a tour that does
# not fit fails with ENOSPC, and then it is remounted read-only. Each failed tour gets a reason that names
# the path and the error, what the server accepted before stays whole, queries are still answered, once
# the disk is writable again the next tour goes through against the earlier one, and with the server's own
# floor (limits.min_free_bytes) a tour is refused before the disk fills. Needs root (mount).
# Usage: storage_faults_test.sh BIN_DIR   (run from the repository root; exit 77: skipped)
set -euo pipefail
bin=$1
fail() { echo "FAIL: $*" >&2; exit 1; }
[[ $(id -u) -eq 0 ]] || { echo "storage faults test: skipped, needs root to mount a tmpfs"; exit 77; }
work=$(mktemp -d)
data=$work/data
server_pid=
cleanup() {
  [[ -n $server_pid ]] && kill -9 "$server_pid" 2> /dev/null
  umount "$data" 2> /dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
. scripts/dds-domain.sh
claim_dds_domain
mkdir -p "$data"
mount -t tmpfs -o size=24m smnet-faults "$data"

"$bin/smnet-sim" generate --preset small --split test --episodes 1 --seed 4242 --out "$work/episode" > /dev/null 2>&1 ||
  fail "smnet-sim could not generate the episode"
episode=$(dirname "$(find "$work/episode" -name episode.json | head -n 1)")
# The server's own free-space floor (limits.min_free_bytes) is off at first, so that the disk itself fails.
start_server() {  # MIN_FREE_BYTES
  sed "s/^    min_free_bytes: .*/    min_free_bytes: $1/" configs/server.yaml > "$work/server.yaml"
  grep -q "min_free_bytes: $1\$" "$work/server.yaml" || fail "configs/server.yaml has no limits.min_free_bytes line"
  "$bin/smnet-server" --config "$work/server.yaml" --data-dir "$data" --domain "$dds_domain" >> "$work/server.log" 2>&1 &
  server_pid=$!
}
start_server 0
upload() {  # ENV TOUR SOURCE: the client's exit status, its output in $work/upload.log
  "$bin/smnet" upload --domain "$dds_domain" --timeout 60 --log-level warn "$@" > "$work/upload.log" 2>&1
}
upload home a "$episode/a" || fail "the first tour failed: $(tail -3 "$work/upload.log")"

# Disk full: fill the tmpfs up to about 200 KB, so that tour b's chunks do not fit.
free_kb=$(df --output=avail -k "$data" | tail -n 1)
dd if=/dev/zero of="$data/filler" bs=1k count=$(( free_kb - 200 )) status=none 2> /dev/null || true
if upload home b "$episode/b"; then fail "tour b was accepted on a full disk"; fi
grep -q "No space left on device" "$work/upload.log" || fail "no ENOSPC reason: $(tail -3 "$work/upload.log")"
grep -q "$data/envs/home/tours/b" "$work/upload.log" || fail "the reason does not name the path: $(tail -3 "$work/upload.log")"
rm -f "$data/filler"

# Read-only: the next tour fails naming the error, and queries are still answered from what is stored.
mount -o remount,ro "$data"
if upload home c "$episode/b"; then fail "tour c was accepted on a read-only disk"; fi
grep -q "Read-only file system" "$work/upload.log" || fail "no EROFS reason: $(tail -3 "$work/upload.log")"
"$bin/smnet" query --domain "$dds_domain" --timeout 30 --json home --since a > "$work/query.json" 2>&1 ||
  fail "a query failed while the disk was read-only: $(tail -3 "$work/query.json")"
kill -0 "$server_pid" || fail "the server died: $(tail -5 "$work/server.log")"
mount -o remount,rw "$data"

# Writable again: tour b goes through and is matched against a, whose files were never touched.
upload home b "$episode/b" || fail "tour b failed once the disk was writable: $(tail -3 "$work/upload.log")"
grep -q "tour a -> b" "$work/upload.log" || fail "b was not matched against a: $(tail -3 "$work/upload.log")"
for f in commit.json detections.json map.json report.json; do
  [[ -s $data/envs/home/tours/a/$f ]] || fail "tour a lost $f"
done

# The floor on: with less free space than limits.min_free_bytes left, the next tour is refused before the
# disk fills, and the server says which limit.
kill -TERM "$server_pid"
wait "$server_pid" || true
free_bytes=$(( $(df --output=avail -k "$data" | tail -n 1) * 1024 ))
start_server $(( free_bytes - 100000 ))
if upload home d "$episode/b"; then fail "tour d was accepted past limits.min_free_bytes"; fi
grep -q "limits.min_free_bytes" "$work/upload.log" || fail "no min_free_bytes reason: $(tail -3 "$work/upload.log")"
[[ ! -d $data/envs/home/tours/d/chunks ]] || fail "tour d kept its chunks"
echo "storage faults: ENOSPC and read-only tours failed with their paths; a kept; b done against a;" \
  "d refused at limits.min_free_bytes"
