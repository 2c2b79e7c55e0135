"""Command chatter in cruise (issue 22, item 3): every compared method on a crane file.

    python3 tools/chatter.py [--crane target/release/crane] [--file experiments/gantry.toml]
                             [--methods III,damped,zvd,zvd-damped,lqr,mpc] [--limit 0.05]

Runs `crane run FILE --method M` for each method and reads its log.csv back: the chatter of
u_x and u_y is the p99, over the samples in the constant-velocity zone, of the part of u that
changes within five samples (u less its centred five-sample mean), as a fraction of the drive's
limit (the file's `[controller] command_limit`, else the lab rig's 24 V). Prints a line per method; exits 1 if a method stopped
on a fault, or chattered above --limit on an axis. `crates/crane-sim/tests/your_crane.rs`
(`no_method_chatters_in_cruise_on_the_gantry`) checks the same in `cargo test`, but for `mpc`,
whose two programs a sample take 25 s here.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def chatter(log: Path, limit: list[float]) -> list[float]:
    with log.open(newline="") as f:
        rows = list(csv.DictReader(f))
    cruise = [r["zone"] == "constant_velocity" for r in rows]
    out = []
    for i, col in enumerate(("u_x", "u_y")):
        u = [float(r[col]) for r in rows]
        hp = sorted(abs(u[k] - sum(u[k - 2 : k + 3]) / 5) / limit[i] for k in range(2, len(u) - 2) if cruise[k])
        if len(hp) < 500:
            raise SystemExit(f"{log}: only {len(hp)} cruise samples")
        out.append(hp[round(0.99 * (len(hp) - 1))])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--crane", default=str(ROOT / "target/release/crane"))
    ap.add_argument("--file", default=str(ROOT / "experiments/gantry.toml"))
    ap.add_argument("--methods", default="III,damped,zvd,zvd-damped,lqr,mpc")
    ap.add_argument("--limit", type=float, default=0.05, help="largest chatter allowed, a fraction of the limit")
    a = ap.parse_args()
    controller = tomllib.loads(Path(a.file).read_text()).get("controller", {})
    limit = controller.get("command_limit", controller.get("voltage_limit", [24.0, 24.0, 24.0]))
    if not isinstance(limit, list):
        limit = [float(limit)] * 3
    bad = []
    with tempfile.TemporaryDirectory(prefix="crane-chatter-") as tmp:
        for m in a.methods.split(","):
            out = Path(tmp) / m
            r = subprocess.run([a.crane, "run", a.file, "--method", m, "--out", str(out)], capture_output=True, text=True)
            if r.returncode != 0:
                bad.append(f"{m}: crane run exited {r.returncode}: {r.stderr.strip()[-300:]}")
                print(f"FAIL {m}: exit {r.returncode}", flush=True)
                continue
            c = chatter(out / "log.csv", limit)
            ok = all(v <= a.limit for v in c)
            print(f"{'ok  ' if ok else 'FAIL'} {m}: chatter in cruise x {c[0] * 100:.1f} %, y {c[1] * 100:.1f} % of the limit", flush=True)
            if not ok:
                bad.append(m)
    if bad:
        print(f"over {a.limit * 100:.0f} % or failed: {', '.join(bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
