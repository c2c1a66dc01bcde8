#!/usr/bin/env bash
# Resident memory of a planner across domain rejoins: the deployed primary's config with
# rejoin_after_silence_s 0.2, on a domain of its own. io_bridge and the estimator fly it
# for 2 s, then stop; from then on it hears no estimate and leaves and joins the domain
# again (a new DDS participant, a new planner) about every 0.2 s plus its set-up,
# REJOINS times. Its VmRSS is sampled after each rejoin; the report
# gives it after the 10th and the last, and the slope between them.
# Usage: bench/rejoin_soak.sh BIN_DIR [REJOINS=100] [OUT_DIR=rejoin_soak]
set -euo pipefail
bin="$1"; rejoins="${2:-100}"; out="${3:-rejoin_soak}"
repo="$(cd "$(dirname "$0")/.." && pwd)"
mkdir -p "$out"; out="$(cd "$out" && pwd)"
domain=$((200 + $$ % 20))
# Each process with the configuration the deployed stack gives it.
stack_args() {
  local words
  words=$("$bin/harrier_deploy" config-args "$2") || exit 2
  mapfile -t "$1" <<< "$words"
}
stack_args planner_args planner_a
"$bin/planner" "${planner_args[@]}" --set "rejoin_after_silence_s: 0.2" \
  --domain "$domain" --name planner_soak \
  --dds-profiles "$repo/deploy/dds_profiles.xml" > "$out/planner.log" 2>&1 &
pid=$!
trap 'kill -INT $pid 2> /dev/null || true' EXIT
for p in io_bridge estimator; do
  stack_args args "$p"
  "$bin/$p" "${args[@]}" --domain "$domain" \
    --dds-profiles "$repo/deploy/dds_profiles.xml" > "$out/$p.log" 2>&1 &
  eval "${p}_pid=$!"
done
sleep 2
kill -INT "$io_bridge_pid" "$estimator_pid"; wait "$io_bridge_pid" "$estimator_pid" || true
grep -q "warmed up\|no mission yet" "$out/planner.log" || { echo "the planner never heard an estimate"; exit 1; }
echo "rejoin,rss_kb" > "$out/rss.csv"
last=0
deadline=$((SECONDS + 30 + rejoins * 3))
while [ "$last" -lt "$rejoins" ] && [ $SECONDS -lt $deadline ]; do
  kill -0 $pid 2> /dev/null || { echo "the planner exited"; tail -5 "$out/planner.log"; exit 1; }
  n=$(grep -c "joining the domain again" "$out/planner.log" || true)
  if [ "$n" -gt "$last" ]; then
    last=$n
    echo "$n,$(awk '/^VmRSS/ {print $2}' /proc/$pid/status)" >> "$out/rss.csv"
  fi
  sleep 0.05
done
kill -INT $pid; wait $pid || true
trap - EXIT
python3 - "$out/rss.csv" "$rejoins" <<'EOF'
import csv, sys
rows = [(int(r["rejoin"]), int(r["rss_kb"])) for r in csv.DictReader(open(sys.argv[1]))]
want = int(sys.argv[2])
if len(rows) < 2 or rows[-1][0] < want:
    sys.exit(f"only {rows[-1][0] if rows else 0} of {want} rejoins")
first = min(10, want)  # the slope is taken from the 10th rejoin on (from the last, if fewer)
at_first = next(kb for n, kb in rows if n >= first)
last_n, last_kb = rows[-1]
slope = (last_kb - at_first) / max(last_n - first, 1)
print(f"{last_n} rejoins: resident {rows[0][1]} kB after the 1st, {at_first} kB after rejoin {first}, "
      f"{last_kb} kB after the {last_n}th: {last_kb - at_first:+d} kB from rejoin {first} on "
      f"({slope:+.1f} kB a rejoin)")
EOF
