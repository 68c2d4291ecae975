#!/usr/bin/env bash
# Every glTF 2.0, OBJ and OFF file of Debian's assimp-testmodels (files nobody on the team made,
# many of them deliberately broken) through `lsf render` at 64^2 under a generated interior HDRI
# (bench/RESULTS.md, "Inputs from outside").
#
#   bash scripts/experiments/foreign_assets.sh [OUT]   # OUT defaults to /tmp/lsf-foreign-assets
#
# Prints one line per file: the exit code, the file, and the last error line (empty on success);
# then the count per exit code. A rendered file exits 0; a refused one 1 with a message naming
# the file; anything else (a crash, a signal, a timeout) is a bug.
set -u
cd "$(dirname "$0")/../.."
LSF=${LSF:-$PWD/build/cli/lsf}
T=${1:-/tmp/lsf-foreign-assets}
M=/usr/share/assimp/models
[ -d "$M" ] || { echo "foreign_assets: $M is missing (apt-get install assimp-testmodels)" >&2; exit 1; }
mkdir -p "$T"
[ -f "$T/interior.exr" ] || "$LSF" -q datagen hdri --kind interior --out "$T/interior.exr"
cat >"$T/camera.json" <<'JSON'
{"position": [0.0, 0.0, 3.0], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov_y_deg": 50,
 "width": 64, "height": 64}
JSON
find "$M/glTF2" "$M/OBJ" "$M/OFF" \( -name '*.gltf' -o -name '*.glb' -o -name '*.obj' -o -name '*.off' \) |
  sort >"$T/files.txt"
: >"$T/results.txt"
while read -r f; do
  out=$(timeout 300 "$LSF" -q render --asset "$f" --hdri "$T/interior.exr" --camera "$T/camera.json" \
    --out "$T/image.exr" 2>&1)
  rc=$?
  echo "$rc | ${f#"$M"/} | $(grep -i error <<<"$out" | tail -1 | cut -c1-200)" | tee -a "$T/results.txt"
done <"$T/files.txt"
echo "exit codes (count, code):"
cut -d'|' -f1 "$T/results.txt" | sort | uniq -c
