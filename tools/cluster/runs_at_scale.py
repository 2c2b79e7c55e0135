"""How a sweep's runs.csv of 10^6 runs loads (docs/cluster.md, "runs.csv at 10^6 runs"): the
runs.csv of a real sweep replicated to ROWS rows (index renumbered; every float column with many
distinct values jittered by a relative 1e-12, so that each row is distinct as in a real sweep,
where the draws and results all differ: without that, Parquet's dictionaries and gzip would see
the same few thousand values again and again), written as CSV as crane writes it, CSV gzipped
and Parquet (pyarrow, snappy and zstd), then each read back by pandas and polars, best of 3.

    python tools/cluster/runs_at_scale.py out/sweep-2000/runs.csv --rows 1000000 --work /tmp/scale

Needs pandas, pyarrow and polars.
"""

import argparse
import gzip
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd
import polars as pl


def best(f, n=3):
    times = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs_csv", type=Path)
    p.add_argument("--rows", type=int, default=1_000_000)
    p.add_argument("--work", type=Path, required=True, help="folder for the generated files")
    a = p.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)

    src = pd.read_csv(a.runs_csv, keep_default_na=False, dtype=str)
    reps = -(-a.rows // len(src))
    big = pd.concat([src] * reps, ignore_index=True).iloc[: a.rows].copy()
    big["index"] = np.arange(a.rows).astype(str)
    rng = np.random.default_rng(0)
    for c in big.columns:
        if c == "index":
            continue
        v = pd.to_numeric(big[c], errors="coerce")
        if v.notna().all() and src[c].nunique() > 100:
            jittered = v.to_numpy() * (1 + 1e-12 * rng.standard_normal(a.rows))
            big[c] = [repr(float(x)) for x in jittered]
    csv = a.work / "runs.csv"
    big.to_csv(csv, index=False)

    gz = a.work / "runs.csv.gz"
    with open(csv, "rb") as f, gzip.open(gz, "wb", compresslevel=6) as g:
        shutil.copyfileobj(f, g)
    df = pd.read_csv(csv)
    pq = {c: a.work / f"runs.{c}.parquet" for c in ["snappy", "zstd"]}
    for c, path in pq.items():
        df.to_parquet(path, compression=c, index=False)

    mb = lambda path: path.stat().st_size / 1e6
    rows = [
        ("runs.csv", csv, lambda: pd.read_csv(csv), lambda: pl.read_csv(csv)),
        ("runs.csv, pandas engine=pyarrow", csv, lambda: pd.read_csv(csv, engine="pyarrow"), None),
        ("runs.csv.gz (gzip -6)", gz, lambda: pd.read_csv(gz), lambda: pl.read_csv(gz)),
        ("runs.parquet (snappy)", pq["snappy"], lambda: pd.read_parquet(pq["snappy"]),
         lambda: pl.read_parquet(pq["snappy"])),
        ("runs.parquet (zstd)", pq["zstd"], lambda: pd.read_parquet(pq["zstd"]),
         lambda: pl.read_parquet(pq["zstd"])),
    ]
    print(f"{a.rows} rows x {len(df.columns)} columns; pandas {pd.__version__}, polars {pl.__version__}, "
          f"pyarrow {__import__('pyarrow').__version__}")
    print("| file | MB | pandas load [s] | polars load [s] |")
    print("|---|---:|---:|---:|")
    for name, path, pd_read, pl_read in rows:
        t_pl = f"{best(pl_read):.2f}" if pl_read else "-"
        print(f"| {name} | {mb(path):.0f} | {best(pd_read):.2f} | {t_pl} |", flush=True)


if __name__ == "__main__":
    main()
