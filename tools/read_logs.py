#!/usr/bin/env python3
"""Reads every log.csv, events.csv and runs.csv under a directory with pandas, as a user would,
and checks that each reads as its header says: no column shifted into the index, no unnamed
column, the columns of log.csv (runs.csv) those of its log.json (runs.json) schema with the types
it gives, units given, time k*Ts from 0, the true position at t = 0 read within one count by the
encoder, and a sweep's summary.json giving the statistics of runs.csv's figures by their names.

    python3 tools/read_logs.py out

Exits 1 with a message on the first file that does not read back; prints what it checked.
"""
import json
import pathlib
import sys

import pandas as pd


def fail(path, msg):
    sys.exit(f"{path}: {msg}")


def check_table(path, sidecar):
    """A CSV table and its schema beside it: the same columns, rows and types."""
    df = pd.read_csv(path)
    if not isinstance(df.index, pd.RangeIndex):
        fail(path, "pandas made columns the index: rows have more fields than the header")
    if any(str(c).startswith("Unnamed") for c in df.columns):
        fail(path, f"unnamed columns {list(df.columns)}")
    schema = json.loads(path.with_name(sidecar).read_text())
    if schema["path"] != path.name:
        fail(path, f"{sidecar} describes {schema['path']}")
    names = [f["name"] for f in schema["schema"]["fields"]]
    if list(df.columns) != names:
        fail(path, f"columns differ from {sidecar}")
    if schema["rows"] != len(df):
        fail(path, f"{sidecar} says {schema['rows']} rows, pandas read {len(df)}")
    for f in schema["schema"]["fields"]:
        if "unit" not in f or not f.get("description"):
            fail(path, f"field {f['name']} has no unit or description")
        if f["type"] == "number" and len(df) and not pd.api.types.is_float_dtype(df[f["name"]]):
            fail(path, f"column {f['name']} is {df[f['name']].dtype}, the schema says number")
        if f["type"] == "integer" and len(df) and not pd.api.types.is_integer_dtype(df[f["name"]]):
            fail(path, f"column {f['name']} is {df[f['name']].dtype}, the schema says integer")
    return df, schema


def check_log(path):
    df, schema = check_table(path, "log.json")
    dt = df.t.diff().dropna()
    if df.t.iloc[0] != 0 or (dt - dt.iloc[0]).abs().max() > 1e-9:
        fail(path, "t is not k*Ts from 0")
    units = {f["name"]: f["unit"] for f in schema["schema"]["fields"]}
    # The rig's encoders (a count is 58 µm) for voltage drives; industrial drives (force, speed)
    # come with the 1 mm encoders of experiments/gantry.toml.
    lab = all(units[u] == "V" for u in ["u_x", "u_y", "u_l"])
    count = 6e-5 if lab else 1.1e-3
    for axis in ["x", "y", "l"]:
        if abs(df[f"{axis}_meas"].iloc[0] - df[axis].iloc[0]) > count:
            fail(path, f"{axis}_meas at t = 0 is not {axis} within a count")
    for u in ["u_x", "u_y", "u_l"]:
        if units[u] not in ("V", "N", "m/s"):
            fail(path, f"{u} has unit {units[u]!r}, not a drive's (V, N, m/s)")
        if units[u] == "V" and (df[u].abs() > 1e4).any():
            fail(path, f"implausible voltages in {u}")
    return len(df), len(df.columns)


def main(root):
    root = pathlib.Path(root)
    logs = sorted(root.rglob("log.csv"))
    if not logs:
        fail(root, "no log.csv found")
    for p in logs:
        rows, cols = check_log(p)
        print(f"ok {p}: {rows} rows x {cols} columns")
    for p in sorted(root.rglob("events.csv")):
        ev = pd.read_csv(p)
        if list(ev.columns) != ["t", "kind", "detail"] or not isinstance(ev.index, pd.RangeIndex):
            fail(p, f"columns {list(ev.columns)}")
        print(f"ok {p}: {len(ev)} events")
    for p in sorted(root.rglob("*gains.toml")):
        import tomllib

        doc = tomllib.loads(p.read_text())
        c = doc["controller"]
        for axis in ["x", "y", "l"]:
            if len(c[axis]["feedback"]) != 2 or len(c[axis]["observer"]) != 2:
                fail(p, f"controller.{axis} has no feedback and observer pair")
        print(f"ok {p}: [controller] gains for x, y, l")
    for p in sorted(root.rglob("crane.toml")):
        import tomllib

        c = tomllib.loads(p.read_text())["crane"]
        keys = {"inertia", "damping", "gear_ratio", "pulley_radius", "voltage_gain", "coulomb_pos", "coulomb_neg"}
        if not c.get("load_mass", 0) > 0 or any(set(c[a]) != keys for a in ["x", "y", "l"]):
            fail(p, f"not an identified [crane] section: {c}")
        print(f"ok {p}: load_mass {c['load_mass']:.3f} kg, x inertia {c['x']['inertia']:.3e}")
    for p in sorted(root.rglob("runs.csv")):
        runs, schema = check_table(p, "runs.json")
        summary = json.loads(p.with_name("summary.json").read_text())
        if summary["runs_done"] != len(runs):
            fail(p, f"summary.json says {summary['runs_done']} runs, runs.csv has {len(runs)}")
        figures = [f["name"] for f in schema["schema"]["fields"] if f["type"] == "number" and f["name"] in summary]
        for name in figures:
            stats = summary[name]
            values = runs[name].dropna()
            if stats is None:
                if len(values):
                    fail(p, f"summary.json has no statistics of {name}, runs.csv has {len(values)} values")
                continue
            if abs(stats["worst"] - values.max()) > 1e-12 * max(1.0, abs(values.max())):
                fail(p, f"summary.json's worst {name} is {stats['worst']}, runs.csv's largest {values.max()}")
        if len(figures) < 7:
            fail(p, f"summary.json gives the statistics of {figures} only")
        print(f"ok {p}: {len(runs)} runs, summary of {len(figures)} figures")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out")
