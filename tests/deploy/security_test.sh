#!/usr/bin/env bash
# DDS Security with real processes and real certificates (deploy/make_pki.sh), the probes of issue 22: the
# server runs with its identity and permissions, started by the container's entrypoint
# (SMNET_DDS_SECURITY). alice may upload to environment a only, bob to b, ops to every one; carol was
# revoked (deploy/revoke.sh) before the server started.
#   - alice uploads to a, queries it and reads its status; bob uploads to b;
#   - alice cannot upload to b, read b's reports or statuses, query b, or ask for bob's replies;
#   - a chunk of b that alice sends in her own partition reaches the server and is refused in its log;
#   - a participant without security, one of another CA, an expired one and the revoked one find no
#     server and leave nothing on it;
#   - alice cannot create a writer of the server's topics, and ops sees exactly one server;
#   - a bit flipped in an encrypted chunk on the wire (flip_bit_preload.c) is rejected before the service
#     sees it, and the chunk is sent again; without security the same flip reaches the service, whose CRC
#     check catches it.
# Usage: security_test.sh BIN_DIR FLIP_BIT_PRELOAD_SO   (run from the repository root)
set -euo pipefail
bin=$1
flip_so=$2
fail() { echo "FAIL: $*" >&2; exit 1; }
work=$(mktemp -d)
server_pid=
plain_pid=
cleanup() {
  [[ -n $server_pid ]] && kill -9 "$server_pid" 2> /dev/null
  [[ -n $plain_pid ]] && kill -9 "$plain_pid" 2> /dev/null
  rm -rf "$work"
}
trap cleanup EXIT
. scripts/dds-domain.sh
claim_dds_domain

pki=$work/pki
bash deploy/make_pki.sh "$pki" alice:upload=a bob:upload=b ops carol:upload=a > /dev/null
DAYS=0 bash deploy/make_pki.sh "$pki" expired > /dev/null
bash deploy/make_pki.sh "$work/other-pki" mallory > /dev/null
bash deploy/revoke.sh "$pki" carol > /dev/null
config() { echo "$pki/$1/cyclonedds.xml"; }

"$bin/smnet-sim" generate --preset small --split test --episodes 1 --seed 4243 --out "$work/episode" > /dev/null 2>&1 ||
  fail "smnet-sim could not generate the episode"
episode=$(dirname "$(find "$work/episode" -name episode.json | head -n 1)")
# The server as the container starts it: the entrypoint writes its configuration with SMNET_DDS_SECURITY.
SMNET_SERVER=$bin/smnet-server SMNET_CONFIG=configs/server.yaml SMNET_DATA_DIR=$work/data SMNET_DOMAIN=$dds_domain \
  SMNET_DDS_INTERFACE=lo SMNET_DDS_SECURITY=$pki/server SMNET_DDS_CONFIG=$work/server-dds.xml \
  sh deploy/entrypoint.sh > "$work/server.log" 2>&1 &
server_pid=$!

smnet() {  # WHO LOG SUBCOMMAND ARGS...: runs the client as WHO, its output in $work/LOG
  local who=$1 log=$2 sub=$3
  shift 3
  "$bin/smnet" "$sub" --config "$(config "$who")" --domain "$dds_domain" --log-level warn "$@" > "$work/$log" 2>&1
}
refused() {  # LOG WHAT: the client's output says DDS Security refused it
  grep -q 'Not Allowed By Security' "$work/$1" || fail "$2 was not refused by DDS Security: $(tail -3 "$work/$1")"
}
start=$(date +%s%N)
smnet alice upload.log upload a a "$episode/a" --timeout 60 || fail "alice's upload failed: $(tail -3 "$work/upload.log")"
echo "security: alice's tour uploaded and reported in $(( ($(date +%s%N) - start) / 1000000 )) ms"
smnet bob bob.log upload b b1 "$episode/a" --timeout 60 || fail "bob's upload failed: $(tail -3 "$work/bob.log")"
smnet alice query.log query a --since a --client alice --timeout 20 || fail "alice's query of a failed: $(tail -3 "$work/query.log")"
smnet alice status-a.log status a --timeout 20 || fail "alice's status of a failed: $(tail -3 "$work/status-a.log")"
grep -q "a/a" "$work/status-a.log" || grep -q "\ba\b.*done" "$work/status-a.log" ||
  fail "alice's status of a does not show her tour: $(cat "$work/status-a.log")"
echo "security: alice uploads to, queries and reads a; bob uploads to b"

# alice on b, and on bob's replies: her own participant refuses to make the endpoints.
smnet alice up-b.log upload b intruder "$episode/a" --timeout 10 && fail "alice uploaded to b"
refused up-b.log "alice's upload to b"
smnet alice watch-b.log watch b --count 1 --timeout 10 && fail "alice watched b"
refused watch-b.log "alice's watch of b"
smnet alice status-b.log status b --timeout 10 && fail "alice read b's statuses"
refused status-b.log "alice's status of b"
smnet alice query-b.log query b --since b1 --client alice --timeout 10 && fail "alice queried b"
refused query-b.log "alice's query of b"
smnet alice query-bob.log query a --since a --client bob --timeout 10 && fail "alice received replies as bob"
refused query-bob.log "alice's query as bob"
# A client whose library ignored its own permissions would still be limited by the server's: what alice
# may write lands in her partition env.a, and the server refuses a sample there that names b.
"$bin/smnet_proto_peer" "$dds_domain" "$(config alice)" b chunk 4096 env.a < /dev/null > "$work/peer.log" 2>&1 ||
  fail "alice's chunk of b in env.a was not sent: $(tail -3 "$work/peer.log")"
