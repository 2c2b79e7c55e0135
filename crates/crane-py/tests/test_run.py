"""`run` and `compare`: the metrics and the log `crane run` writes, in memory."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cranestack as cs
from conftest import EXPERIMENTS, assert_tables_equal, read_csv

FAST = EXPERIMENTS / "fast.toml"
# Measured wall-clock figures, if a run reports any, differ between two runs of the same crane.
TIMED = {"solve_time_us"}


@pytest.fixture(scope="module")
def fast_iii() -> cs.Result:
    return cs.run(FAST, method="III")


def test_metrics_have_the_keys_and_values_of_crane_run_json(fast_iii, cli_fast):
    cli = cli_fast["III"]["json"]
    assert list(fast_iii.metrics) == list(cli)
    for k in cli:
        if k not in TIMED:
            assert fast_iii.metrics[k] == cli[k], k
    assert fast_iii.metrics["method"] == fast_iii.method == "III"


def test_log_has_one_row_per_sample_at_k_ts(fast_iii):
    ts = cs.experiment(FAST).ts
    n = len(fast_iii.log["t"])
    assert n > 1
    assert all(len(v) == n for v in fast_iii.log.values())
    k = np.arange(n)
    # t = k·Ts, as the runtime computes it (k as f64 times Ts).
    np.testing.assert_array_equal(fast_iii.log["t"], k * ts)
    assert fast_iii.metrics["duration_s"] == pytest.approx(fast_iii.log["t"][-1])


def test_columns_carry_the_schema_units_and_descriptions(fast_iii, cli_fast):
    schema = json.loads((cli_fast["III"]["dir"] / "log.json").read_text())["schema"]["fields"]
    assert [c.name for c in fast_iii.columns] == [f["name"] for f in schema]
    for c, f in zip(fast_iii.columns, schema):
        assert (c.unit, c.description) == (f["unit"], f["description"]), c.name
    u = fast_iii.units
    assert (u["t"], u["x"], u["theta_x"], u["vx"], u["omega_y"]) == ("s", "m", "rad", "m/s", "rad/s")
    assert u["u_x"] == fast_iii.command_units[0] == "V"
    assert fast_iii.log["x"].dtype == np.float64
    assert fast_iii.log["zone"].dtype == object


def test_to_pandas_round_trips_the_log(fast_iii):
    pytest.importorskip("pandas")
    df = fast_iii.to_pandas()
    assert list(df.columns) == [c.name for c in fast_iii.columns]
    assert df.attrs["units"] == fast_iii.units
    assert_tables_equal({c: df[c].to_numpy() for c in df.columns}, fast_iii.log)


@pytest.mark.parametrize("method", ["III", "zvd-damped"])
def test_log_equals_the_cli_log_csv_bit_for_bit(method, cli_fast, fast_iii):
    r = fast_iii if method == "III" else cs.run(FAST, method=method)
    df = read_csv(cli_fast[method]["dir"] / "log.csv")
    assert list(df.columns) == list(r.log)
    csv = {}
    for c in df.columns:
        v = df[c].to_numpy()
        csv[c] = v.astype(np.float64) if r.log[c].dtype == np.float64 else v
    assert_tables_equal(csv, r.log)
    cli = cli_fast[method]["json"]
    assert {k: v for k, v in r.metrics.items() if k not in TIMED} == {k: v for k, v in cli.items() if k not in TIMED}


def test_events_end_with_the_load_where_load_final_says(fast_iii):
    t, kind, detail = fast_iii.events[-1]
    assert kind == "end"
    assert t == pytest.approx(len(fast_iii.log["t"]) * cs.experiment(FAST).ts)
    # The final load position lies below the trolley by about the rope.
    x, y, z = fast_iii.load_final
    assert z < 0 and abs(z) == pytest.approx(fast_iii.log["l"][-1], abs=0.01)


def test_compare_gives_each_method_the_metrics_of_its_own_run():
    methods = ["I", "III", "zvd-damped"]
    results = cs.compare(FAST, methods=methods)
    assert list(results) == methods
    for m, r in results.items():
        alone = cs.run(FAST, method=m)
        assert r.method == m
        assert {k: v for k, v in r.metrics.items() if k not in TIMED} == {
            k: v for k, v in alone.metrics.items() if k not in TIMED
        }
        np.testing.assert_array_equal(r.log["u_x"], alone.log["u_x"])


def test_compare_by_default_runs_the_papers_three_and_the_compared_methods():
    default = list(cs._native.compared_methods())
    assert default[:3] == ["I", "II", "III"]
    assert "zero" not in default
    assert set(default) <= set(cs.methods())
    results = cs.compare(cs.FAST_TOML, trajectory={"repetitions": 1})
    assert list(results) == default
    assert all(r.completed for r in results.values())
