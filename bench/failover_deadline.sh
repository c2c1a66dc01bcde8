#!/usr/bin/env bash
# Failover with real-time iterations: how short the trajectory deadline can be, and how fast
# the standby then takes over.
#   1. For each deadline D [ms]: deploy/dds_profiles.xml with the trajectory writer's and
#      reader's deadline set to D, both planners in real-time iterations (a plan for every
#      estimate) with the keep-alive every D/4 ms; one healthy flight of
#      deploy/scenarios/mpc/launch.pbtxt for DURATION s: changes of owner to the standby counted
#      (each is spurious).
#   2. At the shortest D without an owner change: harrier_failover, kill and hang of the
#      primary, TRIALS trials each (the maneuver phase), switch latency p50 / p99.
# Usage: failover_deadline.sh BIN_DIR OUT_DIR [DEADLINES_MS ("10 15 20 25 50")] [TRIALS (20)]
#        [DURATION_S (60)]
set -euo pipefail
bin="$1"; out="$2"; deadlines="${3:-10 15 20 25 50}"; trials="${4:-20}"; duration="${5:-60}"
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mkdir -p "$out"
domain=$(( 100 + RANDOM % 50 ))
echo "deadline_ms,owner_changes,hover_check,published_a,published_b,estimates_a,estimates_b" > "$out/deadlines.csv"
chosen=""
for d in $deadlines; do
  dir="$out/d$d"
  mkdir -p "$dir"
  cp "$repo"/deploy/*.pbtxt "$dir/"
  python3 - "$repo/deploy/dds_profiles.xml" "$dir/dds_profiles.xml" "$d" <<'PY'
import re, sys
src, dst, d = sys.argv[1], sys.argv[2], int(sys.argv[3])
text = open(src).read()
def shorten(m):
    return re.sub(r"<nanosec>50000000</nanosec>", "<nanosec>%d</nanosec>" % (d * 1000000), m.group(0))
text, n = re.subn(r'<data_(writer|reader) profile_name="trajectory_(writer|reader)">.*?</data_(writer|reader)>',
                  shorten, text, flags=re.S)
assert n == 2, "trajectory profiles not found"
open(dst, "w").write(text)
PY
  keepalive=$(python3 -c "print($d / 4000.0)")
  for p in planner_a planner_b; do
    printf '\nreal_time_iterations: true\nkeepalive_period_s: %s\n' "$keepalive" >> "$dir/$p.pbtxt"
  done
  HARRIER_DDS_PROFILES="$dir/dds_profiles.xml" "$bin/harrier_launch" --config "$dir/mpc.launch.pbtxt" \
    --domain "$domain" --duration "$duration" --summary-json "$dir/summary.json" > "$dir/launch.log" 2>&1 || true
  # Changes to the standby: each moved the plan away from a healthy primary (a change to
  # the primary can be the start, when the standby warmed up first).
  changes=$(grep -c "trajectory owner .*-> planner_b" "$dir/launch.log" || true)
  check=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['hover_check']['pass'])" "$dir/summary.json" 2>/dev/null || echo none)
  pub() { grep "\[$1\].*stopping: hover" "$dir/launch.log" | sed -E 's/.* ([0-9]+) published.*/\1/' | tail -1; }
  est() { grep "\[$1\].*real-time iterations:" "$dir/launch.log" | sed -E 's/.*: ([0-9]+) estimates received.*/\1/' | tail -1; }
  echo "$d,$changes,$check,$(pub planner_a),$(pub planner_b),$(est planner_a),$(est planner_b)" >> "$out/deadlines.csv"
  echo "deadline $d ms: $changes owner changes in a healthy ${duration} s flight, hover check $check"
  if [ -z "$chosen" ] && [ "$changes" = 0 ] && [ "$check" = True ]; then chosen="$d"; fi
done
if [ -z "$chosen" ]; then
  echo "no deadline of ($deadlines) ms flew without an owner change"
  exit 1
fi
echo "shortest deadline without an owner change: $chosen ms; failover trials"
HARRIER_DDS_PROFILES="$out/d$chosen/dds_profiles.xml" "$bin/harrier_failover" --deploy-dir "$out/d$chosen" \
  --faults kill,hang --trials "$trials" --phases maneuver --out "$out/failover_d$chosen" --domain "$domain"
