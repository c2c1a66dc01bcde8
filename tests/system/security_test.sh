#!/usr/bin/env bash
# System tests of DDS Security (deploy/security_setup.sh, --security DIR). One mode per ctest:
#   refuse     an expired or revoked certificate, permissions signed by another CA, a missing identity
#              and an identity whose grant lacks the process's topics: each process exits
#              2 at start-up, naming the file and the reason, before it joins the domain
#   intruders  a secure io_bridge holding its initial state; a participant without
#              credentials discovers no endpoint, receives nothing, and its commands reach
#              no reader; the console's identity (valid, no grant to write command) has its
#              command writer refused by Fast DDS; io_bridge accepts 0 commands throughout
#   hover      the hover demo plain and then secure: both pass their hover check; latency
#              per hop and CPU per process side by side (reported, not asserted)
#   mpc        the secure 6 m receding horizon maneuver (both planners) passes its check
#   record     a secure stack recorded, the file replayed by the replayer identity into a
#              secure replay domain and recorded there again, sample for sample; the
#              replayer is refused a flight domain
#   forged     an identity holder (recorder) signs permissions of its own ("allow
#              everything") with its own key: Harrier's start-up check refuses them, and
#              joined without that check (harrier_probe --unchecked) its commands reach no
#              reader and io_bridge accepts none; the same for a governance it signed
# Usage: security_test.sh MODE BIN_DIR REPO_DIR OUT_DIR
set -uo pipefail
mode="$1"; bin="$2"; repo="$3"; out="$4/security_$1"
source "$(dirname "$0")/common.sh"
rm -rf "$out"; mkdir -p "$out"
fail() { echo "FAIL: $*"; exit 1; }
sec="$out/credentials"
"$repo/deploy/security_setup.sh" "$sec" > "$out/setup.log" 2>&1 || { cat "$out/setup.log"; fail "setup"; }
# Flight domains of the credentials are 0-229, replay domains 230-232.
domain=$(( $(harrier_test_domain "security_$mode") % 229 + 1 ))
harrier_shm_clean

# expect_refusal NAME PATTERN CMD...: CMD exits 2 and its output holds PATTERN.
expect_refusal() {
  local name="$1" pattern="$2" rc=0; shift 2
  timeout 30 "$@" > "$out/$name.log" 2>&1 || rc=$?
  [ "$rc" = 2 ] || { tail -5 "$out/$name.log"; fail "$name: exit $rc, expected 2"; }
  grep -qF -- "$pattern" "$out/$name.log" || { tail -5 "$out/$name.log"; fail "$name: no '$pattern'"; }
  echo "ok: $name refused: $(grep -F -- "$pattern" "$out/$name.log" | head -1 | sed 's/.*\] //')"
}

# json FILE EXPR: a Python expression over the JSON document d.
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"; }

fly() {  # fly NAME LAUNCH_FILE [ARGS...]: a secure flight; exit code checked by the caller
  local name="$1" file="$2"; shift 2
  (cd "$out" && timeout 150 "$bin/harrier_launch" --config "$file" --domain "$domain" \
     --security "$sec" --summary-json "$out/$name.json" "$@" > "$out/$name.txt" 2>&1)
}
fly_plain() {  # fly_plain NAME LAUNCH_FILE: the same flight without DDS Security
  (cd "$out" && timeout 150 "$bin/harrier_launch" --config "$2" --domain "$domain" \
     --summary-json "$out/$1.json" > "$out/$1.txt" 2>&1)
}

