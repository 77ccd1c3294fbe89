#!/usr/bin/env bash
# Prints a seeded N-point room (floor 10 x 8 m and four 2.5 m walls, grey-brown) as an ascii PLY, the
# large tour the viewer and security benchmarks upload. Usage: bench/room_ply.sh N > room.ply
set -euo pipefail
n=${1:?usage: bench/room_ply.sh N}
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "room_ply: N must be a positive integer, not '$n'" >&2; exit 2; }
awk -v n="$n" 'BEGIN {
  srand(1)
  printf "ply\nformat ascii 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n", n
  printf "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
  for (i = 0; i < n; ++i) {
    k = i % 3
    if (k == 0) { x = 10 * rand(); y = 8 * rand(); z = 0 }
    else if (k == 1) { x = 10 * rand(); y = (rand() < 0.5) ? 0 : 8; z = 2.5 * rand() }
    else { x = (rand() < 0.5) ? 0 : 10; y = 8 * rand(); z = 2.5 * rand() }
    printf "%.4f %.4f %.4f 150 140 130\n", x, y, z
  }
}'
