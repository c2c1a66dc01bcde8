#!/usr/bin/env bash
# Attacks on the wire of a flying stack, with no credential (tests/fuzz/wire_fuzz.py): the
# hover demo (io_bridge, estimator, tracker and the launcher's monitor) flies on loopback
# while datagrams made from its own captured traffic are sent at its participants' ports:
#   fuzz       COUNT of them mutated in every way the fuzzer knows
#   departure  COUNT forged departures of the tracker, as if from it
#   fragment   COUNT malformed fragments: claiming a 32 MB sample and carrying 64 bytes,
#              and with the inline QoS offset inside the fixed fields
#   sequence   COUNT samples of the tracker's own writers, as if from it, numbered 2^40
#   rewrite    COUNT announcements of the tracker with a lease of 0, as if from it and from
#              a stranger
# Every process must keep running and matched (the launcher exits 0: nothing died, the
# hover check passed, nothing silent at the end; the tracker's commands kept reaching
# io_bridge), and the RTPS guards must have dropped what they are for.
# Needs root (tcpdump); skipped (77) otherwise.
# Usage: wire_fuzz_test.sh BIN_DIR REPO_DIR OUT_DIR MODE [COUNT=100000] [RATE=5000] [SEED=1]
set -uo pipefail
bin="$1"; repo="$2"; mode="$4"; out="$3/wire_$mode"; count="${5:-100000}"; rate="${6:-5000}"; seed="${7:-1}"
case "$mode" in
  fuzz) attack=() ;;
  departure) attack=(--attack departure --name tracker) ;;
  fragment) attack=(--attack fragment) ;;
  sequence) attack=(--attack sequence --name tracker) ;;
  rewrite) attack=(--attack rewrite --name tracker) ;;
  *) echo "unknown mode $mode"; exit 2 ;;
esac
here="$(cd "$(dirname "$0")" && pwd)"
source "$repo/tests/system/common.sh"
if [ "$(id -u)" -ne 0 ] || ! command -v tcpdump > /dev/null; then
  echo "SKIP: needs root and tcpdump to capture the stack's traffic"; exit 77
fi
rm -rf "$out"; mkdir -p "$out"
domain=$(harrier_test_domain "wire_$mode")
fuzz_s=$(python3 -c "print(int($count / $rate) + 1)")
duration=$((fuzz_s + 16))
"$bin/harrier_launch" --config "$repo/deploy/scenarios/demo/launch.pbtxt" --duration "$duration" \
  --domain "$domain" \
  --summary-json "$out/summary.json" > "$out/launch.log" 2>&1 &
launcher=$!
for _ in $(seq 1 300); do
  grep -q "plant live" "$out/launch.log" && break
  kill -0 $launcher 2> /dev/null || break
  sleep 0.1
done
grep -q "plant live" "$out/launch.log" || { tail -20 "$out/launch.log"; echo "FAIL: the stack never went live"; exit 1; }
tcpdump -i any -U -s 0 -w "$out/capture.pcap" udp > "$out/tcpdump.log" 2>&1 &
dump=$!
sleep 2
kill -INT $dump; wait $dump 2> /dev/null
python3 "$here/wire_fuzz.py" "$out/capture.pcap" "$count" --rate "$rate" --seed "$seed" --domain "$domain" --stats "$out/fuzz.json" \
  "${attack[@]}" ||
  { kill -INT $launcher; wait $launcher; echo "FAIL: the fuzzer"; exit 1; }
wait $launcher
rc=$?
tail -12 "$out/launch.log"
python3 - "$out" "$rc" "$mode" <<'PY'
import json, re, sys
out, rc, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
log = open(f"{out}/launch.log").read()
drops = re.findall(r"\[(\w+)\] \[info\] \w+: the RTPS guard dropped (\d+) participant departures "
                   r".*?, (\d+) malformed datagrams, (\d+) sequence jumps and (\d+) rewritten", log)
departures = sum(int(d[1]) for d in drops)
malformed = sum(int(d[2]) for d in drops)
jumps = sum(int(d[3]) for d in drops)
rewrites = sum(int(d[4]) for d in drops)
fuzz = json.load(open(f"{out}/fuzz.json"))
ok = rc == 0
gap = float("nan")
try:
    s = json.load(open(f"{out}/summary.json"))
    gap = s.get("max_command_gap_ms", float("nan"))
    ok = ok and s["hover_check"]["pass"] and not s.get("silent_at_end")
except (OSError, KeyError, ValueError):
    ok = False
print(f"longest command gap at io_bridge {gap:.1f} ms")
if mode in ("departure", "sequence", "rewrite") and not gap < 100.0:
    print("FAIL: the tracker's commands stopped reaching io_bridge"); ok = False
if mode == "departure" and departures < fuzz["sent"] // 2:
    print("FAIL: the forged departures were not dropped"); ok = False
if mode == "fragment" and malformed < fuzz["sent"] // 2:
    print("FAIL: the fragments were not dropped"); ok = False
# io_bridge and the launcher's monitor read the tracker's writers: two participants of four
if mode == "sequence" and jumps < fuzz["sent"] // 4:
    print("FAIL: the sequence jumps were not dropped"); ok = False
if mode == "rewrite" and malformed + rewrites < fuzz["sent"] // 2:
    print("FAIL: the rewritten announcements were not dropped"); ok = False
print(f"{fuzz['sent']} mutated datagrams sent; launcher exit {rc}; the guards dropped {departures} "
      f"forged departures, {malformed} malformed datagrams, {jumps} sequence jumps and {rewrites} "
      f"rewritten announcements ({', '.join(f'{n} {d}+{m}+{j}+{r}' for n, d, m, j, r in drops)})")
if departures + malformed + jumps + rewrites == 0:
    print("FAIL: the guards dropped nothing"); ok = False
print(f"wire {mode}: PASS" if ok else f"wire {mode}: FAIL (a process died, lost its peers or the hover check failed)")
sys.exit(0 if ok else 1)
PY
