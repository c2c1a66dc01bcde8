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
