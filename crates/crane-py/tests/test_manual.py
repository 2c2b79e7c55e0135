"""Manual operation from Python: a Controller driven by a live stick against the simulated crane."""

import math

import pytest

import cranestack as cs


def drive(suppression: bool, method: str = "zvd-damped"):
    # A 2 m runway: the lab rig's 0.72 m is too short to brake from full speed, shaped.
    # The file's move is not run: a manual Controller starts where it starts, on its stick.
    src = "[trajectory]\nstart = [0.05, 0.3, 0.3]\nmoves = [{ to = [0.3, 0.3] }]\n[workspace]\nx = { min = 0.0, max = 2.0 }\n"
    ctrl = cs.Controller(src, method=method, manual=True)
    plant = cs.Plant(src)
    y = plant.measurement
    for k in range(1600):
        t = k * ctrl.ts
        ctrl.set_stick((1.0 if 0.5 <= t < 3.5 else 0.0, 0.0, 0.0), suppression)
        y = plant.step(ctrl.step(y, truth=plant))
    return ctrl.metrics(truth=plant), plant


def test_a_live_stick_drives_the_trolley_and_the_load_comes_still_after_a_release():
    on, plant = drive(True)
    assert on["outcome"] == "completed" and on["fault"] is None
    m = on["manual"]
    assert m["releases"] == 1
    period = 2 * math.pi * math.sqrt(0.3 / 9.81)
    # The shaped brake: v/a (1.5 s) plus the ZVD's period, and v²/(2a) + v·T/2 of travel.
    assert m["release_to_still_s"][0] <= 1.5 + period + 0.1
    assert abs(m["release_travel_m"][0] - (0.3**2 / 0.4 + 0.3 * period / 2)) < 0.01
    assert plant.state.x > 0.72  # it went along x, past the lab rig's length (0.72 m)

    off, _ = drive(False)
    # Without suppression the load swings on after the brake: later still, larger swing.
    still_off = off["manual"]["release_to_still_s"][0]
    assert still_off is None or still_off > m["release_to_still_s"][0] + period
    assert off["max_swing_deg"]["x"] > on["max_swing_deg"]["x"] + 0.5


def test_set_stick_needs_a_manual_controller_and_a_stick_in_range():
    with pytest.raises(ValueError, match="manual=True"):
        cs.Controller(cs.FAST_TOML).set_stick((1.0, 0.0, 0.0))
    ctrl = cs.Controller(cs.FAST_TOML, manual=True)
    for bad in [(1.5, 0.0, 0.0), (0.0, float("nan"), 0.0), (1.0, 0.0)]:
        with pytest.raises(ValueError, match="stick"):
            ctrl.set_stick(bad)
    with pytest.raises(cs.SimulationError, match="manual mode"):
        cs.Controller(cs.FAST_TOML, method="mpc", manual=True)
