#!/usr/bin/env bash
# The cost of DDS Security on one host: the same flight plain and secure, alternating, N
# times each; with a second BIN_DIR (COMPARE_BIN), the same flights of its binaries too,
# alternating binaries within each round (e.g. the stack with and without the RTPS guard).
# Per hop (harrier_launch's latency: measurement -> state, state -> command, command
# delivery, measurement -> command) the median over runs of each run's p50 and p99; per
# process the median CPU share of one core; the start-up time to the plant's first command
# (discovery and, in secure mode, authentication included). Prints a table and writes JSON.
# Usage: bench/security_cost.sh BIN_DIR [N=3] [LAUNCH_FILE=deploy/scenarios/mpc/launch.pbtxt]
#        [DURATION_S=25] [OUT_JSON=security_cost.json] [COMPARE_BIN]
# A run whose plant never went live (no command reached it) is counted apart and left out
# of the medians.
set -euo pipefail
bin="$1"; n="${2:-3}"
repo="$(cd "$(dirname "$0")/.." && pwd)"
file="${3:-$repo/deploy/scenarios/mpc/launch.pbtxt}"; duration="${4:-25}"; json="${5:-security_cost.json}"
compare="${6:-}"
work="$(mktemp -d)"
"$repo/deploy/security_setup.sh" "$work/credentials" > /dev/null
domain=$(( 100 + RANDOM % 100 ))
variants=(plain secure)
[ -n "$compare" ] && variants=(plain secure plain-B secure-B)
for ((i = 1; i <= n; ++i)); do
  for kind in "${variants[@]}"; do
    args=()
    case "$kind" in secure*) args=(--security "$work/credentials") ;; esac
    dir="$bin"
    case "$kind" in *-B) dir="$compare" ;; esac
    (cd "$work" && timeout 300 "$dir/harrier_launch" --config "$file" --domain "$domain" \
       --duration "$duration" --summary-json "$work/$kind-$i.json" "${args[@]}" \
       > "$work/$kind-$i.txt" 2>&1) || true
    echo "$kind $i: $(grep -oE "plant live after [0-9.]+ s|hover check +[A-Z]+" "$work/$kind-$i.txt" | tr '\n' ' ')"
  done
done
python3 - "$work" "$n" "$json" "${variants[@]}" <<'PY'
import json, re, statistics, sys
work, n, out, variants = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4:]
hops = ["measurement_to_state", "state_to_command", "command_delivery", "measurement_to_command"]
result = {}
for kind in variants:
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
w = 11
print(f"\n{'hop':24} " + " ".join(f"{k + ' p50':>{w}}" for k in variants) + " " +
      " ".join(f"{k + ' p99':>{w}}" for k in variants) + f"  [ms, median of {n} runs]")
for h in hops:
    print(f"{h:24} " + " ".join(f"{result[k]['hops'][h]['p50_ms']:{w}.3f}" for k in variants) + " " +
          " ".join(f"{result[k]['hops'][h]['p99_ms']:{w}.3f}" for k in variants))
print(f"\n{'process':24} " + " ".join(f"{k + ' cpu %':>{w + 2}}" for k in variants))
for proc in result[variants[0]]["cpu_percent"]:
    print(f"{proc:24} " + " ".join(f"{result[k]['cpu_percent'].get(proc, float('nan')):{w + 2}.1f}"
                                   for k in variants))
fmt = lambda v: "none" if v is None else f"{v:.2f}"
print("\nstart-up to the first command (median): " +
      ", ".join(f"{k} {fmt(result[k]['startup_s_median'])} s" for k in variants))
print("hover checks passed: " + ", ".join(f"{k} {result[k]['hover_check_pass']}/{n}" for k in variants) +
      "; plant never live: " + ", ".join(f"{k} {result[k]['not_live']}" for k in variants))
PY
rm -rf "$work"
