"""``costs.Qe``, the tracking weight in r2: the scenario field, the simulator's r2 (an exact identity on one
trajectory), the optimum of that cost (the two optima's cross inequalities and the replay), and the
controllers whose games do not contain it refusing it."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.experiments.optimum import optimum, replay
from usv_envs import load_scenario
from usv_envs.rollout import leader_cost, rollout

QE = 170.723  # 20.3 x 2.9^2 per axis: Q on Gamma1 e


def _exact(horizon: float, Qe=None):
    sc = load_scenario("paper").without_randomization()
    costs = dict(sc.config["costs"]) if Qe is None else {**sc.config["costs"], "Qe": Qe}
    return load_scenario({**sc.config, "horizon": horizon, "costs": costs})


def test_the_field_defaults_to_zero_and_is_validated():
    sc = load_scenario("paper")
    assert not sc.tracking_weight and np.array_equal(sc.Qe, np.zeros((3, 3))) and "Qe" not in sc.config["costs"]
    np.testing.assert_array_equal(_exact(1.0, [1.0, 2.0, 0.0]).Qe, np.diag([1.0, 2.0, 0.0]))  # semidefinite: fine
    assert load_scenario(yaml.safe_load(_exact(1.0, QE).to_yaml())).tracking_weight  # the YAML keeps it
    for bad, message in ((-1.0, "positive semidefinite"), ([1.0, 2.0], "a list of 3"), ("x", "must be a number")):
        with pytest.raises(ValueError, match=f"scenario.costs.Qe.*{message}"):
            _exact(1.0, bad)


def test_r2_adds_e_Qe_e_to_the_same_trajectory():
    # DOB-SMC does not read the costs: the same forces, the same states; J2 grows by exactly dt sum e' Qe e
    Qe = np.array([[QE, 10.0, 0.0], [10.0, 50.0, 0.0], [0.0, 0.0, 3.0]])
    plain, weighted = _exact(5.0), _exact(5.0, Qe.tolist())
    a = rollout(make_controller("dob-smc", plain), plain, seed=0)
    b = rollout(make_controller("dob-smc", weighted), weighted, seed=0)
    np.testing.assert_array_equal(a["tau"], b["tau"])
    np.testing.assert_array_equal(a["eta"], b["eta"])
    extra = np.einsum("ti,ij,tj->t", b["e"], Qe, b["e"])
    # row k holds the cost of step k - 1, evaluated at that step's start (row 0: none yet)
    np.testing.assert_allclose((b["r2"] - a["r2"])[1:], extra[:-1], rtol=1e-12, atol=1e-9)
    assert b["r2"][0] == a["r2"][0] == 0.0
    assert leader_cost(b) - leader_cost(a) == pytest.approx(plain.dt * extra[:-1].sum(), rel=1e-9)
    np.testing.assert_array_equal(a["r1"], b["r1"])  # the follower's cost is the paper's


def test_the_optimum_honours_the_tracking_weight():
    # each optimum is the least of its own cost: the plain optimum scored with Qe is not below the Qe optimum,
    # and the Qe optimum scored without Qe is not below the plain one; the Qe optimum's commands replayed
    # through the simulator give its J2
    plain, weighted = _exact(3.0), _exact(3.0, QE)
    a, b = optimum(plain, 0, cache=False), optimum(weighted, 0, cache=False)
    assert b.J2_optimal > a.J2_optimal
    b_run, a_run = replay(b, weighted), replay(a, weighted)
    assert b_run["J2"] == pytest.approx(b.J2_optimal, rel=1e-6)
    assert a_run["J2"] > b.J2_optimal * (1 + 1e-4)
    assert replay(b, plain)["J2"] > a.J2_optimal * (1 + 1e-4)


def test_the_irl_controller_refuses_a_weight_its_games_do_not_have():
    with pytest.raises(ValueError, match="sets costs.Qe .* the leader games of this value split do not contain"):
        make_controller("irl", _exact(1.0, QE))


def test_the_disturbance_splits_game_holds_the_tracking_weight_in_the_leaders_cost_only():
    from stackelberg_irl.vessel.disturbance_game import disturbance_game, disturbance_game_matrices

    plain, weighted = _exact(1.0), _exact(1.0, QE)
    Qp, Qw = disturbance_game_matrices(plain, q_scale=2.0)[2], disturbance_game_matrices(weighted, q_scale=2.0)[2]
    np.testing.assert_array_equal(Qw - Qp, np.pad(QE * np.eye(3), ((3, 6), (3, 6))))
    a, b = disturbance_game(plain, q_scale=2.0), disturbance_game(weighted, q_scale=2.0)
    assert np.linalg.eigvalsh(b.P_leader - a.P_leader).min() > 0  # a dearer tracking error: a dearer value
    ctrl = make_controller("irl-disturbance", weighted)  # accepted: its learner's cost holds Qe on J'e
    S = np.diag(ctrl.disturbance.scale)
    np.testing.assert_allclose(ctrl.learner.Q, S @ Qw[:6, :6] @ S, rtol=1e-12)


def test_the_example_scenario_is_the_papers_with_the_tracking_weight():
    example = load_scenario(str(Path(__file__).resolve().parents[1] / "examples" / "paper_tracking.yaml"))
    paper = load_scenario("paper")
    np.testing.assert_array_equal(example.Qe, QE * np.eye(3))
    assert {**example.config, "name": "paper", "costs": paper.config["costs"]} == paper.config
