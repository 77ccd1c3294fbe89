#!/usr/bin/env bash
# The Debian packages (cmake/smnet_package.cmake) installed the way a user installs them: cpack makes
# smnet-client, libsmnet-client-dev and smnet-server from the build folder; a Debian 12 root file system from
# the archive holds only what their Depends name, plus a compiler, CMake and Ninja; dpkg installs the three
# into it, so that a dependency the archive cannot satisfy fails here. Inside it, in its own mount and PID
# namespaces, smnet-server runs as its systemd unit runs it (from /usr/share/smnet), examples/ builds against
# the installed CMake package, and the example uploads an episode's two tours and gets the change report and
# the answer to a query, so that a dependency missing from Depends fails too. Needs root (mmdebstrap, chroot).
# Usage: packages_test.sh BUILD_DIR [ROOT_CACHE_DIR]   (run from the repository root; exit 77: skipped)
set -euo pipefail
build=$1
cache=${2:-$build/packages-root}
fail() { echo "FAIL: $*" >&2; exit 1; }
[[ $(id -u) -eq 0 ]] || { echo "packages test: skipped, needs root for mmdebstrap and chroot"; exit 77; }
command -v mmdebstrap > /dev/null || fail "mmdebstrap is not installed (scripts/install-deps.sh installs it)"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "== cpack"
(cd "$build" && cpack -G DEB -B "$work/debs") > "$work/cpack.log" 2>&1 || fail "cpack: $(tail -n 10 "$work/cpack.log")"
version=$(sed -n 's/^CMAKE_PROJECT_VERSION:STATIC=//p' "$build/CMakeCache.txt")
deb() { echo "$work/debs/$1_${version}_amd64.deb"; }
for package in smnet-client libsmnet-client-dev smnet-server; do
  [[ -f $(deb "$package") ]] || fail "cpack made no $(basename "$(deb "$package")"): $(ls "$work/debs")"
done
depends() { dpkg-deb -f "$(deb "$1")" Depends; }
contains() { dpkg-deb -c "$(deb "$1")" > "$work/contents.txt"; grep -q " \./usr/$2\$" "$work/contents.txt" || fail "$1 does not hold /usr/$2"; }
[[ $(depends smnet-server) == *libtorch1.13* ]] || fail "smnet-server does not depend on LibTorch: $(depends smnet-server)"
if grep -iE "torch|embree|opencv|open3d|pcl|tbb" <<< "$(depends smnet-client)"; then
  fail "smnet-client depends on a server library: $(depends smnet-client)"
fi
contains smnet-client bin/smnet
contains smnet-client share/smnet/cyclonedds.xml
contains libsmnet-client-dev lib/cmake/smnet/smnetConfig.cmake
contains libsmnet-client-dev include/smnet/client/tour_uploader.h
contains smnet-server bin/smnet-server
contains smnet-server share/smnet/configs/server.yaml
contains smnet-server share/smnet/models/detector-homes-2026.pt
contains smnet-server lib/systemd/system/smnet-server.service
contains smnet-server share/smnet/viewer/index.html
contains smnet-server share/smnet/viewer/node_modules/three/build/three.module.js

# The root holds what the packages depend on (the first of alternatives) and the example's tools; it is
# rebuilt only when that list changes.
packages=$(for package in smnet-client libsmnet-client-dev smnet-server; do depends "$package" | tr ',' '\n'; done |
  sed 's/|.*//; s/(.*)//; s/^ *//; s/ *$//' | grep -vxE 'smnet-client|' | sort -u | paste -sd, -),cmake,g++,ninja-build
root=$cache/root
if [[ ! -f $cache/packages || $(cat "$cache/packages") != "$packages" || ! -x $root/usr/bin/dpkg ]]; then
  rm -rf "$cache"
  mkdir -p "$cache"
  echo "packages test: mmdebstrap bookworm with $packages"
  mmdebstrap --variant=minbase --include="$packages" bookworm "$root" http://deb.debian.org/debian \
    > "$cache/mmdebstrap.log" 2>&1 || fail "mmdebstrap failed: $(tail -n 5 "$cache/mmdebstrap.log")"
  echo "$packages" > "$cache/packages"
