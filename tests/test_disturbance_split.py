"""The disturbance split of the IRL controller (value_split="disturbance", stackelberg_irl.vessel.disturbance_split)
against answers known independently: the load observer's poles and its exact recovery of a constant and harmonic
load, the analytic game's leader as the controller's frozen law (value error 0, the command of the probe law
of scripts/vessel_game_split.py step by step), the learner's exclusion of a run's window, runs independent of
their batch, and the file round trip."""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from stackelberg_irl.learner import IRLConfig, StackelbergIRL
from stackelberg_irl.vessel import IRLController, USVIRLConfig, disturbance_game, value_error
from stackelberg_irl.vessel.config import DISTURBANCE_LEARNER, DisturbanceConfig
from stackelberg_irl.vessel.disturbance_split import OBSERVER_POLES, load_observer
from stackelberg_irl.vessel.disturbance_split import analytic_leader as analytic
from usv_envs.rollout import rollout, rollouts
from usv_envs.scenario import load_scenario

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"
EXACT = load_scenario("paper").without_randomization()


def test_the_load_observers_poles_are_the_ones_asked_for():
    for omega, bw in ((1.0, 5.0), (0.6, 2.0)):
        Ao, L = load_observer(omega, bw)
        C = np.array([[1.0, 0.0, 0.0, 0.0]])
        poles = np.sort(np.linalg.eigvals(Ao - np.outer(L, C)).real)
        np.testing.assert_allclose(poles, np.sort(-bw * np.asarray(OBSERVER_POLES)), rtol=1e-9)


def test_the_load_observer_recovers_a_constant_and_a_harmonic_load():
    # q_dot = u + c + a sin(w t): the observer (load_observer's matrices, a forward Euler step on the same grid)
    # converges to c, a sin(w t) and a w cos(w t); its error dynamics are linear with the placed poles
    omega, dt, c, a = 1.0, 1e-3, 0.7, 1.3
    Ao, L = load_observer(omega, 5.0)
    z, q = np.array([0.0, 0.0, 0.0, 0.0]), 0.0
    for k in range(10_000):
        t = k * dt
        u = np.sin(3 * t)
        z = z + dt * (Ao @ z + L * (q - z[0]) + np.array([u, 0, 0, 0]))
        q = q + dt * (u + c + a * np.sin(omega * t))  # the same Euler grid as the observer
    t = 10_000 * dt
    np.testing.assert_allclose(z[1:], [c, a * np.sin(omega * t), a * omega * np.cos(omega * t)], atol=5e-3)


def test_the_splits_observer_step_is_the_documented_update():
    # z_k = z_{k-1} + dt (Ao z_{k-1} + L (q_k - z_{k-1,0}) + e0 u_{k-1}): the previous estimate corrected by the
    # newest measurement (q_k = M theta_k), u the applied force plus M times the known drift of the last step
    ds = IRLController(EXACT, USVIRLConfig.for_split("disturbance")).disturbance
    rng = np.random.default_rng(3)
    ds.start(2)
    q0 = rng.normal(size=(2, 3))
    z = ds._loads(q0).copy()
    np.testing.assert_array_equal(z[:, :, 0], q0)
    assert not z[:, :, 1:].any()
    u, q1 = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    ds.u_in = u
    expected = z + ds.dt * (z @ ds.Ao.T + (q1 - z[:, :, 0])[:, :, None] * ds.L)
    expected[:, :, 0] += ds.dt * u
    np.testing.assert_allclose(ds._loads(q1), expected, rtol=1e-15, atol=1e-15)


def test_with_its_games_analytic_leader_the_value_error_is_zero_and_the_prior_is_the_stiffer_games():
    ctrl = IRLController(EXACT, USVIRLConfig.for_split("disturbance", learning=False))
    ds = ctrl.disturbance
    d = ds.d
    kw = {"omega": d.load_frequency, "discount": 1e-2, "follower_weight": d.follower_weight}
    prior = disturbance_game(EXACT, "stackelberg", q_scale=d.prior_q_scale, **kw).P_leader[:6, :6]
    exact = disturbance_game(EXACT, "stackelberg", q_scale=d.q_scale, **kw).P_leader[:6, :6]
    expected = np.linalg.norm(prior - exact) / np.linalg.norm(exact)
    assert value_error(ctrl)[0] == pytest.approx(expected, rel=1e-9)
    assert expected > 0.3
    assert value_error(analytic(ctrl))[0] < 1e-12


