#!/usr/bin/env python3
"""No circle of files: within each crate under crates/, the modules' `crate::` and `super::`
imports (comments and test modules left out) form no cycle, a module and its own parent or child
aside. Prints each crate's cycles; exits 1 if there is any.

    python3 tools/module_cycles.py
"""
import glob
import os
import re
import sys


def module(crate, path):
    rel = os.path.relpath(path, f"crates/{crate}/src")[:-3]
    if rel.endswith("/mod"):
        rel = rel[:-4]
    return "" if rel in ("lib", "main") else rel.replace("/", "::")


def imports(crate, files):
    mods = {module(crate, f): f for f in files}
    edges = {m: set() for m in mods}
    for m, f in mods.items():
        text = open(f).read().split("#[cfg(test)]")[0]
        text = "\n".join(line.split("//")[0] for line in text.split("\n"))
        for used in re.findall(r"\bcrate::([a-z_]+(?:::[a-z_]+)*)", text):
            parts = used.split("::")
            for k in range(len(parts), 0, -1):
                cand = "::".join(parts[:k])
                if cand in mods and cand != m:
                    edges[m].add(cand)
                    break
        base = "::".join(m.split("::")[:-1])
        for used in re.findall(r"\bsuper::([a-z_]+)", text):
            cand = f"{base}::{used}" if base else used
            if cand in mods and cand != m:
                edges[m].add(cand)
    return edges


def related(a, b):
    return a == "" or b == "" or a == b or b.startswith(a + "::") or a.startswith(b + "::")


def cycles(edges):
    found = set()
    for start in edges:
        stack = [(start, [start])]
        while stack:
            node, path = stack.pop()
            for nxt in edges[node]:
                if related(node, nxt):
                    continue
                if nxt == start:
                    found.add(tuple(sorted(path)))
                elif nxt not in path and len(path) < 8:
                    stack.append((nxt, path + [nxt]))
    return sorted(found)


def main():
    bad = 0
    for crate in sorted(os.path.basename(os.path.dirname(d)) for d in glob.glob("crates/*/")):
        files = glob.glob(f"crates/{crate}/src/**/*.rs", recursive=True)
        found = cycles(imports(crate, files))
        bad += len(found)
        print(f"{crate}: " + ("no cycle" if not found else "; ".join(" <-> ".join(c) for c in found)))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