for _ in $(seq 50); do grep -q "refused a TourChunk of environment 'b'" "$work/server.log" && break; sleep 0.1; done
grep -q "refused a TourChunk of environment 'b' tour 'large' from a writer in \[env.a\]" "$work/server.log" ||
  fail "the server's log does not show the refused chunk: $(tail -5 "$work/server.log")"
[[ ! -e $work/data/envs/b/tours/intruder && ! -e $work/data/envs/b/tours/large ]] || fail "the server stored alice's tour of b"
echo "security: alice cannot upload to, watch, read or query b, nor read bob's replies; the server refused her chunk of b"

# Strangers: no security at all, another CA, an expired certificate, a revoked one. Each waits 10 s.
for who in plain mallory expired carol; do
  case $who in
    plain) cfg=configs/cyclonedds.xml ;;
    mallory) cfg=$work/other-pki/mallory/cyclonedds.xml ;;
    # A revoked client keeps the revocation list it had, so it is the server that must refuse it.
    carol) cfg=$work/carol.xml; grep -v '<CRL>' "$(config carol)" > "$cfg" ;;
    *) cfg=$(config "$who") ;;
  esac
  if "$bin/smnet" upload --config "$cfg" --domain "$dds_domain" --timeout 10 --log-level warn a "$who" \
    "$episode/a" > "$work/$who.log" 2>&1; then
    fail "$who uploaded without a valid identity: $(tail -3 "$work/$who.log")"
  fi
  case $who in
    expired) reason="certificate has expired" ;;
    *) reason="no smnet server on DDS domain" ;;
  esac
  grep -q "$reason" "$work/$who.log" || fail "$who was not refused with '$reason': $(tail -3 "$work/$who.log")"
  [[ ! -e $work/data/envs/a/tours/$who ]] || fail "the server stored a tour of $who"
done
grep -q "certificate revoked; subject: /O=smnet/CN=carol" "$work/server.log" ||
  fail "the server's log does not show carol's revoked certificate: $(tail -3 "$work/server.log")"
echo "security: a participant without security, one of another CA, an expired one and a revoked one (in the server's log) found no server"

# alice posing as the server: her permissions do not allow writing its topics.
if "$bin/smnet_proto_peer" "$dds_domain" "$(config alice)" impostor state < /dev/null > "$work/impostor.log" 2>&1; then
  fail "alice wrote the server's topics: $(tail -3 "$work/impostor.log")"
fi
grep -q "smnet/TourStatus in .*: Cyclone DDS returned \"Not Allowed By Security\"" "$work/impostor.log" ||
  fail "the impostor failed for another reason: $(tail -3 "$work/impostor.log")"
smnet ops status.txt status --timeout 5 || fail "smnet status failed: $(tail -3 "$work/status.txt")"
grep -q "1 server" "$work/status.txt" || fail "ops does not see exactly one server: $(head -3 "$work/status.txt")"
kill -0 "$server_pid" || fail "the server died: $(tail -5 "$work/server.log")"
echo "security: a client cannot write the server's topics; ops sees one server and every environment"

# A bit flipped in the middle of the 5th datagram of 30 KB or more (a fragment of a chunk: handshakes are
# smaller) of an upload, with security and without.
flipped_upload() {  # CONFIG TOUR LOG: alice's upload to a through the shim
  LD_PRELOAD=$flip_so SMNET_FLIP_NTH=5 SMNET_FLIP_MIN_BYTES=30000 "$bin/smnet" upload --config "$1" --domain "$dds_domain" --timeout 60 \
    --log-level warn a "$2" "$episode/a" > "$work/$3" 2>&1 || fail "the upload with a flipped bit failed: $(tail -3 "$work/$3")"
  grep -q "flip_bit_preload: flipped" "$work/$3" || fail "the shim flipped no bit: $(tail -3 "$work/$3")"
}
flipped_upload "$(config alice)" flipped flip-secure.log
grep -q "CRC mismatch" "$work/server.log" && fail "a flipped bit reached the service under security: $(grep "CRC mismatch" "$work/server.log")"
kill "$server_pid"
wait "$server_pid" || true
server_pid=
# The control: without security the flip reaches the service, so the check above could fail.
SMNET_SERVER=$bin/smnet-server SMNET_CONFIG=configs/server.yaml SMNET_DATA_DIR=$work/plain-data SMNET_DOMAIN=$dds_domain \
  SMNET_DDS_INTERFACE=lo SMNET_DDS_CONFIG=$work/plain-dds.xml sh deploy/entrypoint.sh > "$work/plain.log" 2>&1 &
plain_pid=$!
flipped_upload configs/cyclonedds.xml flipped flip-plain.log
grep -q "a/flipped chunk [0-9]* dropped: CRC mismatch" "$work/plain.log" ||
  fail "without security the flipped bit did not reach the service: $(tail -3 "$work/plain.log")"
echo "security: a bit flipped on the wire is rejected under security (the chunk is sent again); without it the CRC check catches it"
