# Shared by the system tests (sourced).
# A domain of its own per test run: concurrent runs never see each other's traffic.
harrier_test_domain() {
  local name="$1"
  local h
  h=$(printf '%s-%s' "$name" "$$" | cksum | cut -d' ' -f1)
  echo $(( 1 + h % 230 ))
}

# Fast DDS shared-memory leftovers of killed processes: `fastdds shm clean` removes the
# segments whose owners are gone; files no live process holds open are removed by hand.
harrier_shm_clean() {
  fastdds shm clean > /dev/null 2>&1 || true
  local open_files
  open_files=$(ls -l /proc/[0-9]*/fd 2>/dev/null | grep -o '/dev/shm/[^ ]*' | sort -u || true)
  for f in /dev/shm/fastrtps_* /dev/shm/sem.fastrtps_*; do
    [ -e "$f" ] || continue
    if ! grep -qxF "$f" <<< "$open_files"; then rm -f "$f"; fi
  done
}

# harrier_near_target SUMMARY_JSON: exit 0 when, over the hover check's window, the flight
# stayed near its target (x within 0.1 m, pitch within 5 deg). For tests whose subject is not
# hover precision (DDS Security, a packet capture): on a loaded 2-core machine their flights
# may miss the hover check's 5 cm / 1 deg band (exit 3) and still have flown the vehicle home.
harrier_near_target() {
  python3 - "$1" <<'PY'
import json, sys
hc = json.load(open(sys.argv[1])).get("hover_check", {})
x, pitch, n = hc.get("max_x_error_m"), hc.get("max_theta_error_deg"), hc.get("samples", 0)
ok = n > 0 and x is not None and pitch is not None and x < 0.1 and pitch < 5.0
print(f"hover check band missed: max |x| {x} m, pitch {pitch} deg over {n} samples: "
      f"{'near the target' if ok else 'NOT near the target'}")
sys.exit(0 if ok else 1)
PY
}
