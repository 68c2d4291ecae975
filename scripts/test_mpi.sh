#!/usr/bin/env bash
# The MPI end-to-end checks (issue 20), run by scripts/test.sh against the Release build:
# `mpirun -np 2 --oversubscribe` on the micro dataset (seconds to make).
#   1. a dataset rendered by 2 ranks, and one rendered as 3 array-style shards (one of them
#      missing at first: the merge must name it, and re-running it alone must complete the
#      dataset), are the unsharded dataset byte for byte (the manifest's measured render times
#      apart);
#   2. 2-rank training gives the weights of 1-process training with the same batch_parts, bit for
#      bit (and, after 10 steps, the one-tape step's within 1e-6 relative);
#   3. a rank killed mid-training fails the job with mpirun's message, and --resume completes it
#      to the same weights.
# LSF=path/to/lsf overrides the binary; a build without MPI fails here unless LSF_SKIP_MPI=1.
set -euo pipefail
cd "$(dirname "$0")/.."
LSF=${LSF:-build/cli/lsf}
BUILD=${BUILD:-build}
if [ "${LSF_SKIP_MPI:-0}" = "1" ]; then
  echo "== MPI tests skipped (LSF_SKIP_MPI=1)"
  exit 0
fi
if ! grep -q '^LSF_WITH_MPI:INTERNAL=ON' "$BUILD/CMakeCache.txt" || ! command -v mpirun >/dev/null; then
  echo "test_mpi: $BUILD is built without MPI (or mpirun is missing): install libopenmpi-dev and" \
    "openmpi-bin (scripts/setup.sh), reconfigure, or set LSF_SKIP_MPI=1" >&2
  exit 1
fi
if [ "$(id -u)" -eq 0 ]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
# A fresh CI machine has no network interfaces worth probing; keep Open MPI on this host.
export OMPI_MCA_btl=self,vader OMPI_MCA_btl_vader_single_copy_mechanism=none
MPIRUN=(mpirun -np 2 --oversubscribe)
T="$BUILD/test-tmp/mpi"
rm -rf "$T"
mkdir -p "$T"
fail() {
  echo "test_mpi: FAIL: $*" >&2
  exit 1
}
# Two dataset folders equal byte for byte, but for the manifest's measured render times.
same_dataset() {
  diff -r -x manifest.json "$1" "$2" >/dev/null || fail "$2 differs from $1: $(diff -rq -x manifest.json "$1" "$2" | head -3)"
  diff <(grep -v 'render_seconds"' "$1/manifest.json") <(grep -v 'render_seconds"' "$2/manifest.json") >/dev/null ||
    fail "$2/manifest.json differs from $1/manifest.json beyond the render times"
}

echo "== MPI: sharded datagen is the unsharded dataset"
"$LSF" -q datagen dataset --preset micro --out "$T/whole"
"${MPIRUN[@]}" "$LSF" -q datagen dataset --preset micro --out "$T/mpi"
same_dataset "$T/whole" "$T/mpi"
echo "   mpirun -np 2: identical"
# Array-style: shards 0 and 2 of 3; the merge must refuse and name shard 1; then shard 1 alone.
"$LSF" -q datagen dataset --preset micro --out "$T/array" --shard 0/3
"$LSF" -q datagen dataset --preset micro --out "$T/array" --shard 2/3
if out=$("$LSF" datagen merge "$T/array" 2>&1); then fail "merge succeeded with shard 1/3 missing"; fi
grep -q "shard 1/3: not run" <<<"$out" || fail "merge did not name the missing shard: $out"
"$LSF" -q datagen dataset --preset micro --out "$T/array" --shard 1/3
"$LSF" -q datagen merge "$T/array"
same_dataset "$T/whole" "$T/array"
echo "   --shard 0/3, 2/3, (merge refused: shard 1/3 not run), 1/3, merge: identical"
if out=$("$LSF" datagen dataset --preset micro --out "$T/bad" --shard 2/2 2>&1); then
  fail "--shard 2/2 was accepted"
fi
grep -q -- "--shard: expected K/N" <<<"$out" || fail "unclear --shard error: $out"

echo "== MPI: 2-rank training equals 1-rank training"
# Long enough (~5 s) that the kill below lands between the first checkpoint and the end.
cat >"$T/cfg.json" <<'JSON'
{"steps": 150, "batch_rows": 512, "warmup_steps": 10, "val_interval": 0,
 "checkpoint_interval": 10, "val_images": 1,
 "model": {"lighting": {"token_height": 25, "token_width": 50}, "field": {"hidden": [32, 32]}}}
