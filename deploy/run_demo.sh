#!/usr/bin/env bash
# The software-in-the-loop demo: installs dependencies, builds, and flies the real
# multi-process stack over DDS on loopback (deploy/scenarios/demo/launch.pbtxt). Arguments go to
# harrier_launch, e.g. --keep-flying, --duration 30, --summary-json out.json.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$root/deploy/install_deps.sh"
"$root/deploy/build.sh" --target io_bridge estimator tracker harrier_launch harrier_latency
exec "$root/build/bin/harrier_launch" --config "$root/deploy/scenarios/demo/launch.pbtxt" "$@"
