#!/usr/bin/env bash
# The container's entrypoint.sh and healthcheck.sh, outside Docker, against the build's binaries: the health
# check fails while no server runs, passes once the server is up, SIGTERM stops the server with exit status
# 0, and the health check fails again after. Usage: entrypoint_test.sh BIN_DIR [SERVER_CONFIG]   (run from the
# repository root; the server options default to configs/server.yaml, the shipped models)
set -euo pipefail
bin=$1
work=$(mktemp -d)
server_pid=
cleanup() { [ -n "$server_pid" ] && kill -9 "$server_pid" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

export SMNET_SERVER=$bin/smnet-server SMNET_CLI=$bin/smnet
. scripts/dds-domain.sh
claim_dds_domain
export SMNET_CONFIG=${2:-configs/server.yaml} SMNET_DATA_DIR=$work/data SMNET_DOMAIN=$dds_domain
export SMNET_DDS_INTERFACE=lo SMNET_DDS_PEERS= TMPDIR=$work

start=$(date +%s)
if deploy/healthcheck.sh 2>/dev/null; then fail "healthy with no server running"; fi
[ $(( $(date +%s) - start )) -le 20 ] || fail "the failing health check took longer than 20 s"

deploy/entrypoint.sh > "$work/server.log" 2>&1 &
server_pid=$!
healthy=0
for _ in $(seq 1 60); do
  if deploy/healthcheck.sh 2>/dev/null; then healthy=1; break; fi
  kill -0 "$server_pid" 2>/dev/null || fail "the server exited: $(tail -5 "$work/server.log")"
  sleep 1
done
[ "$healthy" = 1 ] || fail "never healthy: $(tail -5 "$work/server.log")"

kill -TERM "$server_pid"
status=0
wait "$server_pid" || status=$?
server_pid=
[ "$status" = 0 ] || fail "SIGTERM gave exit status $status: $(tail -5 "$work/server.log")"
grep -q "stopped" "$work/server.log" || fail "no clean stop in the log: $(tail -5 "$work/server.log")"
sleep 6  # the health sample's liveliness lease (5 s) runs out
if deploy/healthcheck.sh 2>/dev/null; then fail "still healthy after the server stopped"; fi
echo "entrypoint and health check: ok"
