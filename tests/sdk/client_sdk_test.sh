#!/usr/bin/env bash
# The client SDK as another project uses it: configures common, proto and client alone
# (SMNET_CLIENT_ONLY) with every server-only package made unfindable, installs them into a scratch prefix,
# checks what was installed (no DDS, LibTorch or Embree header; no server library in the binaries), builds
# examples/ against the installed CMake package, and runs the example against the real server and shipped
# models on a small generated episode. Usage: client_sdk_test.sh BIN_DIR   (run from the repository root;
# BIN_DIR holds the full build's smnet-server and smnet-sim)
set -euo pipefail
bin=$1
work=$(mktemp -d)
server_pid=
cleanup() { [ -n "$server_pid" ] && kill -9 "$server_pid" 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
prefix=$work/prefix

echo "== configure and build the SDK alone"
disabled=()
for package in Torch embree OpenCV Open3D PCL TBB assimp benchmark GTest; do
  disabled+=("-DCMAKE_DISABLE_FIND_PACKAGE_$package=ON")
done
cmake -S . -B "$work/build" -G Ninja --no-warn-unused-cli -DCMAKE_BUILD_TYPE=Release -DSMNET_CLIENT_ONLY=ON \
  -DCMAKE_INSTALL_PREFIX="$prefix" "${disabled[@]}" > "$work/configure.log" 2>&1 ||
  fail "configure: $(tail -n 20 "$work/configure.log")"
cmake --build "$work/build" --parallel "$(nproc)" > "$work/build.log" 2>&1 || fail "build: $(tail -n 20 "$work/build.log")"
cmake --install "$work/build" > "$work/install.log" 2>&1 || fail "install: $(tail -n 20 "$work/install.log")"

echo "== what was installed"
for f in bin/smnet lib/libsmnet_client.a lib/libsmnet_proto.a lib/libsmnet_common.a \
         include/smnet/client/tour_uploader.h include/smnet/proto/bus.h include/smnet/common/point_cloud.h \
         lib/cmake/smnet/smnetConfig.cmake lib/cmake/smnet/smnetConfigVersion.cmake share/smnet/cyclonedds.xml; do
  [ -f "$prefix/$f" ] || fail "$f was not installed"
done
[ ! -e "$prefix/include/smnet/proto/topics.h" ] || fail "proto/topics.h (the DDS types) was installed"
[ ! -e "$prefix/include/smnet/client/cli_output.h" ] || fail "the CLI's cli_output.h was installed"
if grep -rnE '#include [<"](dds/|smnet\.h|torch/|ATen/|embree|opencv|open3d|pcl/|tbb/|oneapi/)' "$prefix/include"; then
  fail "an installed header includes DDS, LibTorch, Embree or another server library"
fi

echo "== build examples/ against the installed package"
cmake -S examples -B "$work/examples" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" > "$work/examples.log" 2>&1 ||
  fail "configure examples: $(tail -n 20 "$work/examples.log")"
cmake --build "$work/examples" > "$work/examples-build.log" 2>&1 || fail "build examples: $(tail -n 20 "$work/examples-build.log")"
example=$work/examples/where_did_it_go/where_did_it_go
for program in "$example" "$prefix/bin/smnet"; do
  if ldd "$program" | awk '{print $1}' | grep -iE 'torch|c10|embree|opencv|open3d|pcl|tbb'; then
    fail "$program links a server library"
  fi
done
status=0
"$example" > "$work/usage.txt" 2>&1 || status=$?
[ "$status" = 2 ] && grep -q "usage:" "$work/usage.txt" || fail "no usage and status 2 without arguments ($status)"

# Run from outside a checkout, the installed CLI uses the DDS configuration installed beside it.
status=0
(cd "$work" && "$prefix/bin/smnet" status --timeout 0.5 --domain 229) > "$work/cli.txt" 2>&1 || status=$?
[ "$status" = 2 ] && grep -qF "($prefix/share/smnet/cyclonedds.xml)" "$work/cli.txt" ||
  fail "the installed smnet did not default to its installed DDS configuration: $(cat "$work/cli.txt")"

mkdir -p "$work/unknown"
cat > "$work/unknown/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.22)
project(unknown_component LANGUAGES CXX)
find_package(smnet REQUIRED COMPONENTS viewer)
CMAKE
if cmake -S "$work/unknown" -B "$work/unknown/build" -DCMAKE_PREFIX_PATH="$prefix" > "$work/unknown.log" 2>&1; then
  fail "find_package(smnet COMPONENTS viewer) succeeded"
fi
grep -q "smnet has no component 'viewer'" "$work/unknown.log" || fail "no clear message for an unknown component"

echo "== the example against the real server"
"$bin/smnet-sim" generate --split test --episodes 1 --seed 3 --preset small --out "$work/data" 2> "$work/sim.log" ||
  fail "smnet-sim: $(tail -n 5 "$work/sim.log")"
. scripts/dds-domain.sh
claim_dds_domain
"$bin/smnet-server" --config configs/server.yaml --data-dir "$work/server" --domain "$dds_domain" > "$work/server.log" 2>&1 &
server_pid=$!
episode=$work/data/test-00000
"$example" home a "$episode/a.drc" chair "$dds_domain" > "$work/a.txt" 2>&1 || fail "tour a: $(cat "$work/a.txt")"
"$example" home b "$episode/b.drc" chair "$dds_domain" > "$work/b.txt" 2>&1 || fail "tour b: $(cat "$work/b.txt")"
grep -q "^home: (first tour) -> a, " "$work/a.txt" || fail "no first-tour report for a: $(cat "$work/a.txt")"
grep -q "^home: a -> b, " "$work/b.txt" || fail "no a -> b report: $(cat "$work/b.txt")"
grep -q "^where is chair: " "$work/b.txt" || fail "no answer to the query: $(cat "$work/b.txt")"
status=0
"$example" home c "$work/missing.ply" chair "$dds_domain" > "$work/missing.txt" 2>&1 || status=$?
[ "$status" = 2 ] && grep -q "missing.ply" "$work/missing.txt" || fail "a missing cloud: status $status, $(cat "$work/missing.txt")"
kill -TERM "$server_pid"
wait "$server_pid" || fail "the server's exit status after SIGTERM: $(tail -n 5 "$work/server.log")"
server_pid=
cat "$work/b.txt"
echo "client SDK: ok"
