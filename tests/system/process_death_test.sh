#!/usr/bin/env bash
# System test: when a process of the stack dies unexpectedly (SIGKILL of the estimator
# while flying), harrier_launch says which and how, stops the others and exits 1. A process
# that is not flight-critical (an operator's console whose profile has a typo) ends alone:
# the launcher says so and the flight goes on.
set -uo pipefail
launch="$1"; config="$2"; out_dir="$3"
source "$(dirname "$0")/common.sh"
domain=$(harrier_test_domain process_death)
mkdir -p "$out_dir"
log="$out_dir/process_death.log"
harrier_shm_clean
"$launch" --config "$config" --domain "$domain" --keep-flying > "$log" 2>&1 &
launcher=$!
# Wait (bounded) for the plant to go live: discovery, not a fixed sleep.
for _ in $(seq 1 600); do
  grep -q "plant live" "$log" && break
  kill -0 $launcher 2>/dev/null || break
  sleep 0.1
done
grep -q "plant live" "$log" || { echo "stack never went live"; cat "$log"; kill $launcher; exit 1; }
victim=$(pgrep -f -- "estimator --config .* --domain $domain " | head -1)
[ -n "$victim" ] || { echo "no estimator process found"; kill $launcher; exit 1; }
kill -9 "$victim"
wait $launcher
rc=$?
harrier_shm_clean
tail -5 "$log"
[ $rc -eq 1 ] || { echo "expected exit code 1, got $rc"; exit 1; }
grep -q "estimator (pid $victim) killed by signal" "$log" || { echo "death not reported"; exit 1; }
echo "process death: PASS"

printf '1.0 sett mass_kg 3\n' > "$out_dir/typo.profile"
cat > "$out_dir/console_exit.launch.pbtxt" <<EOF
base: "$config"
process { name: "console" executable: "harrier_console" config: "$out_dir/typo.profile" flight_critical: false }
duration_s: 12
EOF
log="$out_dir/console_exit.log"
"$launch" --config "$out_dir/console_exit.launch.pbtxt" --domain "$domain" \
  --summary-json "$out_dir/console_exit.json" > "$log" 2>&1
rc=$?
harrier_shm_clean
grep -E "console .*flight goes on|hover check" "$log"
[ $rc -eq 0 ] || { tail -20 "$log"; echo "console exit: expected exit code 0, got $rc"; exit 1; }
grep -q "console (pid [0-9]*) exited with code 2: not flight-critical, the flight goes on" "$log" ||
  { echo "console exit: not reported"; exit 1; }
python3 -c "import json,sys; j=json.load(open(sys.argv[1])); assert j['noncritical_exits'] == ['console exited with code 2'], j['noncritical_exits']" \
  "$out_dir/console_exit.json" || exit 1
echo "console exit: PASS (the flight went on)"
