#!/bin/bash
# Coverage-guided fuzzing of volmem's readers (libFuzzer, tests/fuzz/): installs clang and the libFuzzer
# runtime if missing (scripts/setup.sh with VOLMEM_SETUP_FUZZ=1), builds only the fuzz targets with
# ASan+UBSan into build-fuzz/ (ccache), then runs each target for SECONDS, one after the other.
#   bash scripts/fuzz.sh SECONDS [TARGET...]      (default: every target; .ci/run uses 7 s each)
# Per target it prints the executions, the corpus size and whether it crashed. New corpus inputs go
# to build-fuzz/tests/fuzz/corpus_<target>/ (never into the source tree); a crash, leak, timeout or
# sanitizer report leaves its input in build-fuzz/fuzz-artifacts/<target>/ and makes the script exit 1.
# Such an input, once the bug is fixed, belongs in tests/data/fuzz/<target>/ (ctest fuzz_regress runs it).
#   VOLMEM_FUZZ_BUILD_DIR  build directory (default: build-fuzz)
#   VOLMEM_FUZZ_ARGS       extra libFuzzer flags (e.g. -jobs=2 -workers=2)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 1 ] || ! [[ $1 =~ ^[0-9]+$ ]] || [ "$1" -lt 1 ]; then
  echo "usage: bash scripts/fuzz.sh SECONDS [TARGET...]" >&2
  exit 2
fi
seconds=$1
shift
build=${VOLMEM_FUZZ_BUILD_DIR:-build-fuzz}
VOLMEM_SETUP_FUZZ=1 VOLMEM_SETUP_NO_BUILD=1 bash scripts/setup.sh
flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g"
CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVOLMEM_FUZZ=ON \
  -DVOLMEM_BENCH=OFF -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" >/dev/null
cmake --build "$build" -j"$(nproc)" --target volmem_fuzz

# the targets and their seed directories, as tests/fuzz/CMakeLists.txt lists them: "TARGET SEED_DIR..."
list=$build/tests/fuzz/targets.txt
targets=("$@")
[ ${#targets[@]} -gt 0 ] || mapfile -t targets < <(cut -d' ' -f1 "$list")
[ ${#targets[@]} -gt 0 ] || { echo "fuzz: no fuzz targets listed in $list" >&2; exit 1; }
export ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
export LSAN_OPTIONS=suppressions=$PWD/tests/fuzz/lsan.supp  # teem's own leak on a bad header field
failed=0
printf '%-14s %8s %12s %8s %s\n' target seconds executions corpus result
for t in "${targets[@]}"; do
  bin=$build/bin/fuzz_$t
  [ -x "$bin" ] || { echo "fuzz: no target fuzz_$t (known: $(cut -d' ' -f1 "$list" | tr '\n' ' '))" >&2; exit 2; }
  corpus=$build/tests/fuzz/corpus_$t
  art=$build/fuzz-artifacts/$t
  mkdir -p "$corpus" "$art"
  read -r -a seeds < <(grep "^$t " "$list" | cut -d' ' -f2-)
  log=$build/fuzz-artifacts/$t.log
  rc=0
  # shellcheck disable=SC2086
  "$bin" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -max_len=262144 -print_final_stats=1 \
    -artifact_prefix="$art/" ${VOLMEM_FUZZ_ARGS:-} "$corpus" "${seeds[@]}" >"$log" 2>&1 || rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  size=$(find "$corpus" -type f | wc -l)
  result=ok
  if [ $rc != 0 ]; then
    result="FAILED (exit $rc): $(ls "$art" | head -3 | tr '\n' ' ')see $log"
    failed=1
  fi
  printf '%-14s %8s %12s %8s %s\n' "$t" "$seconds" "${execs:-?}" "$size" "$result"
done
exit $failed
