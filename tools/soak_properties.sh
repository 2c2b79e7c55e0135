#!/usr/bin/env bash
# Soaks the property tests with fresh random seeds (the tests themselves draw from a fixed seed,
# so that CI reproduces). Each round runs the reliability, file and controller properties with a
# new PROPTEST_RNG_SEED, each with its own number of cases unless CASES is given (PROPTEST_CASES
# then sets every property's, the MPC's too: mind its 2 s a case); a failure prints its seed and
# proptest's minimal case, which then goes into the tests as a named regression case (never
# deleted to make CI pass). One round takes about 5 minutes on 2 cores.
#
#   tools/soak_properties.sh [ROUNDS] [CASES]     # default 5 rounds, each property's own cases
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-5}
if [[ -n ${2:-} ]]; then
  export PROPTEST_CASES=$2
fi
cargo test --release -p crane-sim --test reliability --test file_invariants --no-run --quiet
cargo test --release -p crane-control --test invariants --no-run --quiet
for ((r = 1; r <= rounds; r++)); do
  seed=$(od -An -N8 -tu8 /dev/urandom | tr -d ' ')
  echo "round $r of $rounds: PROPTEST_RNG_SEED=$seed${PROPTEST_CASES:+ PROPTEST_CASES=$PROPTEST_CASES}"
  if ! PROPTEST_RNG_SEED=$seed cargo test --release -p crane-sim --test reliability --test file_invariants --quiet ||
    ! PROPTEST_RNG_SEED=$seed cargo test --release -p crane-control --test invariants --quiet; then
    echo "failed with PROPTEST_RNG_SEED=$seed (rerun with that seed to reproduce)" >&2
    exit 1
  fi
done
echo "no failure in $rounds rounds"
