"""The paper's comparison (Khatamianfar & Savkin 2019, section 6.2, Figs. 11-13): the fast
experiment under Scenarios I, II and III, their figures side by side and the swing and the
trolley over time.

    python examples/python/paper_comparison.py [--out out/python/paper_comparison.png]

Angles are plotted in degrees and errors printed in millimetres (the edges); everything computed
is SI.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cranestack as cs  # noqa: E402

METHODS = ["I", "II", "III"]
COLOURS = {"I": "tab:red", "II": "tab:orange", "III": "tab:blue"}

# (label, metrics key, axes): the figures the paper compares.
FIGURES = [
    ("max swing [deg]", "max_swing_deg", "xy"),
    ("residual swing [deg]", "residual_swing_deg", "xy"),
    ("max tracking error [mm]", "max_tracking_error_mm", "xy"),
    ("rms tracking error [mm]", "rms_tracking_error_mm", "xy"),
    ("final error [mm]", "final_error_mm", "xy"),
    ("max command [V]", "max_command", "xy"),
]


def table(results: Dict[str, cs.Result]) -> str:
    """The figures per method, one row each, x/y per axis."""
    head = f"{'':<32}" + "".join(f"{m:>18}" for m in results)
    lines = [head, "-" * len(head)]
    for label, key, axes in FIGURES:
        cells = []
        for r in results.values():
            v = r.metrics[key]
            cells.append("/".join("-" if v.get(a) is None else f"{v[a]:.3f}" for a in axes))
        lines.append(f"{label + ' (x/y)':<32}" + "".join(f"{c:>18}" for c in cells))
    lines.append(f"{'outcome':<32}" + "".join(f"{r.metrics['outcome']:>18}" for r in results.values()))
    return "\n".join(lines)


def plot(results: Dict[str, cs.Result], out: Path) -> None:
    """θx, θy [deg], the trolley's x and y [m] and its tracking error [mm] over time."""
    fig, axs = plt.subplots(4, 1, figsize=(11, 12), sharex=True, constrained_layout=True)
    ref = next(iter(results.values()))
    for m, r in results.items():
        t = r.log["t"]
        c = COLOURS.get(m)
        axs[0].plot(t, np.degrees(r.log["theta_x"]), color=c, lw=0.9, label=f"Scenario {m}")
        axs[1].plot(t, np.degrees(r.log["theta_y"]), color=c, lw=0.9, label=f"Scenario {m}")
        axs[2].plot(t, r.log["x"], color=c, lw=1.2, label=f"x, Scenario {m}")
        axs[2].plot(t, r.log["y"], color=c, lw=1.2, ls=":", label=f"y, Scenario {m}")
        axs[3].plot(t, 1e3 * (r.log["x"] - r.log["x_ref"]), color=c, lw=0.9, label=f"x, Scenario {m}")
    axs[2].plot(ref.log["t"], ref.log["x_nom"], color="k", lw=0.8, ls="--", label="planned x (LSPB)")
    axs[0].set_ylabel("swing θx [deg]")
    axs[1].set_ylabel("swing θy [deg]")
    axs[2].set_ylabel("trolley position [m]")
    axs[3].set_ylabel("tracking error x − x_ref [mm]")
    axs[3].set_xlabel("time t [s]")
    axs[0].set_title(
        "Fast experiment (paper section 6.2), Scenarios I, II, III: load swing (true angles, degrees), "
        "trolley positions and tracking error",
        fontsize=10,
    )
    for ax in axs:
        ax.grid(True, alpha=0.3)
    for ax in (axs[0], axs[1], axs[3]):
        lo, hi = ax.get_ylim()
        lim = max(abs(lo), abs(hi))
        ax.set_ylim(-lim, 1.45 * lim)  # room for the legend above the traces
        ax.legend(loc="upper right", fontsize=8, ncol=3, framealpha=0.9)
    lo, hi = axs[2].get_ylim()
    axs[2].set_ylim(lo, hi + 0.45 * (hi - lo))
    axs[2].legend(loc="upper right", fontsize=8, ncol=4, framealpha=0.9)
    axs[3].set_xlim(0, float(ref.log["t"][-1]))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: Optional[Sequence[str]] = None) -> Dict[str, cs.Result]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("out/python/paper_comparison.png"))
    a = p.parse_args(argv)
    results = cs.compare(cs.FAST_TOML, methods=METHODS)
    print(table(results))
    plot(results, a.out)
    print(f"figure: {a.out}")
    return results


if __name__ == "__main__":
    main()
