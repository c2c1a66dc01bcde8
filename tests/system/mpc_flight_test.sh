#!/usr/bin/env bash
# System tests of receding horizon flight on the real multi-process stack:
#   experiment  the short version of the paper's Fig. 8 runner: one horizon (T = 3 s), the
#               6 m offset, the CLF terminal cost; must settle to the spec's |x error| < 5 cm
#               within 20 s inside the actuator limits. The machine's own stalls are probed
#               beside the flight (harrier_jitter): a flight that misses while the probe was
#               held off for over 50 ms (ten control periods) is flown once more, and the
#               second verdict stands (docs/design.md, "Timing on a 2-core x86-64 VM").
#   rti         the 6 m maneuver with both planners in real-time iterations
#               (deploy/scenarios/mpc_rti/launch.pbtxt), with the stall probe as above: the hover
#               check passes, most steps are one
#               iteration and each planner publishes more plans than the full mode's 100 Hz
#               cap would allow (a plan for nearly every estimate)
#   mission     a target change in flight (deploy/scenarios/mpc_mission_change/launch.pbtxt) reaches
#               the planners and the tracker and is followed: |x - x_target| < 10 cm and
#               |theta - 90 deg| < 10 deg from 15 s after it
#   customize   online customization in flight (deploy/scenarios/customize/launch.pbtxt and its
#               console profile): both planners apply every valid version and refuse the
#               two bad ones with their reason, the previous version staying in force; no
#               process restarts; the hover check passes
#   payload     receding horizon hover, then a 15 % payload that no model knows
#               (deploy/scenarios/mpc_payload/launch.pbtxt): the tracker's altitude integral brings z
#               within 1 cm of the target within 10 s and holds it within 3 mm on average
#   scenarios   short versions of two scenarios of tools/scenarios/harrier_scenarios.py:
#               forward flight (the first 25 s of the Fig. 5 stick profile: the fan reaches
#               forward flight, the tracker never leaves the planners' trajectory, both
#               planners solve it, each owner change flown after the trajectories', plots
#               written) and the bad changes (each refused by both planners with its
#               reason, the good ones applied, no owner change, the trajectory never left);
#               the owner changes and mode exits are the launcher's summary's (traces);
#               flown once more after a machine stall, as the experiment
#   console     harrier_console typed at (its standard input) while the receding horizon
#               stack flies: a good change applied by both planners, a bad one refused with
#               its reason, a mistyped line reported and not sent
# Usage: mpc_flight_test.sh MODE BIN_DIR REPO_DIR OUT_DIR
set -uo pipefail
mode="$1"; bin="$2"; repo="$3"; out="$4"
source "$(dirname "$0")/common.sh"
mkdir -p "$out"
harrier_shm_clean

# fly_with_stall_probe FLIGHT NAME SECONDS: runs the function FLIGHT with harrier_jitter
# beside it (out/NAME_ATTEMPT.json). A flight that fails while the probe was held off for
# over 50 ms (ten control periods) is flown once more, and the second verdict stands.
fly_with_stall_probe() {
  local flight="$1" name="$2" seconds="$3" attempt flight_rc late
  for attempt in 1 2; do
    "$bin/harrier_jitter" --duration "$seconds" --json "$out/${name}_$attempt.json" > /dev/null 2>&1 &
    local probe=$!
    "$flight"
    flight_rc=$?
    wait "$probe"
    [ $flight_rc -eq 0 ] && return 0
    [ $attempt -eq 2 ] && return $flight_rc
    late=$(python3 -c "import json, sys; print(json.load(open(sys.argv[1]))['late_max_ms'])" \
             "$out/${name}_$attempt.json" 2>/dev/null || echo 0)
    if ! python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) > 50 else 1)" "$late"; then
      echo "failed with no machine stall over 50 ms (longest $late ms)"
      return $flight_rc
    fi
    echo "the machine held a 5 ms SCHED_FIFO loop off for $late ms during the flight: once more"
  done
}
case "$mode" in
experiment)
  domain=$(harrier_test_domain mpc_experiment)
  flight() {
    "$bin/harrier_experiment" --out "$out/fig8_short" --horizons 3 --terminal-cost on \
      --duration 25 --domain "$domain" --settle-band 0.05 --require-converged
  }
  fly_with_stall_probe flight fig8_jitter 32
  rc=$?
  ;;
