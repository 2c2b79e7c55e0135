"""`identify`: the axis model fitted to a run's log, from a `Result`, a DataFrame and the CSV the
`crane` command writes, alike and as `crane identify --json` finds it."""

from __future__ import annotations

import json
import sys

import pytest

import cranestack as cs
from conftest import EXPERIMENTS, run_cli

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")

IDENTIFY = EXPERIMENTS / "identify.toml"


@pytest.fixture(scope="module")
def excitation() -> cs.Result:
    return cs.run(IDENTIFY)


@pytest.fixture(scope="module")
def cli_identified(crane_cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("identify")
    run_cli(crane_cli, "run", str(IDENTIFY), "--out", str(d / "run"))
    p = run_cli(
        crane_cli, "identify", str(d / "run" / "log.csv"), "--json",
        "--out", str(d / "crane.toml"), "--figure", str(d / "fit.png"),
    )
    return d / "run" / "log.csv", json.loads(p.stdout)


def check(found):
    assert found["ok"] is True
    assert found["failures"] == [] or not found["failures"]
    assert found["summary"]
    fragment = tomllib.loads(found["toml"])
    crane = fragment["crane"]
    assert crane["load_mass"] > 0
    for axis in "xyl":
        assert crane[axis]["inertia"] > 0 and crane[axis]["damping"] > 0
        assert crane[axis]["coulomb_pos"] > 0 and crane[axis]["coulomb_neg"] > 0
    return found["result"]["axes"], found["result"]["load_mass"]


def test_identify_from_a_result(excitation):
    assert excitation.completed
    check(cs.identify(excitation))


def test_identify_from_a_dataframe_equals_from_the_result(excitation):
    pytest.importorskip("pandas")
    assert check(cs.identify(excitation.to_pandas())) == check(cs.identify(excitation))


def test_identify_from_the_cli_csv_equals_crane_identify(excitation, cli_identified):
    csv, cli = cli_identified
    from_csv = check(cs.identify(str(csv)))
    assert from_csv == (cli["axes"], cli["load_mass"])
    # The simulated run is the CLI's run: the same fit from memory.
    assert check(cs.identify(excitation)) == from_csv


def test_identified_crane_runs(excitation):
    fragment = tomllib.loads(cs.identify(excitation)["toml"])
    r = cs.run(cs.FAST_TOML, crane=fragment["crane"], trajectory={"repetitions": 1})
    assert r.completed


def test_identify_without_the_needed_columns_is_refused():
    with pytest.raises(ValueError, match="u_x"):
        cs.identify({"t": [0.0, 0.01], "x": [0.0, 0.0]})
