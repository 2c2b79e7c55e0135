"""A force-driven crane described in Python alone: a 4 t load on a 12 m rope below a 1.5 t
trolley on a 5.5 t bridge, forces in N. Gains from `cs.design`, then a run and a `Controller`.

    python examples/python/force_crane.py
"""

from __future__ import annotations

from typing import Any, Dict

import cranestack as cs

# The crane (SI: kg, N·s/m, N, m, m/s, m/s²); each axis's mass moves without the load, so the
# bridge's is the bridge with the trolley on it.
CRANE: Dict[str, Any] = dict(
    crane={
        "load_mass": 4000.0,
        "x": {"drive": "force", "mass": 5500.0 + 1500.0, "damping": 1200.0, "coulomb_pos": 500.0, "coulomb_neg": 500.0},
        "y": {"drive": "force", "mass": 1500.0, "damping": 300.0, "coulomb_pos": 150.0, "coulomb_neg": 150.0},
        "l": {"drive": "force", "mass": 600.0, "damping": 2500.0, "coulomb_pos": 800.0, "coulomb_neg": 800.0},
    },
    workspace={"x": {"min": 0.0, "max": 25.0}, "y": {"min": 0.0, "max": 12.0}, "l": {"min": 1.0, "max": 15.0}},
    limits={"v_max": 0.5, "a_max": 0.25, "v_hoist_max": 0.15, "a_hoist_max": 0.2},
    sensors={"position_resolution": [1e-3, 1e-3, 1e-3]},
    trajectory={
        "start": [2.0, 2.0, 12.0],
        "moves": [{"to": [18.0, 9.0], "rope_lift": 11.0, "rope_end": 12.0, "dwell": 15.0}],
    },
)
COMMAND_LIMIT = [20000.0, 8000.0, 60000.0]  # [N]: the drives' largest forces


def main() -> Dict[str, Any]:
    limit = {"command_limit": COMMAND_LIMIT}
    d = cs.design(controller=limit, **CRANE)  # gains for this crane: poles, observers, swing gain
    controller = dict(d["controller"], method="zvd", **limit)
    ctrl = cs.Controller(controller=controller, **CRANE)  # step it against your crane
    r = cs.run(controller=controller, **CRANE)  # or run it on the simulated one
    print(d["report"])
    print(f"{ctrl!r}: commands in {ctrl.command_units}")
    for k in ("outcome", "final_error_mm", "max_swing_deg", "residual_swing_deg", "max_command", "command_unit"):
        print(f"{k:>20}: {r.metrics[k]}")
    return r.metrics


if __name__ == "__main__":
    main()
