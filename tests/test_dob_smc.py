"""DOB-SMC on the paper scenario: the behaviour docs/method.md section 6 reports, through the env."""

import json

import numpy as np
import pytest
import yaml

from baselines import DOBSMC, DOBSMCGains
from usv_envs import load_scenario
from usv_envs.model import damping_matrix
from usv_envs.rollout import rollout, tracking_metrics


@pytest.fixture(scope="module")
def paper_run():
    sc = load_scenario("paper").without_randomization()  # docs/method.md's experiment: the paper's start and phases
    return rollout(DOBSMC(sc, DOBSMCGains.paper()), sc, seed=0)


def test_dob_smc_settles_and_tracks_the_paper_reference(paper_run):
    t, e = paper_run["t"], paper_run["e"]
    pos = np.hypot(e[:, 0], e[:, 1])
    assert pos[0] == pytest.approx(np.hypot(-1.41, -1.98), rel=1e-3)  # the 2.4 m initial error
    late = t >= 30.0
    assert pos[late].max() < 0.06  # "a few centimetres"
    assert np.abs(e[late, 2]).max() < 0.12  # "about 0.08 rad"
    assert pos[t >= 25.0][0] < 0.1  # settled in about 25 s
    assert not paper_run["diverged"]


def test_observer_estimates_the_lumped_disturbance():
    # calm water on a straight line: the only unknown is the damping the nominal model leaves
    # out, constant once the vessel settles, so d_hat -> d = -D(nu) nu
    cfg = yaml.safe_load(load_scenario("calm").to_yaml())
    cfg["reference"] = {"type": "line", "speed": 0.3, "course": 0.4}
    sc = load_scenario(cfg)
    ctrl = DOBSMC(sc)
    traj = rollout(ctrl, sc, seed=0, max_steps=6000)
    nu = traj["nu"][-1]
    d_true = -damping_matrix(sc.vessel, nu) @ nu
    assert np.abs(d_true).max() > 0.4
    np.testing.assert_allclose(ctrl.d_hat, d_true, atol=1e-3)


def test_observer_starts_at_zero_estimate():
    # with xi(0) = -K0 M nu(0) the first command has no observer spike: it is the command of d_hat = 0,
    # within the actuator limits before any saturation (the env's saturation flags stay off)
    ctrl = DOBSMC("paper", DOBSMCGains.paper())  # docs/method.md's gains (the matched ones saturate at once)
    traj = rollout(ctrl, "paper", seed=0, max_steps=1)
    assert not traj["leader_saturated"][1].any()
    ctrl.reset()
    info = {
        "eta": np.array([0.0, 0.0, 0.0]),
        "nu": np.array([0.5, 0.0, 0.0]),
        "eta_ref": np.zeros(3),
        "eta_ref_dot": np.zeros(3),
        "eta_ref_ddot": np.zeros(3),
    }
    ctrl.act(None, info)
    np.testing.assert_allclose(ctrl.d_hat, 0.0, atol=1e-12)


def test_the_observer_matters(paper_run):
    # without it (K0 -> 0) the error is several times larger (docs/method.md section 6)
    sc = load_scenario("paper").without_randomization()
    no_dob = rollout(DOBSMC(sc, DOBSMCGains(K0=1e-9)), sc, seed=0)
    with_dob = tracking_metrics(paper_run, after=30.0)["rmse_position"]
    assert tracking_metrics(no_dob, after=30.0)["rmse_position"] > 3 * with_dob


def test_save_load_round_trip_and_bad_files(tmp_path):
    ctrl = DOBSMC("waves", DOBSMCGains(K=(3.0, 3.0, 1.5)))
    path = tmp_path / "dob.json"
    ctrl.save(path)
    again = DOBSMC.load(path)
    assert again.gains == ctrl.gains and again.scenario.name == "waves"
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a DOB-SMC controller file"):
        DOBSMC.load(tmp_path / "junk.json")
    (tmp_path / "other.json").write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(ValueError, match="not a DOB-SMC controller file"):
        DOBSMC.load(tmp_path / "other.json")
    payload = json.loads(path.read_text())
    payload["version"] = 99
    (tmp_path / "future.json").write_text(json.dumps(payload))
    with pytest.raises(ValueError, match="version 99"):
        DOBSMC.load(tmp_path / "future.json")


def test_invalid_gains_are_rejected():
    with pytest.raises(ValueError, match=r"DOBSMCGains.K\[1\]"):
        DOBSMCGains(K=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="phi"):
        DOBSMCGains(phi=0.0)


def test_the_matched_default_is_the_irl_loops_gains_and_holds_the_paper_scenario_within_1_cm():
    sc = load_scenario("paper")
    g = DOBSMC(sc).gains
    np.testing.assert_allclose(g.gamma1, np.diag(sc.gamma1))  # the IRL controller's virtual control
    np.testing.assert_allclose(g.K, 2.2 * np.diag(sc.nominal.mass_matrix))  # Gamma_theta M
    assert g.K0 == (10.0, 10.0, 10.0) and DOBSMCGains.paper() == DOBSMCGains()
    from usv_envs.rollout import rollouts, run_metrics

    runs = [run_metrics(r) for r in rollouts(DOBSMC(sc), sc, list(range(5)))]
    late = [r["rmse_position_after_30s"] for r in runs]
    assert max(late) <= 0.01 and np.std(late) > 0  # measured 0.0027 +- 0.0003 m
    with pytest.raises(ValueError, match="theta_gain"):
        DOBSMCGains.matched(sc, theta_gain=0.0)


def test_the_compiled_kernel_is_the_numpy_specification():
    # DOBSMC(compiled=False) runs dob_smc_act (numpy matrices) per vessel; the kernel writes the products
    # out in another order, so the two agree to 1e-12 (not bit for bit), observer state included
    sc = load_scenario("paper")
    rng = np.random.default_rng(5)
    fast, spec = DOBSMC(sc), DOBSMC(sc, compiled=False)
    n = 4
    for step in range(3):
        info = {
            "eta": rng.normal(size=(n, 3)),
            "nu": rng.normal(scale=0.3, size=(n, 3)),
            "eta_ref": rng.normal(size=(n, 3)),
            "eta_ref_dot": rng.normal(scale=0.2, size=(n, 3)),
            "eta_ref_ddot": rng.normal(scale=0.1, size=(n, 3)),
        }
        if step == 2:
            fast.reset_runs([1]), spec.reset_runs([1])
        a, b = fast.act(None, info), spec.act(None, info)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(fast.d_hat, spec.d_hat, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(fast.xi, spec.xi, rtol=1e-12, atol=1e-10)
