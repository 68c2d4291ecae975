#!/usr/bin/env bash
# The test command: installs dependencies, checks every C++ source against .clang-format,
# builds lsf (Release), runs the whole GoogleTest suite and the MPI end-to-end checks
# (scripts/test_mpi.sh: mpirun -np 2 on the micro dataset), fuzzes every file reader for a short
# seeded run (scripts/fuzz.sh --short: each harness 30 s over its corpus, two at a time, in a
# clang build of the libraries they need), then builds again with clang, ASan + UBSan (without MPI:
# Open MPI is noisy under leak detection, and the MPI code is one file of cli/) and runs the
# suite once more under the sanitizers (the tests listed in LSF_ASAN_EXCLUDE are skipped there:
# they are slow under ASan and their code paths are covered by the other suites). Each stage
# prints its time, so CI's log shows where its budget goes.
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}

# Each stage's header carries the seconds since the start.
start=$SECONDS
stage() { echo "== $* (at $((SECONDS - start)) s)"; }

stage "Setup"
bash scripts/setup.sh

stage "Format"
bash scripts/check_format.sh

stage "Release build"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$JOBS"
stage "Release tests"
ctest --test-dir build --output-on-failure -j"$JOBS" --timeout 900
stage "MPI tests (Release)"
bash scripts/test_mpi.sh

if [ "${LSF_SKIP_FUZZ:-0}" = "1" ]; then
  stage "Fuzz run skipped (LSF_SKIP_FUZZ=1)"
else
  stage "Fuzz (clang + libFuzzer + ASan/UBSan; each harness ${LSF_FUZZ_SECONDS:-30} s, seeded)"
  JOBS=$JOBS bash scripts/fuzz.sh --short "${LSF_FUZZ_SECONDS:-30}"
fi

if [ "${LSF_SKIP_ASAN:-0}" = "1" ]; then
  stage "ASan+UBSan run skipped (LSF_SKIP_ASAN=1)"
  exit 0
fi
LSF_ASAN_EXCLUDE=${LSF_ASAN_EXCLUDE:-"Bench|Slow"}
stage "ASan+UBSan build"
# clang, not gcc: gcc took 2.8x as long on a sanitized test file (78 s against 28 s; its UBSan
# and ASan instrumentation at -O3), which was most of the budget. The Release build stays gcc.
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
  -DLSF_SANITIZE=ON -DLSF_MPI=OFF >/dev/null
cmake --build build-asan -j"$JOBS"
stage "ASan+UBSan tests (excluding: $LSF_ASAN_EXCLUDE)"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir build-asan --output-on-failure -j"$JOBS" --timeout 1800 -E "$LSF_ASAN_EXCLUDE"
stage "Done"
