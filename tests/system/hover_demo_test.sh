#!/usr/bin/env bash
# System test: the real multi-process stack over DDS on loopback recovers hover from a
# 1 m horizontal offset with the hover LQR (|x error| < 5 cm, |theta error| < 1 deg after
# 10 s). harrier_launch waits for discovery (the plant goes live on the first command),
# not for a fixed time, and exits 3 if the hover check fails.
set -uo pipefail
launch="$1"; config="$2"; out_dir="$3"
source "$(dirname "$0")/common.sh"
domain=$(harrier_test_domain hover_demo)
mkdir -p "$out_dir"
harrier_shm_clean
"$launch" --config "$config" --domain "$domain" --duration 12 \
  --summary-json "$out_dir/hover_demo_summary.json" > "$out_dir/hover_demo.log" 2>&1
rc=$?
harrier_shm_clean
sed -n '/=== summary ===/,$p' "$out_dir/hover_demo.log"
if [ $rc -ne 0 ]; then
  echo "harrier_launch exited $rc; last lines of the log:"
  tail -40 "$out_dir/hover_demo.log"
  exit 1
fi
grep -q '"pass": true' "$out_dir/hover_demo_summary.json" || { echo "hover check did not pass"; exit 1; }
echo "hover demo: PASS"
