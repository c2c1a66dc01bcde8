#!/usr/bin/env bash
# Faults on the six-host rig (deploy/rig.sh) that no planner failover covers, flown by
# harrier_failover on the rig deployment with its --check:
#   cuts   the tracker's host loses its link for 2 s in hover: io_bridge's hover hold keeps
#          the fan within 10 cm and 5 deg of where the cut found it, the tracker has it again
#          once the link is back, every process rejoins and the hover check passes;
#   start  the primary planner's host crashes in the first 2 s after the plant went live:
#          the standby, ready before the first command, takes over like at any other time.
# Usage: rig_faults_test.sh BIN_DIR REPO_DIR OUT_DIR cuts|start
set -euo pipefail
bin="$1"; repo="$2"; mode="$4"; out="$3/rig_faults_$mode"
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/rig_common.sh"
rig_skip_unless_root

rm -rf "$out"; mkdir -p "$out"
prefix="rq$$"
# shellcheck disable=SC2046
rig_up "$prefix" $("$bin/harrier_deploy" hosts "$repo/deploy/rig.deployment.pbtxt") > /dev/null
case "$mode" in
  cuts) args=(--phases hover --faults host_cut --cut-hosts tracker --cut-s 2) ;;
  start) args=(--phases start --faults host_crash) ;;
  *) echo "unknown mode $mode"; exit 2 ;;
esac
marker="$out/started"; touch "$marker"
rc=0
"$bin/harrier_failover" --deployment "$repo/deploy/rig.deployment.pbtxt" --via "netns:$prefix" \
  --trials 1 --seed 3 "${args[@]}" --out "$out" --check > "$out/failover.txt" 2>&1 || rc=$?
cat "$out/failover.txt"
# Nothing the flights' processes left in /dev/shm (every launcher removes its children's,
# the killed host's included; the discovery servers make none).
left=$(find /dev/shm -maxdepth 1 -newer "$marker" \( -name 'fast_datasharing_*' -o -name 'fastrtps_*' \) | wc -l)
echo "shared-memory segments left by the flights: $left"
[ "$left" -eq 0 ] || { ls -la /dev/shm; rc=1; }
exit $rc
