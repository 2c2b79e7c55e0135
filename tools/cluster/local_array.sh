#!/usr/bin/env bash
# The Slurm job of slurm_submit.sh without Slurm: the N tasks of the array one after another
# (slurm_sweep.sh with SLURM_ARRAY_TASK_ID = 1..N and SLURM_ARRAY_TASK_COUNT = N set as Slurm sets
# them), then the merge (slurm_merge.sh), then checks that the merged sweep is the unsharded one:
# summary.json equal as JSON but for elapsed_s (the sum of the shards' wall times), runs.csv,
# runs.json and the histograms byte for byte.
#
#   SWEEP_SHARDS=3 SWEEP_RUNS=6 tools/cluster/local_array.sh
#
# Environment as slurm_sweep.sh's, but: SWEEP_SHARDS (N) 3, SWEEP_RUNS 6, CRANE the repository's
# target/release/crane, SWEEP_OUT a fresh temporary directory (removed at the end unless given).
# The unsharded sweep goes to SWEEP_OUT/whole. Exits 1 when the merge differs.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
export CRANE=${CRANE:-$root/target/release/crane}
export SWEEP_FILE=${SWEEP_FILE:-$root/experiments/sweep.toml}
export SWEEP_RUNS=${SWEEP_RUNS:-6}
export SWEEP_SEED=${SWEEP_SEED:-0}
export SWEEP_PROGRESS=${SWEEP_PROGRESS:-none}
n=${SWEEP_SHARDS:-3}
[[ -x $CRANE ]] || command -v "$CRANE" >/dev/null || {
  echo "local_array.sh: $CRANE: not found (cargo build --release -p crane-cli, or set CRANE)" >&2
  exit 2
}
if [[ -z ${SWEEP_OUT:-} ]]; then
  SWEEP_OUT=$(mktemp -d)
  trap 'rm -rf "$SWEEP_OUT"' EXIT
fi
export SWEEP_OUT

# The array's tasks: SWEEP_SHARDS unset, so N comes from SLURM_ARRAY_TASK_COUNT as on Slurm.
for ((k = 1; k <= n; k++)); do
  env -u SWEEP_SHARDS SLURM_ARRAY_JOB_ID=local SLURM_ARRAY_TASK_ID="$k" SLURM_ARRAY_TASK_COUNT="$n" \
    SLURM_ARRAY_TASK_MIN=1 SLURM_ARRAY_TASK_MAX="$n" bash "$here/slurm_sweep.sh" >/dev/null
done
# The merge job, as slurm_submit.sh submits it.
SWEEP_SHARDS=$n bash "$here/slurm_merge.sh" >/dev/null

whole=(sweep "$SWEEP_FILE" --runs "$SWEEP_RUNS" --seed "$SWEEP_SEED" --progress none)
[[ -z ${SWEEP_METHOD:-} ]] || whole+=(--method "$SWEEP_METHOD")
"$CRANE" "${whole[@]}" --out "$SWEEP_OUT/whole" >/dev/null

status=0
for f in runs.csv runs.json hist_max_swing.png hist_residual_swing.png hist_final_error.png; do
  if ! cmp -s "$SWEEP_OUT/merged/$f" "$SWEEP_OUT/whole/$f"; then
    echo "local_array.sh: merged/$f differs from the unsharded sweep's" >&2
    status=1
  fi
done
python3 - "$SWEEP_OUT/merged/summary.json" "$SWEEP_OUT/whole/summary.json" <<'PY' || status=1
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
for s in (a, b):
    s.pop("elapsed_s")
if a != b:
    diff = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
    sys.exit(f"local_array.sh: merged summary.json differs from the unsharded sweep's in {diff}")
PY
if ((status == 0)); then
  echo "local_array.sh: $n shards of $SWEEP_RUNS runs merged equal the unsharded sweep (summary.json but elapsed_s, runs.csv, runs.json, histograms)"
fi
exit "$status"
