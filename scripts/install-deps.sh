#!/usr/bin/env bash
# Installs every Debian 12 package smnet needs to build, test and run; safe to re-run.
set -euo pipefail

packages=(
  # toolchain
  build-essential cmake ninja-build pkg-config git
  # common layer
  libeigen3-dev libdraco-dev zlib1g-dev libyaml-cpp-dev nlohmann-json3-dev
  libspdlog-dev libfmt-dev libtbb-dev libcli11-dev
  # proto / server / client
  cyclonedds-dev cyclonedds-tools libpng-dev libturbojpeg0-dev
  # server: /metrics and /health
  libcpp-httplib-dev
  # DDS Security: the PKI of deploy/make_pki.sh
  openssl
  # sim
  libembree-dev libopencv-dev libassimp-dev assimp-testmodels libminizip-dev libopen3d-dev
  # sim: real furniture models (Sweet Home 3D catalogues: CC0 and CC-BY 3.0)
  sweethome3d-furniture
  # detect / match
  libtorch-dev libopenblas0-pthread
  # tests and benchmarks (mmdebstrap: the container test's root file system)
  libgtest-dev libgmock-dev libbenchmark-dev mmdebstrap
  # fuzzing (scripts/fuzz.sh): clang with libFuzzer
  clang libfuzzer-14-dev
  # the change viewer's browser test: headless chromium, which puppeteer-core drives
  chromium
)
# Node.js and npm for the viewer's front-end packages: Debian's, unless a node with npm is already installed.
if ! command -v node > /dev/null || ! command -v npm > /dev/null; then packages+=(nodejs npm); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
else
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -q
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# The viewer's npm packages (three.js; puppeteer-core for its test) at viewer/package-lock.json's versions,
# from the npm registry; again only when the lockfile changed. Absent in the image's first build layer.
viewer=$(dirname "$0")/../viewer
if [ -f "$viewer/package-lock.json" ] && [ "$viewer/package-lock.json" -nt "$viewer/node_modules/.package-lock.json" ]; then
  echo "install-deps: npm ci in viewer/"
  (cd "$viewer" && npm ci --no-audit --no-fund)
fi
echo "install-deps: done"
