"""`sweep`: the summary and the runs `crane sweep` writes; run i from (seed, i) alone; Ctrl-C."""

from __future__ import annotations

import json
import signal
import threading
import warnings

import numpy as np
import pytest

import cranestack as cs
from conftest import EXPERIMENTS, assert_tables_equal, read_csv, run_cli

SWEEP = EXPERIMENTS / "sweep.toml"
RUNS = 12


@pytest.fixture(scope="module")
def small() -> cs.SweepResult:
    return cs.sweep(SWEEP, runs=RUNS, progress=False)


def without_elapsed(summary):
    return {k: v for k, v in summary.items() if k != "elapsed_s"}


def test_summary_equals_crane_sweep_json(small, crane_cli, tmp_path):
    p = run_cli(crane_cli, "sweep", str(SWEEP), "--runs", str(RUNS), "--json", "--out", str(tmp_path / "s"))
    cli = json.loads(p.stdout)
    assert without_elapsed(small.summary) == without_elapsed(cli)
    assert small.summary["runs_done"] == small.summary["runs_requested"] == RUNS
    assert small.interrupted is False and small.summary["interrupted"] is False
    # runs.csv, read back with pandas, is the same table.
    text = [c for c, v in small.runs.items() if v.dtype == object]
    df = read_csv(tmp_path / "s" / "runs.csv", dtype={c: str for c in text}, keep_default_na=False)
    assert list(df.columns) == list(small.runs)
    csv = {c: df[c].to_numpy(small.runs[c].dtype) for c in df.columns}
    assert_tables_equal(csv, small.runs)


def test_runs_table_has_a_row_per_run_with_units(small):
    assert small.runs["index"].tolist() == list(range(RUNS))
    u = {c.name: c.unit for c in small.columns}
    assert (u["load_mass"], u["max_swing_deg"], u["final_error_mm"]) == ("kg", "deg", "mm")
    lo, hi = 0.6, 1.0  # sweep.toml's load_mass range [kg]
    assert np.all((small.runs["load_mass"] >= lo) & (small.runs["load_mass"] <= hi))
    assert len(set(small.runs["load_mass"].tolist())) == RUNS  # each run draws its own crane
    df = small.to_pandas()
    assert len(df) == RUNS


def test_run_i_depends_on_seed_and_i_alone(small):
    again = cs.sweep(SWEEP, runs=RUNS, progress=False)
    assert_tables_equal(again.runs, small.runs)
    # The same runs in a shard (the second of three: runs 4..7) are the same rows.
    part = cs.sweep(SWEEP, runs=RUNS, shard=(2, 3), progress=False)
    idx = part.runs["index"].tolist()
    assert 0 < len(idx) < RUNS
    rows = {name: col[idx] for name, col in small.runs.items()}
    assert_tables_equal(part.runs, rows)
    # Another seed draws other cranes.
    other = cs.sweep(SWEEP, runs=RUNS, seed=1, progress=False)
    assert other.summary["seed"] == 1
    assert not np.array_equal(other.runs["load_mass"], small.runs["load_mass"])


def test_ctrl_c_stops_the_sweep_and_keeps_the_finished_runs():
    requested = 5000  # minutes of work on two cores: still running when Ctrl-C comes
    timer = threading.Timer(0.3, lambda: signal.raise_signal(signal.SIGINT))
    timer.start()
    try:
        with pytest.warns(RuntimeWarning, match="interrupted"):
            s = cs.sweep(SWEEP, runs=requested, progress=False)
    finally:
        timer.cancel()
    assert s.interrupted and s.summary["interrupted"] is True
    done = s.summary["runs_done"]
    assert 0 < done < requested
    assert s.summary["runs_requested"] == requested
    assert len(s.runs["index"]) == done
    # The rows kept are whole runs: each the run a sweep of just that run gives.
    idx = sorted(s.runs["index"].tolist())
    assert len(set(idx)) == done and all(0 <= i < requested for i in idx)
    assert np.all(np.isfinite(s.runs["max_swing_deg"]))
    # Run i draws from (seed, i) alone, not from the run count: the first runs kept are the
    # first runs of a small sweep.
    head = [i for i in idx if i < 4]
    if head:
        ref = cs.sweep(SWEEP, runs=4, progress=False)
        rows = [int(np.nonzero(s.runs["index"] == i)[0][0]) for i in head]
        assert_tables_equal(
            {n: c[rows] for n, c in s.runs.items()}, {n: c[head] for n, c in ref.runs.items()}
        )


def test_sweep_refuses_zero_runs():
    with pytest.raises(ValueError, match="runs"):
        cs.sweep(SWEEP, runs=0, progress=False)


needs_merge = pytest.mark.skipif(
    not hasattr(cs._native, "merge_sweeps"), reason="cs.merge needs _native.merge_sweeps, not wired yet"
)


@needs_merge
def test_shards_in_any_order_merge_into_the_whole_sweep(small):
    parts = [cs.sweep(SWEEP, runs=RUNS, shard=(k, 3), progress=False) for k in (3, 1, 2)]
    assert sum(p.summary["runs_done"] for p in parts) == RUNS
    merged = cs.merge(parts)
    assert merged.shard is None and not merged.interrupted
    assert without_elapsed(merged.summary) == without_elapsed(small.summary)
    assert_tables_equal(merged.runs, small.runs)


@needs_merge
def test_merge_refuses_a_missing_a_repeated_or_a_foreign_shard(small):
    a, b, c = (cs.sweep(SWEEP, runs=RUNS, shard=(k, 3), progress=False) for k in (1, 2, 3))
    with pytest.raises(ValueError, match="missing"):
        cs.merge([a, b])
    with pytest.raises(ValueError, match="twice"):
        cs.merge([a, a, b, c])
    with pytest.raises(ValueError, match="seed"):
        cs.merge([a, b, cs.sweep(SWEEP, runs=RUNS, seed=1, shard=(3, 3), progress=False)])
    with pytest.raises(ValueError, match="runs"):
        cs.merge([a, b, cs.sweep(SWEEP, runs=RUNS + 1, shard=(3, 3), progress=False)])
    with pytest.raises(ValueError, match="shard"):
        cs.merge([small])
