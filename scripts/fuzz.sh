#!/usr/bin/env bash
# Fuzzes lsf's file readers with libFuzzer (tests/fuzz/, README "Fuzzing").
#
#   bash scripts/fuzz.sh FORMAT MINUTES   a campaign: one harness (or "all", each in turn) for
#                                         MINUTES, from its committed corpus; new inputs go to
#                                         build-fuzz/corpus/FORMAT, crashes to
#                                         build-fuzz/crashes/FORMAT/
#   bash scripts/fuzz.sh --short [SECONDS] the test command's run (scripts/test.sh): every harness
#                                         for SECONDS (30), seeded, two at a time (2 cores)
#   bash scripts/fuzz.sh --build          only builds the harnesses
#
# FORMAT: gltf obj off image scene train_config weights checkpoint prepared. The harnesses are
# built in build-fuzz with clang, ASan + UBSan and libFuzzer's coverage, from the libraries they
# need only. A crash, a sanitizer report, an input slower than 1 s or an allocation above 512 MB
# fails the run; its input is kept (crash-*, timeout-*, oom-*, leak-*) to add to
# tests/fuzz/corpus/FORMAT/ as a regression case once the library is fixed.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}
BUILD=${LSF_FUZZ_BUILD:-build-fuzz}
# The harnesses tests/fuzz/CMakeLists.txt builds: one per tests/fuzz/<format>_fuzz.cpp.
FORMATS=()
for src in tests/fuzz/*_fuzz.cpp; do
  name=${src##*/}
  FORMATS+=("${name%_fuzz.cpp}")
done
# What fails a run (the issue's "done when"), and the sanitizers' settings: a small quarantine
# keeps ASan's own memory inside the RSS limit; leaks are reported by libFuzzer itself, less
# the third-party ones tests/fuzz/lsan.supp lists.
LIMITS=(-rss_limit_mb=512 -malloc_limit_mb=512 -timeout=1)
export ASAN_OPTIONS=${ASAN_OPTIONS:-quarantine_size_mb=16:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/fuzz/lsan.supp:print_suppressions=0}

build() {
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" -DLSF_FUZZ=ON -DLSF_BUILD_TESTS=OFF >/dev/null
  cmake --build "$BUILD" -j"$JOBS" --target lsf_fuzzers
}

# run FORMAT SECONDS SEED WORK_CORPUS: prints the final statistics line of the run.
run() {
  local format=$1 seconds=$2 seed=$3 work=$4
  local crashes="$BUILD/crashes/$format" log="$BUILD/logs/$format.log"
  mkdir -p "$work" "$crashes" "$(dirname "$log")"
  local status=0
  "$BUILD/tests/fuzz/fuzz_$format" "${LIMITS[@]}" -max_total_time="$seconds" -seed="$seed" \
    -print_final_stats=1 -artifact_prefix="$crashes/" "$work" "tests/fuzz/corpus/$format" \
    >"$log" 2>&1 || status=$?
  local execs cov
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  if [ "$status" -ne 0 ]; then
    echo "fuzz $format: FAILED after ${execs:-?} executions; log $log, input in $crashes/" >&2
    grep -m1 -E 'ERROR|runtime error|deadly signal|Timeout|out-of-memory|uncaught' "$log" >&2 || true
    return 1
  fi
  echo "fuzz $format: ${seconds} s, ${execs:-?} executions, ${cov:-?} edges, no crash"
}

case "${1:-}" in
  --build)
    build
    ;;
  --short)
    seconds=${2:-30}
    build
    failed=0
    pids=()
    for i in "${!FORMATS[@]}"; do
      format=${FORMATS[$i]}
      work="$BUILD/short-corpus/$format"
      rm -rf "$work"
      run "$format" "$seconds" 1 "$work" &
      pids+=($!)
      # Two at a time: one per core.
      if [ ${#pids[@]} -eq 2 ] || [ "$i" -eq $((${#FORMATS[@]} - 1)) ]; then
        for pid in "${pids[@]}"; do wait "$pid" || failed=1; done
        pids=()
      fi
    done
    exit "$failed"
    ;;
  "" | -h | --help)
    sed -n '2,17p' "$0"
    exit 2
    ;;
  *)
    format=$1
    minutes=${2:?usage: scripts/fuzz.sh FORMAT MINUTES}
    build
    if [ "$format" = all ]; then
      for f in "${FORMATS[@]}"; do run "$f" $((minutes * 60)) 0 "$BUILD/corpus/$f"; done
    else
      [[ " ${FORMATS[*]} " == *" $format "* ]] || { echo "unknown format $format" >&2; exit 2; }
      run "$format" $((minutes * 60)) 0 "$BUILD/corpus/$format"
    fi
    ;;
esac
