#!/usr/bin/env python3
"""Detection times of injected faults, and false faults on cranes other than believed.

Runs the `crane` binary on the lab rig's fast round trip and on experiments/gantry.toml with one
injected fault at a time (frozen encoders in motion and at rest, dead motors, a disconnected or
frozen angle encoder) under every method, and on the corners of the crane ranges the supervisor
must accept (Coulomb friction x0.5-2.5 on every axis at once, damping x0.7-1.5, load x0.25-2.5 of
the believed; on the gantry x0.25-1.5, the heaviest its hoist lifts) with no fault injected. A method
that `crane run` refuses for the crane before it runs (exit 2, Scenario I on the gantry) is listed
with its reason and not counted. Prints, per fault, how many runs found it, and the median and
worst delay from the injection to the detection; per crane, the runs that stopped on a fault
nobody injected.

    python3 tools/detection_times.py [--crane target/release/crane] [--methods I,III,zvd-damped]
        [--cranes lab,gantry] [--json out.json] [--jobs 2]

Exits 1 when a run with no injected fault stopped on one (a false fault) or an injected fault was
never detected, so that a regression shows in its exit code too.
"""
import argparse
import concurrent.futures as cf
import itertools
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
METHODS = "I,II,III,damped,zv,zvd,ei,zvd-damped,zvd-mpc,lqr,mpc"

LAB = {
    "text": '[trajectory]\npreset = "fast"\nrepetitions = 1\ndwell = 4.0\n[sensors]\nideal = false\n',
    "load": 0.8,
    "axes": {
        "x": dict(damping=96.3e-3, coulomb_pos=23e-4, coulomb_neg=21e-4),
        "y": dict(damping=97.5e-3, coulomb_pos=14e-4, coulomb_neg=11e-4),
        "l": dict(damping=24.5e-2, coulomb_pos=13e-4, coulomb_neg=14e-4),
    },
    # accelerating, cruising, at rest in the dwell, just before the move back
    "times": {"accelerating": 1.0, "cruising": 2.5, "at rest": 6.0, "before a move": 8.9},
    "loads": [0.25, 2.5],
}
GANTRY = {
    "text": None,  # experiments/gantry.toml
    "load": 5000.0,
    "axes": {
        "x": dict(damping=2000.0, coulomb_pos=1200.0, coulomb_neg=1200.0),
        "y": dict(damping=600.0, coulomb_pos=400.0, coulomb_neg=400.0),
        "l": dict(damping=3000.0, coulomb_pos=1000.0, coulomb_neg=1000.0),
    },
    "times": {"accelerating": 3.0, "cruising": 15.0, "at rest": 42.0, "before a move": 47.0},
    # x2.5 (12.5 t) is beyond the 80 kN hoist (8.2 t with its friction; the plan's lift needs more
    # than 80 kN from 8 t): the heaviest corner is x1.5, 7.5 t. The file's load cell weighs each.
    "loads": [0.25, 1.5],
}


def base(crane):
    if crane == "lab":
        return LAB["text"], LAB
    with open(os.path.join(ROOT, "experiments", "gantry.toml")) as f:
        return f.read(), GANTRY


def plant(c, friction, damping, load):
    s = f"\n[plant]\nload_mass = {c['load'] * load}\n"
    for a, p in c["axes"].items():
        s += (
            f"[plant.{a}]\ndamping = {p['damping'] * damping}\n"
            f"coulomb_pos = {p['coulomb_pos'] * friction}\ncoulomb_neg = {p['coulomb_neg'] * friction}\n"
        )
    return s


def faults(c):
    """(name, TOML, injected channel or motor, injection time) of every injected fault."""
    out = []
    for when, t in c["times"].items():
        for ch in ["x", "y", "l"]:
            out.append((f"frozen {ch} encoder, {when}", sensor(ch, "frozen", t), ch, t))
            out.append((f"dead {ch} motor, {when}", f'[[faults.motor]]\nmotor = "{ch}"\nkind = "dead"\nstart = {t}\n', ch, t))
    for when in ["accelerating", "cruising"]:
        t = c["times"][when]
        for ch in ["theta_x", "theta_y"]:
            out.append((f"frozen {ch} encoder, {when}", sensor(ch, "frozen", t), ch, t))
            out.append((f"disconnected {ch} encoder, {when}", sensor(ch, "lost", t), ch, t))
    return out


