#!/usr/bin/env bash
# The merge of a sharded sweep's N shards (docs/cluster.md), a Slurm job submitted after the
# array (tools/cluster/slurm_submit.sh: --dependency=afterok:ARRAY_JOB):
#
#   crane sweep merge $SWEEP_OUT/shard-1 ... $SWEEP_OUT/shard-N --out $SWEEP_OUT/merged
#
# The shards are named 1..N, not globbed, so a stale shard-K of an earlier, larger N is not
# picked up. crane refuses (exit 2, naming what differs) a missing or doubled shard, shards of
# another file, ranges, method, seed, --runs or crane version, and a shard cut short.
#
# Environment, with defaults:
#   CRANE          the crane binary                     crane (on PATH)
#   SWEEP_OUT      the shards' parent directory         out/sweep-cluster
#   SWEEP_SHARDS   N                                    (required)
#   SWEEP_MERGED   output directory                     SWEEP_OUT/merged
#
#SBATCH --job-name=crane-sweep-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=crane-sweep-merge-%j.log
set -euo pipefail

die() {
  echo "slurm_merge.sh: $*" >&2
  exit 2
}

crane=${CRANE:-crane}
out=${SWEEP_OUT:-out/sweep-cluster}
n=${SWEEP_SHARDS:-}
merged=${SWEEP_MERGED:-$out/merged}

[[ -n $n ]] || die "SWEEP_SHARDS is not set: how many shards to merge?"
[[ $n =~ ^[1-9][0-9]*$ ]] || die "SWEEP_SHARDS='$n' is not a whole number >= 1"
[[ -d $out ]] || die "$out: no such directory (SWEEP_OUT, relative to $(pwd))"
command -v "$crane" >/dev/null || die "$crane: not found (set CRANE to the crane binary)"

dirs=()
for ((k = 1; k <= n; k++)); do
  dirs+=("$out/shard-$k")
done
"$crane" sweep merge "${dirs[@]}" --out "$merged"