fi

echo "== dpkg -i in a root with only their dependencies"
chroot "$root" dpkg --purge smnet-server libsmnet-client-dev smnet-client > /dev/null 2>&1 || true
rm -rf "$root/tmp/smnet"
mkdir -p "$root/tmp/smnet/debs"
cp "$work"/debs/*.deb "$root/tmp/smnet/debs/"
chroot "$root" dpkg -i /tmp/smnet/debs/smnet-client_"$version"_amd64.deb /tmp/smnet/debs/libsmnet-client-dev_"$version"_amd64.deb \
  /tmp/smnet/debs/smnet-server_"$version"_amd64.deb > "$work/dpkg.log" 2>&1 || fail "dpkg -i: $(tail -n 10 "$work/dpkg.log")"
# The unit's command line, so that the test runs the server as the package's service would.
exec_start=$(sed -n 's/^ExecStart=//p' "$root/lib/systemd/system/smnet-server.service")
[[ $exec_start == "/usr/bin/smnet-server --config configs/server.yaml --data-dir /var/lib/smnet" ]] ||
  fail "unexpected ExecStart: $exec_start"

"$build/bin/smnet-sim" generate --split test --episodes 1 --seed 3 --preset small --out "$work/data" 2> "$work/sim.log" ||
  fail "smnet-sim: $(tail -n 5 "$work/sim.log")"
cp -r "$work/data/test-00000" "$root/tmp/smnet/episode"
cp -r examples "$root/tmp/smnet/examples"
. scripts/dds-domain.sh
claim_dds_domain
cat > "$root/tmp/smnet/run.sh" <<SCRIPT
set -e
cd /usr/share/smnet
$exec_start --domain $dds_domain > /tmp/smnet/server.log 2>&1 &
server=\$!
cmake -S /tmp/smnet/examples -B /tmp/smnet/build -G Ninja > /tmp/smnet/examples.log 2>&1
cmake --build /tmp/smnet/build >> /tmp/smnet/examples.log 2>&1
example=/tmp/smnet/build/where_did_it_go/where_did_it_go
\$example home a /tmp/smnet/episode/a.drc chair $dds_domain > /tmp/smnet/a.txt 2>&1
\$example home b /tmp/smnet/episode/b.drc chair $dds_domain > /tmp/smnet/b.txt 2>&1
kill -TERM \$server
wait \$server
SCRIPT
mkdir -p "$root/var/lib/smnet"
rm -rf "$root/var/lib/smnet"/*
status=0
unshare --mount --pid --fork --kill-child=SIGKILL --mount-proc="$root/proc" \
  chroot "$root" env -i PATH=/usr/bin:/bin HOME=/root sh /tmp/smnet/run.sh || status=$?
for log in examples.log a.txt b.txt server.log; do
  [[ $status == 0 ]] || { echo "--- $log"; tail -n 15 "$root/tmp/smnet/$log" 2> /dev/null || true; }
done
[[ $status == 0 ]] || fail "the installed packages did not run the example (status $status)"
grep -q "^home: (first tour) -> a, " "$root/tmp/smnet/a.txt" || fail "no first-tour report: $(cat "$root/tmp/smnet/a.txt")"
grep -q "^home: a -> b, " "$root/tmp/smnet/b.txt" || fail "no a -> b report: $(cat "$root/tmp/smnet/b.txt")"
grep -q "^where is chair: " "$root/tmp/smnet/b.txt" || fail "no answer to the query: $(cat "$root/tmp/smnet/b.txt")"
[[ -f $root/var/lib/smnet/envs/home/tours/b/report.json ]] || fail "no report in /var/lib/smnet of the root"
echo "packages: $(cd "$work/debs" && ls -- *.deb | paste -sd' ' -) installed on $(wc -l <<< "${packages//,/$'\n'}") packages; example done"
