"""A robustness sweep split into shards that run as independent Dask tasks, merged exactly into
the sweep one process would give (every row, every statistic).

    python examples/python/dask_sweep.py [--runs 200] [--shards 4] [--seed 0] [--workers 2]

`LocalCluster` runs on this machine; the same `client.map` runs on Slurm or Kubernetes through
Dask's deployers (dask-jobqueue, dask-kubernetes): only the cluster line changes.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Dict, List

import cranestack as cs

SWEEP = str(Path(__file__).resolve().parents[2] / "experiments" / "sweep.toml")


def shard(path: str, runs: int, seed: int, k: int, n: int) -> cs.SweepResult:
    """The k-th of n shards (1-based) of the sweep: a task of its own, on any worker."""
    return cs.sweep(path, runs=runs, seed=seed, shard=(k, n), progress=False)


def distributed_sweep(path: str, runs: int, seed: int, shards: int, workers: int = 2) -> cs.SweepResult:
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, processes=True, threads_per_worker=1)  # type: ignore[no-untyped-call]
    with cluster, Client(cluster) as client:  # type: ignore[no-untyped-call]
        ks = list(range(1, shards + 1))
        futures = client.map(shard, [path] * shards, [runs] * shards, [seed] * shards, ks, [shards] * shards, pure=False)
        parts: List[cs.SweepResult] = client.gather(futures)
    return cs.merge(parts)


def main(argv: Any = None) -> Dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--experiment", default=SWEEP)
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--shards", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    a = p.parse_args(argv)
    merged = distributed_sweep(a.experiment, a.runs, a.seed, a.shards, a.workers)
    s = merged.summary
    print(f"{s['runs_done']} of {s['runs_requested']} runs in {a.shards} shards on {a.workers} workers")
    for k in ("max_swing_deg", "residual_swing_deg", "final_error_mm"):
        print(f"{k:>20}: median {s[k]['median']:.4g}, p95 {s[k]['p95']:.4g}, worst {s[k]['worst']:.4g}")
    return s


if __name__ == "__main__":
    main()
