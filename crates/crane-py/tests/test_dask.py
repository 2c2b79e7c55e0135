"""The Dask example: a sweep's shards on a `LocalCluster` of two worker processes, merged, equal
the sweep run in one process."""

from __future__ import annotations

import importlib.util

import pytest

import cranestack as cs
from conftest import EXAMPLES, EXPERIMENTS, assert_tables_equal

pytest.importorskip("dask.distributed")


def load_example():
    spec = importlib.util.spec_from_file_location("dask_sweep", EXAMPLES / "dask_sweep.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.skipif(not hasattr(cs._native, "merge_sweeps"), reason="cs.merge needs _native.merge_sweeps, not wired yet")
def test_dask_shards_merge_into_the_one_process_sweep():
    ex = load_example()
    runs, seed, shards = 24, 3, 3
    merged = ex.distributed_sweep(str(EXPERIMENTS / "sweep.toml"), runs, seed, shards, workers=2)
    whole = cs.sweep(EXPERIMENTS / "sweep.toml", runs=runs, seed=seed, progress=False)
    strip = lambda s: {k: v for k, v in s.items() if k != "elapsed_s"}  # noqa: E731
    assert strip(merged.summary) == strip(whole.summary)
    assert merged.summary["runs_done"] == runs and not merged.interrupted
    assert_tables_equal(merged.runs, whole.runs)


def test_shards_pickle_as_dask_ships_them():
    import pickle

    part = cs.sweep(EXPERIMENTS / "sweep.toml", runs=6, shard=(2, 2), progress=False)
    back = pickle.loads(pickle.dumps(part))
    assert back.summary == part.summary and back.shard == part.shard
    assert_tables_equal(back.runs, part.runs)
    exp = cs.experiment(EXPERIMENTS / "sweep.toml")
    again = pickle.loads(pickle.dumps(exp))
    assert again.toml == exp.toml and again.name == exp.name