case "$mode" in
refuse)
  # Another deployment's CA signs these permissions; an identity expired last year.
  "$repo/deploy/security_setup.sh" "$out/other" io_bridge=io_bridge > /dev/null
  "$repo/deploy/security_setup.sh" "$sec" --start 20200101000000Z --end 20210101000000Z \
    old=io_bridge > /dev/null
  # An identity revoked after it was made (a lost machine's).
  "$repo/deploy/security_setup.sh" "$sec" lost=io_bridge > /dev/null
  "$repo/deploy/security_setup.sh" "$sec" --revoke lost > /dev/null
  cp "$out/other/identities/io_bridge/permissions.p7s" "$sec/identities/io_bridge/permissions.p7s"
  io=("$bin/io_bridge" --config "$repo/deploy/io_bridge.pbtxt" --domain "$domain" --security "$sec")
  expect_refusal expired "$sec/identities/old/cert.pem: certificate expired on Jan  1 00:00:00 2021 GMT" \
    "${io[@]}" --identity old
  expect_refusal revoked "$sec/identities/lost/cert.pem: certificate not accepted by the identity CA $sec/ca.pem (certificate revoked)" \
    "${io[@]}" --identity lost
  expect_refusal other_ca "$sec/identities/io_bridge/permissions.p7s: signature not made by the permissions authority $sec/permissions_ca.pem" \
    "${io[@]}"
  expect_refusal missing "$sec/identities/io_bridge_2: no such identity directory" \
    "${io[@]}" --identity io_bridge_2
  # A valid identity without the grant for what the tracker does.
  expect_refusal no_grant "$sec/identities/console/permissions.p7s: identity 'console' may not publish 'harrier/command' on domain $domain" \
    "$bin/tracker" --config "$repo/deploy/tracker.pbtxt" --set "min_ready_planners: 0" --domain "$domain" \
    --security "$sec" --identity console
  # The launcher refuses its own credentials before it starts a child.
  rm "$sec/identities/launch/key.pem"
  expect_refusal launcher "$sec/identities/launch/key.pem: cannot read" \
    "$bin/harrier_launch" --config "$repo/deploy/scenarios/demo/launch.pbtxt" --domain "$domain" --security "$sec"
  if grep -q "\[io_bridge\]" "$out/launcher.log"; then fail "launcher: a child started"; fi
  ;;
intruders)
  "$bin/io_bridge" --config "$repo/deploy/io_bridge.pbtxt" --domain "$domain" --security "$sec" \
    > "$out/io_bridge.log" 2>&1 &
  io_pid=$!
  sleep 1
  probe() {  # probe NAME ARGS...: 4 s of harrier_probe, its report in $out/NAME.json
    local name="$1"; shift
    timeout 30 "$bin/harrier_probe" --domain "$domain" --duration 4 --json "$out/$name.json" "$@" \
      > "$out/$name.log" 2>&1 || { tail -5 "$out/$name.log"; fail "$name: probe failed"; }
    echo "$name: $(tail -1 "$out/$name.log")"
  }
  probe outsider --command-rate 100
  probe outsider_listen
  probe console --command-rate 100 --security "$sec" --identity console
  probe recorder --security "$sec" --identity recorder
  kill -INT $io_pid; wait $io_pid
  grep "stopping after" "$out/io_bridge.log" | sed 's/.*\] //'
  python3 - "$out" <<'EOF' || fail "intruders"
import json, sys, os
o = sys.argv[1]
r = {n: json.load(open(os.path.join(o, n + ".json"))) for n in ("outsider", "outsider_listen", "console", "recorder")}
for n in ("outsider", "outsider_listen"):
    d = r[n]
    assert d["writers_discovered"] == 0 and d["readers_discovered"] == 0, f"{n} discovered endpoints: {d}"
    assert d["samples_received_total"] == 0, f"{n} received samples: {d['samples_received']}"
assert r["outsider"]["command_writer"] == "created" and r["outsider"]["commands_written"] > 300
assert r["outsider"]["command_readers_matched"] == 0, "an outsider's command writer matched a reader"
c = r["console"]
assert c["command_writer"] == "refused", c
assert "may not publish 'harrier/command'" in c["command_writer_refusal"], c["command_writer_refusal"]
rec = r["recorder"]
assert rec["samples_received"]["harrier/truth"] > 100, "the recorder identity received no truth"
assert rec["max_commands_accepted_seen"] == 0, "io_bridge accepted a command"
print(f"ok: outsider: 0 endpoints, 0 samples, {r['outsider']['commands_written']} commands written to 0 readers; "
      f"console identity: command writer refused; recorder identity: "
      f"{rec['samples_received']['harrier/truth']} truth samples, io_bridge accepted 0 commands")