rti)
  domain=$(harrier_test_domain mpc_rti)
  flight() {
    "$bin/harrier_launch" --config "$repo/deploy/scenarios/mpc_rti/launch.pbtxt" --domain "$domain" \
      --summary-json "$out/rti_summary.json" > "$out/rti.log" 2>&1
  }
  fly_with_stall_probe flight rti_jitter 32
  rc=$?
  sed -n '/=== summary ===/,$p' "$out/rti.log"
  grep -E "real-time iterations:|stopping: hover" "$out/rti.log"
  if [ $rc -eq 0 ]; then
    python3 - "$out/rti.log" <<'EOF'
import re, sys
log = open(sys.argv[1]).read()
for planner in ("planner_a", "planner_b"):
    rti = re.search(r"\[%s\].*real-time iterations: (\d+) estimates received, (\d+) plans of one "
                    r"iteration of (\d+) steps" % planner, log)
    pub = re.search(r"\[%s\].*stopping: hover (\d+) solves, (\d+) failures, (\d+) published" % planner, log)
    assert rti and pub, f"{planner}: no real-time iteration summary"
    estimates, one, steps = map(int, rti.groups())
    published = int(pub.group(3))
    # Most steps are one iteration (the rest full solves), and the loop follows the
    # estimates: more plans than the full mode's 100 Hz cap allows.
    assert one >= 0.8 * steps, f"{planner}: {one} of {steps} steps were one iteration"
    assert published > 0.6 * estimates, f"{planner}: {published} plans for {estimates} estimates"
    print(f"{planner}: {published} plans for {estimates} estimates, {one} of {steps} steps one iteration")
EOF
    rc=$?
  fi
  ;;
mission)
  domain=$(harrier_test_domain mpc_mission)
  "$bin/harrier_launch" --config "$repo/deploy/scenarios/mpc_mission_change/launch.pbtxt" --domain "$domain" \
    --summary-json "$out/mission_change_summary.json" > "$out/mission_change.log" 2>&1
  rc=$?
  sed -n '/=== summary ===/,$p' "$out/mission_change.log"
  grep -E "mission 2" "$out/mission_change.log" | head -3
  ;;
customize)
  domain=$(harrier_test_domain mpc_customize)
  rm -f "$out/customize_versions.json"
  (cd "$out" && "$bin/harrier_launch" --config "$repo/deploy/scenarios/customize/launch.pbtxt" \
     --domain "$domain" --summary-json "$out/customize_summary.json" > "$out/customize.log" 2>&1)
  rc=$?
  sed -n '/=== summary ===/,/hover check/p' "$out/customize.log"
  if [ $rc -eq 0 ]; then
    python3 - "$out/customize_versions.json" <<'EOF'
import json, sys
versions = {v["version"]: v for v in json.load(open(sys.argv[1]))["versions"]}
refused = {2: "contains the vehicle", 4: "mass_kg = -1: must be in [0.1, 100] kg"}
assert sorted(versions) == list(range(1, 8)), sorted(versions)
for n, v in sorted(versions.items()):
    for planner in ("planner_a", "planner_b"):
        a = v["answers"].get(planner)
        assert a is not None, f"version {n} ({v['command']}): no answer from {planner}"
        if n in refused:
            assert a["refused"] and refused[n] in a["reason"], (n, planner, a)
        else:
            assert not a["refused"], (n, planner, a)
        # Within a few solves of the change (a solve takes milliseconds; 0.5 s of margin
        # for the machine's stalls).
        assert a["after_ms"] < 500, (n, planner, a)
    print(f"ok: version {n} '{v['command']}': " + ", ".join(
        f"{p} {'REFUSED' if a['refused'] else 'applied'} after {a['after_ms']:.1f} ms"
        for p, a in sorted(v["answers"].items())))
