#!/usr/bin/env bash
# System tests of recording and replay. One script, one mode per ctest:
#   record   records the full stack (deploy/scenarios/record_mpc: plant, EKF, both
#            planners, tracker, and harrier_record) for DURATION s; checks that no sample is
#            lost (header.seq continuity per source from seq 1, last seq = the publishers'
#            own totals), 0 dropped, reports the recorder's CPU use
#   bad      corrupt/truncated/foreign files, CRC mismatches and a SIGKILLed recorder: clear
#            error with offset, valid prefix listed and replayed, never a crash or hang
#   replay   replays the recording at 1x into a second recorder on another domain and
#            compares inter-sample timing (p99 within 1 ms of this machine's own timer
#            jitter p99, measured before and during each replay); 2x and --fast
#   estimator  feeds the recording into a fresh EKF (harrier_estimator_replay)
#   js       the official TypeScript MCAP reader and OMG IDL decoder (tests/mcap_js)
# Usage: record_replay_test.sh MODE BIN_DIR REPO_DIR OUT_DIR [DURATION]
set -uo pipefail
mode="$1"; bin="$2"; repo="$3"; out="$4"; duration="${5:-60}"
source "$(dirname "$0")/common.sh"
mkdir -p "$out"
rec="$out/harrier_mpc.mcap"
fail() { echo "FAIL: $*"; exit 1; }

