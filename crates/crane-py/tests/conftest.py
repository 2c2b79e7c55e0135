"""Shared fixtures of the cranestack tests: where the experiments are, the `crane` command (built
when missing), and bit-for-bit comparison of tables."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any, Dict, Mapping

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
EXPERIMENTS = ROOT / "experiments"
EXAMPLES = ROOT / "examples" / "python"


def _crane_binary() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "crane"


@pytest.fixture(scope="session")
def crane_cli() -> Path:
    """The `crane` command of this workspace (release build), built once when missing."""
    exe = _crane_binary()
    if not exe.exists():
        if shutil.which("cargo") is None:
            pytest.skip(f"{exe} is missing and cargo is not on PATH to build it")
        p = subprocess.run(
            ["cargo", "build", "--release", "-p", "crane-cli"], cwd=ROOT, capture_output=True, text=True
        )
        if p.returncode != 0 or not exe.exists():
            pytest.skip(f"cargo build --release -p crane-cli failed: {p.stderr[-2000:]}")
    return exe


def run_cli(exe: Path, *args: str) -> subprocess.CompletedProcess:
    """Runs `crane ARGS` (absolute paths) in a scratch directory, so no default output lands in
    the workspace; fails the test on an unexpected exit code (3, a crane that did not complete
    the plan, is a result, not an error)."""
    with tempfile.TemporaryDirectory() as scratch:
        p = subprocess.run([str(exe), *args], cwd=scratch, capture_output=True, text=True, timeout=300)
    assert p.returncode in (0, 3), f"crane {' '.join(args)}: exit {p.returncode}\n{p.stderr}"
    return p


@pytest.fixture(scope="session")
def cli_fast(crane_cli: Path, tmp_path_factory: pytest.TempPathFactory) -> Dict[str, Any]:
    """`crane run experiments/fast.toml --json --out DIR` under III and zvd-damped: the JSON it
    prints and the directory it wrote, by method."""
    out: Dict[str, Any] = {}
    for method in ("III", "zvd-damped"):
        d = tmp_path_factory.mktemp(f"cli-fast-{method}") / "run"
        p = run_cli(
            crane_cli, "run", str(EXPERIMENTS / "fast.toml"), "--method", method, "--json", "--out", str(d)
        )
        out[method] = {"json": json.loads(p.stdout), "dir": d}
    return out


def read_csv(path: Path, **kw: Any) -> Any:
    """A CSV the `crane` command wrote, read as a user reads it, every float parsed exactly
    (the CSV writes shortest round-trip floats)."""
    pd = pytest.importorskip("pandas")
    if int(pd.__version__.split(".")[0]) < 3:
        kw.setdefault("float_precision", "round_trip")
    return pd.read_csv(path, **kw)


def bits(a: Any) -> np.ndarray:
    """A float array's bit patterns (so -0.0 != 0.0 and NaN == NaN of the same bits)."""
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64)).view("<i8")


def assert_tables_equal(a: Mapping[str, np.ndarray], b: Mapping[str, np.ndarray]) -> None:
    """Every column of two tables equal: floats bit for bit, counts and names exactly."""
    assert list(a) == list(b)
    for name in a:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        assert x.shape == y.shape, name
        if x.dtype.kind == "f" or y.dtype.kind == "f":
            diff = np.nonzero(bits(x) != bits(y))[0]
            assert diff.size == 0, f"column {name}: first difference at row {diff[:1]}: {x[diff[:1]]} vs {y[diff[:1]]}"
        else:
            assert x.tolist() == y.tolist(), f"column {name}"
