#!/usr/bin/env bash
# Installs dependencies, builds everything and runs every test (unit, integration and
# system). Pass a ctest label to narrow it: `deploy/run_tests.sh -L fast`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/deploy/install_deps.sh"
"$root/deploy/build.sh"
cd "$root/build"
# System tests start DDS processes: one at a time, so that their timing is not measured on
# a machine busy with other tests.
ctest --output-on-failure -j1 "$@"
