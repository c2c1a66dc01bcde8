#!/usr/bin/env bash
# The stack is defined once (deploy/stack.launch.pbtxt): every scenario, deployment,
# failover trial and Figure 8 run flies its planner, tracker, estimator and io_bridge
# configurations changed only where its `set` says. harrier_deploy drift checks each one
# (the campaigns write theirs with --dry-run); a planted drift (a planner config that lost
# intermediate_points) must be reported; and only the stack names the process configs.
# Usage: stack_drift_test.sh BIN_DIR REPO OUT_DIR
set -uo pipefail
bin="$1"; repo="$(cd "$2" && pwd)"; out="$3/stack_drift"
fail() { echo "FAIL: $*"; exit 1; }
rm -rf "$out"; mkdir -p "$out"

"$bin/harrier_experiment" --dry-run --out "$out/experiment" > /dev/null || fail "experiment --dry-run"
"$bin/harrier_experiment" --dry-run --real-time-iterations --out "$out/experiment_rti" > /dev/null ||
  fail "experiment --dry-run --real-time-iterations"
"$bin/harrier_failover" --dry-run --trials 1 --phases maneuver,start,hover --out "$out/failover" > /dev/null ||
  fail "failover --dry-run"
for d in rig rig_servers; do
  kinds=link_cut,host_cut,host_crash,loss
  [ $d = rig_servers ] && kinds=server_kill,servers_kill
  "$bin/harrier_failover" --dry-run --trials 1 --deployment "$repo/deploy/$d.deployment.pbtxt" \
    --via netns:drift --faults "$kinds" --out "$out/$d" > /dev/null || fail "failover --dry-run on $d"
done
mapfile -t generated < <(find "$out" -name launch.pbtxt -o -name deployment.pbtxt | sort)
[ "${#generated[@]}" -ge 30 ] || fail "the campaigns wrote ${#generated[@]} runs"
"$bin/harrier_deploy" drift "$repo/deploy/stack.launch.pbtxt" "$repo"/deploy/scenarios/*/launch.pbtxt \
  "$repo"/deploy/*.deployment.pbtxt "${generated[@]}" > "$out/drift.txt" 2>&1
rc=$?
grep -v "flies the deployed stack" "$out/drift.txt"
[ $rc -eq 0 ] || fail "drift from the deployed stack (exit $rc)"
echo "ok: $(grep -c "flies the deployed stack" "$out/drift.txt") launch files and deployments fly the deployed stack"

# A planted drift: planner_a on a copy of the deployed file without intermediate_points.
grep -v "^intermediate_points" "$repo/deploy/planner.pbtxt" > "$out/planted_planner.pbtxt"
printf 'base: "%s"\nprocess { name: "planner_a" config: "planted_planner.pbtxt" }\n' \
  "$repo/deploy/stack.launch.pbtxt" > "$out/planted.launch.pbtxt"
"$bin/harrier_deploy" drift "$out/planted.launch.pbtxt" > "$out/planted.txt" 2>&1 && fail "planted drift not reported"
grep -q "process 'planner_a'.*intermediate_points" "$out/planted.txt" || { cat "$out/planted.txt"; fail "planted drift: no field named"; }
echo "ok: planted drift reported: $(cut -c1-160 "$out/planted.txt")"

# Only the stack names the process configuration files.
named=$(grep -lE '(planner|tracker|estimator|io_bridge)[a-z_]*\.pbtxt' \
          "$repo"/deploy/*.pbtxt "$repo"/deploy/scenarios/*/* "$repo"/tools/campaigns/*.cpp | sort)
[ "$named" = "$repo/deploy/stack.launch.pbtxt" ] || fail "process configs named outside the stack: $named"
echo "ok: only deploy/stack.launch.pbtxt names the process configurations"
