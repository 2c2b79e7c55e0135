"""The user's own loops: their Python controller on our `Plant`, and our `Controller` on their
Python plant. Physics checked on the true state, not numbers copied from a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cranestack as cs

G = 9.81  # [m/s^2], the lab crane's gravity (Table 1)


def pd_move(plant: cs.Plant, distance: float, samples: int):
    """A user's law on the lab crane's x drive [V]: PID on a ramped reference (0.1 m/s), plus a
    little swing-rate feedback; velocity and swing rate by differences of the encoders."""
    kp, kd, ki, ks = 150.0, 30.0, 100.0, 5.0  # [V/m], [V/(m/s)], [V/(m·s)], [V/(rad/s)]
    limit = plant.experiment.command_limit[0]
    ts = plant.ts
    y = plant.measurement
    x0, target = y.x, y.x + distance
    xp, tp, integral = y.x, y.theta_x, 0.0
    states = []
    for k in range(samples):
        ref = min(target, x0 + 0.1 * k * ts)
        v, w = (y.x - xp) / ts, (y.theta_x - tp) / ts
        xp, tp = y.x, y.theta_x
        e = ref - y.x
        integral += e * ts
        u = float(np.clip(kp * e - kd * v + ki * integral + ks * w, -limit, limit))
        y = plant.step([u, 0.0, 0.0])
        states.append(np.asarray(plant.state))
    return target, np.array(states)


@pytest.fixture(scope="module")
def moved():
    plant = cs.Plant(cs.FAST_TOML)
    start = plant.state
    target, states = pd_move(plant, 0.3, 2000)
    return plant, start, target, states


def test_users_pd_law_moves_the_trolley_and_the_swing_decays(moved):
    plant, start, target, states = moved
    names = cs.State.names
    x, th = states[:, names.index("x")], states[:, names.index("theta_x")]
    assert abs(x[-1] - target) < 3e-3
    assert abs(plant.state.vx) < 1e-4
    # Only x was driven: y stays; the rope, at 0 V on the hoist, creeps down under the load.
    assert abs(plant.state.y - start.y) < 1e-3
    assert 0 <= plant.state.l - start.l < 0.01
    peak = np.max(np.abs(th))
    assert peak > math.radians(0.2)  # the move swings the load ...
    assert np.max(np.abs(th[-300:])) < 0.5 * peak  # ... and the swing decays
    assert np.all(np.isfinite(states))


def test_free_swing_after_the_trolley_stops_has_the_pendulum_period(moved):
    plant, _, _, states = moved
    names = cs.State.names
    ts = plant.ts
    x, th, w = (states[:, names.index(n)] for n in ("x", "theta_x", "omega_x"))
    vx = states[:, names.index("vx")]
    # From where the trolley has stopped for good (held by its friction).
    still = np.nonzero(np.abs(vx) > 1e-9)[0]
    first = int(still[-1]) + 1 if still.size else 0
    assert first < len(x) - 400, "the trolley must stop with a few periods to spare"
    th, w = th[first:], w[first:]
    t = (np.arange(len(th)) + first) * ts
    up = np.nonzero((th[:-1] < 0) & (th[1:] >= 0))[0]
    # Upward zero crossings, interpolated within the sample.
    crossings = t[up] + ts * (-th[up]) / (th[up + 1] - th[up])
    assert len(crossings) >= 3
    period = np.mean(np.diff(crossings))
    l = plant.state.l
    assert period == pytest.approx(2 * math.pi * math.sqrt(l / G), rel=0.01)
    # A passive pendulum: its energy per unit mass [J/kg] does not grow.
    energy = 0.5 * (l * w) ** 2 + G * l * (1 - np.cos(th))
    assert energy[-1] <= energy[0] * 1.01
    assert energy[0] > 0


def test_plant_step_advances_ts_and_reset_restarts():
    plant = cs.Plant(cs.FAST_TOML)
    m0, s0 = plant.measurement, plant.state
    assert plant.k == 0 and plant.t == 0.0
    assert plant.command_units == ("V", "V", "V")
    for _ in range(10):
        y = plant.step(cs.Command(5.0, 0.0, 0.0))
    assert plant.k == 10 and plant.t == pytest.approx(10 * plant.ts)
    assert isinstance(y, cs.Measurement)
    assert plant.state.vx > 0 and plant.state.x > s0.x  # +V drives +x
    # The encoders read the true position to their resolution.
    assert abs(y.x - plant.state.x) < 1e-3
    plant.reset()
    assert plant.k == 0 and plant.measurement == m0
    assert np.asarray(plant.state).tolist() == np.asarray(s0).tolist()


class MotorPlant:
    """A user's own crane model: per axis a first-order motor, v' = (K·u − v)/τ, x' = v, and the
    linearised pendulum θ'' = −(g·θ + a)/l on each trolley axis, integrated in 10 substeps."""

    def __init__(self, start, ts, gain=(0.02, 0.02, 0.005), tau=0.05):
        self.q = np.array(start, dtype=float)  # x, y, l [m]
        self.v = np.zeros(3)  # [m/s]
        self.th = np.zeros(2)  # [rad]
        self.w = np.zeros(2)  # [rad/s]
        self.ts, self.gain, self.tau = ts, np.array(gain), tau  # [s], [m/s per V], [s]

    def measurement(self):
        return np.concatenate([self.q, self.th])

    def step(self, u):
        h = self.ts / 10
        for _ in range(10):
            a = (self.gain * np.asarray(u) - self.v) / self.tau
            self.v += h * a
            self.q += h * self.v
            self.w += h * (-(G * self.th + a[:2]) / self.q[2])
            self.th += h * self.w
        return self.measurement()


def test_our_controller_drives_a_users_own_plant_toward_the_target():
    ctrl = cs.Controller(cs.FAST_TOML, method="zvd-damped")
    ours = cs.Plant(ctrl.experiment).state
    plant = MotorPlant([ours.x, ours.y, ours.l], ctrl.ts)
    limit = np.array(ctrl.experiment.command_limit)
    y = plant.measurement()
    start = y[:2].copy()
    commands_, xy_ = [], []
    while ctrl.move_index <= 1:  # the first move and its dwell
        u = np.asarray(ctrl.step(y))
        if ctrl.move_index > 1:
            break
        tel = ctrl.telemetry()
        target = np.array([tel["x_nom"], tel["y_nom"]])
        commands_.append(u)
        y = plant.step(u)
        xy_.append(y[:2].copy())
    commands, xy = np.array(commands_), np.array(xy_)
    assert np.all(np.isfinite(commands))
    assert np.all(np.abs(commands) <= limit)
    assert ctrl.fault is None
    assert np.linalg.norm(target - start) > 0.1
    # Toward the target, and there to a centimetre on a model the controller was not designed for.
    assert np.linalg.norm(xy[-1] - target) < 0.01
    d = np.linalg.norm(xy - target, axis=1)
    assert d[-1] < 0.05 * d[0]
    assert np.max(np.abs(plant.th)) < math.radians(5)
