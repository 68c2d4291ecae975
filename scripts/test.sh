#!/usr/bin/env bash
# The test command: installs dependencies, checks every C++ source against .clang-format,
# builds lsf (Release), runs the whole GoogleTest suite and the MPI end-to-end checks
# (scripts/test_mpi.sh: mpirun -np 2 on the micro dataset), then builds again with ASan + UBSan
# (without MPI: Open MPI is noisy under leak detection, and the MPI code is one file of cli/)
# and runs the suite once more under the sanitizers (the tests listed in LSF_ASAN_EXCLUDE are
# skipped there: they are slow under ASan and their code paths are covered by the other suites).
set -euo pipefail
cd "$(dirname "$0")/.."
JOBS=${JOBS:-$(nproc)}

bash scripts/setup.sh

echo "== Format"
bash scripts/check_format.sh

echo "== Release build"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$JOBS"
echo "== Release tests"
ctest --test-dir build --output-on-failure -j"$JOBS" --timeout 900
echo "== MPI tests (Release)"
mpi_start=$SECONDS
bash scripts/test_mpi.sh
echo "== MPI tests took $((SECONDS - mpi_start)) s"

if [ "${LSF_SKIP_FUZZ:-0}" = "1" ]; then
  echo "== Fuzz run skipped (LSF_SKIP_FUZZ=1)"
else
  echo "== Fuzz (clang + libFuzzer + ASan/UBSan; each harness ${LSF_FUZZ_SECONDS:-30} s, seeded)"
  fuzz_start=$SECONDS
  JOBS=$JOBS bash scripts/fuzz.sh --short "${LSF_FUZZ_SECONDS:-30}"
  echo "fuzz: build and runs took $((SECONDS - fuzz_start)) s"
fi

if [ "${LSF_SKIP_ASAN:-0}" = "1" ]; then
  echo "== ASan+UBSan run skipped (LSF_SKIP_ASAN=1)"
  exit 0
fi
LSF_ASAN_EXCLUDE=${LSF_ASAN_EXCLUDE:-"Bench|Slow"}
echo "== ASan+UBSan build"
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=Release -DLSF_SANITIZE=ON -DLSF_MPI=OFF >/dev/null
cmake --build build-asan -j"$JOBS"
echo "== ASan+UBSan tests (excluding: $LSF_ASAN_EXCLUDE)"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
ctest --test-dir build-asan --output-on-failure -j"$JOBS" --timeout 1800 -E "$LSF_ASAN_EXCLUDE"