EOF
  grep -q "0 commands accepted, 0 invalid and 0 stale refused" "$out/io_bridge.log" || fail "io_bridge accepted commands"
  ;;
forged)
  # The recorder's grant with every topic allowed, signed with the recorder's own key (it
  # chains to the identity CA, not to the permissions authority).
  id="$sec/identities/recorder"
  sed -e 's|<default>DENY</default>|<default>ALLOW</default>|' \
      -e 's|<subscribe><topics>|<publish><topics><topic>harrier/*</topic></topics></publish><subscribe><topics>|' \
      "$id/permissions.xml" > "$out/forged.xml"
  openssl smime -sign -text -in "$out/forged.xml" -out "$id/permissions.p7s" \
    -signer "$id/cert.pem" -inkey "$id/key.pem" || fail "forged: openssl"
  "$bin/io_bridge" --config "$repo/deploy/io_bridge.pbtxt" --domain "$domain" --security "$sec" \
    > "$out/io_bridge.log" 2>&1 &
  io_pid=$!
  sleep 1
  expect_refusal forged_check "$id/permissions.p7s: signature not made by the permissions authority" \
    "$bin/harrier_probe" --domain "$domain" --duration 2 --security "$sec" --identity recorder --command-rate 1000
  rc=0
  timeout 30 "$bin/harrier_probe" --domain "$domain" --duration 4 --security "$sec" --identity recorder \
    --unchecked --command-rate 1000 --json "$out/unchecked.json" > "$out/unchecked.log" 2>&1 || rc=$?
  echo "unchecked recorder with forged permissions: exit $rc: $(tail -1 "$out/unchecked.log")"
  # A forged governance, signed by an identity, refused the same way.
  cp "$sec/governance.p7s" "$out/governance.p7s.orig"
  openssl smime -sign -text -in "$sec/governance.xml" -out "$sec/governance.p7s" \
    -signer "$sec/identities/console/cert.pem" -inkey "$sec/identities/console/key.pem" || fail "forged: openssl"
  expect_refusal forged_governance "$sec/governance.p7s: signature not made by the permissions authority" \
    "$bin/harrier_probe" --domain "$domain" --duration 2 --security "$sec" --identity console
  cp "$out/governance.p7s.orig" "$sec/governance.p7s"
  kill -INT $io_pid; wait $io_pid
  grep "stopping after" "$out/io_bridge.log" | sed 's/.*\] //'
  # Fast DDS (the probe's own access control, or the peers') refuses the forged permissions:
  # either the participant is never created, or its command writer matches no reader.
  if [ "$rc" = 0 ]; then
    [ "$(json "$out/unchecked.json" 'd["command_readers_matched"]')" = 0 ] ||
      fail "forged: a command writer with forged permissions matched a reader"
  fi
  grep -q "0 commands accepted, 0 invalid and 0 stale refused" "$out/io_bridge.log" ||
    fail "forged: io_bridge accepted commands"
  echo "ok: forged permissions and governance refused by Harrier's check and by Fast DDS; io_bridge accepted 0 commands"
  ;;
