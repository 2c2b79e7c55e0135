#!/usr/bin/env python3
"""Where a sweep of experiments/sweep.toml misses the arrival targets, by when its gust ended.

    python3 tools/sweep_gusts.py out/sweep-sweep-zvd-damped [--arrival 5.9] [--lp]

Reads the sweep's runs.csv as a user would (pandas) and prints, for bins of the time the run's
gust ended, how many runs there are, how many arrive swinging more than 0.3 deg or more than
0.3 mm off, and the p99 of both. The sweep draws every gust in the first move (start 0-5 s,
0.1-0.5 s long); the ZVD-shaped first move arrives at 5.9 s (`--arrival`).

--lp asks, for every run that misses a target, whether any correction of the trolley's
acceleration within |a| <= 0.2 m/s^2 (the planner's a_max; `--a-max`) could have met both on the linear
model: d'' = a, l*phi'' = -a - g*phi + F/m from the gust's start to the arrival, the load still
when the gust begins, the rope fixed (both the shortest rope of the move, 0.12 m, and the rope at
the arrival are tried), the trolley within 0.3 mm of its target and at rest (1 mm/s) at the
arrival, the smallest box bound s on (phi, phi'/w0) at the arrival minimised by linear
programming (SciPy's HiGHS). It knows the gust as it begins, so it is a bound no causal
controller reaches: a run out of reach on both ropes is out of reach of any controller whose
correction stays within the limit. `--after-gust` lets the correction act only once the gust is
over (a controller that reacts to it late), `--a-max` sets the limit.

With --lp the exit status says whether the sweep meets the bound: a miss whose targets the
linear program reaches on both ropes is one a controller so limited could have avoided, and the
issue's target (p99 of each figure within 0.3) allows 1 % of the runs (`--allow`) to miss. More
avoidable misses than that is exit 1, with the runs on stderr; misses out of reach of any such
controller (on either rope) do not count against it. A runs.csv that cannot be read is exit 2.
"""

import argparse
import sys

import numpy as np
import pandas as pd

G = 9.81
A_MAX = 0.2
LIMIT_DEG = 0.3
LIMIT_MM = 0.3


