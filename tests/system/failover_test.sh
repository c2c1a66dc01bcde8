#!/usr/bin/env bash
# System test: the short failover harness, one trial per fault kind in steady hover (kill,
# hang, injected solver failure, both planners killed, restart). Every trial must switch
# planner (or fall back to hover), keep the fan converged, keep every process alive and let
# no non-owner sample reach the control law (harrier_failover --check). Switch latencies
# and command gaps are printed, not checked: timing targets live in the campaign's notes.
set -uo pipefail
bin="$1"; out="$2"
source "$(dirname "$0")/common.sh"
domain=$(harrier_test_domain failover)
harrier_shm_clean
"$bin/harrier_failover" --trials 1 --phases hover --faults kill,hang,fail,kill_both,restart \
  --out "$out/failover_short" --domain "$domain" --check
rc=$?
harrier_shm_clean
exit $rc
