#!/usr/bin/env bash
# Builds the libFuzzer targets (clang-14, ASan+UBSan, fuzz/) in build-fuzz and runs each one for
# FUZZ_SECONDS (default 60), one at a time, starting from the committed seeds in
# fuzz/corpus/<target>/ plus the corpus grown by earlier runs (build-fuzz/corpus/<target>/).
# Prints executions, speed and coverage per target; a crash stops the script with the input
# saved as build-fuzz/artifacts/<target>/crash-* and a non-zero exit.
#
#   scripts/fuzz.sh [target ...]          (make fuzz FUZZ_SECONDS=600 FUZZ_TARGETS="ply_fuzzer")
# Environment: FUZZ_SECONDS, FUZZ_RUNS (also stop after this many executions, 0 = no limit),
#   BUILD_DIR (build-fuzz), JOBS (2), CXX (clang++-14), FUZZ_SUMMARY (a CSV to append to),
#   FUZZ_NO_BUILD=1 (run what is built). Inputs are at most 4 KB (libFuzzer's default -max_len,
#   or the largest seed).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build-fuzz}
FUZZ_SECONDS=${FUZZ_SECONDS:-60}
FUZZ_RUNS=${FUZZ_RUNS:-0}
JOBS=${JOBS:-2}
CXX_BIN=${CXX:-clang++-14}
CC_BIN=${CC:-clang-14}
case "$CXX_BIN" in *clang*) ;; *) CXX_BIN=clang++-14; CC_BIN=clang-14 ;; esac
if ! command -v "$CXX_BIN" >/dev/null; then
  echo "fuzz.sh: $CXX_BIN not found: apt-get install clang-14 libclang-rt-14-dev" >&2
  exit 2
fi

ALL_TARGETS=(osc_packet_fuzzer facecap_fuzzer vmc_fuzzer livelink_fuzzer ifacialmocap_fuzzer
  client_message_fuzzer config_fuzzer ply_fuzzer npz_fuzzer pkl_fuzzer obj_fuzzer
  recording_csv_fuzzer)
if [ $# -gt 0 ]; then TARGETS=("$@"); else TARGETS=("${ALL_TARGETS[@]}"); fi

if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER="$CC_BIN" -DCMAKE_CXX_COMPILER="$CXX_BIN" \
    -DSPLATCAST_FUZZ=ON -DSPLATCAST_BUILD_TESTS=OFF -DSPLATCAST_BUILD_BENCH=OFF \
    -DSPLATCAST_WERROR=OFF -DSPLATCAST_SANITIZE=address,undefined,fuzzer-no-link \
    "-DCMAKE_CXX_FLAGS=-fno-sanitize-recover=all" "-DCMAKE_C_FLAGS=-fno-sanitize-recover=all" \
    > "$BUILD_DIR.configure.log" 2>&1 || { cat "$BUILD_DIR.configure.log"; exit 1; }
fi
[ "${FUZZ_NO_BUILD:-0}" = 1 ] || cmake --build "$BUILD_DIR" --target "${TARGETS[@]}" -j "$JOBS"

export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
printf '%-24s %12s %10s %8s %8s %s\n' target executions exec/s cov corpus result
status=0
for t in "${TARGETS[@]}"; do
  seeds=fuzz/corpus/${t%_fuzzer}
  corpus=$BUILD_DIR/corpus/$t
  artifacts=$BUILD_DIR/artifacts/$t
  log=$BUILD_DIR/logs/$t.log
  mkdir -p "$corpus" "$artifacts" "$(dirname "$log")"
  dirs=("$corpus")
  [ -d "$seeds" ] && dirs+=("$seeds")
  args=(-max_total_time="$FUZZ_SECONDS" -timeout=10 -rss_limit_mb=2560
    -print_final_stats=1 -artifact_prefix="$artifacts/")
  [ "$FUZZ_RUNS" != 0 ] && args+=(-runs="$FUZZ_RUNS")
  [ -f "fuzz/dict/${t%_fuzzer}.dict" ] && args+=(-dict="fuzz/dict/${t%_fuzzer}.dict")
  # yaml-cpp recurses per nesting level, so nearly every config input allocates from a new call
  # stack, and ASan's stack depot keeps each one (~1.3 MB per 1000 inputs: a 10 M run would pass
  # the RSS limit). config_fuzzer runs without allocation stacks; rerun a crash with them.
  asan=$ASAN_OPTIONS
  [ "$t" = config_fuzzer ] && asan+=:malloc_context_size=0
  rc=0
  start=$(date +%s)
  ASAN_OPTIONS=$asan "$BUILD_DIR/fuzz/$t" "${args[@]}" "${dirs[@]}" > "$log" 2>&1 || rc=$?
  secs=$(( $(date +%s) - start ))
  execs=$(grep -ao 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  speed=$(grep -ao 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -ao 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  ncorp=$(ls "$corpus" | wc -l)
  result=ok
  if [ $rc -ne 0 ]; then
    result="CRASH (rc $rc, see $log and $artifacts)"
    status=1
    # libFuzzer prints no final stats after a crash: take the last progress line.
    execs=${execs:-$(grep -ao '^#[0-9]*' "$log" | tail -1 | tr -d '#')}
  fi
  printf '%-24s %12s %10s %8s %8s %s\n' "$t" "${execs:-?}" "${speed:-?}" "${cov:-?}" "$ncorp" "$result"
  if [ -n "${FUZZ_SUMMARY:-}" ]; then
    echo "$(date -u +%FT%TZ),$t,${execs:-0},${speed:-0},${secs},${cov:-0},$ncorp,${result%% *}" >> "$FUZZ_SUMMARY"
  fi
done
exit $status
