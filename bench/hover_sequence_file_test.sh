#!/bin/bash
# The stored hover sequence reads back whole, and damaged copies are refused with a message
# that names the problem.  Usage: hover_sequence_file_test.sh harrier_hover_sequence FILE
set -u
tool=$1 file=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
expect() {  # expect EXIT_CODE PATTERN ARGS...
  local want=$1 pattern=$2
  shift 2
  local out
  out=$("$tool" "$@" 2>&1)
  local rc=$?
  if [[ $rc -ne $want ]] || ! grep -q -- "$pattern" <<<"$out"; then
    echo "FAIL: $tool $* -> exit $rc (want $want, output matching '$pattern'):"
    echo "$out"
    failures=$((failures + 1))
  else
    echo "ok: $* -> exit $rc: $(grep -m1 -- "$pattern" <<<"$out")"
  fi
}
expect 0 "T3_bp11_l4: 40 states" --check "$file"
expect 0 "T3_bp16_l8: 40 states" --check "$file"

sed '3s/,[^,]*$/,nan/' "$file" >"$tmp/nan.csv"
expect 1 "nan.csv:3: field 11 \"nan\" is not a finite number" --check "$tmp/nan.csv"
grep -v '^T3_bp11_l4,' "$file" >"$tmp/missing.csv"
expect 1 "no rows for T3_bp11_l4" --check "$tmp/missing.csv"
sed '1s/^key/name/' "$file" >"$tmp/header.csv"
expect 1 "header.csv:1: header is not" --check "$tmp/header.csv"
sed '5d' "$file" >"$tmp/gap.csv"
expect 1 "out of order: expected 3" --check "$tmp/gap.csv"
sed '4s/$/,1/' "$file" >"$tmp/extra.csv"
expect 1 "extra.csv:4: more than 11 fields" --check "$tmp/extra.csv"
expect 1 "cannot open" --check "$tmp/absent.csv"
expect 2 "usage" --frobnicate

[[ $failures -eq 0 ]] && echo "all checks passed" || { echo "$failures checks failed"; exit 1; }
