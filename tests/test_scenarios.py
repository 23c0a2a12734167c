"""Scenarios: built-ins, the YAML schema of the issue, and named errors for invalid input."""

import os

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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
        (_with(initial__spread={"eta": [0.1, 0.1, 0.0]}), r"initial\.spread moved to scenario\.randomize"),
        (_with(randomize={"disturbance_scale": 1.0}), r"randomize\.disturbance_scale must be in \[0, 1\)"),
        (_with(randomize={"time_offset": -1.0}), r"randomize\.time_offset"),
        (_with(randomize={"eta": [0.1, -0.1, 0.0]}), r"randomize\.eta"),
        (_with(randomize={"phase": 1.0}), r"randomize: unknown keys \['phase'\]"),
        (_with(sensors={"eta_noise": [0.1, -0.1, 0.0]}), r"sensors\.eta_noise\[1\]"),
        (_with(sensors={"nu_bias": [0.0, 0.0]}), r"sensors\.nu_bias must be a number or a list of 3"),
        (_with(sensors={"gps": 1.0}), r"sensors: unknown keys \['gps'\]"),
        (_with(actuators={"time_constant": -0.1}), r"actuators\.time_constant"),
        (_with(actuators={"rate_limits": [10.0, 0.0, 5.0]}), r"actuators\.rate_limits\[1\]"),
        (_with(actuators={"lag": 0.1}), r"actuators: unknown keys \['lag'\]"),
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


# ---------------------------------------------------------------- randomize: seeds are real repetitions
def _randomized(offset=3.0, scale=0.25):
    return load_scenario(
        {
            "name": "r",
            "vessel": {"damping": "paper"},
            "nominal": {"damping": "none"},
            "horizon": 2.0,
            "initial": {"eta": [-1.0, -1.0, 0.0], "nu": [0.3, 0.0, 0.0]},
            "randomize": {
                "eta": [0.5, 0.5, 0.2],
                "nu": [0.1, 0.1, 0.05],
                "time_offset": offset,
                "disturbance_scale": scale,
            },
            "reference": {"type": "paper"},
            "disturbances": [{"type": "sinusoid", "amplitude": [-7.5, 2.6, -3.0], "omega": [1.0, 1.1, 1.0]}],
        }
    )


def test_randomize_shifts_the_exogenous_signals_and_scales_the_forces_per_run():
    # known answer: run i sees the reference and the sinusoids at t + offset_i (on the step grid), the force
    # times scale_i, while its own clock t starts at 0
    from usv_envs.simulator import Simulator

    sc = _randomized()
    sim = Simulator(sc, 4)
    state = sim.reset([np.random.default_rng(s) for s in range(4)])
    for _ in range(7):
        state = sim.step(state, None, None)
    off, scale = sim._offset, sim._scale
    assert len(set(off.tolist())) == 4 and np.all((0 <= off) & (off <= 300)) and np.all(np.abs(scale - 1) <= 0.25)
    np.testing.assert_allclose(state.t, 7 * sc.dt)
    t = (7 + off) * sc.dt
    ref = np.stack(sc.reference(t), axis=1)
    np.testing.assert_allclose(state.ref, ref, rtol=1e-12, atol=1e-12)
    force = np.stack([-7.5 * np.sin(t), 2.6 * np.sin(1.1 * t), -3.0 * np.sin(t)], axis=1) * scale[:, None]
    np.testing.assert_allclose(state.time_force, force, rtol=1e-12, atol=1e-12)


def test_randomize_draws_the_initial_state_within_its_spread_and_repeats_per_seed():
    from usv_envs.simulator import Simulator

    sc = _randomized()
    a = Simulator(sc, 3).reset([np.random.default_rng(s) for s in (0, 1, 2)])
    b = Simulator(sc, 3).reset([np.random.default_rng(s) for s in (0, 1, 2)])
    np.testing.assert_array_equal(a.data, b.data)  # same seeds, same draws
    assert len({tuple(r) for r in a.eta.round(12)}) == 3
    assert np.all(np.abs(a.eta - [-1.0, -1.0, 0.0]) <= [0.5, 0.5, 0.2])
    assert np.all(np.abs(a.nu - [0.3, 0.0, 0.0]) <= [0.1, 0.1, 0.05])
    fixed = sc.without_randomization()
    assert not fixed.randomized and sc.randomized
    c = Simulator(fixed, 2).reset([np.random.default_rng(s) for s in (0, 1)])
    np.testing.assert_array_equal(c.data[0], c.data[1])


def test_every_builtin_randomizes_its_seeds():
    from baselines import DOBSMC
    from usv_envs.rollout import rollouts, run_metrics

    for name in BUILTIN_SCENARIOS:
        sc = load_scenario(name)
        assert sc.randomized, name
    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"] = 5.0
    runs = rollouts(DOBSMC(cfg), cfg, list(range(10)))
    J2 = [run_metrics(r)["J2"] for r in runs]
    assert np.std(J2) > 0 and len(set(J2)) == 10  # the seeds of `paper` are ten different episodes