JSON
sed 's/"batch_rows": 512,/"batch_rows": 512, "batch_parts": 2,/' "$T/cfg.json" >"$T/cfg_parts2.json"
train() { "$LSF" -q train --data "$T/whole" "$@"; }
train --out "$T/run_1rank" --config "$T/cfg_parts2.json"
"$LSF" -q export --run "$T/run_1rank" --out "$T/1rank.lsfw"
"${MPIRUN[@]}" "$LSF" -q train --data "$T/whole" --out "$T/run_2ranks" --config "$T/cfg.json"
"$LSF" -q export --run "$T/run_2ranks" --out "$T/2ranks.lsfw"
cmp=$("$LSF" compare --test "$T/2ranks.lsfw" --reference "$T/1rank.lsfw")
echo "   2 ranks vs 1 process (batch_parts 2): $cmp"
grep -q "bit-identical" <<<"$cmp" || fail "2-rank weights differ from the 1-process run's"
# The one-tape step (batch_parts 1) sums the batch in one pass where two ranks sum two parts: the
# same maths in another order. Adam compounds that rounding over the steps (1e-6 of the weights
# after the 150 above, 2.7e-7 after 10), so the two are compared after 10 steps, where rounding
# stays well inside 1e-6 and a part's gradient lost or counted twice would not.
sed 's/"steps": 150,/"steps": 10,/' "$T/cfg.json" >"$T/cfg10.json"
"${MPIRUN[@]}" "$LSF" -q train --data "$T/whole" --out "$T/run_2ranks10" --config "$T/cfg10.json"
"$LSF" -q export --run "$T/run_2ranks10" --out "$T/2ranks10.lsfw"
train --out "$T/run_1tape" --config "$T/cfg10.json"
"$LSF" -q export --run "$T/run_1tape" --out "$T/1tape.lsfw"
rel=$("$LSF" compare --json --test "$T/2ranks10.lsfw" --reference "$T/1tape.lsfw")
echo "   2 ranks vs 1 process (batch_parts 1, the one-tape step), 10 steps: $rel"
awk -v r="$(sed 's/.*"max_rel_diff":\([^,}]*\).*/\1/' <<<"$rel")" 'BEGIN { exit !(r <= 1e-6) }' ||
  fail "2-rank weights are more than 1e-6 (relative) from the one-tape run's"

echo "== MPI: a killed rank fails the job; --resume completes it"
"${MPIRUN[@]}" "$LSF" train --data "$T/whole" --out "$T/run_killed" \
  --config "$T/cfg.json" >"$T/killed.log" 2>&1 &
mp=$!
for _ in $(seq 600); do
  [ -f "$T/run_killed/checkpoint.bin" ] && break
  sleep 0.05
done
[ -f "$T/run_killed/checkpoint.bin" ] || fail "no checkpoint within 30 s: $(tail -5 "$T/killed.log")"
# Rank 1: the child of this mpirun whose environment says so (no procps needed).
killed=""
for stat in /proc/[0-9]*/stat; do
  pid=${stat#/proc/}
  pid=${pid%/stat}
  { read -r line <"$stat"; } 2>/dev/null || continue
  fields=(${line##*) })
  [ "${fields[1]}" = "$mp" ] || continue
  if { tr '\0' '\n' <"/proc/$pid/environ"; } 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=1"; then
    kill -9 "$pid" && killed=$pid
  fi
done
[ -n "$killed" ] || fail "found no rank 1 to kill"
if wait "$mp"; then fail "mpirun succeeded although rank 1 (pid $killed) was killed"; fi
grep -q "exited on signal 9" "$T/killed.log" || fail "no clear message: $(tail -5 "$T/killed.log")"
echo "   rank 1 killed: mpirun failed with: $(grep -m1 "exited on signal" "$T/killed.log" | sed 's/^ *//')"
"${MPIRUN[@]}" "$LSF" -q train --data "$T/whole" --out "$T/run_killed" --resume
"$LSF" -q export --run "$T/run_killed" --out "$T/resumed.lsfw"
cmp=$("$LSF" compare --test "$T/resumed.lsfw" --reference "$T/1rank.lsfw")
echo "   resumed vs 1 process: $cmp"
grep -q "bit-identical" <<<"$cmp" || fail "the resumed run differs from the uninterrupted one"
bash -n scripts/cluster/*.sh scripts/cluster/*.sbatch
echo "== MPI tests passed"
