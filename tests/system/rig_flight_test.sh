#!/usr/bin/env bash
# The deployment on six hosts (network namespaces, multicast blocked; deploy/rig.sh):
#   control  multicast discovery cannot work here: nothing is discovered, the launcher says
#            which endpoints are missing and fails;
#   peers    the 6 m receding horizon maneuver with initial peers: full discovery, the
#            hover check passes;
#   servers  the same through two discovery servers.
# Usage: rig_flight_test.sh BIN_DIR REPO_DIR OUT_DIR [control|peers|servers ...]
set -euo pipefail
bin="$1"; repo="$2"; out="$3/rig_flight"; shift 3
modes=("$@")
[ ${#modes[@]} -gt 0 ] || modes=(control peers servers)
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/rig_common.sh"
rig_skip_unless_root

rm -rf "$out"; mkdir -p "$out"
prefix="rf$$"
# shellcheck disable=SC2046
rig_up "$prefix" $("$bin/harrier_deploy" hosts "$repo/deploy/rig.deployment.pbtxt")
"$RIG_SH" check --prefix "$prefix" | tail -2

fail() { echo "FAIL: $*"; exit 1; }

# The launcher of one mode: description, extra flags; its output in $out/MODE.txt.
fly() {
  local mode="$1" description="$2"; shift 2
  local rc=0
  (cd "$out" && timeout 240 "$bin/harrier_launch" --deployment "$description" \
     --via "netns:$prefix" --run-dir "$out/run_$mode" --summary-json "$out/$mode.json" "$@" \
     > "$out/$mode.txt" 2>&1) || rc=$?
  echo "$rc"
}

for mode in "${modes[@]}"; do
  case "$mode" in
    control)
      # The peers description with multicast discovery and a short start-up wait; its
      # paths made absolute since the copy lives in $out.
      sed -e 's/discovery { mode: INITIAL_PEERS }/discovery { mode: MULTICAST }/' \
          -e 's/startup_timeout_s: 60/startup_timeout_s: 8/' \
          -e "s|\([ {]\)config: \"|\1config: \"$repo/deploy/|" \
          -e "s|restart_config: \"|restart_config: \"$repo/deploy/|" \
          "$repo/deploy/rig.deployment.pbtxt" > "$out/control.pbtxt"
      echo "qos_profiles: \"$repo/deploy/dds_profiles.xml\"" >> "$out/control.pbtxt"
      rc=$(fly control "$out/control.pbtxt")
      [ "$rc" = 1 ] || fail "control: exit $rc, expected 1 (nothing discovered)"
      grep -q "not discovered: io_bridge writing harrier/measurement" "$out/control.txt" ||
        fail "control: the launcher did not say what was not discovered"
      if grep -q "full discovery" "$out/control.txt"; then fail "control: discovered"; fi
      echo "ok: control (multicast blocked, no peers, no server): nothing discovered, exit 1"
      ;;
    peers|servers)
      description="$repo/deploy/rig.deployment.pbtxt"
      [ "$mode" = servers ] && description="$repo/deploy/rig_servers.deployment.pbtxt"
      rc=$(fly "$mode" "$description")
      grep -E "full discovery|hover check|final position" "$out/$mode.txt" || true
      [ "$rc" = 0 ] || { tail -30 "$out/$mode.txt"; fail "$mode: exit $rc"; }
      python3 - "$out/$mode.json" "$mode" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
assert s["discovery_s"] is not None and s["discovery_s"] >= 0, "no full discovery"
assert s["hover_check"]["pass"], s["hover_check"]
print(f"ok: {sys.argv[2]}: full discovery after {s['discovery_s']:.2f} s, "
      f"final |x| {abs(s['final_state'][0]):.4f} m, longest command gap "
      f"{s['max_command_gap_ms']:.1f} ms")
EOF
      ;;
    *) fail "unknown mode $mode" ;;
  esac
done
