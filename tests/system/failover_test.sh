#!/usr/bin/env bash
# System test: the short failover harness, one trial per fault kind in steady hover (kill,
# hang, injected solver failure, both planners killed, restart). Every trial must switch
# planner (or fall back to hover), keep the fan converged, keep every process alive and let
# no sample of a dead, hung or failing planner reach the control law later than 0.5 s after
# the fault (harrier_failover --check; the 0.5 s grace absorbs a 2-core VM's ~100 ms thread
# stalls on top of the 50 ms deadline, the campaign measures the latency itself). Switch
# latencies, command gaps and spurious switches (a healthy primary missing
# its deadline in a machine stall) are printed, not checked: timing targets live in the
# campaign's notes.
set -uo pipefail
bin="$1"; out="$2"
source "$(dirname "$0")/common.sh"
domain=$(harrier_test_domain failover)
harrier_shm_clean
"$bin/harrier_failover" --trials 1 --phases hover --faults kill,hang,fail,kill_both,restart \
  --out "$out/failover_short" --domain "$domain" --converged-band 0.1 --grace-ms 500 --check
rc=$?
harrier_shm_clean
exit $rc
