"""Scenarios: built-ins, the YAML schema of the issue, and named errors for invalid input."""

import numpy as np
import pytest
import yaml

from usv_envs import BUILTIN_SCENARIOS, load_scenario

EXAMPLE = """
name: example
vessel: {model: cybership2, mass_scale: 1.0, damping: paper, damping_scale: 1.0}
nominal: {damping: none}           # what model-based controllers are told
integrator: {method: rk4, dt: 0.01, substeps: 1}
horizon: 100.0
initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
reference: {type: paper}           # or {type: circle, radius: 5.0, speed: 0.25, center: [0, 0]}, ...
disturbances:
  - {type: sinusoid, amplitude: [-7.5, 0.0, -3.0], omega: [1.0, 1.0, 1.0], phase: [0, 0, 0], bias: [0, 0, 0]}
  - {type: waves, spectrum: jonswap, hs: 0.5, tp: 2.0, direction: 0.8, components: 50}
  - {type: current, speed: 0.2, direction: 1.2}
actuator_limits: [20.0, 20.0, 10.0]    # the paper scenario needs limits above its disturbances
follower_limits: [10.0, 10.0, 5.0]
costs: {Q: 20.3, R: 0.38, G: 0.89}
max_position_error: 50.0           # optional; past it an episode terminates as diverged
"""


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_builtin_scenarios_load(name):
    sc = load_scenario(name)
    assert sc.name == name
    assert sc.horizon_steps == 10_000
    np.testing.assert_allclose(sc.Q, 20.3 * np.eye(3))


def test_paper_scenario_is_the_reconstruction():
    sc = load_scenario("paper")
    assert sc.vessel.damping_name == "paper" and sc.nominal.damping_name == "none"
    np.testing.assert_allclose(sc.nominal.mass_matrix, sc.vessel.mass_matrix)
    assert sc.eta0 == (-1.41, -1.98, 0.0) and sc.nu0 == (0.5, 0.0, 0.0)
    np.testing.assert_allclose(sc.gamma1, 2.9 * np.eye(3))
    np.testing.assert_allclose(np.diag(sc.R), 0.38)
    np.testing.assert_allclose(np.diag(sc.G), 0.89)
    assert sc.actuator_limits == (20.0, 20.0, 10.0)


def test_issue_example_yaml_loads_from_a_file(tmp_path):
    path = tmp_path / "example.yaml"
    path.write_text(EXAMPLE)
    sc = load_scenario(str(path))
    assert sc.name == "example"
    assert [d["type"] for d in sc.disturbances] == ["sinusoid", "waves", "current"]
    assert sc.max_position_error == 50.0
    assert sc.integrator == "rk4" and sc.dt == 0.01
    assert load_scenario(path).name == "example"


def test_weights_accept_scalar_diagonal_and_full_forms():
    base = yaml.safe_load(EXAMPLE)
    base["costs"] = {"Q": [1.0, 2.0, 3.0], "R": [[2.0, 0.5, 0.0], [0.5, 2.0, 0.0], [0.0, 0.0, 1.0]], "G": 4.0}
    sc = load_scenario(base)
    np.testing.assert_allclose(sc.Q, np.diag([1.0, 2.0, 3.0]))
    assert sc.R[0, 1] == 0.5
    np.testing.assert_allclose(sc.G, 4.0 * np.eye(3))


def _with(**changes):
    cfg = yaml.safe_load(EXAMPLE)
    for dotted, value in changes.items():
        keys = dotted.split("__")
        d = cfg
        for k in keys[:-1]:
            d = d[k]
        d[keys[-1]] = value
    return cfg


@pytest.mark.parametrize(
    "cfg, match",
    [
        (_with(integrator__dt=-0.01), r"integrator\.dt"),
        (_with(integrator__method="rk45"), r"integrator\.method"),
        (_with(integrator__substeps=0), r"integrator\.substeps"),
        (_with(costs__Q=-1.0), r"costs\.Q.*positive definite"),
        (_with(costs__R=[[1, 2, 0], [2, 1, 0], [0, 0, 1]]), r"costs\.R.*positive definite"),
        (_with(costs__G=[[1, 1, 0], [0, 1, 0], [0, 0, 1]]), r"costs\.G.*symmetric"),
        (_with(reference={"type": "spiral"}), r"reference\.type"),
        (_with(colour="red"), r"unknown keys \['colour'\]"),
        (_with(vessel__hull="box"), r"vessel: unknown keys"),
        (_with(vessel__damping="linear"), r"vessel.*damping"),
        (_with(initial__eta=[0.0, 1.0]), r"initial\.eta"),
        (_with(actuator_limits=[20.0, 0.0, 10.0]), r"actuator_limits\[1\]"),
        (_with(horizon=10.005), r"horizon"),
        (_with(max_position_error=0.0), r"max_position_error"),
        (_with(disturbances=[{"type": "waves", "hs": 0.1, "tp": 1.0, "colour": 1}]), r"disturbances\[waves\]"),
    ],
)
def test_invalid_scenarios_fail_at_construction_naming_the_field(cfg, match):
    with pytest.raises(ValueError, match=match):
        load_scenario(cfg)


def test_unknown_name_or_bad_file_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="built-in name"):
        load_scenario("stormy")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_scenario(bad)
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match="mapping"):
        load_scenario(listy)


def test_scenario_round_trips_through_yaml(tmp_path):
    sc = load_scenario("waves")
    path = tmp_path / "copy.yaml"
    path.write_text(sc.to_yaml())
    again = load_scenario(path)
    assert again.disturbances == sc.disturbances
    np.testing.assert_array_equal(again.Q, sc.Q)