# wait_for TIMEOUT_S WHAT PREDICATE...: runs PREDICATE every 0.1 s until it succeeds (0).
# Returns 1 with "timed out ... waiting for WHAT" after TIMEOUT_S s, or at once when the
# predicate returns 2 (it can no longer succeed, e.g. the process it watches is gone).
wait_for() {
  local timeout=$1 what=$2
  shift 2
  local deadline=$((${EPOCHREALTIME//[!0-9]/} + timeout * 1000000)) rc  # [us]
  while true; do
    "$@"; rc=$?
    [ $rc -eq 0 ] && return 0
    [ $rc -eq 2 ] && { echo "gave up waiting for $what"; return 1; }
    [ "${EPOCHREALTIME//[!0-9]/}" -ge $deadline ] &&
      { echo "timed out after $timeout s waiting for $what"; return 1; }
    sleep 0.1
  done
}
# alive PID LOG: 0 while PID runs, else 2 with the tail of its LOG.
alive() {
  kill -0 "$1" 2> /dev/null && return 0
  echo "process $1 exited:"; tail -5 "$2"; return 2
}
# log_line PID LOG PATTERN: PATTERN is in LOG (1 while PID runs without it).
log_line() { grep -q -- "$3" "$2" && return 0; alive "$1" "$2" || return 2; return 1; }
# readable FILE N: harrier_bag reads at least N messages in FILE (flushed so far).
readable() {
  local n
  n=$("$bin/harrier_bag" info "$1" 2> /dev/null | sed -n 's/^Messages: *//p')
  [ "${n:-0}" -ge "$2" ]
}
# recording PID LOG FILE N: the recorder PID is running and FILE holds N messages.
recording() { alive "$1" "$2" || return 2; readable "$3" "$4"; }

case "$mode" in
record)
  domain=$(harrier_test_domain record)
  harrier_shm_clean
  # The deployed full-stack recording, run in $out: its recording lands there.
  rm -f "$rec"
  (cd "$out" && "$bin/harrier_launch" --config "$repo/deploy/scenarios/record_mpc/launch.pbtxt" \
     --domain "$domain" --duration "$duration" > "$out/record_test.log" 2>&1)
  rc=$?
  harrier_shm_clean
  # 3 = the hover check failed (a loaded machine); not this test's subject.
  [ $rc -eq 0 ] || [ $rc -eq 3 ] || { tail -30 "$out/record_test.log"; fail "harrier_launch exited $rc"; }
  sed -n '/^topic .*received/,/recorder CPU/p' "$out/record_test.log"
  "$bin/harrier_bag" info "$rec" || fail "harrier_bag info on a clean recording"
  # Its CRCs as an independent implementation (Python's zlib) computes them.
  python3 - "$rec" <<'PY' || fail "the recording's CRCs"
import struct, sys, zlib
b = open(sys.argv[1], "rb").read()
footer = len(b) - 8 - 29
summary_start, _, summary_crc = struct.unpack_from("<QQI", b, footer + 9)
data_end = summary_start - 13
(data_crc,) = struct.unpack_from("<I", b, data_end + 9)
ok = b[data_end] == 0x0F and data_crc == zlib.crc32(b[:data_end]) and \
    summary_crc == zlib.crc32(b[summary_start:footer + 25])
print(f"CRCs: data section 0x{data_crc:08x}, summary 0x{summary_crc:08x}: "
      f"{'match' if ok else 'MISMATCH with'} Python's zlib")
sys.exit(0 if ok else 1)
PY
  "$bin/harrier_bag" seq "$rec" --json "$out/record_test_seq.json" || fail "harrier_bag seq"
  python3 - "$out/record_test_seq.json" "$out/harrier_mpc_record_stats.json" "$out/record_test.log" <<'PY' || exit 1
import json, re, sys
seq = json.load(open(sys.argv[1])); stats = json.load(open(sys.argv[2])); log = open(sys.argv[3]).read()
ok = True
streams = {(s["topic"], s["source"]): s for s in seq["streams"]}
for s in seq["streams"]:
    # The standby's trajectory samples reach the recorder only while it owns the topic
    # (EXCLUSIVE): before the primary's first and after the primary left, so its gaps are
    # ownership, not loss.
    standby = s["topic"] == "harrier/trajectory" and s["source"] != "planner_a"
    if s["duplicates"] or s["undecodable"] or (s["missing"] and not standby):
        print("LOSS", s); ok = False
# The publishers' own totals, logged at shutdown.
est = int(re.search(r"\[estimator\] \[info\] stopping: .*; (\d+) estimates published", log).group(1))
trk = re.search(r"\[tracker\] \[info\] stopping: (\d+) commands from estimates, (\d+) releases", log)
cmd = int(trk.group(1)) + int(trk.group(2))
iob = re.search(r"\[io_bridge\] \[info\] stopping after .*: (\d+) measurements and (\d+) truth samples published", log)
totals = {("harrier/state", "estimator"): est, ("harrier/command", "tracker"): cmd,
          ("harrier/measurement", "io_bridge"): int(iob.group(1)), ("harrier/truth", "io_bridge"): int(iob.group(2))}
planners = re.findall(r"\[(planner_\w+)\] \[info\] stopping: .*? (\d+) published \(\+(\d+) keep-alive\), (\d+) status", log)
if len(planners) != 2:
    print("expected the shutdown lines of two planners, found", planners); ok = False
for name, plans, keepalive, status in planners:
    totals[("harrier/planner_status", name)] = int(status)
    # trajectory is EXCLUSIVE: every reader, the recorder too, gets the strongest live
    # writer's samples only. The primary (planner_a, strength 20) owns the whole run.
    if name == "planner_a":
        totals[("harrier/trajectory", name)] = int(plans) + int(keepalive)
    else:
        s = streams.get(("harrier/trajectory", name))
        print(f"harrier/trajectory     {name}: {int(plans) + int(keepalive)} published, "
              f"{s['samples'] if s else 0} recorded (the recorder asks for no deadline: the standby's samples "
              f"reach it only before the primary's first or after the primary leaves)")
for (topic, src), total in totals.items():
    s = streams.get((topic, src))
    if s is None:
        print(f"{topic} from {src}: {total} published, none recorded"); ok = False; continue
    print(f"{topic:22s} {src:9s} publisher {total:6d}  recorded {s['samples']:6d}  seq {s['first_seq']}..{s['last_seq']}  "
          f"before discovery {s['first_seq'] - 1}  lost after discovery {s['missing'] + total - s['last_seq']}")
    if s["last_seq"] != total: ok = False
    if s["first_seq"] != 1: ok = False  # io_bridge waits for the recorder; the rest follow it
if stats["dropped"] != 0 or stats["written"] != stats["received"]:
    print("recorder dropped samples", stats); ok = False
print(f"recorder: {stats['received']} received, {stats['written']} written, {stats['dropped']} dropped, "
      f"CPU {stats['cpu_percent']:.2f} % of one core")
sys.exit(0 if ok else 1)
PY
  echo "record: PASS"
  ;;
bad)
  [ -f "$rec" ] || fail "no recording $rec (fixture)"
  corpus="$repo/tests/data/mcap_corpus"
  check() {  # FILE EXPECTED_EXIT PATTERN
    timeout 10 "$bin/harrier_bag" info "$1" > "$out/bad.txt" 2>&1
    local rc=$?
    grep -q -- "$3" "$out/bad.txt" || { cat "$out/bad.txt"; fail "$1: no '$3' in the output"; }
    [ $rc -eq "$2" ] || { cat "$out/bad.txt"; fail "$1: exit $rc, expected $2"; }
    echo "$(basename "$1"): exit $rc: $(grep -E 'State|warning|harrier_bag' "$out/bad.txt" | head -2 | tr -s ' ' | tr '\n' ' ')"
  }
  size=$(stat -c %s "$rec")
  head -c $((size / 2)) "$rec" > "$out/truncated.mcap"
  check "$out/truncated.mcap" 3 "DAMAGED at offset"
  check "$corpus/wrong_magic.mcap" 3 "wrong magic"
  check "$corpus/unknown_opcode.mcap" 0 "unknown opcode 0x42 at offset"
  check "$corpus/missing_schema.mcap" 3 "missing schema"
  check "$corpus/corrupt_length.mcap" 3 "truncated record at offset"
  check "$corpus/no_footer.mcap" 3 "without a Footer"
  check "$corpus/crc_valid.mcap" 0 "complete (footer read)"
  check "$corpus/data_crc_mismatch.mcap" 3 "data section CRC mismatch: stored 0x"
  check "$corpus/summary_crc_mismatch.mcap" 3 "summary CRC mismatch: stored 0x"
  timeout 10 "$bin/harrier_bag" seq "$corpus/data_crc_mismatch.mcap" > "$out/bad.txt" 2>&1; rc=$?
  [ $rc -eq 3 ] && grep -q "data section CRC mismatch" "$out/bad.txt" ||
    { cat "$out/bad.txt"; fail "harrier_bag seq of a data section CRC mismatch: exit $rc, expected 3"; }
  for f in "$corpus"/*.mcap; do
    timeout 10 "$bin/harrier_bag" info "$f" > /dev/null 2>&1; rc=$?
    [ $rc -eq 0 ] || [ $rc -eq 3 ] || fail "$f: exit $rc (crash or hang?)"
  done
  # The valid prefix of a damaged file is replayed (exit 3 = damaged, prefix sent).
  domain=$(harrier_test_domain bad_replay)
  timeout 60 "$bin/harrier_replay" --bag "$out/truncated.mcap" --domain "$domain" --fast \
    --wait-readers 0 > "$out/bad_replay.txt" 2>&1; rc=$?
  grep -E "damaged|replayed" "$out/bad_replay.txt"
  [ $rc -eq 3 ] || fail "replay of a truncated file: exit $rc, expected 3"
  # A data section CRC mismatch leaves no verified message: nothing is replayed.
  timeout 60 "$bin/harrier_replay" --bag "$corpus/data_crc_mismatch.mcap" --domain "$domain" \
    --fast --wait-readers 0 > "$out/bad_replay.txt" 2>&1; rc=$?
  grep -E "CRC mismatch|replayed" "$out/bad_replay.txt"
  [ $rc -eq 3 ] && grep -q "none of its 3 messages is replayed" "$out/bad_replay.txt" ||
    fail "replay of a data section CRC mismatch: exit $rc, expected 3 and nothing replayed"
  # A SIGKILLed recorder leaves a readable prefix.
  harrier_shm_clean
  "$bin/harrier_record" --domain "$domain" --output "$out/killed.mcap" > "$out/killed.log" 2>&1 &
  rpid=$!
  wait_for 20 "harrier_record to create its readers" \
    log_line $rpid "$out/killed.log" "recording [0-9]* topics to" ||
    { kill -KILL $rpid 2> /dev/null; fail "recorder did not start"; }
  timeout 60 "$bin/harrier_replay" --bag "$rec" --domain "$domain" --wait-readers 10 > /dev/null 2>&1 &
  ppid=$!
  # Killed mid-stream, once well over the 100 messages checked below are on disk.
  wait_for 30 "the recorder to write 1000 messages of the replay" \
    recording $rpid "$out/killed.log" "$out/killed.mcap" 1000 ||
    { kill -KILL $rpid $ppid 2> /dev/null; fail "recorder wrote too little"; }
  kill -KILL $rpid; wait $rpid 2>/dev/null
  kill -INT $ppid; wait $ppid 2>/dev/null
  harrier_shm_clean
  # Killed between records: no footer; killed mid-record: a damaged tail. Either way the
  # prefix stays readable.
  check "$out/killed.mcap" 3 "without a Footer\\|DAMAGED at offset"
  n=$(grep -o 'Messages: *[0-9]*' "$out/bad.txt" | grep -o '[0-9]*$')
  [ "${n:-0}" -gt 100 ] || fail "killed recorder: only ${n:-0} messages readable"
  echo "killed recorder: $n messages readable"
  echo "bad: PASS"
  ;;
replay)
  [ -f "$rec" ] || fail "no recording $rec (fixture)"
  domain=$(harrier_test_domain replay)
  # This machine's timer jitter: 5 ms sleeps, p99 lateness [ms] written to FILE, for
  # SECONDS or (0) until SIGTERM.   python3 "$probe" SECONDS FILE
  probe="$out/jitter_probe.py"
  cat > "$probe" <<'PY'
import signal, sys, time
seconds, path = float(sys.argv[1]), sys.argv[2]
lat = []
signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
try:
    t0 = nxt = time.monotonic()
    while seconds == 0 or time.monotonic() - t0 < seconds:
        nxt += 0.005
        d = nxt - time.monotonic()
        if d > 0: time.sleep(d)
        lat.append((time.monotonic() - nxt) * 1e3)
finally:
    lat.sort()
    open(path, "w").write("%.3f\n" % (lat[int(len(lat) * 0.99)] if lat else 0.0))
PY
  python3 "$probe" 3 "$out/jitter_before.txt"
  baseline=$(cat "$out/jitter_before.txt")
  echo "this machine's timer jitter (5 ms sleeps, 3 s): p99 $baseline ms"
  result=0
  # One replay at RATE into a second recorder, with the probe running; its verdict on the
  # 1 ms target (exit 0 met, 1 not met).
  replay_once() {
    local rate=$1
    harrier_shm_clean
    rm -f "$out/replayed_$rate.mcap" "$out/jitter_$rate.txt"
    # Replayer and recorder at SCHED_FIFO, as the stack runs (a warning without the right).
    "$bin/harrier_record" --domain "$domain" --output "$out/replayed_$rate.mcap" \
      --realtime-priority 20 > "$out/replayed_$rate.log" 2>&1 &
    local rpid=$!
    # The same 5 ms sleep probe during the replay: a VM's stalls come and go, so a
    # baseline taken before can miss the one that hits the replay.
    python3 "$probe" 0 "$out/jitter_$rate.txt" &
    local jpid=$!
    timeout 180 "$bin/harrier_replay" --bag "$rec" --domain "$domain" --rate $rate --wait-readers 10 \
      --realtime-priority 30 --timing-json "$out/replay_$rate.json" | tail -1
    kill -TERM $jpid; wait $jpid
    local during
    during=$(cat "$out/jitter_$rate.txt" 2>/dev/null || echo 0)
    echo "timer jitter during the ${rate}x replay: p99 $during ms"
    local jitter
    jitter=$(python3 -c "print(max($baseline, $during))")
    # The recorder stops once it holds every sample sent; if some never arrive, the timing
    # check below counts them missing.
    local sent
    sent=$(python3 -c "import json; print(json.load(open('$out/replay_$rate.json'))['sent'])" 2> /dev/null)
    wait_for 15 "the recorder of the ${rate}x replay to hold the ${sent:-?} samples sent" \
      recording $rpid "$out/replayed_$rate.log" "$out/replayed_$rate.mcap" "${sent:-1}"
    kill -INT $rpid; wait $rpid
    "$bin/harrier_bag" timing "$rec" "$out/replayed_$rate.mcap" --rate $rate \
      --json "$out/replay_timing_$rate.json" | tail -1
    python3 - "$out/replay_timing_$rate.json" "$jitter" $rate <<'PY'
import json, sys
t = json.load(open(sys.argv[1])); base = float(sys.argv[2]); rate = sys.argv[3]
missing = sum(x["missing"] for x in t["topics"])
# The replay's own error on top of the machine's timer jitter, continuous in the jitter.
limit = base + 1.0
print(f"rate {rate}x: inter-sample timing error p50 {t['p50_ms']:.3f} ms, p99 {t['p99_ms']:.3f} ms over {t['pairs']} intervals, "
      f"{missing} samples missing; limit {limit:.3f} ms (machine jitter {base:.3f} ms + 1 ms)")
sys.exit(0 if t["p99_ms"] < limit and missing == 0 else 1)
PY
  }
  for rate in 1 2; do
    if ! replay_once $rate; then
      # A replay during which the replayer itself (SCHED_FIFO) was held off its deadline for
      # over 20 ms (its own send-time error) was timed through a machine stall, not its
      # timing: it is run once more, and the second verdict stands (docs/design.md).
      held=$(python3 -c "import json; print(json.load(open('$out/replay_$rate.json'))['send_error_max_ms'])")
      if awk -v h="$held" 'BEGIN { exit !(h > 20.0) }'; then
        echo "rate ${rate}x: the replayer was held off for $held ms (a machine stall): once more"
        replay_once $rate || result=1
      else
        result=1
      fi
    fi
  done
  harrier_shm_clean
  timeout 60 "$bin/harrier_replay" --bag "$rec" --domain "$domain" --fast --start 2 --topics 'harrier/state' \
    --topics 'harrier/command' --wait-readers 0 | tail -1 || result=1
  [ $result -eq 0 ] || fail "replay timing"
  echo "replay: PASS"
  ;;
estimator)
  [ -f "$rec" ] || fail "no recording $rec (fixture)"
  "$bin/harrier_estimator_replay" --bag "$rec" --config "$repo/deploy/estimator.pbtxt" \
    --settle-s 5 --json "$out/estimator_replay.json"
  ;;
js)
  [ -f "$rec" ] || fail "no recording $rec (fixture)"
  js="$repo/tests/mcap_js"
  command -v npm > /dev/null || fail "npm not installed (deploy/install_deps.sh installs nodejs and npm)"
  (cd "$js" && npm ci --no-audit --no-fund --silent) || fail "npm ci"
  node "$js/check_recording.mjs" "$rec" --min-topics 7 || fail "independent reader"
  ;;
*)
  fail "unknown mode $mode"
  ;;
esac