EOF
    rc=$?
  fi
  ;;
payload)
  domain=$(harrier_test_domain mpc_payload)
  rm -rf "$out/payload" && mkdir -p "$out/payload"
  "$bin/harrier_launch" --config "$repo/deploy/scenarios/mpc_payload/launch.pbtxt" --domain "$domain" \
    --trace "$out/payload/" > "$out/payload.log" 2>&1
  rc=$?
  grep -E "hover check|altitude integral" "$out/payload.log"
  if [ $rc -eq 0 ]; then
    python3 - "$out/payload/truth.csv" <<'EOF'
import csv, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["armed"] == "1"]
onset = float(rows[0]["t_s"]) + 8.0  # payload_at_s of deploy/scenarios/mpc_payload/launch.pbtxt
after = [(float(r["t_s"]) - onset, float(r["z_m"])) for r in rows if float(r["t_s"]) >= onset]
assert after and after[-1][0] > 15.0, "the flight ended too soon after the payload"
sag = max(abs(z) for _, z in after)
last_out = max([t for t, z in after if abs(z) > 0.01], default=0.0)
tail = [z for t, z in after if t >= 12.0]
mean = sum(tail) / len(tail)
print(f"payload: sank {100 * sag:.1f} cm, within 1 cm from {last_out:.2f} s after it, "
      f"mean z from 12 s on {1000 * mean:+.2f} mm")
assert sag > 0.02, "the payload did not show (no sag)"
assert last_out < 10.0, f"z outside 1 cm until {last_out:.2f} s after the payload"
assert abs(mean) < 0.003, f"mean z {mean:+.4f} m"
EOF
    rc=$?
  fi
  ;;
