#!/usr/bin/env bash
# Builds the MCAP reader fuzzer with clang (libFuzzer + ASan + UBSan) and runs it on a copy
# of the seed corpus (tests/data/mcap_corpus) for SECONDS (default 20). New interesting
# inputs stay in the working copy (OUT_DIR/corpus); crashes fail the run and are kept as
# OUT_DIR/crash-*. Usage: run_fuzz.sh REPO_DIR OUT_DIR [SECONDS]
set -euo pipefail
repo="$1"; out="$2"; seconds="${3:-20}"
src="$repo/services/record"
command -v clang++ > /dev/null || { echo "clang++ missing (deploy/install_deps.sh installs clang)"; exit 1; }
mkdir -p "$out/corpus"
cp -n "$repo"/tests/data/mcap_corpus/*.mcap "$out/corpus/" 2> /dev/null || true
clang++ -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I "$src/include" "$src/fuzz/mcap_reader_fuzz.cpp" "$src/src/mcap_reader.cpp" -lz \
  -o "$out/mcap_reader_fuzz"
cd "$out"
./mcap_reader_fuzz -max_total_time="$seconds" -max_len=65536 -timeout=5 -print_final_stats=1 \
  corpus 2>&1 | grep -E "^#[0-9]+ *DONE|stat::number_of_executed_units|ERROR|SUMMARY|crash-" || true
# libFuzzer exits non-zero on a crash; re-check that no crash file was written.
if ls crash-* leak-* timeout-* 2> /dev/null | grep -q .; then
  echo "fuzzer found a failing input: $(ls crash-* leak-* timeout-* 2> /dev/null)"; exit 1
fi
echo "fuzz: PASS ($(ls corpus | wc -l) corpus inputs)"
