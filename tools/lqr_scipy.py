#!/usr/bin/env python3
"""Independent LQR gains for `crates/crane-control/tests/lqr.rs`, by SciPy.

Builds each case's continuous trolley-and-swing model (crane_control::lqr's docs) from its physical
coefficients, discretises it with a zero-order hold (scipy.linalg.expm), appends the rectangle-rule
integral of the position error, and solves the discrete algebraic Riccati equation with
scipy.linalg.solve_discrete_are. Writes the gains to tests/data/lqr_scipy.json, or with --check
compares a fresh computation with that file.

    python tools/lqr_scipy.py            # regenerate
    python tools/lqr_scipy.py --check    # exit 1 if the committed file differs
"""
import json
import math
import sys
from pathlib import Path

import numpy as np
import scipy.linalg as sl

OUT = Path(__file__).resolve().parent.parent / "crates/crane-control/tests/data/lqr_scipy.json"

# Table 1's x and y axes in force units (J_e/(r_g R_p), B_e/(r_g R_p), K_e/(r_g R_p)) and a 5 t
# gantry's trolley, at rope lengths across each crane's range.
CRANES = [
    {"name": "lab x", "mass": 15.384615384615385, "damping": 197.53846153846155, "force_per_volt": 2.871794871794872,
     "load_mass": 0.8, "gravity": 9.81, "ts": 0.01, "ropes": [0.05, 0.1, 0.2, 0.4, 0.65]},
    {"name": "lab y", "mass": 8.205128205128206, "damping": 200.00000000000003, "force_per_volt": 2.871794871794872,
     "load_mass": 0.8, "gravity": 9.81, "ts": 0.01, "ropes": [0.1, 0.3]},
    {"name": "gantry", "mass": 8000.0, "damping": 4000.0, "force_per_volt": 50.0,
     "load_mass": 5000.0, "gravity": 9.81, "ts": 0.02, "ropes": [2.0, 12.0]},
]


def inv2(v):
    return 1.0 / (v * v)


# The defaults of crane_control::lqr::LqrWeights (Bryson's rule).
Q = [inv2(2e-3), inv2(0.02), inv2(math.radians(0.5)), inv2(0.1), inv2(2e-3)]
R = inv2(12.0)


def gain(c, rope):
    m_t, b, k, m, g, ts = c["mass"], c["damping"], c["force_per_volt"], c["load_mass"], c["gravity"], c["ts"]
    ac = np.array([
        [0, 1, 0, 0],
        [0, -b / m_t, m * g / m_t, 0],
        [0, 0, 0, 1],
        [0, b / (m_t * rope), -(m * g / m_t + g) / rope, 0],
    ])
    bc = np.array([[0], [k / m_t], [0], [-k / (m_t * rope)]])
    block = np.zeros((5, 5))
    block[:4, :4] = ac
    block[:4, 4:] = bc
    e = sl.expm(block * ts)
    a = np.zeros((5, 5))
    a[:4, :4] = e[:4, :4]
    a[4, 0] = ts
    a[4, 4] = 1.0
    bd = np.zeros((5, 1))
    bd[:4, 0] = e[:4, 4]
    q = np.diag(Q)
    r = np.array([[R]])
    p = sl.solve_discrete_are(a, bd, q, r)
    return np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ a).ravel().tolist()


def compute():
    cases = []
    for c in CRANES:
        for rope in c["ropes"]:
            case = {k: v for k, v in c.items() if k != "ropes"}
            case.update({"rope": rope, "q": Q, "r": R, "k": gain(c, rope)})
            cases.append(case)
    return {"generator": "python tools/lqr_scipy.py (scipy.linalg.solve_discrete_are)", "cases": cases}


def main():
    fresh = compute()
    if "--check" in sys.argv:
        old = json.loads(OUT.read_text())
        for a, b in zip(old["cases"], fresh["cases"]):
            if not np.allclose(a["k"], b["k"], rtol=1e-9, atol=0):
                print(f"{OUT}: {a['name']} at l = {a['rope']}: {a['k']} != {b['k']}")
                return 1
        print(f"{OUT}: {len(old['cases'])} cases agree with SciPy {sl.__name__}")
        return 0
    OUT.write_text(json.dumps(fresh, indent=1) + "\n")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
