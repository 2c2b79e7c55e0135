#!/usr/bin/env bash
# Submits a sharded sweep to Slurm (docs/cluster.md): the job array of SWEEP_SHARDS tasks
# (tools/cluster/slurm_sweep.sh) and the merge (tools/cluster/slurm_merge.sh), which starts only
# if every task succeeded (--dependency=afterok). Prints the two job ids.
#
#   SWEEP_SHARDS=50 SWEEP_RUNS=100000 tools/cluster/slurm_submit.sh [SBATCH OPTIONS...]
#
# Options after the script's name go to both sbatch calls (e.g. --partition=short, --account=X).
# The jobs run in the current directory (sbatch's default), so SWEEP_FILE and SWEEP_OUT relative
# to it must be on a file system every node sees. Environment as in slurm_sweep.sh, plus:
#   SWEEP_SHARDS   N, the tasks of the array              8
#   SWEEP_THROTTLE at most this many tasks at once (--array=1-N%T)  (no limit)
#   CRANE_SBATCH   the sbatch command                     sbatch
set -euo pipefail

die() {
  echo "slurm_submit.sh: $*" >&2
  exit 2
}

here=$(cd "$(dirname "$0")" && pwd)
sbatch=${CRANE_SBATCH:-sbatch}
n=${SWEEP_SHARDS:-8}
if ! [[ $n =~ ^[1-9][0-9]*$ ]] || ((n > 10000)); then
  die "SWEEP_SHARDS='$n' must be a whole number in [1, 10000]"
fi
command -v "$sbatch" >/dev/null || die "$sbatch: not found; is this a Slurm login node? (tools/cluster/local_array.sh runs the same steps here)"
file=${SWEEP_FILE:-experiments/sweep.toml}
[[ -f $file ]] || die "$file: no such experiment file (SWEEP_FILE; relative to $(pwd))"

array=1-$n
[[ -z ${SWEEP_THROTTLE:-} ]] || array+=%$SWEEP_THROTTLE
export SWEEP_SHARDS=$n
# --export=ALL: the tasks see SWEEP_* and CRANE as set here.
array_job=$("$sbatch" --parsable --export=ALL --array="$array" "$@" "$here/slurm_sweep.sh")
array_job=${array_job%%;*} # --parsable prints JOBID or JOBID;CLUSTER
[[ $array_job =~ ^[0-9]+$ ]] || die "sbatch printed '$array_job', not a job id"
merge_job=$("$sbatch" --parsable --export=ALL --dependency=afterok:"$array_job" "$@" "$here/slurm_merge.sh")
merge_job=${merge_job%%;*}
echo "array job $array_job ($n shards into ${SWEEP_OUT:-out/sweep-cluster}/shard-K), merge job $merge_job (into ${SWEEP_MERGED:-${SWEEP_OUT:-out/sweep-cluster}/merged})"