def sensor(ch, kind, t):
    return f'[[faults.sensor]]\nchannel = "{ch}"\nkind = "{kind}"\nstart = {t}\n'


def run(binary, text, method, work, name):
    path = os.path.join(work, name + ".toml")
    with open(path, "w") as f:
        f.write(text)
    r = subprocess.run(
        [binary, "run", path, "--method", method, "--json", "--out", os.path.join(work, name)],
        capture_output=True,
        text=True,
    )
    try:
        return json.loads(r.stdout)
    except json.JSONDecodeError:
        # Exit 2 before the run: the method cannot run on this crane (it says why), whatever the
        # plant; anything else is an error.
        return {"refused" if r.returncode == 2 else "error": r.stderr.strip()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--crane", default=os.path.join(ROOT, "target", "release", "crane"))
    ap.add_argument("--methods", default=METHODS)
    ap.add_argument("--cranes", default="lab,gantry")
    ap.add_argument("--json")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--no-injected", action="store_true", help="only the false-fault corners")
    a = ap.parse_args()
    methods = a.methods.split(",")
    jobs = []
    for crane in a.cranes.split(","):
        text, c = base(crane)
        corners = [(1.0, 1.0, 1.0)] + list(itertools.product([0.5, 2.5], [0.7, 1.5], c["loads"]))
        for m in methods:
            for f, d, l in corners:
                jobs.append((crane, m, "none", text + plant(c, f, d, l), None, None, f"friction x{f}, damping x{d}, load x{l}"))
            if not a.no_injected:
                for name, ft, ch, t in faults(c):
                    jobs.append((crane, m, name, text + ft, ch, t, "nominal"))
    results = []
    with tempfile.TemporaryDirectory() as work, cf.ThreadPoolExecutor(a.jobs) as ex:
        futs = [ex.submit(run, a.crane, j[3], j[1], work, f"r{i}") for i, j in enumerate(jobs)]
        for j, fu in zip(jobs, futs):
            crane, m, name, _, ch, t, plant_name = j
            r = fu.result()
            fault = r.get("fault")
            results.append(
                {
                    "crane": crane,
                    "method": m,
                    "fault": name,
                    "plant": plant_name,
                    "error": r.get("error"),
                    "refused": r.get("refused"),
                    "detected": fault and {"kind": fault["kind"], "channel": fault["channel"], "at_s": fault["detected_at_s"]},
                    "delay_s": (fault["detected_at_s"] - t) if fault and t is not None else None,
                    "outcome": r.get("outcome"),
                }
            )
    bad = 0
    print("False faults (no fault injected; stops on a fault per crane and plant corner):")
    for crane in a.cranes.split(","):
        rows = [r for r in results if r["crane"] == crane and r["fault"] == "none"]
        refused = sorted({r["method"] for r in rows if r["refused"]})
        rows = [r for r in rows if not r["refused"]]
        false = [r for r in rows if r["detected"] or r["error"]]
        bad += len(false)
        print(f"  {crane}: {len(false)} of {len(rows)} runs")
        for m in refused:
            reason = next(r["refused"] for r in results if r["crane"] == crane and r["method"] == m and r["refused"])
            print(f"    {m:>10} refused before it runs: {reason}")
        for r in false:
            d = r["detected"]
            what = f"{d['kind']} on {d['channel']} at {d['at_s']:.2f} s" if d else r["error"]
            print(f"    {r['method']:>10} {r['plant']}: {what}")
    if not a.no_injected:
        print("Injected faults: found / runs, delay median and worst [s] (over the methods)")
        for crane in a.cranes.split(","):
            names = [n for n, *_ in faults(base(crane)[1])]
            for n in names:
                rows = [r for r in results if r["crane"] == crane and r["fault"] == n and not r["refused"]]
                delays = [r["delay_s"] for r in rows if r["delay_s"] is not None and r["delay_s"] >= -1e-9]
                missed = [r["method"] for r in rows if r["delay_s"] is None or r["delay_s"] < -1e-9]
                bad += len(missed)
                med = f"{statistics.median(delays):6.2f}" if delays else "     -"
                worst = f"{max(delays):6.2f}" if delays else "     -"
                print(f"  {crane:>6} {n:<42} {len(delays):>2}/{len(rows):<2} {med} {worst}  {'missed: ' + ','.join(missed) if missed else ''}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=1)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
