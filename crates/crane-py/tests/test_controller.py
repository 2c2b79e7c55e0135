"""`Controller` stepped from Python against `Plant`: every method, the loop that reproduces
`crane run` bit for bit, new moves, stops, reset, telemetry and the values that cross the loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cranestack as cs
from conftest import EXPERIMENTS, assert_tables_equal

FAST = EXPERIMENTS / "fast.toml"
GANTRY = EXPERIMENTS / "gantry.toml"
# Methods whose step costs milliseconds (a QP every sample) are stepped over the first move only.
SLOW = {"mpc": 1500}


def close_loop(ctrl: cs.Controller, plant: cs.Plant, samples: int | None = None):
    """The user's loop, as the README gives it; the commands and, per move, the true state at
    its last sample and the planned target there (the nominal reference of the telemetry)."""
    y = plant.measurement
    commands = []
    ends = {}
    while not ctrl.done and (samples is None or ctrl.k < samples):
        u = ctrl.step(y, truth=plant)
        commands.append(np.asarray(u))
        y = plant.step(u)
        tel = ctrl.telemetry()
        s = plant.state
        ends[ctrl.move_index] = ((s.x, s.y, s.l), (tel["x_nom"], tel["y_nom"], tel["l_nom"]))
    return np.array(commands), ends


@pytest.mark.parametrize("method", list(cs.methods()))
def test_every_method_steps_the_plant_within_its_limits(method):
    ctrl = cs.Controller(FAST, method=method)
    plant = cs.Plant(ctrl.experiment)
    assert ctrl.method == method
    u, ends = close_loop(ctrl, plant, SLOW.get(method))
    limit = np.array(ctrl.experiment.command_limit)
    assert u.shape == (ctrl.k, 3)
    assert np.all(np.isfinite(u))
    assert np.all(np.abs(u) <= limit + 1e-12)
    assert ctrl.fault is None
    s = plant.state
    assert all(math.isfinite(v) for v in s)
    if method == "zero":
        assert np.all(u == 0.0)
        return
    assert np.any(u != 0.0)
    metrics = ctrl.metrics(truth=plant)
    if metrics["outcome"] == "completed":
        assert metrics["moves_arrived"] == metrics["moves_planned"] > 0
        for move, (where, target) in ends.items():
            if move == 0:
                continue
            # Each move's end (its dwell's last sample): the trolley at the planned target.
            np.testing.assert_allclose(where, target, atol=3e-3, err_msg=f"move {move}")
    else:
        assert SLOW.get(method), metrics["outcome"]
        # Stepped over the first move only: it got there.
        where, target = ends[1]
        np.testing.assert_allclose(where, target, atol=3e-3)


def stepped(source, method=None):
    ctrl = cs.Controller(source, method=method, log=True)
    plant = cs.Plant(ctrl.experiment)
    y = plant.measurement
    while not ctrl.done:
        u = ctrl.step(y, truth=plant)
        y = plant.step(u)
    return ctrl, plant


@pytest.mark.parametrize(
    "source, method", [(FAST, "III"), (FAST, "zvd-damped"), (GANTRY, None)], ids=["fast-III", "fast-zvd-damped", "gantry"]
)
def test_python_loop_reproduces_crane_run_exactly(source, method):
    ctrl, plant = stepped(source, method)
    r = cs.run(source, method=method)
    assert ctrl.metrics(truth=plant) == r.metrics
    mine = ctrl.result(truth=plant)
    assert ctrl.k == len(r.log["t"])
    assert [c.name for c in mine.columns] == [c.name for c in r.columns]
    assert_tables_equal(mine.log, r.log)
    assert mine.events == r.events
    assert mine.load_final == r.load_final


def test_gantry_runs_force_drives_in_newtons():
    ctrl = cs.Controller(GANTRY)
    assert ctrl.command_units == ("N", "N", "N")
    assert cs.Plant(GANTRY).command_units == ("N", "N", "N")


def fresh(method="zvd-damped"):
    ctrl = cs.Controller(cs.FAST_TOML, method=method)
    return ctrl, cs.Plant(ctrl.experiment)


def test_plan_gives_new_moves_from_where_the_crane_is():
    ctrl, plant = fresh()
    start = plant.state
    first = [{"to": [0.3, 0.2]}]
    ctrl.plan(first)
    close_loop(ctrl, plant)
    m = ctrl.metrics(truth=plant)
    assert m["outcome"] == "completed" and m["moves_planned"] == 1
    assert (plant.state.x, plant.state.y) == pytest.approx((0.3, 0.2), abs=2e-3)
    assert plant.state.l == pytest.approx(start.l, abs=2e-3)
    # A second plan starts from the last measurement; the records start again with it.
    ctrl.plan([{"to": [0.6, 0.7], "dwell": 1.0}, {"to": [0.1, 0.6]}])
    assert ctrl.k == 0 and not ctrl.done
    close_loop(ctrl, plant)
    m = ctrl.metrics(truth=plant)
    assert m["outcome"] == "completed" and m["moves_planned"] == 2
    assert (plant.state.x, plant.state.y) == pytest.approx((0.1, 0.6), abs=2e-3)


def test_plan_outside_the_workspace_is_refused_naming_the_key():
    ctrl, _ = fresh()
    with pytest.raises(cs.ExperimentError) as e:
        ctrl.plan([{"to": [50.0, 0.2]}])
    assert "trajectory" in (e.value.key or "")


def test_request_stop_brakes_to_rest_short_of_the_target():
    ctrl, plant = fresh()
    y = plant.measurement
    while ctrl.zone != "constant_velocity":
        y = plant.step(ctrl.step(y, truth=plant))
    moving = plant.state
    assert math.hypot(moving.vx, moving.vy) > 0.05
    ctrl.request_stop()
    while not ctrl.done:
        y = plant.step(ctrl.step(y, truth=plant))
    f = ctrl.fault
    assert f is not None and f["kind"] == "stop_requested"
    assert f["t"] == pytest.approx(f["sample"] * ctrl.ts)
    assert ctrl.finished
    s = plant.state
    assert abs(s.vx) < 1e-3 and abs(s.vy) < 1e-3 and abs(s.vl) < 1e-3
    # At rest where it braked, not at the target (0.5, 0.5).
    assert moving.x < s.x < 0.5 - 0.05
    assert ctrl.metrics(truth=plant)["outcome"] == "stopped"


def test_reset_gives_the_commands_of_a_fresh_controller():
    ctrl, plant = fresh()
    y = plant.measurement
    for _ in range(250):
        y = plant.step(ctrl.step(y, truth=plant))
    ctrl.reset()
    assert ctrl.k == 0 and ctrl.fault is None
    plant.reset()
    assert plant.k == 0
    other, other_plant = fresh()
    y = plant.measurement
    for _ in range(400):
        u = ctrl.step(y, truth=plant)
        assert u == other.step(y, truth=other_plant)
        y = plant.step(u)
        other_plant.step(u)


def test_telemetry_keys_are_the_signals():
    ctrl, plant = fresh()
    ctrl.step(plant.measurement, truth=plant)
    tel = ctrl.telemetry()
    sig = ctrl.signals()
    assert list(tel) == [name for name, _, _ in sig]
    units = {name: unit for name, unit, _ in sig}
    assert units["x_nom"] == "m" and units["theta_x_hat"] == "rad"
    assert all(doc for _, _, doc in sig)
    # The log's method columns are these signals.
    r = cs.run(cs.FAST_TOML, method="zvd-damped", trajectory={"repetitions": 1})
    assert set(tel) <= set(r.log)


def test_measurement_command_and_state_read_as_sequences_and_arrays():
    m = cs.Measurement(0.1, 0.2, 0.3, 0.01, -0.02)
    assert list(m) == m.tolist() == [0.1, 0.2, 0.3, 0.01, -0.02]
    assert (m.x, m.y, m.l, m.theta_x, m.theta_y, m.stale) == (0.1, 0.2, 0.3, 0.01, -0.02, 0)
    assert len(m) == 5 and m[-1] == -0.02
    a = np.asarray(m)
    assert a.dtype == np.float64 and a.shape == (5,)
    assert np.asarray(m, dtype=np.float32).dtype == np.float32
    with pytest.raises(IndexError):
        m[5]
    assert m == cs.Measurement(*m)
    c = cs.Command(1.0, -2.0, 3.0)
    assert (c.x, c.y, c.l) == tuple(c) == (1.0, -2.0, 3.0)
    assert np.asarray(c).tolist() == [1.0, -2.0, 3.0]
    assert c == cs.Command(1.0, -2.0, 3.0) and c != cs.Command(1.0, -2.0, 3.5)
    s = cs.State(0.1, 0.2, 0.5, theta_x=0.1)
    assert len(s) == len(cs.State.names) == 10
    assert dict(zip(cs.State.names, s))["theta_x"] == 0.1
    # The load hangs a rope below the trolley, swung by θx.
    lx, ly, lz = s.load_position
    assert math.hypot(lx - s.x, ly - s.y, lz) == pytest.approx(s.l)
    assert lx > s.x and lz < 0


def test_step_takes_a_measurement_a_list_or_a_numpy_row_alike():
    plant = cs.Plant(cs.FAST_TOML)
    ms = []
    y = plant.measurement
    for _ in range(200):
        ms.append(y)
        y = plant.step([0.5, 0.3, 0.0])
    outs = []
    for form in (lambda m: m, lambda m: m.tolist(), lambda m: np.asarray(m), lambda m: tuple(m)):
        ctrl = cs.Controller(cs.FAST_TOML, method="zvd-damped")
        outs.append([ctrl.step(form(m)).tolist() for m in ms])
    assert all(o == outs[0] for o in outs[1:])


def test_a_nan_reading_latches_a_fault_and_the_commands_stay_finite():
    ctrl, plant = fresh()
    y = plant.measurement
    for _ in range(100):
        y = plant.step(ctrl.step(y, truth=plant))
    u = ctrl.step([float("nan"), y.y, y.l, y.theta_x, y.theta_y], truth=plant)
    assert all(math.isfinite(v) for v in u)
    assert u.x == 0.0  # the x drive no longer trusts its encoder
    f = ctrl.fault
    assert f is not None and (f["kind"], f["channel"], f["sample"]) == ("non_finite", "x", 100)
    assert ctrl.telemetry()["distrusted"] & 1