scenarios)
  domain=$(harrier_test_domain mpc_scenarios)
  # Both scenarios and their checks are one flight for the stall probe.
  flight() {
    python3 "$repo/tools/scenarios/harrier_scenarios.py" --short --bin "$bin" --deploy "$repo/deploy" \
      --out "$out/scenarios" --domain "$domain" forward_flight bad_changes || return $?
    python3 - "$out/scenarios" <<'EOF'
import json, os, sys
out = sys.argv[1]
s = {r["scenario"]: r for r in json.load(open(os.path.join(out, "summary.json")))["scenarios"]}
f = s["forward_flight"]
solves = f["forward_solves"]
print(f"forward flight: max speed {f['max_speed_mps']:.2f} m/s, {solves['converged']}/{solves['n']} "
      f"plans converged (p50 {solves['p50_ms']} ms), RMS theta {f['rms_theta_deg']:.2f} deg, "
      f"x' {f['rms_x_dot_mps']:.3f} m/s, z {1000 * f['rms_z_m']:.1f} mm")
assert f["max_speed_mps"] > 3.0, "the fan never reached forward flight"
assert f["tracker_left_trajectory"] == 0, "the tracker left the planners' trajectory"
assert solves["n"] >= 8 and solves["converged"] >= 0.6 * solves["n"], solves
# Both planners plan forward flight (the hot standby too), and the plans flown have horizons.
assert all(solves["per_planner"][p] >= 4 for p in ("planner_a", "planner_b")), solves
lo, hi = solves["horizon_s_range"]
assert solves["plans_received"] >= 4 and 0.0 < lo <= hi <= 10.0, solves
# The owner changes, switch gaps and mode exits come from the launcher's trace analysis: the
# commands fly a new owner's plan only after its trajectories took over.
for name in ("forward_flight", "bad_changes"):
    traces = json.load(open(os.path.join(out, name, "launch_summary.json")))["traces"]
    assert all(isinstance(traces[k], list) for k in
               ("owner_changes", "owner_switches", "trajectory_mode_exits")), (name, traces)
    assert all(g["gap_ms"] >= 0.0 for g in traces["owner_switches"]), (name, traces)
    assert s[name]["owner_changes"] == len(traces["owner_changes"]), (name, traces)
    assert s[name]["owner_switch_gaps_ms"] == [g["gap_ms"] for g in traces["owner_switches"]], name
    for c in traces["owner_changes"]:
        assert any(w["to"] == c["to"] and w["t_s"] <= c["t_s"] for w in traces["owner_switches"]), (name, c)
assert f["rms_x_dot_mps"] < 0.2 and f["rms_theta_deg"] < 5.0, f
# The circle sent in forward flight is refused by both planners (forward flight does not
# enforce regions) and no process had it in force.
(circle,) = [v for v in f["versions"] if v["command"].startswith("circle")]
for planner, a in circle["answers"].items():
    assert a is not None and a["refused"] and "enforced in hover only" in a["reason"], (planner, a)
for process, v in f["customization_in_force"].items():
    assert circle["version"] not in v["seen"], (process, v)
print(f"ok: the circle in forward flight refused by both planners: {circle['answers']['planner_a']['reason']}")
for png in ("fig5a.png", "fig5b.png", "fig6.png"):
    path = os.path.join(out, "forward_flight", png)
    assert os.path.getsize(path) > 10000, f"{path}: no plot"
b = s["bad_changes"]
refused = {2: "q_diag[0] = nan", 4: "r_diag[0] = -0.5", 6: "fzb_bounds", 8: "contains the vehicle",
           10: "mass_kg = -1", 12: "mg_eff_n = 1000"}
versions = {v["version"]: v for v in b["versions"]}
assert sorted(versions) == list(range(1, 14)), sorted(versions)
for n, v in sorted(versions.items()):
    for planner, a in v["answers"].items():
        assert a is not None, f"version {n} ({v['command']}): no answer from {planner}"
        if n in refused:
            assert a["refused"] and refused[n] in a["reason"], (n, planner, a)
        else:
            assert not a["refused"], (n, planner, a)
    print(f"ok: version {n} '{v['command']}': " + ", ".join(
        f"{p} {'REFUSED (' + a['reason'] + ')' if a['refused'] else 'applied'} after {a['after_ms']:.1f} ms"
        for p, a in sorted(v["answers"].items())))
assert b["owner_changes_after_first_change"] == 0, b["owner_changes_after_first_change"]
assert b["tracker_left_trajectory"] == 0, "a refused change made the tracker leave the trajectory"
# One version for the vehicle: no process ever had a refused version in force, and all end
# on the planners' last.
in_force = b["customization_in_force"]
for process in ("estimator", "tracker", "planner_a", "planner_b"):
    assert process in in_force, (process, sorted(in_force))
    bad = sorted(set(in_force[process]["seen"]) & set(refused))
    assert not bad, f"{process} had refused versions {bad} in force"
    assert in_force[process]["last"] == 13, (process, in_force[process])
print("ok: in force at the estimator, the tracker and both planners: " +
      ", ".join(f"{p} {sorted(v['seen'])}" for p, v in sorted(in_force.items())))
# Fat-fingered missions: the target 1e9 m off is refused by both planners and the tracker
# (whose hover fallback would chase it), forward flight at z = 1e9 m by both planners, each
# planner's answer on its status (the console's summary): the forward one is refused for its
# altitude alone (the console does not keep a refused target); the good mission after is in
# force; the fan holds the origin and flies the planners' plans.
import re
assert b["final_x_error_m"] < 0.05 and b["final_z_error_mm"] < 50.0, (b["final_x_error_m"], b["final_z_error_mm"])
missions = {m["command"].split("#")[0].strip(): m for m in b["missions"]}
expect = {"target 1e9 0": "target (1e+09, 0) m: outside the arena", "target 0 0": None,
          "forward 3 1e9": "forward flight command: altitude z = 1e+09 m"}
assert sorted(missions) == sorted(expect), sorted(missions)
assert min(m["mission_id"] for m in b["missions"]) > 1, "the console's missions must number above the launcher's"
for command, reason in expect.items():
    for planner, a in missions[command]["answers"].items():
        assert a is not None, f"mission '{command}': no answer from {planner}"
        if reason is None:
            assert not a["refused"], (command, planner, a)
        else:
            assert a["refused"] and reason in a["reason"], (command, planner, a)
log = open(os.path.join(out, "bad_changes", "launch.log"), errors="replace").read()
assert re.search(r"\[tracker\] \[warning\] refused mission \d+: target \(1e\+09, 0\) m: outside the arena",
                 log), "the tracker did not refuse the target 1e9 m off"
print("ok: missions " + "; ".join(
    f"'{c}' " + ", ".join(f"{p} {'REFUSED (' + a['reason'] + ')' if a['refused'] else 'in force'} after "
                          f"{a['after_ms']:.1f} ms" for p, a in sorted(m["answers"].items()))
    for c, m in missions.items()) + "; the tracker refused the far target too")
EOF
  }
  fly_with_stall_probe flight scenarios_jitter 45
  rc=$?
  ;;
