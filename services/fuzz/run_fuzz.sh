#!/usr/bin/env bash
# Builds the RTPS guard's fuzzer with clang (libFuzzer + ASan + UBSan) and runs it for
# SECONDS (default 20) from a seed corpus of RTPS messages (an announcement, a departure, a
# fragment). Crashes fail the run and are kept as OUT_DIR/crash-*.
# Usage: run_fuzz.sh REPO_DIR OUT_DIR [SECONDS]
set -euo pipefail
repo="$1"; out="$2"; seconds="${3:-20}"
src="$repo/services"
command -v clang++ > /dev/null || { echo "clang++ missing (deploy/install_deps.sh installs clang)"; exit 1; }
mkdir -p "$out/corpus"
python3 - "$out/corpus" <<'PY'
import os, struct, sys
out = sys.argv[1]
head = b"RTPS" + bytes([2, 3, 1, 15]) + bytes(range(0xa0, 0xac))
def sub(i, flags, body):
    return bytes([i, flags | 1]) + struct.pack("<H", len(body)) + body
def data(writer, flags, qos=b"", payload=b"\x00\x03\x00\x00" + b"x" * 12):
    return sub(0x15, flags | (2 if qos else 0), struct.pack("<HH", 0, 16) + b"\x00\x01\x00\xc7" + writer +
               struct.pack("<iI", 0, 1) + qos + payload)
spdp = b"\x00\x01\x00\xc2"
status = struct.pack("<HH", 0x71, 4) + b"\x00\x00\x00\x03" + struct.pack("<HH", 1, 0)
frag = sub(0x16, 0, struct.pack("<HH", 0, 28) + b"\x00\x00\x12\x04\x00\x00\x12\x03" +
           struct.pack("<iIIHHI", 0, 1, 1, 1, 64, 64) + b"y" * 64)
ts = sub(0x09, 0, b"\x01\x02\x03\x04\x05\x06\x07\x08")
for name, msg in {"announce": head + ts + data(spdp, 4), "depart": head + ts + data(spdp, 8, status, b""),
                  "frag": head + ts + frag}.items():
    open(os.path.join(out, name), "wb").write(msg)
PY
clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I "$src/include" "$src/fuzz/rtps_guard_fuzz.cpp" "$src/src/rtps_guard.cpp" \
  "$src/src/rtps_guard_payload.cpp" "$src/src/rtps_guard_state.cpp" \
  -o "$out/rtps_guard_fuzz"
cd "$out"
./rtps_guard_fuzz -max_total_time="$seconds" -max_len=2048 -timeout=5 -print_final_stats=1 \
  corpus 2>&1 | grep -E "^#[0-9]+ *DONE|stat::number_of_executed_units|ERROR|SUMMARY|crash-" || true
if ls crash-* leak-* timeout-* 2> /dev/null | grep -q .; then
  echo "fuzzer found a failing input: $(ls crash-* leak-* timeout-* 2> /dev/null)"; exit 1
fi
echo "fuzz: PASS ($(ls corpus | wc -l) corpus inputs)"