def test_the_frozen_analytic_law_is_the_probe_laws_command_step_by_step():
    # scripts/vessel_game_split.py's SplitLaw (the law whose J2 on this episode docs/findings.md reports) with the
    # game's equilibrium leader gain: the controller gives the same command at every step of 30 s
    sys.path.insert(0, str(SCRIPTS))
    try:
        from vessel_game_split import SplitLaw
    finally:
        sys.path.remove(str(SCRIPTS))
    ctrl = analytic(IRLController(EXACT, USVIRLConfig.for_split("disturbance", learning=False)))
    K = -disturbance_game(EXACT, "stackelberg", discount=1e-2, q_scale=2.0, follower_weight=3.0).K_leader
    law = {"omega": 1.0, "bandwidth": 5.0, "kin": True, "perfect": False, "switch": "sat", "hold": 1.0, "stiff": 0.3}
    probe = SplitLaw(EXACT, K, **law)
    a, b = rollout(ctrl, EXACT, seed=0, max_steps=3000), rollout(probe, EXACT, seed=0, max_steps=3000)
    assert probe.t_switch is not None and probe.t_switch < 10.0  # the game's law acts for most of the 30 s
    assert float(ctrl.disturbance.t_switch[0]) == pytest.approx(probe.t_switch)
    np.testing.assert_allclose(a["tau"], b["tau"], rtol=0, atol=1e-8)


def test_an_excluded_run_keeps_its_critics_and_actors_and_the_others_learn_as_alone():
    cfg = IRLConfig(critic="least_squares", ls_intervals=6, interval_steps=2, ls_actor_step=0.5)
    rng = np.random.default_rng(0)
    xs, us = rng.normal(size=(13, 2, 2)), rng.normal(size=(12, 2, 1))

    def run(batch_rows, exclude=None):
        lrn = StackelbergIRL(2, 1, np.eye(2), 1.0, 4.0, config=cfg, batch=len(batch_rows))
        lrn.W2a = lrn.W2a + 0.1  # a damped actor that is not at its critic: it must not move on no data
        before = lrn.state_dict()
        for k in range(12):
            if exclude is not None and k == 3:
                lrn.exclude(np.asarray(exclude))
            lrn.observe(xs[k][batch_rows], us[k][batch_rows], xs[k + 1][batch_rows], np.array([[0.0], [1.0]]))
        return lrn, before

    both, before = run([0, 1], exclude=[False, True])
    alone, _ = run([0])
    assert both.iterations == 1 and both.excluded == 1 and both.solved.tolist() == [True, False]
    for k in ("W1c", "W1a", "W2c", "W2a"):
        np.testing.assert_array_equal(both.state_dict()[k][1], before[k][1])
        np.testing.assert_allclose(both.state_dict()[k][0], alone.state_dict()[k][0], rtol=1e-12)
    assert not np.allclose(both.W2c[0], before["W2c"][0]) and not np.allclose(both.W2a[0], before["W2a"][0])
    with pytest.raises(ValueError, match=r"^StackelbergIRL.exclude: runs must be 2 bools"):
        both.exclude([1, 0])
    with pytest.raises(ValueError, match=r"^StackelbergIRL.exclude: only the least-squares critic"):
        StackelbergIRL(2, 1, np.eye(2), 1.0, 4.0).exclude(np.array([True]))


def test_learning_runs_are_independent_of_their_batch_and_the_file_round_trip_is_exact(tmp_path):
    ctrl = IRLController("paper", USVIRLConfig.for_split("disturbance"))
    prior = ctrl.learner.W2c.copy()
    together = rollouts(ctrl, "paper", seeds=[3, 4], max_steps=6000)
    W_together = ctrl.learner.W2c.copy()
    # two 20 s windows in 60 s: the first holds the transient and is left out, the second is solved
    assert ctrl.learner.iterations == 2 and ctrl.learner.excluded == 2 and ctrl.disturbance.refused == 0
    assert not np.allclose(W_together, prior)  # both runs learned
    alone = rollouts(ctrl, "paper", seeds=[4], max_steps=6000)[0]
    np.testing.assert_allclose(alone["tau"], together[1]["tau"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ctrl.learner.W2c[0], W_together[1], rtol=1e-10)
    rollout(ctrl, "paper", seed=5, max_steps=6000)
    ctrl.end_episode()
    assert not np.allclose(ctrl._initial[0]["W2c"], prior)  # what is saved is learned, not the prior
    ctrl.save(tmp_path / "m.pt")
    back = IRLController.load(tmp_path / "m.pt")
    assert back.config == ctrl.config and back.config.disturbance.state_scale == ctrl.config.disturbance.state_scale
    a, b = rollout(ctrl, "paper", seed=6, max_steps=6000), rollout(back, "paper", seed=6, max_steps=6000)
    np.testing.assert_array_equal(a["tau"], b["tau"])


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"learner": IRLConfig(critic="least_squares", ls_intervals=200)}, "needs learner.critic 'least_squares'"),
        ({"learner": IRLConfig(leader="commitment", critic="least_squares", discount=0.01)}, "the leader"),
        ({"disturbance": {"q_scale": 2}}, "USVIRLConfig.disturbance must be a DisturbanceConfig"),
        ({"prior_gain": 0.02}, "does not use prior_gain"),
        ({"observer_gain": 5.0, "gamma_h": 2.0}, "does not use gamma_h, observer_gain"),
        ({"learner": replace(DISTURBANCE_LEARNER, ls_monotone=True)}, "does not support learner.ls_monotone"),
    ],
)
def test_bad_settings_are_named(settings, message):
    with pytest.raises(ValueError, match=message):
        USVIRLConfig.for_split("disturbance", **settings)
    with pytest.raises(ValueError, match="^USVIRLConfig: disturbance settings are for value_split 'disturbance'"):
        USVIRLConfig(disturbance=DisturbanceConfig(settle=5.0))  # the learned-feedback split's


