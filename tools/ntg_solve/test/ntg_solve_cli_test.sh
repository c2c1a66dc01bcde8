#!/usr/bin/env bash
# ntg_solve: solves every example file (exit 0, JSON status "converged"), writes
# the CSV, and refuses bad files with file:line (or the file and the rule) and a non-zero
# exit, an infeasible problem with exit 2 -- never a crash (a signal gives rc >= 128).
# Usage: ntg_solve_cli_test.sh NTG_SOLVE EXAMPLES_DIR DATA_DIR
set -uo pipefail
bin="$1"; examples="$2"; data="$3"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0

samples=41  # CSV rows asked for; the file holds them and a header
for f in "$examples"/*.pbtxt; do
  out=$("$bin" "$f" --csv "$tmp/out.csv" --samples "$samples" 2>"$tmp/err"); rc=$?
  status=$(jq -r .status <<< "$out" 2>/dev/null)
  if [ $rc -ne 0 ] || [ "$status" != "converged" ]; then
    echo "FAIL: $(basename "$f"): rc=$rc status=$status"; cat "$tmp/err"; fail=1
  elif [ "$(wc -l < "$tmp/out.csv")" -ne $((samples + 1)) ]; then
    echo "FAIL: $(basename "$f"): CSV has $(wc -l < "$tmp/out.csv") lines, expected $((samples + 1))"; fail=1
  else
    echo "ok: $(basename "$f"): $(jq -c '{status, cost, max_violation, iterations, solve_time_s}' <<< "$out")"
  fi
done

refuse() {  # refuse FILE EXPECTED_RC EXPECTED_TEXT
  local out rc
  out=$("$bin" "$1" 2>&1 >/dev/null); rc=$?
  if [ $rc -ne "$2" ] || ! grep -qF -- "$3" <<< "$out"; then
    echo "FAIL: $(basename "$1"): rc=$rc, expected $2 and '$3' in:"; echo "$out"; fail=1
  else
    echo "ok: refused $(basename "$1") (rc $rc): $(grep -F -- "$3" <<< "$out" | head -1)"
  fi
}
refuse "$data/bad_syntax.pbtxt" 1 "bad_syntax.pbtxt:3:"
refuse "$data/bad_unknown_field.pbtxt" 1 "bad_unknown_field.pbtxt:3:"
refuse "$data/bad_range.pbtxt" 1 "bad_range.pbtxt:3:3: field 'hover_mpc.horizon_s' = -1"
refuse "$data/bad_count.pbtxt" 1 "bad_count.pbtxt:2:3: field 'hover_mpc.initial_state': has 5 values, must have 6"
refuse "$data/bad_missing.pbtxt" 1 "bad_missing.pbtxt:2:1: field 'hover_mpc.initial_state': is required but missing"
refuse "$data/bad_empty.pbtxt" 1 "bad_empty.pbtxt: one formulation is required"
refuse "$data/bad_spline.pbtxt" 1 "bad_spline.pbtxt: invalid problem"
refuse "$data/does_not_exist.pbtxt" 1 "cannot open the file"
refuse "$data/infeasible_pvtol.pbtxt" 2 "infeasible_pvtol.pbtxt: not solved"
exit $fail
