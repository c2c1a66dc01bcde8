#!/usr/bin/env bash
# System tests of receding horizon flight on the real multi-process stack (issue 4):
#   experiment  the short version of the paper's Fig. 8 runner: one horizon (T = 3 s), the
#               6 m offset, the CLF terminal cost; must settle to |x error| < 15 cm within
#               20 s inside the actuator limits (the smoke bound: on this 2-core VM the loop
#               keeps a 3-6 cm wobble; the 5 cm figures are measured by the full runner)
#   mission     a target change in flight (deploy/mpc_mission_change.launch.pbtxt) reaches
#               the planners and the tracker and is followed: |x - x_target| < 10 cm and
#               |theta - 90 deg| < 10 deg from 15 s after it
# Usage: mpc_flight_test.sh MODE BIN_DIR REPO_DIR OUT_DIR
set -uo pipefail
mode="$1"; bin="$2"; repo="$3"; out="$4"
source "$(dirname "$0")/common.sh"
mkdir -p "$out"
harrier_shm_clean
case "$mode" in
experiment)
  domain=$(harrier_test_domain mpc_experiment)
  "$bin/harrier_experiment" --out "$out/fig8_short" --horizons 3 --terminal-cost on \
    --duration 25 --domain "$domain" --settle-band 0.15 --require-converged
  rc=$?
  ;;
mission)
  domain=$(harrier_test_domain mpc_mission)
  "$bin/harrier_launch" --config "$repo/deploy/mpc_mission_change.launch.pbtxt" --domain "$domain" \
    --summary-json "$out/mission_change_summary.json" > "$out/mission_change.log" 2>&1
  rc=$?
  sed -n '/=== summary ===/,$p' "$out/mission_change.log"
  grep -E "mission 2" "$out/mission_change.log" | head -3
  ;;
*)
  echo "unknown mode $mode"; exit 2 ;;
esac
harrier_shm_clean
exit $rc
