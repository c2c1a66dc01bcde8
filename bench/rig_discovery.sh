#!/usr/bin/env bash
# Time from bring-up to full discovery on the six-host rig (deploy/rig.sh), per discovery
# mode (initial peers, discovery servers, initial peers with DDS Security: credentials from
# deploy/security_setup.sh), over N bring-ups each, the modes alternating: every expected writer and reader
# seen by the console (harrier_launch's "full discovery after" figure, from its start), and
# the plant's first command. Prints p50/p99/max and writes JSON.
# Usage (root): bench/rig_discovery.sh BIN_DIR [N=10] [OUT_JSON=rig_discovery.json]
set -euo pipefail
bin="$1"; n="${2:-10}"; json="${3:-rig_discovery.json}"
repo="$(cd "$(dirname "$0")/.." && pwd)"
source "$repo/tests/system/rig_common.sh"
rig_skip_unless_root
work="$(mktemp -d)"
prefix="rd$$"
# shellcheck disable=SC2046
rig_up "$prefix" $("$bin/harrier_deploy" hosts "$repo/deploy/rig.deployment.pbtxt") > /dev/null
declare -A files=([peers]=rig.deployment.pbtxt [servers]=rig_servers.deployment.pbtxt
                  [secure]=rig.deployment.pbtxt)
"$repo/deploy/security_setup.sh" "$work/credentials" \
  --hosts "$("$bin/harrier_deploy" hosts "$repo/deploy/rig.deployment.pbtxt" | cut -d= -f1 | xargs)" > /dev/null
modes=(peers servers secure)
for ((i = 1; i <= n; ++i)); do
  for mode in "${modes[@]}"; do
    out="$work/$mode-$i"
    security=()
    [ "$mode" = secure ] && security=(--security "$work/credentials")
    (cd "$work" && timeout 120 "$bin/harrier_launch" --deployment "$repo/deploy/${files[$mode]}" \
       --via "netns:$prefix" --run-dir "$out" --duration 2 --summary-json "$out.json" \
       "${security[@]}" > "$out.txt" 2>&1) || true
    grep -oE "full discovery after [0-9.]+ s|plant live after [0-9.]+ s" "$out.txt" |
      tr '\n' ' ' | sed "s/^/$mode $i: /"; echo
  done
done
python3 - "$work" "$n" "$json" <<'PY'
import json, re, sys, glob, statistics
work, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def pct(v, q):
    v = sorted(v); k = max(0, min(len(v) - 1, round(q * (len(v) - 1))))
    return v[k]
result = {}
for mode in ("peers", "servers", "secure"):
    disc, live, failed = [], [], 0
    for i in range(1, n + 1):
        text = open(f"{work}/{mode}-{i}.txt").read()
        d = re.search(r"full discovery after ([0-9.]+) s", text)
        l = re.search(r"plant live after ([0-9.]+) s", text)
        if d: disc.append(float(d.group(1)))
        else: failed += 1
        if l: live.append(float(l.group(1)))
    result[mode] = {"bring_ups": n, "not_discovered": failed,
                    "discovery_s": {"p50": pct(disc, .5), "p99": pct(disc, .99), "max": max(disc)} if disc else None,
                    "plant_live_s": {"p50": pct(live, .5), "p99": pct(live, .99), "max": max(live)} if live else None}
    r = result[mode]
    if disc:
        print(f"{mode:8s} full discovery p50 {r['discovery_s']['p50']:.2f} s  p99 {r['discovery_s']['p99']:.2f} s  "
              f"max {r['discovery_s']['max']:.2f} s; plant live p50 {r['plant_live_s']['p50']:.2f} s; "
              f"{failed} of {n} not discovered")
json.dump(result, open(out, "w"), indent=2)
PY
rm -rf "$work"
