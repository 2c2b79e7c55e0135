"""What the schema does not check in the Kubernetes manifests (docs/cluster.md), then the pods'
commands run here.

The OpenAPI schema (kubernetes-validate, run by check.sh before this) checks fields and types
but not enumerated values (its schemas carry no enums: `completionMode: Indexd` passes it), nor
that the three manifests agree. This checks what the sharding relies on: the sweep Job Indexed
with `completions` equal to its SWEEP_SHARDS and the merge Job's, `parallelism` at most that,
`restartPolicy: Never` (backoffLimitPerIndex needs it), both Jobs on the same image, SWEEP_OUT
and claim, and that claim the PVC's, ReadWriteMany.

With --run CRANE, the pods' shell commands then run here as the Job controller would start them
(JOB_COMPLETION_INDEX = 0..N-1, the manifests' environment, /data and /opt/crane mapped to
temporary and repository folders, `crane` on the PATH), at SWEEP_RUNS=--runs, then the merge
Job's, and the merged summary.json is compared (but elapsed_s) with an unsharded `crane sweep`.

    python k8s_check.py tools/cluster [--run target/release/crane --runs 6]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml


def load(path):
    docs = [d for d in yaml.safe_load_all(path.read_text()) if d is not None]
    if len(docs) != 1:
        sys.exit(f"{path}: {len(docs)} documents, expected one")
    return docs[0]


def pod(job):
    spec = job["spec"]["template"]["spec"]
    (container,) = spec["containers"]
    env = {e["name"]: e.get("value", "") for e in container.get("env", [])}
    claims = [v["persistentVolumeClaim"]["claimName"] for v in spec["volumes"] if "persistentVolumeClaim" in v]
    return spec, container, env, claims


def check(folder):
    """The errors in the three manifests, as (file, what) pairs."""
    errors = []
    pvc = load(folder / "k8s-pvc.yaml")
    sweep = load(folder / "k8s-sweep-job.yaml")
    merge = load(folder / "k8s-merge-job.yaml")

    def need(ok, file, what):
        if not ok:
            errors.append(f"{file}: {what}")

    s = sweep["spec"]
    need(s.get("completionMode") == "Indexed", "k8s-sweep-job.yaml",
         f"completionMode is {s.get('completionMode')!r}, not 'Indexed' (no JOB_COMPLETION_INDEX otherwise)")
    n = s.get("completions")
    sspec, scont, senv, sclaims = pod(sweep)
    mspec, mcont, menv, mclaims = pod(merge)
    need(str(n) == senv.get("SWEEP_SHARDS"), "k8s-sweep-job.yaml",
         f"completions {n} but SWEEP_SHARDS {senv.get('SWEEP_SHARDS')!r}")
    need(str(n) == menv.get("SWEEP_SHARDS"), "k8s-merge-job.yaml",
         f"SWEEP_SHARDS {menv.get('SWEEP_SHARDS')!r} but the sweep Job's completions {n}")
    need(isinstance(s.get("parallelism"), int) and 1 <= s["parallelism"] <= (n or 0), "k8s-sweep-job.yaml",
         f"parallelism {s.get('parallelism')!r} not in [1, completions = {n}]")
    for file, spec in [("k8s-sweep-job.yaml", sspec), ("k8s-merge-job.yaml", mspec)]:
        need(spec.get("restartPolicy") == "Never", file, f"restartPolicy {spec.get('restartPolicy')!r}, not 'Never'")
    need(scont.get("image") == mcont.get("image"), "k8s-merge-job.yaml",
         f"image {mcont.get('image')!r}, the sweep Job's is {scont.get('image')!r} (one crane version for both)")
    need(senv.get("SWEEP_OUT") == menv.get("SWEEP_OUT"), "k8s-merge-job.yaml",
         f"SWEEP_OUT {menv.get('SWEEP_OUT')!r}, the sweep Job's is {senv.get('SWEEP_OUT')!r}")
    name = pvc["metadata"]["name"]
    for file, claims in [("k8s-sweep-job.yaml", sclaims), ("k8s-merge-job.yaml", mclaims)]:
        need(claims == [name], file, f"claims {claims}, not the PVC {name!r} of k8s-pvc.yaml")
    need("ReadWriteMany" in pvc["spec"].get("accessModes", []), "k8s-pvc.yaml",
         "accessModes lacks ReadWriteMany (the shards' pods run on several nodes at once)")
    return errors, (sweep, merge)


def run(folder, crane, runs, sweep, merge):
    """Runs the pods' commands here; returns an error or None."""
    crane = Path(crane).resolve()
    root = folder.resolve().parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        data.mkdir()

        def local(value):
            return value.replace("/opt/crane/experiments", str(root / "experiments")).replace("/data", str(data))

        def start(job, index=None):
            _, container, env, _ = pod(job)
            env = {k: local(v) for k, v in env.items()}
            if "SWEEP_RUNS" in env:
                env["SWEEP_RUNS"] = str(runs)
            env["PATH"] = f"{crane.parent}:{os.environ['PATH']}"
            if index is not None:
                env["JOB_COMPLETION_INDEX"] = str(index)
            cmd = container["command"] + [local(a) for a in container["args"]]
            done = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if done.returncode != 0:
                sys.stderr.write(done.stderr)
            return done.returncode, env

        for i in range(sweep["spec"]["completions"]):
            code, senv = start(sweep, i)
            if code != 0:
                return f"k8s-sweep-job.yaml: the pod of index {i} exited {code}"
        code, _ = start(merge)
        if code != 0:
            return f"k8s-merge-job.yaml: the merge pod exited {code}"
        whole = Path(tmp) / "whole"
        cmd = [str(crane), "sweep", senv["SWEEP_FILE"], "--runs", str(runs), "--seed", senv["SWEEP_SEED"],
               "--progress", "none", "--out", str(whole)]
        if senv.get("SWEEP_METHOD"):
            cmd += ["--method", senv["SWEEP_METHOD"]]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        a, b = (json.loads((d / "summary.json").read_text()) for d in (Path(senv["SWEEP_OUT"]) / "merged", whole))
        a.pop("elapsed_s"), b.pop("elapsed_s")
        if a != b:
            return "the pods' merged summary.json differs from the unsharded sweep's"
        for f in ["runs.csv", "runs.json"]:
            if (Path(senv["SWEEP_OUT"]) / "merged" / f).read_bytes() != (whole / f).read_bytes():
                return f"the pods' merged {f} differs from the unsharded sweep's"
    return None


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folder", type=Path, help="tools/cluster")
    p.add_argument("--run", metavar="CRANE", help="run the pods' commands here with this crane binary")
    p.add_argument("--runs", type=int, default=6, help="SWEEP_RUNS for --run [default 6]")
    a = p.parse_args()
    errors, (sweep, merge) = check(a.folder)
    for e in errors:
        print(f"k8s_check.py: {e}", file=sys.stderr)
    if errors:
        sys.exit(1)
    if a.run:
        err = run(a.folder, a.run, a.runs, sweep, merge)
        if err:
            sys.exit(f"k8s_check.py: {err}")
        n = sweep["spec"]["completions"]
        print(f"k8s_check.py: the {n} pods of the Indexed Job and the merge, run here on {a.runs} runs, "
              "give the unsharded sweep")
    else:
        print("k8s_check.py: the manifests agree")


if __name__ == "__main__":
    main()
