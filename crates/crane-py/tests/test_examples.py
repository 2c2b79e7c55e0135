"""The examples of examples/python run headless and write what they say."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import EXAMPLES, ROOT

pytest.importorskip("matplotlib")


def test_paper_comparison_writes_a_figure_and_prints_the_table(tmp_path):
    out = tmp_path / "fig" / "paper.png"
    p = subprocess.run(
        [sys.executable, str(EXAMPLES / "paper_comparison.py"), "--out", str(out)],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 50_000  # four panels of traces, not an empty canvas
    from matplotlib.image import imread

    img = imread(out)
    assert img.shape[0] > 800 and img.shape[1] > 800
    assert img[..., :3].std() > 0.05  # not blank
    for m in ("I", "II", "III"):
        assert m in p.stdout
    assert "max swing [deg]" in p.stdout and "residual swing [deg]" in p.stdout
    assert str(ROOT) not in p.stderr  # no traceback
