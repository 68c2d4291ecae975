#!/usr/bin/env bash
# Fails, naming each file, when a C++ source drifts from the root .clang-format (STYLE.md
# "Formatting"). `clang-format -i FILE` fixes a file. The slab albedo table is generated data
# (`lsf datagen albedo-table` writes it byte for byte), not code, so it is not checked.
set -euo pipefail
cd "$(dirname "$0")/.."
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -d '' files < <(git ls-files -z -- '*.h' '*.cpp' '*.inc' \
    ':!:datasets-synthetic/slab_albedo_table.inc')
else
  mapfile -d '' files < <(find . -path ./build -prune -o -path './build-*' -prune -o \
    \( -name '*.h' -o -name '*.cpp' -o -name '*.inc' \) ! -name slab_albedo_table.inc -print0)
fi
# One clang-format run over every file (a process per file takes a minute on two cores); its
# diagnostics start with the file's path.
mapfile -t drifted < <(clang-format --dry-run "${files[@]}" 2>&1 |
  sed -n 's/^\(.*\):[0-9]*:[0-9]*: .*clang-format-violations.*/\1/p' | sort -u)
if [ ${#drifted[@]} -ne 0 ]; then
  echo "format: ${#drifted[@]} file(s) differ from .clang-format (fix with clang-format -i):" >&2
  printf '  %s\n' "${drifted[@]}" >&2
  exit 1
fi
echo "format: ${#files[@]} files match .clang-format"