hover|mpc)
  file="$repo/deploy/scenarios/demo/launch.pbtxt"
  [ "$mode" = mpc ] && file="$repo/deploy/scenarios/mpc/launch.pbtxt"
  if [ "$mode" = hover ]; then
    rc=0; fly_plain plain "$file" || rc=$?
    [ "$rc" = 0 ] || { tail -20 "$out/plain.txt"; fail "plain $mode: exit $rc"; }
  fi
  rc=0; fly "$mode" "$file" || rc=$?
  grep -E "hover check" "$out/$mode.txt"
  # The subject is a secure flight: one that missed the hover band on a loaded machine (exit
  # 3) but ended near the target counts; any other end does not.
  [ "$rc" = 0 ] || { [ "$rc" = 3 ] && harrier_near_target "$out/$mode.json"; } ||
    { tail -20 "$out/$mode.txt"; fail "$mode: exit $rc"; }
  [ "$(grep -c "DDS Security on" "$out/$mode.txt")" -ge 4 ] || fail "$mode: not every process secure"
  python3 - "$out" "$mode" <<'EOF'
import json, os, sys
o, mode = sys.argv[1], sys.argv[2]
runs = [("secure", json.load(open(os.path.join(o, mode + ".json"))))]
if os.path.exists(os.path.join(o, "plain.json")):
    runs.insert(0, ("plain", json.load(open(os.path.join(o, "plain.json")))))
print(f"{'hop [ms]':24}" + "".join(f"{k + ' p50':>12}{k + ' p99':>12}" for k, _ in runs))
for hop in runs[0][1]["latency"]:
    print(f"{hop:24}" + "".join(f"{s['latency'][hop]['p50_ms']:12.3f}{s['latency'][hop]['p99_ms']:12.3f}" for _, s in runs))
print(f"{'cpu [% of a core]':24}" + "".join(f"{k:>12}" for k, _ in runs))
for proc in runs[-1][1]["cpu"]:
    print(f"{proc:24}" + "".join(f"{s['cpu'].get(proc, {}).get('percent', float('nan')):12.1f}" for _, s in runs))
EOF
  echo "ok: secure $mode flight, hover check $(json "$out/$mode.json" 'd["hover_check"]["pass"]')"
  ;;
record)
  rc=0; fly record "$repo/deploy/scenarios/record_demo/launch.pbtxt" || rc=$?
  [ "$rc" = 0 ] || { tail -20 "$out/record.txt"; fail "record: exit $rc"; }
  n=$("$bin/harrier_bag" info "$out/harrier_demo.mcap" | sed -n 's/^Messages: *//p')
  [ "${n:-0}" -gt 2000 ] || fail "secure recording holds ${n:-0} messages"
  echo "ok: secure stack recorded: $n messages"
  # The replayer may not publish into a flight domain.
  expect_refusal replay_flight_domain "grant 'replayer' allows nothing on domain $domain" \
    "$bin/harrier_replay" --bag "$out/harrier_demo.mcap" --domain "$domain" --security "$sec" \
    --identity replayer --fast
  replay_domain=$(( 230 + domain % 3 ))
  "$bin/harrier_record" --domain "$replay_domain" --security "$sec" --identity recorder \
    --output "$out/replayed.mcap" > "$out/replay_recorder.log" 2>&1 &
  rpid=$!
  timeout 120 "$bin/harrier_replay" --bag "$out/harrier_demo.mcap" --domain "$replay_domain" \
    --security "$sec" --identity replayer --rate 4 --wait-readers 15 \
    --timing-json "$out/replay.json" > "$out/replay.log" 2>&1 || { tail -5 "$out/replay.log"; fail "replay"; }
  sent=$(json "$out/replay.json" 'd["sent"]')
  for _ in $(seq 100); do
    m=$("$bin/harrier_bag" info "$out/replayed.mcap" 2> /dev/null | sed -n 's/^Messages: *//p')
    [ "${m:-0}" -ge "$sent" ] && break
    sleep 0.1
  done
  kill -INT $rpid; wait $rpid
  m=$("$bin/harrier_bag" info "$out/replayed.mcap" | sed -n 's/^Messages: *//p')
  [ "$m" = "$sent" ] || fail "replay domain $replay_domain: $m of $sent replayed samples recorded"
  echo "ok: replayed into secure replay domain $replay_domain: $sent sent, $m recorded"
  ;;
*) fail "unknown mode '$mode'" ;;
esac
