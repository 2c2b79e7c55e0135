"""Benchmark (not a test): the cost of `Controller.step` called from Python above the Rust step,
and a sweep from Python against `crane sweep`.

    python crates/crane-py/bench/bench_step.py [N]      # N sweep runs, default 2000

The step: the measurements of a fast.toml zvd-damped run are recorded, then a fresh controller
steps through them (a) in Rust alone (`_step_rust`, the same records), (b) from Python with
`Measurement` objects, (c) with lists, (d) with NumPy rows; best of 5, per call.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, List

import numpy as np

import cranestack as cs

ROOT = Path(__file__).resolve().parents[3]
FAST = ROOT / "experiments" / "fast.toml"
SWEEP = ROOT / "experiments" / "sweep.toml"
METHOD = "zvd-damped"
REPEAT = 5


def recorded() -> List[List[float]]:
    r = cs.run(FAST, method=METHOD)
    cols = ["x_meas", "y_meas", "l_meas", "theta_x_meas", "theta_y_meas"]
    return np.stack([r.log[c] for c in cols], axis=1).tolist()


def loop(inputs: List[Any]) -> Callable[[cs.Controller], float]:
    def run(ctrl: cs.Controller) -> float:
        step = ctrl.step
        t0 = time.perf_counter()
        for m in inputs:
            step(m)
        return time.perf_counter() - t0

    return run


def bench_step() -> None:
    rows = recorded()
    n = len(rows)
    measurements = [cs.Measurement(*r) for r in rows]
    arrays = list(np.array(rows))
    # The same commands whichever way the measurement is given.
    a, b = cs.Controller(FAST, method=METHOD), cs.Controller(FAST, method=METHOD)
    assert all(a.step(m) == b.step(r) for m, r in zip(measurements[:500], rows[:500]))

    cases = [
        ("(a) Rust alone (_step_rust)", lambda c: c._step_rust(rows)),
        ("(b) step(Measurement)", loop(measurements)),
        ("(c) step(list)", loop(rows)),
        ("(d) step(numpy row)", loop(arrays)),
    ]
    # Interleaved rounds, so a busy machine slows every case alike; the best of REPEAT each.
    times: List[List[float]] = [[] for _ in cases]
    for _ in range(REPEAT):
        for i, (_, f) in enumerate(cases):
            times[i].append(f(cs.Controller(FAST, method=METHOD)))
    best_ = [min(t) for t in times]
    us = 1e6 / n
    print(f"Controller.step, {METHOD} on fast.toml, {n} samples, best of {REPEAT} (fresh controller each)")
    for (name, _), t in zip(cases, best_):
        extra = "" if t is best_[0] else f"   overhead above Rust {(t - best_[0]) * us:7.3f} µs"
        print(f"  {name:<28} {t * us:8.3f} µs/step{extra}")


def bench_sweep(runs: int, repeat: int = 3) -> None:
    """Best of `repeat`, the two alternating (so a busy machine slows both alike)."""
    exe = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "crane"
    py: List[float] = []
    cli: List[float] = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        s = cs.sweep(SWEEP, runs=runs, progress=False)
        py.append(time.perf_counter() - t0)
        assert s.summary["runs_done"] == runs
        if exe.exists():
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                subprocess.run(
                    [str(exe), "sweep", str(SWEEP), "--runs", str(runs), "--out", str(Path(tmp) / "s"), "--quiet"],
                    check=True, capture_output=True,
                )
                cli.append(time.perf_counter() - t0)
    print(f"\nsweep of {runs} runs of experiments/sweep.toml on {os.cpu_count()} cores, best of {repeat}")
    print(f"  cs.sweep (Python)           {min(py):8.2f} s   (all: {', '.join(f'{t:.2f}' for t in py)})")
    if not cli:
        print(f"  {exe} missing: cargo build --release -p crane-cli")
        return
    print(f"  crane sweep (CLI, files)    {min(cli):8.2f} s   (all: {', '.join(f'{t:.2f}' for t in cli)})")
    print(f"  ratio Python / CLI          {min(py) / min(cli):8.3f}")


if __name__ == "__main__":
    bench_step()
    bench_sweep(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
