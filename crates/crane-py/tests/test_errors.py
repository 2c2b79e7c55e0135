"""Errors: what the `crane` command refuses is refused here, as a `ValueError` naming the key."""

from __future__ import annotations

import pytest

import cranestack as cs
from conftest import EXPERIMENTS

FAST = EXPERIMENTS / "fast.toml"


def test_experiment_error_is_a_value_error():
    assert issubclass(cs.ExperimentError, ValueError)


def test_out_of_range_value_names_the_key_and_the_range():
    with pytest.raises(cs.ExperimentError) as e:
        cs.run(FAST, crane={"load_mass": -1})
    assert e.value.key == "crane.load_mass"
    assert "-1" in str(e.value) and "kg" in str(e.value)
    assert "fast.toml" in e.value.file


def test_wrong_type_names_the_dotted_key():
    with pytest.raises(cs.ExperimentError) as e:
        cs.Controller(FAST, plant__x__coulomb_pos="abc")
    assert e.value.key == "plant.x.coulomb_pos"
    assert "abc" in str(e.value)


def test_unknown_method_lists_the_known_ones():
    with pytest.raises(cs.ExperimentError) as e:
        cs.run(FAST, method="nope")
    assert e.value.key == "controller.method"
    assert "nope" in str(e.value)
    assert all(m in str(e.value) for m in cs.methods())


def test_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "no-such-experiment.toml"
    with pytest.raises(cs.ExperimentError) as e:
        cs.run(missing)
    assert str(missing) in str(e.value)
    with pytest.raises(cs.ExperimentError, match="no-such-experiment"):
        cs.Plant(str(missing))


def test_toml_syntax_error_gives_the_line():
    text = '[trajectory]\npreset = "fast"\nrepetitions = = 3\n'
    with pytest.raises(cs.ExperimentError) as e:
        cs.run(text)
    assert e.value.line == 3
    assert ":3:" in str(e.value)


def test_unknown_key_is_refused():
    with pytest.raises(cs.ExperimentError) as e:
        cs.run(cs.FAST_TOML, crane={"load_mas": 1.0})
    assert "load_mas" in str(e.value)


def test_step_with_four_numbers_is_a_value_error():
    ctrl = cs.Controller(cs.FAST_TOML)
    with pytest.raises(ValueError, match="4 numbers given, 5 needed"):
        ctrl.step([0.1, 0.2, 0.3, 0.0])
    assert ctrl.k == 0  # nothing stepped


def test_plant_step_with_nan_is_a_value_error():
    plant = cs.Plant(cs.FAST_TOML)
    with pytest.raises(ValueError, match="finite"):
        plant.step([float("nan"), 0.0, 0.0])
    assert plant.k == 0
    plant.step([0.0, 0.0, 0.0])  # it goes on
    assert plant.k == 1


def test_design_with_positive_poles_names_the_option():
    with pytest.raises(ValueError, match="poles="):
        cs.design(cs.FAST_TOML, poles=[1, 2])


def test_a_non_toml_override_value_is_a_type_error():
    with pytest.raises(TypeError, match="crane.load_mass"):
        cs.run(cs.FAST_TOML, crane={"load_mass": object()})


def test_a_force_drive_without_its_command_limit_is_refused_naming_the_key():
    # The default limit is the lab rig's ±24 V: a force drive must say its own, in N.
    with pytest.raises(cs.ExperimentError) as e:
        cs.experiment(cs.FAST_TOML, crane={"x": {"drive": "force", "mass": 10.0, "damping": 5.0}})
    assert e.value.key == "controller.command_limit"
    assert "force" in str(e.value) and "x axis" in str(e.value)


def test_stale_out_of_range_is_a_value_error():
    ctrl = cs.Controller(cs.FAST_TOML)
    for bad in (-1, 32, 1000):
        with pytest.raises(ValueError, match=r"stale"):
            ctrl.step([0.05, 0.05, 0.2, 0.0, 0.0], stale=bad)
