#!/usr/bin/env bash
# DDS Security with real processes and real certificates (deploy/make_pki.sh): smnet-server runs with its
# identity and permissions, started by the container's entrypoint (SMNET_DDS_SECURITY); a client of the same PKI uploads and gets its report; a participant without
# security, one whose certificate another CA signed, and one whose certificate has expired find no server
# and leave nothing on it; a client with a valid certificate cannot create a writer of the server's topics
# (ServerHealth, TourStatus), and the client sees exactly one server.
# Usage: security_test.sh BIN_DIR   (run from the repository root)
set -euo pipefail
bin=$1
fail() { echo "FAIL: $*" >&2; exit 1; }
work=$(mktemp -d)
server_pid=
cleanup() {
  [[ -n $server_pid ]] && kill -9 "$server_pid" 2> /dev/null
  rm -rf "$work"
}
trap cleanup EXIT
. scripts/dds-domain.sh
claim_dds_domain

pki=$work/pki
bash deploy/make_pki.sh "$pki" alice > /dev/null
DAYS=0 bash deploy/make_pki.sh "$pki" expired > /dev/null
bash deploy/make_pki.sh "$work/other-pki" mallory > /dev/null

"$bin/smnet-sim" generate --preset small --split test --episodes 1 --seed 4243 --out "$work/episode" > /dev/null 2>&1 ||
  fail "smnet-sim could not generate the episode"
episode=$(dirname "$(find "$work/episode" -name episode.json | head -n 1)")
# The server as the container starts it: the entrypoint writes its configuration with SMNET_DDS_SECURITY.
SMNET_SERVER=$bin/smnet-server SMNET_CONFIG=configs/server.yaml SMNET_DATA_DIR=$work/data SMNET_DOMAIN=$dds_domain \
  SMNET_DDS_INTERFACE=lo SMNET_DDS_SECURITY=$pki/server SMNET_DDS_CONFIG=$work/server-dds.xml \
  sh deploy/entrypoint.sh > "$work/server.log" 2>&1 &
server_pid=$!

upload() {  # CONFIG TOUR: the client's exit status, its output in $work/upload.log
  "$bin/smnet" upload --config "$1" --domain "$dds_domain" --timeout 60 --log-level warn home "$2" "$episode/a" \
    > "$work/upload.log" 2>&1
}
start=$(date +%s%N)
upload "$pki/alice/cyclonedds.xml" a || fail "alice's upload failed: $(tail -3 "$work/upload.log")"
echo "security: alice's tour uploaded and reported in $(( ($(date +%s%N) - start) / 1000000 )) ms"

# Strangers: no security at all, another CA, an expired certificate. Each waits 10 s for a server.
for who in plain mallory expired; do
  case $who in
    plain) config=configs/cyclonedds.xml ;;
    mallory) config=$work/other-pki/mallory/cyclonedds.xml ;;
    expired) config=$pki/expired/cyclonedds.xml ;;
  esac
  if "$bin/smnet" upload --config "$config" --domain "$dds_domain" --timeout 10 --log-level warn home "$who" \
    "$episode/a" > "$work/$who.log" 2>&1; then
    fail "$who uploaded without a valid identity: $(tail -3 "$work/$who.log")"
  fi
  case $who in
    expired) reason="certificate has expired" ;;
    *) reason="no smnet server on DDS domain" ;;
  esac
  grep -q "$reason" "$work/$who.log" || fail "$who was not refused with '$reason': $(tail -3 "$work/$who.log")"
  [[ ! -e $work/data/envs/home/tours/$who ]] || fail "the server stored a tour of $who"
done
echo "security: a participant without security, one of another CA and an expired one found no server"

# Alice posing as the server: her permissions do not allow writing its topics.
if "$bin/smnet_proto_peer" "$dds_domain" "$pki/alice/cyclonedds.xml" impostor state < /dev/null > "$work/impostor.log" 2>&1; then
  fail "alice wrote the server's topics: $(tail -3 "$work/impostor.log")"
fi
grep -q "smnet/TourStatus: Cyclone DDS returned \"Not Allowed By Security\"" "$work/impostor.log" ||
  fail "the impostor failed for another reason: $(tail -3 "$work/impostor.log")"
"$bin/smnet" status --config "$pki/alice/cyclonedds.xml" --domain "$dds_domain" --timeout 5 > "$work/status.txt" 2>&1 ||
  fail "smnet status failed: $(tail -3 "$work/status.txt")"
grep -q "1 server" "$work/status.txt" || fail "the client does not see exactly one server: $(head -3 "$work/status.txt")"
kill -0 "$server_pid" || fail "the server died: $(tail -5 "$work/server.log")"
echo "security: a client cannot write the server's topics; the client sees one server"
