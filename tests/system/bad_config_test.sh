#!/usr/bin/env bash
# System test: each process refuses a bad configuration at start-up with file, line,
# field and rule, and exits 2 before it creates any DDS entity.
set -uo pipefail
bin="$1"; data="$2"
fail=0
check() {  # check PROCESS CONFIG EXPECTED_TEXT
  local out rc
  out=$("$bin/$1" --config "$2" --domain 231 2>&1); rc=$?
  if [ $rc -ne 2 ] || ! grep -qF -- "$3" <<< "$out"; then
    echo "FAIL: $1 --config $2: rc=$rc, expected 2 and '$3' in:"; echo "$out"; fail=1
  else
    echo "ok: $1 refused $(basename "$2"): $(grep -F -- "$3" <<< "$out" | head -1 | sed 's/^.*critical\] //')"
  fi
}
check io_bridge "$data/bad_io_bridge_range.pbtxt" "bad_io_bridge_range.pbtxt:3:"
check io_bridge "$data/bad_io_bridge_backend.pbtxt" "only \"sim\" is built in"
check io_bridge "$data/does_not_exist.pbtxt" "cannot open the file"
check estimator "$data/bad_estimator_unknown.pbtxt" "bad_estimator_unknown.pbtxt:2:"
check estimator "$data/bad_estimator_type.pbtxt" "bad_estimator_type.pbtxt:1:"
check tracker "$data/bad_tracker_count.pbtxt" "has 5 values, must have 6"
check tracker "$data/bad_tracker_syntax.pbtxt" "bad_tracker_syntax.pbtxt:"
check planner "$data/bad_planner_stall.pbtxt" "field 'rejoin_after_stall_s' = 0.001000: must be 0 (never) or at least 0.05 s"
check harrier_launch "$data/bad_launch_missing_exe.pbtxt" "not found or not executable"
exit $fail
