#!/bin/bash
# The warm-started hover MPC's tail, in iterations (deterministic, unlike times on a shared
# machine): over the stored states (data/hover_sequence_6m.csv), every warm solve converges,
# and within LIMIT SQP iterations at the benchmark sizing (11 breakpoints, T = 1.5-6 s).
# 25 iterations are about 2 ms, the warm p99 target (docs/ntg.md); a solve that needs the
# AL fallback takes over 100 (10-20 ms).
# Usage: warm_tail_test.sh harrier_hover_chain [LIMIT]
set -u
chain=$1 limit=${2:-25}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
check() {  # check LIMIT ARGS...: every row ok, at most LIMIT iterations
  local lim=$1
  shift
  local out
  if ! out=$("$chain" "$@" 2>"$tmp/stderr"); then
    echo "FAIL: $chain $* exited non-zero:"
    cat "$tmp/stderr"
    failures=$((failures + 1))
    return
  fi
  # Rows: k status iters ...; status "ok" only (not "ok-al": the SQP failed and its AL
  # fallback converged; not "ok-cold": solved from a cold start, after a failed warm solve
  # or a failed previous solve).
  # The chain warm-starts every stored state of its sizing after the first (k = 0, cold):
  # the expected row count comes from the file the chain names on its first line.
  local key file expected
  read -r _ key _ file <<<"$(head -1 <<<"$out")"
  expected=$(awk -F, -v key="$key" '$1 == key { n++ } END { print n - 1 }' "$file")
  if [[ -z "$key" || ! -r "$file" || "$expected" -lt 1 ]]; then
    echo "FAIL: $*: cannot read the stored states from its first line: $(head -1 <<<"$out")"
    failures=$((failures + 1))
    return
  fi
  local verdict
  verdict=$(awk -v lim="$lim" -v expected="$expected" '$1 ~ /^[0-9]+$/ {
      n++; if ($2 != "ok") bad = bad " k=" $1 ":" $2; if ($3 + 0 > lim) slow = slow " k=" $1 ":" $3
      if ($3 + 0 > max) max = $3 + 0 }
    END { printf "%d solves, max %d iterations", n, max
          if (n != expected) printf "; %d rows, not %d", n, expected
          if (bad != "") printf "; not plain warm solves:%s", bad
          if (slow != "") printf "; over %d iterations:%s", lim, slow
          if (n != expected || bad != "" || slow != "") exit 1 }' <<<"$out")
  local rc=$?
  if [[ $rc -ne 0 ]]; then
    echo "FAIL: $*: $verdict"
    failures=$((failures + 1))
  else
    echo "ok: $*: $verdict"
  fi
}
for T in 1.5 2 3 4 6; do check "$limit" "$T"; done
# The planner process's sizing (16 breakpoints, 12 coefficients per output): every warm
# solve converges in the SQP (its 100 iterations: none needs the AL fallback).
check 100 3 16 8
exit $((failures > 0))
