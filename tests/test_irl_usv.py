"""The online IRL controller on the vessel, persistence, and the Pi option."""

import numpy as np
import pytest
import torch
import yaml

from stackelberg_irl.laws import matrix_to_weights, weights_to_matrix
from stackelberg_irl.learner import IRLConfig, StackelbergIRL
from stackelberg_irl.usv import IRLController, USVIRLConfig
from usv_envs import load_scenario
from usv_envs.rollout import rollout, tracking_metrics


def short(name="paper", horizon=8.0):
    cfg = yaml.safe_load(load_scenario(name).to_yaml())
    cfg["horizon"] = horizon
    return load_scenario(cfg)


@pytest.fixture(scope="module")
def paper_irl():
    ctrl = IRLController("paper", record=True)
    return ctrl, rollout(ctrl, "paper", seed=0)


def test_online_irl_tracks_the_paper_reference(paper_irl):
    ctrl, traj = paper_irl
    assert not traj["diverged"]
    m = tracking_metrics(traj, after=10.0)
    assert m["rmse_position"] < 0.02 and m["rmse_heading"] < 0.05
    assert m["max_position_error"] < 0.05


def test_weights_converge_during_the_episode(paper_irl):
    ctrl, _ = paper_irl
    for name in ("W1c", "W2c", "W2a"):
        w = np.asarray(ctrl.history[name])
        late = np.abs(w[-1] - w[5000]).max()  # last 50 s
        assert late < 0.02 * max(1.0, np.abs(w[-1]).max()), name
        assert np.abs(w[-1]).max() > 0.1  # they learned something
    assert np.isfinite(ctrl.history["Wf_norm"]).all() and ctrl.history["Wf_norm"][-1] > 0


def test_follower_is_eq_11_to_the_applied_leader_force(paper_irl):
    # w = -1/2 G^-1 (g' dV1 + C' u), dV1 = 2 P1 theta with P1 from the follower's actor weights, g = M^-1
    # of the nominal model, C = R, u the applied leader force; clipped only where it exceeds the budget
    ctrl, traj = paper_irl
    sc = load_scenario("paper")
    g = np.linalg.inv(sc.nominal.mass_matrix)
    P1 = weights_to_matrix(np.asarray(ctrl.history["W1a"]), 3)
    theta = traj["theta"][: len(P1)]
    u = np.asarray(ctrl.history["pi_rc"])
    eq11 = -0.5 * (np.einsum("ij,kjl,kl->ki", g.T, 2 * P1, theta) + u @ sc.R) @ np.linalg.inv(sc.G).T
    pi_rd = np.asarray(ctrl.history["pi_rd"])
    lim = np.array(sc.follower_limits)
    inside = np.abs(eq11) < lim
    assert inside.mean() > 0.99  # on this run the follower's budget is almost never binding
    np.testing.assert_allclose(pi_rd[inside], eq11[inside], rtol=1e-9, atol=1e-9)
    outside = np.sign(eq11) * lim
    np.testing.assert_array_equal(pi_rd[~inside], outside[~inside])


def test_same_seed_same_weights_and_reset_restarts():
    sc = short()
    a, b = IRLController(sc), IRLController(sc)
    rollout(a, sc, seed=1)
    rollout(b, sc, seed=1)
    for name in ("W1c", "W1a", "W2c", "W2a"):
        assert np.array_equal(getattr(a.learner, name), getattr(b.learner, name))
    a.reset()
    a._start(1)  # the first act of an episode starts it from the starting weights
    assert np.count_nonzero(a.learner.W2a) == 0


def test_save_load_frozen_and_warm_start(tmp_path):
    sc = short()
    ctrl = IRLController(sc)
    rollout(ctrl, sc, seed=0)
    ctrl.end_episode()
    path = tmp_path / "irl.pt"
    ctrl.save(path)
    frozen = IRLController.load(path, learning=False)
    assert np.array_equal(frozen.learner.W2a, ctrl.learner.W2a)
    before = frozen.learner.W2a.copy()
    traj = rollout(frozen, sc, seed=2)
    assert np.array_equal(frozen.learner.W2a, before) and not traj["diverged"]
    warm = IRLController.load(path, learning=True)
    rollout(warm, sc, seed=2)
    assert not np.array_equal(warm.learner.W2a, before)
    assert not list(tmp_path.glob("*.tmp"))  # atomic write left no temporary file


def test_bad_model_files_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="no such model file"):
        IRLController.load(tmp_path / "missing.pt")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a torch file at all")
    with pytest.raises(ValueError, match="not a readable checkpoint"):
        IRLController.load(junk)
    foreign = tmp_path / "foreign.pt"
    torch.save({"format": "something/else", "w": torch.zeros(3)}, foreign)
    with pytest.raises(ValueError, match="not a usv-stackelberg/irl-controller file"):
        IRLController.load(foreign)
    unsafe = tmp_path / "unsafe.pt"
    torch.save({"format": "usv-stackelberg/irl-controller", "obj": object()}, unsafe)
    with pytest.raises(ValueError, match="not a readable checkpoint"):
        IRLController.load(unsafe)
    ctrl = IRLController(short())
    payload = ctrl.state()
    payload["version"] = 7
    future = tmp_path / "future.pt"
    torch.save(payload, future)
    with pytest.raises(ValueError, match="version 7"):
        IRLController.load(future)
    payload = ctrl.state()
    payload["weights"]["W2a"] = torch.zeros(4, dtype=torch.float64)
    wrong = tmp_path / "wrong.pt"
    torch.save(payload, wrong)
    with pytest.raises(ValueError, match="invalid IRL controller file"):
        IRLController.load(wrong)


def test_invalid_controller_config():
    with pytest.raises(ValueError, match="IRLConfig.leader"):
        USVIRLConfig(learner=IRLConfig(leader="cournot"))
    with pytest.raises(ValueError, match="identifier_gain"):
        USVIRLConfig(identifier_gain=-1.0)


def test_pi_coupling_adds_the_followers_costate_to_the_leaders_cost():
    P1 = np.array([[-1.0, 0.2], [0.2, -0.5]])
    on = StackelbergIRL(
        2, 1, np.eye(2), 1.0, 4.0, config=IRLConfig(pi_coupling=0.5), follower_weights=matrix_to_weights(P1)
    )
    off = StackelbergIRL(2, 1, np.eye(2), 1.0, 4.0, follower_weights=matrix_to_weights(P1))
    x = np.array([[0.3, -0.7]])
    g = np.array([[0.0], [1.0]])
    r_on = on._sample(x, g, None, None)["r2"]
    r_off = off._sample(x, g, None, None)["r2"]
    np.testing.assert_allclose(r_on - r_off, 0.5 * 2 * (x @ P1 @ x.T)[0], rtol=1e-12)