console)
  domain=$(harrier_test_domain mpc_console)
  rm -f "$out/console_versions.json"
  "$bin/harrier_launch" --config "$repo/deploy/scenarios/mpc/launch.pbtxt" --domain "$domain" \
    --duration 22 > "$out/console_stack.log" 2>&1 &
  stack=$!
  # The operator types three lines a second apart once the stack flies, then waits for answers.
  { sleep 5; echo "set horizon_s 2.5"; sleep 1; echo "sett mass_kg 3"; sleep 1;
    echo "set mass_kg -1"; sleep 3; } |
    "$bin/harrier_console" --domain "$domain" --summary-json "$out/console_versions.json" \
      > "$out/console.log" 2>&1
  console_rc=$?
  # A second console, started mid-flight: it builds on the version in force (1, the horizon;
  # 2 was refused) and numbers its change above every version so far.
  { sleep 1; echo "circle 3 0 0.2"; sleep 3; } |
    "$bin/harrier_console" --domain "$domain" --summary-json "$out/console2_versions.json" \
      > "$out/console2.log" 2>&1
  console_rc=$(( console_rc != 0 || $? != 0 ))
  wait "$stack"
  stack_rc=$?
  grep -E "customization|not a command" "$out/console.log" "$out/console2.log"
  rc=$(( console_rc != 0 || stack_rc != 0 ))
  if [ $rc -eq 0 ]; then
    grep -q "not a command: unknown command 'sett'" "$out/console.log" || { echo "mistyped line not reported"; rc=1; }
  fi
  if [ $rc -eq 0 ]; then
    python3 - "$out/console_versions.json" "$out/console2_versions.json" <<'EOF'
import json, sys
versions = {v["version"]: v for v in json.load(open(sys.argv[1]))["versions"]}
assert sorted(versions) == [1, 2], sorted(versions)  # the mistyped line made no version
for planner in ("planner_a", "planner_b"):
    good, bad = versions[1]["answers"].get(planner), versions[2]["answers"].get(planner)
    assert good is not None and not good["refused"], (planner, good)
    assert bad is not None and bad["refused"] and "mass_kg = -1" in bad["reason"], (planner, bad)
    print(f"ok: {planner} applied 'set horizon_s 2.5' after {good['after_ms']:.1f} ms, refused "
          f"'set mass_kg -1' after {bad['after_ms']:.1f} ms: {bad['reason']}")
second = {v["version"]: v for v in json.load(open(sys.argv[2]))["versions"]}
assert sorted(second) == [3], sorted(second)  # above the refused 2
for planner, a in second[3]["answers"].items():
    assert a is not None and not a["refused"], (planner, a)
print("ok: a console started mid-flight sent version 3, applied by " + ", ".join(sorted(second[3]["answers"])))
EOF
    rc=$?
  fi
  if [ $rc -eq 0 ]; then
    # and version 3 kept what was in force: the horizon of 1, with the new circle.
    for p in planner_a planner_b; do
      grep -qE "\[$p\] \[info\] customization 3 in force: horizon 2.50 s.* 1 circles" "$out/console_stack.log" ||
        { grep "customization 3" "$out/console_stack.log"; echo "$p: version 3 lost the horizon in force"; rc=1; }
    done
  fi
  ;;
*)
  echo "unknown mode $mode"; exit 2 ;;
esac
harrier_shm_clean
exit $rc
