#!/usr/bin/env bash
# The cost of DDS Security on one host: the same flight plain and secure, alternating, N
# times each. Per hop (harrier_launch's latency: measurement -> state, state -> command,
# command delivery, measurement -> command) the median over runs of each run's p50 and p99;
# per process the median CPU share of one core; the start-up time to the plant's first
# command (discovery and, in secure mode, authentication included). Prints a table and
# writes JSON.
# Usage: bench/security_cost.sh BIN_DIR [N=3] [LAUNCH_FILE=deploy/mpc.launch.pbtxt]
#        [DURATION_S=25] [OUT_JSON=security_cost.json]
# A run whose plant never went live (no command reached it) is counted apart and left out
# of the medians.
set -euo pipefail
bin="$1"; n="${2:-3}"
repo="$(cd "$(dirname "$0")/.." && pwd)"
file="${3:-$repo/deploy/mpc.launch.pbtxt}"; duration="${4:-25}"; json="${5:-security_cost.json}"
work="$(mktemp -d)"
"$repo/deploy/security_setup.sh" "$work/credentials" > /dev/null
domain=$(( 100 + RANDOM % 100 ))
for ((i = 1; i <= n; ++i)); do
  for kind in plain secure; do
    args=()
    [ "$kind" = secure ] && args=(--security "$work/credentials")
    (cd "$work" && timeout 300 "$bin/harrier_launch" --config "$file" --domain "$domain" \
       --duration "$duration" --summary-json "$work/$kind-$i.json" "${args[@]}" \
       > "$work/$kind-$i.txt" 2>&1) || true
    echo "$kind $i: $(grep -oE "plant live after [0-9.]+ s|hover check +[A-Z]+" "$work/$kind-$i.txt" | tr '\n' ' ')"
  done
done
python3 - "$work" "$n" "$json" <<'PY'
import json, re, statistics, sys
work, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
hops = ["measurement_to_state", "state_to_command", "command_delivery", "measurement_to_command"]
result = {}
for kind in ("plain", "secure"):
    runs = [json.load(open(f"{work}/{kind}-{i}.json")) for i in range(1, n + 1)]
    not_live = sum(s["latency"]["measurement_to_command"]["samples"] == 0 for s in runs)
    runs = [s for s in runs if s["latency"]["measurement_to_command"]["samples"] > 0]
    live = []
    for i in range(1, n + 1):
        m = re.search(r"plant live after ([0-9.]+) s", open(f"{work}/{kind}-{i}.txt").read())
        if m: live.append(float(m.group(1)))
    r = {"runs": n, "not_live": not_live, "hover_check_pass": sum(bool(s["hover_check"]["pass"]) for s in runs),
         "startup_s_median": statistics.median(live) if live else None, "hops": {}, "cpu_percent": {}}
    for h in hops:
        r["hops"][h] = {q: statistics.median(s["latency"][h][q] for s in runs) for q in ("p50_ms", "p99_ms")}
    for p in sorted(runs[0]["cpu"]):
        r["cpu_percent"][p] = statistics.median(s["cpu"][p]["percent"] for s in runs if p in s["cpu"])
    result[kind] = r
json.dump(result, open(out, "w"), indent=1)
p, s = result["plain"], result["secure"]
print(f"\n{'hop':24} {'plain p50':>10} {'secure p50':>11} {'plain p99':>10} {'secure p99':>11}  [ms, median of {n} runs]")
for h in hops:
    a, b = p["hops"][h], s["hops"][h]
    print(f"{h:24} {a['p50_ms']:10.3f} {b['p50_ms']:11.3f} {a['p99_ms']:10.3f} {b['p99_ms']:11.3f}")
print(f"\n{'process':24} {'plain cpu %':>11} {'secure cpu %':>13}")
for proc in p["cpu_percent"]:
    print(f"{proc:24} {p['cpu_percent'][proc]:11.1f} {s['cpu_percent'].get(proc, float('nan')):13.1f}")
fmt = lambda v: "none" if v is None else f"{v:.2f}"
print(f"\nstart-up to the first command (median): plain {fmt(p['startup_s_median'])} s, "
      f"secure {fmt(s['startup_s_median'])} s")
print(f"hover checks passed: plain {p['hover_check_pass']}/{n}, secure {s['hover_check_pass']}/{n}; "
      f"plant never live: plain {p['not_live']}, secure {s['not_live']}")
PY
rm -rf "$work"
