#!/usr/bin/env bash
# One shard of a sweep, as one task of a Slurm job array (docs/cluster.md): task K of N runs
#
#   crane sweep $SWEEP_FILE --runs $SWEEP_RUNS --seed $SWEEP_SEED --shard K/N --out $SWEEP_OUT/shard-K
#
# K is SLURM_ARRAY_TASK_ID (the array must be 1-based: --array=1-N) and N is SWEEP_SHARDS, else
# SLURM_ARRAY_TASK_COUNT. Set SWEEP_SHARDS when resubmitting only some tasks (--array=3,7): the
# count is then that of the resubmitted tasks, not N. tools/cluster/slurm_submit.sh submits the
# array and the merge (tools/cluster/slurm_merge.sh) after it; tools/cluster/local_array.sh runs
# both without Slurm.
#
# Environment, with defaults:
#   CRANE          the crane binary                     crane (on PATH)
#   SWEEP_FILE     experiment file                      experiments/sweep.toml
#   SWEEP_RUNS     runs of the whole sweep              10000
#   SWEEP_SEED     seed                                 0
#   SWEEP_METHOD   --method, empty for the file's own   (empty)
#   SWEEP_OUT      shards go to SWEEP_OUT/shard-K       out/sweep-cluster
#   SWEEP_SHARDS   N                                    SLURM_ARRAY_TASK_COUNT
#   SWEEP_PROGRESS crane's --progress (plain: a line every 5 s in the task's log)   plain
#   SWEEP_SCRATCH  write the shard here first and copy it to SWEEP_OUT (for a shared file system
#                  without flock, e.g. Lustre mounted without -o flock)         (unset)
#
#SBATCH --job-name=crane-sweep
#SBATCH --array=1-8
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=crane-sweep-%A_%a.log
set -euo pipefail

die() {
  echo "slurm_sweep.sh: $*" >&2
  exit 2
}
whole() { [[ $1 =~ ^[1-9][0-9]*$ ]]; } # no leading 0: bash would read it as octal

crane=${CRANE:-crane}
file=${SWEEP_FILE:-experiments/sweep.toml}
runs=${SWEEP_RUNS:-10000}
seed=${SWEEP_SEED:-0}
method=${SWEEP_METHOD:-}
out=${SWEEP_OUT:-out/sweep-cluster}
progress=${SWEEP_PROGRESS:-plain}
k=${SLURM_ARRAY_TASK_ID:-}
n=${SWEEP_SHARDS:-${SLURM_ARRAY_TASK_COUNT:-}}

[[ -n $k ]] || die "SLURM_ARRAY_TASK_ID is not set: submit this as a job array (sbatch --array=1-N), or see local_array.sh"
[[ -n $n ]] || die "neither SWEEP_SHARDS nor SLURM_ARRAY_TASK_COUNT is set: how many shards?"
whole "$k" || die "SLURM_ARRAY_TASK_ID='$k' is not a whole number >= 1"
whole "$n" || die "the shard count '$n' (SWEEP_SHARDS or SLURM_ARRAY_TASK_COUNT) is not a whole number >= 1"
((k >= 1 && k <= n)) || die "task $k is not in 1..$n: the array must be --array=1-N with N = $n shards"
# An array reaching past N (--array=1-10 with SWEEP_SHARDS=8) is refused in every task, not only
# in those past N; an array that leaves shards out is the merge's to refuse.
if [[ -n ${SLURM_ARRAY_TASK_MAX:-} ]] && ((SLURM_ARRAY_TASK_MAX > n)); then
  die "the array goes up to ${SLURM_ARRAY_TASK_MAX} but N = $n; submit --array=1-$n"
fi
[[ -f $file ]] || die "$file: no such experiment file (SWEEP_FILE; relative to $(pwd))"
command -v "$crane" >/dev/null || die "$crane: not found (set CRANE to the crane binary)"

args=(sweep "$file" --runs "$runs" --seed "$seed" --shard "$k/$n" --progress "$progress")
[[ -z $method ]] || args+=(--method "$method")

dest=$out/shard-$k
mkdir -p "$out"
if [[ -z ${SWEEP_SCRATCH:-} ]]; then
  "$crane" "${args[@]}" --out "$dest"
else
  tmp=$SWEEP_SCRATCH/crane-shard-$k.$$
  "$crane" "${args[@]}" --out "$tmp"
  # Copied beside the target, then renamed into place: a merge never sees half a shard.
  rm -rf "$dest.copy"
  cp -r "$tmp" "$dest.copy"
  rm -rf "$dest"
  mv "$dest.copy" "$dest"
  rm -rf "$tmp"
fi
