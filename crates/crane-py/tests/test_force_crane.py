"""A force-driven crane of another size, described by keywords alone: designed gains, a run and a
`Controller` stepped on it. The example `examples/python/force_crane.py` runs the same."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

import cranestack as cs
from conftest import EXAMPLES


def load_example():
    spec = importlib.util.spec_from_file_location("force_crane", EXAMPLES / "force_crane.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def example():
    return load_example()


@pytest.fixture(scope="module")
def designed(example):
    limit = {"command_limit": example.COMMAND_LIMIT}
    d = cs.design(controller=limit, **example.CRANE)
    return dict(d["controller"], method="zvd", **limit), d


def test_design_gives_gains_for_the_crane_described(designed, example):
    controller, d = designed
    assert set(d) >= {"toml", "report", "poles", "margins", "rope", "controller"}
    # Designed for the plan's ropes, between the 11 m lift and the 12 m rope.
    assert 11.0 <= d["rope"] <= 12.0
    for axis in "xyl":
        kp, kd = controller[axis]["feedback"]
        assert kp > 0 and kd > 0
    # The swing gain is for the rope's pendulum: k = 2ζ·sqrt(g·l) in (39)'s units [m/s per rad/s].
    assert controller["swing_gain"][0] == pytest.approx(2 * 0.07 * math.sqrt(9.81 * d["rope"]), rel=0.05)
    for poles, _observer in d["poles"]:
        assert all(p < 0 for p in poles)


def test_run_of_the_keyword_crane_completes_with_small_error(designed, example):
    controller, _ = designed
    r = cs.run(controller=controller, **example.CRANE)
    assert r.completed
    assert r.command_units == ("N", "N", "N")
    assert all(v < 5.0 for v in r.metrics["final_error_mm"].values())  # [mm] on 16 m of travel
    assert max(r.metrics["residual_swing_deg"].values()) < 0.5
    limit = np.array(example.COMMAND_LIMIT)
    u = np.stack([r.log["u_x"], r.log["u_y"], r.log["u_l"]], axis=1)
    assert np.all(np.abs(u) <= limit)
    # Holding a 4 t load on the hoist takes about its weight [N].
    assert np.median(np.abs(r.log["u_l"])) == pytest.approx(4000.0 * 9.81, rel=0.1)


def test_controller_of_the_keyword_crane_steps_to_the_target(designed, example):
    controller, _ = designed
    ctrl = cs.Controller(controller=controller, **example.CRANE)
    plant = cs.Plant(ctrl.experiment)
    y = plant.measurement
    while not ctrl.done:
        y = plant.step(ctrl.step(y, truth=plant))
    target = example.CRANE["trajectory"]["moves"][-1]["to"]
    assert (plant.state.x, plant.state.y) == pytest.approx(tuple(target), abs=5e-3)
    assert ctrl.metrics(truth=plant) == cs.run(controller=controller, **example.CRANE).metrics


def test_force_crane_example_runs_and_prints_the_metrics(example, capsys):
    metrics = example.main()
    out = capsys.readouterr().out
    assert metrics["outcome"] == "completed"
    assert "final_error_mm" in out and "command_unit" in out
