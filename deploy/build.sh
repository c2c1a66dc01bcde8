#!/usr/bin/env bash
# Configures and builds Harrier into build/ (Release). Extra arguments are passed to the
# build step, e.g. `deploy/build.sh --target io_bridge`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
jobs="${HARRIER_JOBS:-2}"
cmake -S "$root" -B "$root/build" -DCMAKE_BUILD_TYPE=Release > "$root/build.configure.log" 2>&1 \
  || { cat "$root/build.configure.log"; exit 1; }
cmake --build "$root/build" -j"$jobs" "$@"