def lp_smallest_swing(force, mass, duration, start, arrival, rope, a_max=A_MAX, after=False, ts=0.02):
    """The smallest arrival swing bound [deg] on the linear model, or NaN if infeasible; `after`:
    the correction acts only once the gust is over."""
    from scipy.linalg import expm
    from scipy.optimize import linprog

    a = np.array([[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, -G / rope, 0]], float)
    b = np.array([0, 1, 0, -1 / rope], float)
    e = np.array([0, 0, 0, 1 / rope], float)
    n = int(round((arrival - start) / ts))
    if n < 1:
        return float("nan")

    def zoh(col):
        m = np.zeros((5, 5))
        m[:4, :4] = a * ts
        m[:4, 4] = col * ts
        x = expm(m)
        return x[:4, :4], x[:4, 4]

    ad, bd = zoh(b)
    _, ed = zoh(e)
    powers = [np.eye(4)]
    for _ in range(n):
        powers.append(ad @ powers[-1])
    gust = np.array([force / mass if k * ts < duration else 0.0 for k in range(n)])
    free = sum(powers[n - 1 - k] @ ed * gust[k] for k in range(n))
    gain = np.column_stack([powers[n - 1 - k] @ bd for k in range(n)])
    first = int(np.ceil(duration / ts - 1e-9)) if after else 0
    w0 = np.sqrt(G / rope)
    rows, rhs = [], []
    for sign in (1.0, -1.0):
        # |phi| <= s and |phi'/w0| <= s; |d| <= 0.3 mm; |d'| <= 1 mm/s.
        for row, scale, tol, with_s in ((2, 1.0, 0.0, 1.0), (3, w0, 0.0, 1.0), (0, 1.0, 3e-4, 0.0), (1, 1.0, 1e-3, 0.0)):
            rows.append(np.append(sign * gain[row] / scale, -with_s))
            rhs.append(-sign * free[row] / scale + tol)
    cost = np.zeros(n + 1)
    cost[-1] = 1.0
    res = linprog(cost, A_ub=np.array(rows), b_ub=np.array(rhs), bounds=[(0.0, 0.0) if k < first else (-a_max, a_max) for k in range(n)] + [(0, None)], method="highs")
    return float(np.degrees(res.x[-1])) if res.status == 0 else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="the sweep's output directory (with runs.csv)")
    ap.add_argument("--arrival", type=float, default=5.9, help="the first move's arrival [s]")
    ap.add_argument("--lp", action="store_true", help="bound each miss by linear programming")
    ap.add_argument("--a-max", type=float, default=A_MAX, help="the correction's limit in the bound [m/s^2]")
    ap.add_argument("--after-gust", action="store_true", help="the correction acts only once the gust is over")
    ap.add_argument("--allow", type=float, default=0.01,
                    help="with --lp, the fraction of runs that may miss a target within reach (the p99 target's 0.01)")
    args = ap.parse_args()
    try:
        d = pd.read_csv(f"{args.dir}/runs.csv")
    except (OSError, pd.errors.ParserError) as err:
        print(f"{args.dir}/runs.csv: {err}", file=sys.stderr)
        return 2
    need = {"index", "gust_start", "gust_duration", "gust_fx", "gust_fy", "arrival_swing_deg", "final_error_mm"}
    missing = need - set(d.columns)
    if missing:
        print(f"{args.dir}/runs.csv: no column {sorted(missing)}", file=sys.stderr)
        return 2
    d["gust_end"] = d.gust_start + d.gust_duration
    arrival = args.arrival
    labels = ["> 3 s", "2-3 s", "1.5-2 s", "1-1.5 s", "< 1 s"]
    d["before_arrival"] = pd.cut(arrival - d.gust_end, [-np.inf, 1.0, 1.5, 2.0, 3.0, np.inf], labels=labels[::-1])
    print(f"{args.dir}: {len(d)} runs; arrival at {arrival} s")
    print(f"{'gust ends before the arrival':>30} {'runs':>5} {'swing>0.3':>10} {'error>0.3':>10} {'p99 swing':>10} {'p99 error':>10}")
    for label in labels:
        s = d[d.before_arrival == label]
        if s.empty:
            continue
        print(
            f"{label:>30} {len(s):5d} {(s.arrival_swing_deg > LIMIT_DEG).sum():10d} {(s.final_error_mm > LIMIT_MM).sum():10d}"
            f" {s.arrival_swing_deg.quantile(0.99):10.3f} {s.final_error_mm.quantile(0.99):10.3f}"
        )
    s = d
    print(
        f"{'all':>30} {len(s):5d} {(s.arrival_swing_deg > LIMIT_DEG).sum():10d} {(s.final_error_mm > LIMIT_MM).sum():10d}"
        f" {s.arrival_swing_deg.quantile(0.99):10.3f} {s.final_error_mm.quantile(0.99):10.3f}"
    )
    if args.lp:
        miss = d[(d.arrival_swing_deg > LIMIT_DEG) | (d.final_error_mm > LIMIT_MM)]
        reach = []
        for _, r in miss.iterrows():
            force = float(np.hypot(r.gust_fx, r.gust_fy))
            mass = float(r.load_mass)
            ropes = [0.12, 0.2 + float(r.rope_offset)]
            b = [lp_smallest_swing(force, mass, r.gust_duration, r.gust_start, arrival, l, args.a_max, args.after_gust)
                for l in ropes]
            reach.append([np.isfinite(v) and v <= LIMIT_DEG for v in b])
        reach = np.array(reach, bool).reshape(-1, 2)
        every, none = reach.all(axis=1).sum(), (~reach).all(axis=1).sum()
        when = "once the gust is over" if args.after_gust else "from the gust's start"
        print(
            f"linear programming on the {len(miss)} misses, correction within {args.a_max} m/s^2 {when}:"
            f" both targets reachable on either rope in {every}, on neither in {none}"
            f" ({100 * none / len(d):.1f} % of the runs out of reach of any controller so limited)"
        )
        allowed = int(np.floor(args.allow * len(d) + 1e-9))
        if every > allowed:
            avoidable = [str(int(i)) for i in miss["index"][reach.all(axis=1)]]
            runs = ", ".join(avoidable[:20]) + (", ..." if len(avoidable) > 20 else "")
            print(
                f"{args.dir}: the LP bound is missed: {every} runs (index {runs}) miss a target that a correction"
                f" within {args.a_max} m/s^2 {when} reaches on both ropes, more than the {allowed}"
                f" ({100 * args.allow:g} % of {len(d)} runs) the target allows",
                file=sys.stderr,
            )
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

