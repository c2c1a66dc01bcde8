#!/usr/bin/env bash
# The deployment tools on the shipped rig descriptions, without starting anything:
#   - systemd-analyze verify accepts every host's generated units, silently (and, as a
#     check of the check, complains about a unit with a planted bad key);
#   - harrier_launch refuses a bad description with its location and exit 2, before any
#     process starts.
# Usage: deploy_tools_test.sh BIN_DIR REPO_DIR OUT_DIR
set -euo pipefail
bin="$1"; repo="$2"; out="$3/deploy_tools"
rm -rf "$out"; mkdir -p "$out"
fail() { echo "FAIL: $*"; exit 1; }

if ! command -v systemd-analyze > /dev/null; then echo "SKIP: no systemd-analyze"; exit 77; fi
for description in rig.deployment.pbtxt rig_servers.deployment.pbtxt; do
  while IFS='=' read -r host _; do
    dir="$out/${description%%.*}/$host"
    "$bin/harrier_deploy" units "$repo/deploy/$description" --host "$host" --out "$dir" > /dev/null
    # verify prints a warning per problem but exits 0 for most: any output fails.
    if ! report=$(systemd-analyze verify "$dir"/*.service "$dir"/*.target 2>&1) || [ -n "$report" ]; then
      fail "$description $host: systemd-analyze verify: $report"
    fi
  done < <("$bin/harrier_deploy" hosts "$repo/deploy/$description")
  echo "ok: $description: units of every host pass systemd-analyze verify"
done
planted="$out/rig/ops/harrier-recorder.service"
echo "CPUSchedulingPolicy=fifo" >> "$planted"   # lands in [Install]: an unknown key there
report=$(systemd-analyze verify "$planted" 2>&1 || true)
[ -n "$report" ] || fail "a planted bad key went unreported"
echo "ok: a planted bad key is reported: $report"

# A bad description: nothing starts, the location is named.
sed -e 's/name: "planner_b" host: "planner_b"/name: "planner_b" host: "planner_c"/' -e "s|base: \"|base: \"$repo/deploy/|" \
  "$repo/deploy/rig.deployment.pbtxt" > "$out/bad.pbtxt"
rc=0
"$bin/harrier_launch" --deployment "$out/bad.pbtxt" --host io > "$out/bad.txt" 2>&1 || rc=$?
[ "$rc" = 2 ] || fail "bad description: exit $rc, expected 2"
grep -qE "bad.pbtxt:[0-9]+:[0-9]+: field 'process\[3\]\.host': no host named 'planner_c'" "$out/bad.txt" ||
  fail "bad description: no location in: $(cat "$out/bad.txt")"
if grep -q "started" "$out/bad.txt"; then fail "bad description: something started"; fi
echo "ok: a bad description is refused with its location: $(grep -o "bad.pbtxt:.*" "$out/bad.txt")"
