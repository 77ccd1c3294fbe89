#!/usr/bin/env bash
# Prints the Debian packages that hold the shared libraries the given binaries link directly (their ELF
# NEEDED entries, located by ldd, owned per dpkg -S), one per line, sorted: the container's runtime
# package list, derived so that a new library cannot be forgotten (apt installs what those depend on).
# Fails naming the binary and the library that ldd cannot find or no package owns.
# Usage: deploy/runtime_packages.sh BINARY...
set -euo pipefail
[[ $# -gt 0 ]] || { echo "usage: $0 BINARY..." >&2; exit 2; }
declare -A packages=()
# Linked by no binary but chosen: the BLAS that libtorch's libblas.so.3 resolves to (apt would otherwise
# pick the reference BLAS, several times slower; ../shared/STACK.md).
packages[libopenblas0-pthread]=1
for binary in "$@"; do
  [[ -x $binary ]] || { echo "runtime_packages: $binary is not an executable" >&2; exit 1; }
  declare -A location=()
  while read -r name arrow path _; do
    [[ $arrow == "=>" ]] && location[$name]=$path
  done < <(ldd "$binary")
  for needed in $(readelf -d "$binary" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
    path=${location[$needed]:-}
    if [[ -z $path ]]; then
      [[ $needed == ld-linux* ]] && path=$(readlink -f "/lib64/$needed")  # the loader ldd lists by path
      [[ -n $path && $path != "not" ]] || { echo "runtime_packages: $binary: ldd does not find $needed" >&2; exit 1; }
    fi
    # dpkg knows a library under the path its package installed: the path ldd gave, its target, and each
    # with or without /usr (Debian 12 merges /lib into /usr/lib).
    owner=""
    for candidate in "$path" "$(readlink -f "$path")" "${path#/usr}" "/usr$path"; do
      owner=$(dpkg -S "$candidate" 2>/dev/null | head -n 1) && break
      owner=""
    done
    [[ -n $owner ]] || { echo "runtime_packages: $binary: no package owns $path ($needed)" >&2; exit 1; }
    packages["${owner%%:*}"]=1  # "libfoo1:amd64: /usr/lib/..." -> libfoo1
  done
  unset location
done
printf '%s\n' "${!packages[@]}" | sort
