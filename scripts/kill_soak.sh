#!/usr/bin/env bash
# The kill -9 soak: tours of several environments are uploaded while smnet-server is killed (SIGKILL) at
# KILLS random moments (upload, commit, detection, matching, report writing) and started again at once.
# At the end every tour is done, every JSON file of the data directory reads whole, and every change
# report equals the one of a run without kills (stamps aside). Uploads that fail because the server went
# away are sent again, as a user would. The shipped models; small generated episodes, seed 4242.
# Usage: scripts/kill_soak.sh [KILLS (default 100)] [ENVIRONMENTS (default 3)] [BIN_DIR (default build/bin)]
set -euo pipefail
cd "$(dirname "$0")/.."
kills=${1:-100}
envs=${2:-3}
bin=${3:-build/bin}
work=$(mktemp -d /tmp/smnet-soak.XXXXXX)
server_pid=
cleanup() { [[ -n $server_pid ]] && kill -9 "$server_pid" 2> /dev/null; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
. scripts/dds-domain.sh
claim_dds_domain

"$bin/smnet-sim" generate --preset small --split test --episodes "$envs" --seed 4242 --out "$work/episodes" \
  > /dev/null 2>&1 || fail "smnet-sim could not generate the episodes"
mapfile -t episodes < <(find "$work/episodes" -name episode.json -printf '%h\n' | sort)
[[ ${#episodes[@]} -eq $envs ]] || fail "expected $envs episodes, found ${#episodes[@]}"

start_server() {  # DATA_DIR
  "$bin/smnet-server" --config configs/server.yaml --data-dir "$1" --domain "$dds_domain" --log-level warn \
    >> "$work/server.log" 2>&1 &
  server_pid=$!
}
# Uploads every environment's tours a then b, each until the client says done (same content: idempotent).
upload_all() {
  for (( e = 0; e < envs; ++e )); do
    for tour in a b; do
      for attempt in $(seq 1 30); do
        if "$bin/smnet" upload --domain "$dds_domain" --timeout 30 --log-level error "env$e" "$tour" \
             "${episodes[$e]}/$tour" > "$work/upload-env$e-$tour.log" 2>&1; then
          break
        fi
        [[ $attempt -lt 30 ]] || { echo "env$e/$tour never done: $(tail -2 "$work/upload-env$e-$tour.log")"; return 1; }
        sleep 1
      done
    done
  done
}

# The reference: no kills.
start_server "$work/reference"
upload_all || fail "the reference run failed"
kill -9 "$server_pid"
wait "$server_pid" 2> /dev/null || true

# The soak: the uploads in the background, the kills in the foreground.
start_server "$work/soak"
upload_all > "$work/uploads.log" 2>&1 &
uploads_pid=$!
RANDOM=2024
for (( k = 1; k <= kills; ++k )); do
  sleep "$(( RANDOM % 6 )).$(( RANDOM % 10 ))"
  kill -9 "$server_pid" 2> /dev/null || true
  wait "$server_pid" 2> /dev/null || true
  start_server "$work/soak"
  if ! kill -0 "$uploads_pid" 2> /dev/null; then
    # Everything is uploaded: later kills hit detection and matching of what is queued, or an idle server.
    [[ $(( k % 10 )) -eq 0 ]] && echo "soak: $k kills"
  fi
done
wait "$uploads_pid" || fail "uploads failed under the kills: $(cat "$work/uploads.log")"
upload_all || fail "a tour was lost: $(tail -3 "$work"/upload-*.log)"
kill -TERM "$server_pid"
wait "$server_pid" 2> /dev/null || true
server_pid=

python3 - "$work/reference" "$work/soak" "$envs" <<'PY'
import json, pathlib, sys
reference, soak, envs = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), int(sys.argv[3])
def without_stamps(value):
    if isinstance(value, dict):
        return {k: without_stamps(v) for k, v in value.items() if not k.endswith("_ns")}
    if isinstance(value, list):
        return [without_stamps(v) for v in value]
    return value
for path in soak.rglob("*.json"):
    json.loads(path.read_text())  # a torn file fails here
leftovers = [str(p) for p in soak.rglob("*.tmp")]
differ = []
for e in range(envs):
    for tour in ("a", "b"):
        name = f"envs/env{e}/tours/{tour}/report.json"
        if not (soak / name).exists():
            sys.exit(f"FAIL: {name} is missing after the soak")
        if without_stamps(json.loads((soak / name).read_text())) != without_stamps(json.loads((reference / name).read_text())):
            differ.append(name)
if differ:
    sys.exit("FAIL: reports differ from the run without kills: " + ", ".join(differ))
print(f"soak: {2 * envs} reports equal to the run without kills; no torn file; {len(leftovers)} temporary files left")
PY
echo "soak: $kills kills, every tour done"