def test_an_anisotropic_tracking_weight_is_refused():
    cfg = {**EXACT.config, "costs": {**EXACT.config["costs"], "Qe": [100.0, 50.0, 1.0]}}
    with pytest.raises(ValueError, match=r"needs scenario.costs.Qe isotropic in the plane .* got \[\[100.0"):
        IRLController(cfg, USVIRLConfig.for_split("disturbance"))


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("state_scale", (1.0, 2.0), r"state_scale must be a list of 6 numbers"),
        ("state_scale", (1, 1, 1, 1, 1, 0), r"state_scale\[5\] must be a positive number"),
        ("settle", -1.0, r"settle must be a number >= 0"),
        ("follower_weight", 0.0, r"follower_weight must be a positive number"),
    ],
)
def test_bad_disturbance_settings_are_named(field, value, message):
    with pytest.raises(ValueError, match=f"^DisturbanceConfig.{message}"):
        replace(DisturbanceConfig(), **{field: value})


def test_a_leader_that_does_not_stabilize_the_nominal_loop_is_not_admissible():
    ds = IRLController(EXACT, USVIRLConfig.for_split("disturbance")).disturbance
    K = ds.game.K_leader[:, :6] * ds.scale  # the analytic leader in the learner's units: decays at 0.735/s
    assert ds.admissible(K[None]).tolist() == [True]
    # no feedback: the (theta, J'e) loop's eigenvalues are 0 (s^2 = 0 for each axis); a sign flip is unstable
    assert ds.admissible(np.stack([0 * K, -K])).tolist() == [False, False]


def test_with_no_admissible_update_learning_leaves_the_weights_as_they_started():
    cfg = USVIRLConfig.for_split("disturbance")
    cfg = replace(cfg, disturbance=replace(cfg.disturbance, stability_margin=100.0))  # refuses every solve
    ctrl = IRLController("paper", cfg)
    start = ctrl.learner.state_dict()
    rollout(ctrl, "paper", seed=3, max_steps=6000)
    assert ctrl.learner.iterations == 2 and ctrl.learner.excluded == 1 and ctrl.disturbance.refused == 1
    for k in ("W1c", "W1a", "W2c", "W2a"):
        np.testing.assert_array_equal(ctrl.learner.state_dict()[k], start[k])


def test_on_its_linear_game_the_splits_learner_reaches_the_analytic_block_model_free():
    # the split's own learner (its units, its input v_applied + h, its discount) on the linear (theta, J'e) game
    # driven by a harmonic load through the input and the game's load feedforward: the load states are
    # uncontrollable and exogenous, so the value of this 6-state game is exactly the 12-state game's block.
    # States advance by the exact zero-order-hold map; the learner sees states, B and the inputs, never A.
    from scipy.linalg import expm

    # (with the split's default ridge, 1e-4 of the data's largest singular value squared, the weak directions keep
    # the prior's value: docs/findings.md)
    cfg = USVIRLConfig.for_split("disturbance")
    ctrl = IRLController(EXACT, replace(cfg, learner=replace(cfg.learner, ls_ridge=1e-8, ls_min_excitation=1e-5)))
    ds, lrn = ctrl.disturbance, ctrl.learner
    dt, n = EXACT.dt, 6
    big = np.zeros((n + 3, n + 3))
    big[:n, :n], big[:n, n:] = ds.A_s, ds.B_s
    Phi = expm(big * dt)
    Ad, Bd = Phi[:n, :n], Phi[:n, n:]
    rng = np.random.default_rng(1)
    amp, phase = np.array([4.0, 3.0, 0.4]), rng.uniform(0, 2 * np.pi, 3)
    w, p = rng.uniform(0.5, 5.0, (4, 3)), rng.uniform(0, 2 * np.pi, (4, 3))
    s = np.array([0.1, -0.05, 0.02, 0.3, -0.2, 0.05])
    start = value_error(ctrl)[0]
    for k in range(25 * 200 * 10):  # 25 least-squares windows
        t = k * dt
        h = amp * np.sin(t + phase)
        x_load = np.stack([h, amp * np.cos(t + phase)], axis=1).reshape(-1)
        z = s / ds.scale
        v = lrn.act(z[None], ds.g)[0][0] + ds.K_ff @ x_load + 2.0 * np.sin(w * t + p).sum(0)
        u = v + h  # the learner's input: the force beyond the base plus the load
        s_next = Ad @ s + Bd @ u
        lrn.observe(z[None], u[None], (s_next / ds.scale)[None], ds.g, dt=dt)
        s = s_next
    assert lrn.iterations == 25 and lrn.unexcited == 0
    assert value_error(ctrl)[0] < 0.005 < 0.4 < start  # 0.0006
