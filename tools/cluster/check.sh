#!/usr/bin/env bash
# Checks the cluster files of tools/cluster (docs/cluster.md), offline once installed:
#   1. the shell scripts parse (bash -n) and pass shellcheck (Debian's package, installed if
#      missing and root);
#   2. the Kubernetes manifests validate against the Kubernetes OpenAPI schema, strict (unknown
#      fields refused), with kubernetes-validate (PyPI; it bundles the schemas, so the
#      validation itself needs no network), installed into a fresh venv in a temporary folder;
#   3. k8s_check.py: what that schema does not check (it has no enums: `completionMode: Indexd`
#      passes it) and that the manifests agree (N, image, output, claim, ReadWriteMany);
#   4. that 2 and 3 refuse broken copies of the manifests (a misspelt field, a string for a
#      number, `completionMode: Indexd`, N changed in one place), so the checks cannot pass
#      vacuously;
#   5. slurm_submit.sh against a stub sbatch: the array 1-N, then the merge afterok on it;
#   6. the Slurm job without Slurm (local_array.sh: 3 shards of 6 runs of experiments/sweep.toml,
#      the merge, compared with the unsharded sweep) and the Indexed Job's pods run here
#      (k8s_check.py --run), with the release binary (built if missing).
# Exits non-zero on any failure. The Dockerfile is not built (no container engine in CI).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() {
  echo "check.sh: $*" >&2
  exit 1
}

# 1. Shell scripts.
scripts=(tools/cluster/*.sh)
for s in "${scripts[@]}"; do
  bash -n "$s" || fail "$s does not parse"
done
if ! command -v shellcheck >/dev/null && [[ $(id -u) == 0 ]] && command -v apt-get >/dev/null; then
  apt-get install -y -qq shellcheck >/dev/null 2>&1 ||
    { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq shellcheck >/dev/null 2>&1; } || true
fi
command -v shellcheck >/dev/null || fail "shellcheck is not installed (apt-get install shellcheck)"
shellcheck "${scripts[@]}" || fail "shellcheck found the above"
echo "check.sh: ${#scripts[@]} scripts parse and pass shellcheck $(shellcheck --version | sed -n 's/^version: //p')"

# 2. The schema.
python3 -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install --quiet --disable-pip-version-check 'kubernetes-validate==1.37.0'
validate() { "$tmp/venv/bin/kubernetes-validate" --strict --quiet "$@"; }
manifests=(tools/cluster/k8s-pvc.yaml tools/cluster/k8s-sweep-job.yaml tools/cluster/k8s-merge-job.yaml)
validate "${manifests[@]}" || fail "the manifests do not validate against the Kubernetes schema (above)"
# 3. What the schema does not check.
"$tmp/venv/bin/python" tools/cluster/k8s_check.py tools/cluster >/dev/null || fail "the manifests disagree (above)"
echo "check.sh: ${manifests[*]} valid (kubernetes-validate $("$tmp/venv/bin/kubernetes-validate" --version | awk '{print $NF}'), strict) and consistent"

# 4. Broken copies must be refused.
broken() { # broken FILE SED-EXPRESSION WHAT: the copy of FILE edited so must fail 2 or 3
  local file=$1 edit=$2 what=$3
  rm -rf "$tmp/broken" && cp -r tools/cluster "$tmp/broken"
  sed -i "$edit" "$tmp/broken/$file"
  cmp -s "tools/cluster/$file" "$tmp/broken/$file" && fail "the edit '$edit' changed nothing in $file"
  if validate "$tmp/broken/$file" >/dev/null 2>&1 &&
    "$tmp/venv/bin/python" tools/cluster/k8s_check.py "$tmp/broken" >/dev/null 2>&1; then
    fail "a broken $file ($what) passed the checks"
  fi
}
broken k8s-sweep-job.yaml 's/completionMode: Indexed/completionMode: Indexd/' "completionMode: Indexd"
broken k8s-sweep-job.yaml 's/completionMode:/completionMod:/' "a misspelt field"
broken k8s-sweep-job.yaml 's/^  completions: \([0-9]*\)/  completions: "\1"/' "completions a string"
broken k8s-sweep-job.yaml 's/^  completions: [0-9]*/  completions: 9/' "completions not SWEEP_SHARDS"
broken k8s-merge-job.yaml 's/claimName: .*/claimName: elsewhere/' "the merge on another claim"
broken k8s-pvc.yaml 's/ReadWriteMany/ReadWriteOnce/' "a ReadWriteOnce claim"
echo "check.sh: 6 broken copies of the manifests refused"

# 5. slurm_submit.sh's two sbatch calls, against a stub that logs them.
cat >"$tmp/sbatch" <<'STUB'
#!/usr/bin/env bash
echo "$*" >>"$(dirname "$0")/sbatch.log"
n=$(wc -l <"$(dirname "$0")/sbatch.log")
echo "$((4000 + n));cluster"
STUB
chmod +x "$tmp/sbatch"
CRANE_SBATCH=$tmp/sbatch SWEEP_SHARDS=5 bash tools/cluster/slurm_submit.sh --partition=short >/dev/null
mapfile -t calls <"$tmp/sbatch.log"
[[ ${#calls[@]} == 2 ]] || fail "slurm_submit.sh called sbatch ${#calls[@]} times, not 2"
[[ ${calls[0]} == "--parsable --export=ALL --array=1-5 --partition=short $here/slurm_sweep.sh" ]] ||
  fail "slurm_submit.sh's array: sbatch ${calls[0]}"
[[ ${calls[1]} == "--parsable --export=ALL --dependency=afterok:4001 --partition=short $here/slurm_merge.sh" ]] ||
  fail "slurm_submit.sh's merge: sbatch ${calls[1]}"
echo "check.sh: slurm_submit.sh submits the array 1-N and the merge afterok on it"

# 6. The Slurm job and the Kubernetes pods, run here.
crane=target/release/crane
[[ -x $crane ]] || cargo build --release --quiet -p crane-cli
# (Any SWEEP_* of the caller's environment left out: the check is of the defaults.)
env -u SWEEP_OUT -u SWEEP_SEED -u SWEEP_METHOD -u SWEEP_SCRATCH -u SWEEP_PROGRESS SWEEP_SHARDS=3 SWEEP_RUNS=6 \
  SWEEP_FILE=experiments/sweep.toml CRANE="$root/$crane" bash tools/cluster/local_array.sh | sed 's/^/check.sh: /'
"$tmp/venv/bin/python" tools/cluster/k8s_check.py tools/cluster --run "$crane" --runs 10 | sed 's/^/check.sh: /'
echo "check.sh: tools/cluster passed"
