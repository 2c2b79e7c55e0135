#!/usr/bin/env python3
"""Writes the golden files of `tests/golden.rs` from the logs of the commit before the seams
refactor (bcd8f8a): `crane compare experiments/{fast,slow}.toml --out DIR/{fast,slow}`, then
`make_golden.py DIR`.

That commit's log.csv had a malformed header: after `u_l` its rows carried `rejected, zone, move,
fault` while the header named only `zone, move`. This script reads the rows with their true names.

Per column it stores FNV-1a 64 over the values: a number as the 8 little-endian bytes of its f64,
a text as its UTF-8 bytes followed by a 0 byte. It also stores a few sample rows and the metrics.
"""
import csv, json, struct, sys

FNV_OFFSET, FNV_PRIME, MASK = 0xcbf29ce484222325, 0x100000001b3, (1 << 64) - 1
TEXT = {"zone", "fault"}


def fnv(h, data):
    for b in data:
        h = ((h ^ b) * FNV_PRIME) & MASK
    return h


def main(root):
    for exp in ["fast", "slow"]:
        for sc in ["I", "II", "III"]:
            d = f"{root}/{exp}/{sc}"
            with open(f"{d}/log.csv", newline="") as f:
                rows = list(csv.reader(f))
            header = rows[0]
            assert header[-2:] == ["zone", "move"]
            names = header[:-2] + ["rejected", "zone", "move", "fault"]
            body = rows[1:]
            assert all(len(r) == len(names) for r in body)
            hashes = {}
            for j, n in enumerate(names):
                h = FNV_OFFSET
                for r in body:
                    if n in TEXT:
                        h = fnv(h, r[j].encode() + b"\0")
                    else:
                        h = fnv(h, struct.pack("<d", float(r[j])))
                hashes[n] = f"{h:016x}"
            picks = [0, 1, len(body) // 3, len(body) // 2, len(body) - 1]
            samples = [
                {n: (r[j] if n in TEXT else float(r[j])) for j, n in enumerate(names)}
                for r in (body[i] for i in picks)
            ]
            with open(f"{d}/metrics.json") as f:
                metrics = json.load(f)
            out = {"rows": len(body), "columns": hashes, "samples": samples, "metrics": metrics}
            with open(f"{exp}-{sc}.json", "w") as f:
                json.dump(out, f, indent=1, sort_keys=True)
                f.write("\n")


if __name__ == "__main__":
    main(sys.argv[1])