def test_training_seeds_are_disjoint_from_evaluation_seeds():
    from usv_envs.seeds import TRAINING_SEEDS_FROM, training_seed

    seen = {training_seed(s, k) for s in range(20) for k in (0, 1, 99_999)}
    assert len(seen) == 60 and min(seen) == TRAINING_SEEDS_FROM  # one env seed per (run, episode), none below
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="training seed must be an integer >= 0"):
            training_seed(bad)
    with pytest.raises(ValueError, match=r"offset must be an integer in \[0, 100000\)"):
        training_seed(0, 100_000)


# ---------------------------------------------------------------- hardening: bounds, file safety, fuzz
def test_work_multipliers_are_bounded_and_overflowing_values_are_the_fields_error():
    base = yaml.safe_load(load_scenario("paper").to_yaml())
    cases = [
        ({"integrator": {"substeps": 10**30}}, r"integrator\.substeps must be at most 1000"),
        ({"horizon": 1e9}, r"horizon / integrator\.dt must be at most 10,000,000 steps"),
        (
            {"disturbances": [{"type": "waves", "hs": 0.04, "tp": 1.2, "components": 10**7}]},
            r"components must be at most 10000",
        ),
        ({"reference": {"type": "figure8", "period": 1e-300}}, r"scenario\.reference: its values do not give"),
        ({"disturbances": [{"type": "waves", "hs": 1e308, "tp": 1.2}]}, r"disturbances\[waves\]: its values"),
        ({"disturbances": [{"type": "waves", "hs": 0.04, "tp": 1e-300}]}, r"disturbances\[waves\]: its values"),
    ]
    for change, match in cases:
        with pytest.raises(ValueError, match=match):
            load_scenario({**base, **change})


def test_scenario_files_are_read_safely(tmp_path):
    bomb = tmp_path / "bomb.yaml"  # 422 bytes that expand to 9^9 strings under a plain YAML load
    lines = ['a: &a ["x","x","x","x","x","x","x","x","x"]']
    lines += [f"{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]" for p, c in zip("abcdefgh", "bcdefghi")]
    bomb.write_text("\n".join(lines) + "\nname: *i\n")
    with pytest.raises(ValueError, match=r"uses \d+ YAML aliases; at most 50"):
        load_scenario(str(bomb))
    big = tmp_path / "big.yaml"
    big.write_text("name: x\n# " + "x" * 2_000_000 + "\n")
    with pytest.raises(ValueError, match="at most 1,000,000 are read"):
        load_scenario(str(big))
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(b"name: caf\xe9\n")
    with pytest.raises(ValueError, match="is not UTF-8 text"):
        load_scenario(str(latin))


FUZZ_EXAMPLES = int(os.environ.get("USV_FUZZ_EXAMPLES", "120"))  # more in a long local run
_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**40), 10**40),
    st.text(max_size=5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.floats(allow_nan=True), max_size=4),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)
_FIELDS = [
    ("horizon",),
    ("gamma1",),
    ("max_position_error",),
    ("actuator_limits",),
    ("initial", "eta"),
    ("initial", "nu"),
    ("integrator", "dt"),
    ("integrator", "substeps"),
    ("integrator", "method"),
    ("costs", "Q"),
    ("costs", "R"),
    ("randomize", "eta"),
    ("randomize", "time_offset"),
    ("sensors", "eta_noise"),
    ("actuators", "time_constant"),
    ("actuators", "rate_limits"),
    ("reference", "type"),
    ("vessel", "mass_scale"),
    ("vessel", "damping"),
    ("nominal", "mass_scale"),
    ("disturbances",),
]


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(_FIELDS), value=_VALUES)
def test_fuzzed_scenarios_give_a_named_error_or_a_finite_or_terminated_episode(field, value):
    # any value in any field: a ValueError naming the field, or an episode whose every step is finite or
    # ends as diverged (never a traceback of another type, never a silent NaN)
    from usv_envs import USVStackelbergEnv

    cfg = yaml.safe_load(load_scenario("calm").to_yaml())
    cfg["horizon"] = 1.0
    target = cfg
    for key in field[:-1]:
        target = target[key]
    target[field[-1]] = value
    try:
        sc = load_scenario(cfg)
    except ValueError as err:
        assert field[0] in str(err) or "scenario" in str(err)
        return
    env = USVStackelbergEnv(sc)
    obs, _ = env.reset(seed=0)
    assert np.isfinite(obs).all() or env.sim_state.diverged[0]
    for _ in range(20):
        obs, reward, term, trunc, info = env.step(np.zeros(3))
        if term:
            assert info["diverged"] and info["diverged_reason"] > 0
            break
        assert np.isfinite(obs).all() and np.isfinite(reward)
        if trunc:
            break
