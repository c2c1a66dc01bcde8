#!/usr/bin/env bash
# Soak on the six-host rig (deploy/rig.sh): the receding horizon deployment flies for
# MINUTES minutes with a fault every minute, cycling
#   kill      SIGKILL of planner_a (its launcher restarts it as the standby)
#   hang      SIGSTOP of planner_b, SIGCONT 1 s later
#   link cut  planner_a's host off the network for 2 s
#   restart   planner_b's host crashes (every process SIGKILLed; its launcher restarts them)
#   io cut, estimator cut, tracker cut   that host off the network for 2 s
#   fail      planner_a's solves fail for 1 s
# and reports every unexpected exit, each process's restarts and resident memory 10 s
# after its start and at the end, the final position (it must hover within 5 cm), and the
# shared-memory segments left in /dev/shm by processes that are gone.
# Usage (root): bench/rig_soak.sh BIN_DIR [MINUTES=30] [OUT_DIR=rig_soak] [DESCRIPTION]
set -euo pipefail
bin="$(cd "$1" && pwd)"; minutes="${2:-30}"; out="${3:-rig_soak}"
repo="$(cd "$(dirname "$0")/.." && pwd)"
description="${4:-$repo/deploy/rig.deployment.pbtxt}"
source "$repo/tests/system/rig_common.sh"
rig_skip_unless_root
mkdir -p "$out"; out="$(cd "$out" && pwd)"
prefix="rs$$"
# shellcheck disable=SC2046
rig_up "$prefix" $("$bin/harrier_deploy" hosts "$description") > /dev/null

{
  cat "$description"
  echo "config_dir: \"$(cd "$(dirname "$description")" && pwd)\""
  for ((m = 1; m < minutes; ++m)); do
    t=$((m * 60))
    cut() {
      echo "fault { at_s: $t kind: LINK_DOWN host: \"$1\" }"
      echo "fault { at_s: $((t + 2)) kind: LINK_UP host: \"$1\" }"
    }
    case $((m % 8)) in
      1) echo "fault { at_s: $t kind: KILL process: \"planner_a\" }" ;;
      2) echo "fault { at_s: $t kind: STOP process: \"planner_b\" }"
         echo "fault { at_s: $((t + 1)) kind: CONT process: \"planner_b\" }" ;;
      3) cut planner_a ;;
      4) echo "fault { at_s: $t kind: HOST_CRASH host: \"planner_b\" }" ;;
      5) cut io ;;
      6) cut estimator ;;
      7) cut tracker ;;
      0) echo "fault { at_s: $t kind: FAIL process: \"planner_a\" }"
         echo "fault { at_s: $((t + 1)) kind: RECOVER process: \"planner_a\" }" ;;
    esac
  done
} > "$out/soak.pbtxt"

touch "$out/started"
rc=0
(cd "$out" && "$bin/harrier_launch" --deployment "$out/soak.pbtxt" --via "netns:$prefix" \
   --run-dir "$out/run" --duration $((minutes * 60)) --summary-json "$out/summary.json" \
   > "$out/soak.log" 2>&1) || rc=$?
echo "launcher exit $rc (3: the hover check, which faults in flight break by design)"
# Every process of the flight has exited: what is left of them in /dev/shm is left behind.
left=$(find /dev/shm -maxdepth 1 -newer "$out/started" \( -name 'fast_datasharing_*' -o -name 'fastrtps_*' \) | wc -l)
echo "shared-memory segments left behind by the flight's processes: $left"
echo "$left" > "$out/shm_left.txt"
python3 - "$out" <<'PY'
import glob, json, os, sys
out = sys.argv[1]
s = json.load(open(f"{out}/summary.json"))
bad = 0
for path in sorted(glob.glob(f"{out}/run/*/host_summary.json")):
    h = json.load(open(path))
    for p in h["processes"]:
        print(f"{h['host']:10s} {p['name']:20s} restarts {p['restarts']:2d}  "
              f"resident {p['rss_kb_start']:7d} kB at 10 s -> {p['rss_kb_end']:7d} kB at the end  "
              f"last end: {p['last_end']}{'  NOT RESTARTED' if p['given_up'] else ''}")
        bad += 1 if p["given_up"] else 0
    bad += 1 if h["exit_code"] != 0 else 0
x = s["final_state"][0] if "final_state" in s else float("nan")
faults = len(s.get("faults", []))
print(f"{faults} faults injected; final |x| {abs(x):.4f} m; longest command gap "
      f"{s.get('max_command_gap_ms', float('nan')):.1f} ms")
left = int(open(f"{out}/shm_left.txt").read())
ok = bad == 0 and abs(x) < 0.05 and left == 0
print("soak PASS" if ok else "soak FAIL")
sys.exit(0 if ok else 1)
PY
