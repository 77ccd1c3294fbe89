#!/usr/bin/env bash
# The container's runtime stage without a Docker engine: a Debian 12 root file system built by mmdebstrap
# from the archive with the runtime package list deploy/runtime_packages.sh derives from the binaries
# (as deploy/Dockerfile installs it), the binaries, configs, models and scripts copied as the Dockerfile
# copies them, and the system user. Inside it, in its own mount and PID namespaces with /proc, every
# library of both binaries resolves, the entrypoint starts the server as that user, the image's health
# check passes, and a tour uploaded from outside is processed. Needs root (mmdebstrap, chroot).
# Usage: container_test.sh BIN_DIR [ROOT_CACHE_DIR]   (run from the repository root; exit 77: skipped)
set -euo pipefail
bin=$1
cache=${2:-$bin/../container-root}
fail() { echo "FAIL: $*" >&2; exit 1; }
[[ $(id -u) -eq 0 ]] || { echo "container test: skipped, needs root for mmdebstrap and chroot"; exit 77; }
command -v mmdebstrap > /dev/null || fail "mmdebstrap is not installed (scripts/install-deps.sh installs it)"

# The root file system, rebuilt only when the package list changes.
packages=$(deploy/runtime_packages.sh "$bin/smnet-server" "$bin/smnet" | paste -sd, -)
root=$cache/root
if [[ ! -f $cache/packages || $(cat "$cache/packages") != "$packages" || ! -x $root/usr/bin/apt-get ]]; then
  rm -rf "$cache"
  mkdir -p "$cache"
  echo "container test: mmdebstrap bookworm with $packages"
  mmdebstrap --variant=minbase --include="$packages" bookworm "$root" http://deb.debian.org/debian \
    > "$cache/mmdebstrap.log" 2>&1 || fail "mmdebstrap failed: $(tail -5 "$cache/mmdebstrap.log")"
  echo "$packages" > "$cache/packages"
fi

# The Dockerfile's COPY and RUN steps of the runtime stage.
install -m 755 "$bin/smnet-server" "$bin/smnet" deploy/entrypoint.sh deploy/healthcheck.sh deploy/dds_config.sh \
  deploy/dds_security.sh "$root/usr/local/bin/"
rm -rf "$root/opt/smnet" "$root/var/lib/smnet"
mkdir -p "$root/opt/smnet" "$root/var/lib/smnet"
cp -r configs models "$root/opt/smnet/"
chroot "$root" id smnet > /dev/null 2>&1 ||
  chroot "$root" useradd --system --uid 10001 --home-dir /var/lib/smnet --shell /usr/sbin/nologin smnet 2> /dev/null
chroot "$root" chown smnet:smnet /var/lib/smnet

for b in smnet-server smnet; do
  missing=$(chroot "$root" ldd "/usr/local/bin/$b" | grep "not found" || true)
  [[ -z $missing ]] || fail "$b in the container misses libraries: $missing"
done

# DDS Security in the image (SMNET_DDS_SECURITY): the configuration names Cyclone's plugins, and they are there.
rm -rf "$root/etc/smnet/pki"
bash deploy/make_pki.sh "$root/etc/smnet/pki" client > /dev/null
security=$(chroot "$root" /usr/local/bin/dds_config.sh lo "" /etc/smnet/pki/server) ||
  fail "dds_config.sh could not add the security section in the container"
for plugin in $(grep -o '/[^"]*libdds_security_[a-z]*\.so' <<< "$security"); do
  [[ -f $root$plugin ]] || fail "the container lacks the DDS Security plugin $plugin"
done
[[ $(grep -c 'libdds_security_' <<< "$security") == 3 ]] || fail "the security section does not name the three plugins"

. scripts/dds-domain.sh
claim_dds_domain
work=$(mktemp -d)
ns_pid=
# unshare --fork ignores SIGTERM while its child runs: stop the child (the server, PID 1 of the namespace).
stop_inside() {
  pkill "-$1" -P "$ns_pid" 2> /dev/null || true
  wait "$ns_pid" 2> /dev/null || true
  ns_pid=
}
cleanup() {
  [[ -z $ns_pid ]] || stop_inside KILL
  rm -rf "$work"
}
trap cleanup EXIT
# As the image runs: its environment, its user and working directory, entrypoint.sh; the namespace ends
# with the server in it.
inside() {
  exec unshare --mount --pid --fork --kill-child=SIGTERM --mount-proc="$root/proc" \
    chroot --userspec=10001:10001 "$root" env -i PATH=/usr/local/bin:/usr/bin:/bin HOME=/var/lib/smnet \
    SMNET_CONFIG=/opt/smnet/configs/server.yaml SMNET_DATA_DIR=/var/lib/smnet SMNET_DOMAIN="$dds_domain" \
    SMNET_DDS_INTERFACE=lo SMNET_DDS_PEERS= sh -c "cd /opt/smnet && $*"
}
(inside exec /usr/local/bin/entrypoint.sh) > "$work/server.log" 2>&1 &
ns_pid=$!
healthy=0
for _ in $(seq 1 20); do
  if (inside /usr/local/bin/healthcheck.sh) 2> /dev/null; then healthy=1; break; fi
  kill -0 "$ns_pid" 2> /dev/null || fail "the server exited in the container: $(tail -5 "$work/server.log")"
done
[[ $healthy == 1 ]] || fail "the container's health check never passed: $(tail -5 "$work/server.log")"
grep -q "cpuinfo" "$work/server.log" && fail "the server could not read /proc in the container"

# A tour from outside the container, as a device on the same host would send it.
"$bin/smnet-sim" generate --preset small --split test --episodes 1 --seed 31 --out "$work/episode" > /dev/null 2>&1 ||
  fail "smnet-sim could not generate the tour"
episode=$(dirname "$(find "$work/episode" -name episode.json | head -n 1)")
"$bin/smnet" upload --domain "$dds_domain" --timeout 30 --keep-points home a "$episode/a" > "$work/upload.log" 2>&1 ||
  fail "the upload to the container failed: $(tail -3 "$work/upload.log")"
grep -q "home/a: done" "$work/upload.log" || fail "no done in: $(tail -3 "$work/upload.log")"
[[ -f $root/var/lib/smnet/envs/home/tours/a/report.json ]] || fail "no report in the container's data directory"
stop_inside TERM
pgrep -f "data-dir /var/lib/smnet --domain $dds_domain " > /dev/null && fail "the server outlived its namespace"
echo "container: $(wc -l <<< "${packages//,/$'\n'}") runtime packages, server healthy as user smnet, tour done"
