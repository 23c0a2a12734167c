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
from hypothesis import given, settings
from hypothesis import strategies as st

from stackelberg_irl.learner import IRLConfig, StackelbergIRL
from stackelberg_irl.vessel import IRLController, USVIRLConfig, disturbance_game, value_error
from stackelberg_irl.vessel.config import DISTURBANCE_LEARNER, DisturbanceConfig
from stackelberg_irl.vessel.disturbance_split import OBSERVER_POLES, load_observer
from stackelberg_irl.vessel.disturbance_split import analytic_leader as analytic
from stackelberg_irl.vessel.load_frequency import BAND_Q, LoadFrequencyEstimator
from usv_envs.files import save_sealed_torch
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
    _, Ao, L = ds.model(ds.d.load_frequency)
    expected = z + ds.dt * (z @ Ao.T + (q1 - z[:, :, 0])[:, :, None] * L)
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
    fixed = DisturbanceConfig(adaptive_frequency=False)  # the probe's load model is 1 rad/s throughout
    ctrl = analytic(IRLController(EXACT, USVIRLConfig.for_split("disturbance", learning=False, disturbance=fixed)))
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
    start, K_ff = value_error(ctrl)[0], ds.model(1.0)[0]  # the game's feedforward for this 1 rad/s load
    for k in range(25 * 200 * 10):  # 25 least-squares windows
        t = k * dt
        h = amp * np.sin(t + phase)
        x_load = np.stack([h, amp * np.cos(t + phase)], axis=1).reshape(-1)
        z = s / ds.scale
        v = lrn.act(z[None], ds.g)[0][0] + K_ff @ x_load + 2.0 * np.sin(w * t + p).sum(0)
        u = v + h  # the learner's input: the force beyond the base plus the load
        s_next = Ad @ s + Bd @ u
        lrn.observe(z[None], u[None], (s_next / ds.scale)[None], ds.g, dt=dt)
        s = s_next
    assert lrn.iterations == 25 and lrn.unexcited == 0
    assert value_error(ctrl)[0] < 0.005 < 0.4 < start  # 0.0006


# ----------------------------------------------------------------- the load's frequency, estimated online


def _bank_on(signal, lo=1.0, hi=8.0, dt=0.01, seconds=60.0):
    est = LoadFrequencyEstimator(lo, hi, dt, 10.0)
    est.reset(len(signal))
    for k in range(int(round(seconds / dt))):
        est.update(np.stack([f(k * dt) for f in signal]))
    return est


def test_each_band_passes_its_centre_whole():
    # H_k(j w_k) = 1: a unit sinusoid at a band's centre leaves that band's averaged power at 1/2 (the bilinear
    # transform's warping at w dt = 0.04 is 0.01 %), up to the average's ripple: y^2 = (1 - cos 2 w t) / 2 through
    # the first-order average of 10 s leaves 1 / (2 sqrt(1 + (20 w)^2)); the two bands beside it pass |H|^2
    est = LoadFrequencyEstimator(1.0, 8.0, 0.01, 10.0)
    k = 8
    w = est.centers[k]
    est = _bank_on([lambda t: np.array([np.sin(w * t), 0.0, 0.0])], seconds=120.0)
    assert est.power[0, k] == pytest.approx(0.5, abs=0.5 / np.hypot(1.0, 20.0 * w) + 2e-4)
    r = est.centers[k + 1] / w  # a neighbour's gain: |H|^2 = 1 / (1 + Q^2 (r - 1/r)^2), the same on either side
    side = 0.5 / (1.0 + (BAND_Q * (r - 1.0 / r)) ** 2)
    np.testing.assert_allclose(est.power[0, [k - 1, k + 1]], side, rtol=0.05)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(st.floats(1.1, 7.5), st.floats(-5.0, 5.0), st.floats(0.0, 6.3))
def test_a_sinusoidal_load_on_a_constant_gives_its_frequency(omega, bias, phase):
    sig = [lambda t: np.array([bias + 7.5 * np.sin(omega * t + phase), 2.0 * np.cos(omega * t), 0.1])]
    assert _bank_on(sig).estimate()[0] == pytest.approx(omega, rel=0.015)


def test_the_estimate_is_the_stronger_line_and_stays_in_the_range():
    est = _bank_on(
        [
            lambda t: np.array([3.0 * np.sin(5.2 * t) + np.sin(1.0 * t), 0.0, 0.0]),  # the stronger line
            lambda t: np.array([2.0 + 0.1 * t, np.sin(0.3 * t), 0.0]),  # a slow load: the range's floor
            lambda t: np.array([np.sin(12.0 * t), 0.0, 0.0]),  # above the range: its ceiling
        ]
    )
    np.testing.assert_allclose(est.estimate(), [5.2, 1.0, 8.0], rtol=0.015)


def test_the_split_moves_its_load_model_to_the_loads_frequency_after_the_window():
    # the paper's experiment with its loads at 3 rad/s: the model starts at 1 rad/s, holds it for the window, then
    # moves to 3 rad/s within the grid's half step; its feedforward and observer are the game's at that frequency
    base = load_scenario("paper").config
    loads = [{**d, "omega": [3.0, 3.0, 3.0]} for d in base["disturbances"]]
    sc = load_scenario({**base, "disturbances": loads}).without_randomization()
    ctrl = IRLController(sc, USVIRLConfig.for_split("disturbance", learning=False))
    ds = ctrl.disturbance
    rollout(ctrl, sc, seed=0, max_steps=int(round(ds.d.frequency_window / sc.dt)) - 1)
    assert ds.omega[0] == ds.d.load_frequency
    rollout(ctrl, sc, seed=0, max_steps=6000)
    assert ds.omega[0] == pytest.approx(3.0, rel=ds.d.frequency_tolerance)
    kw = {"discount": 1e-2, "q_scale": 2.0, "follower_weight": 3.0}
    K = disturbance_game(sc, "stackelberg", omega=float(ds.omega[0]), **kw).K_leader[:, 6:]
    np.testing.assert_allclose(ds.K_run[0], K, rtol=1e-12)
    np.testing.assert_allclose(ds.Ao_run[0], load_observer(float(ds.omega[0]), 5.0)[0])
    fixed = IRLController(
        sc,
        USVIRLConfig.for_split("disturbance", learning=False, disturbance=DisturbanceConfig(adaptive_frequency=False)),
    )
    rollout(fixed, sc, seed=0, max_steps=6000)
    assert fixed.disturbance.omega[0] == 1.0


def test_a_runs_load_model_moves_as_it_would_alone():
    # per run its own filter bank and model: a batch of two randomized episodes gives each the frequencies it gets
    # alone, and its commands to the learner's rounding (as the batch test above), after the models have moved
    base = load_scenario("paper").config
    sc = load_scenario({**base, "disturbances": [{**d, "omega": [3.0, 3.0, 3.0]} for d in base["disturbances"]]})
    ctrl = IRLController(sc, USVIRLConfig.for_split("disturbance"))
    together = rollouts(ctrl, sc, seeds=[1, 2], max_steps=2000)
    omegas = ctrl.disturbance.omega.copy()
    alone = rollouts(ctrl, sc, seeds=[2], max_steps=2000)[0]
    assert omegas[1] == ctrl.disturbance.omega[0] and abs(omegas[1] / 3.0 - 1) < 0.05
    np.testing.assert_allclose(together[1]["tau"], alone["tau"], rtol=0, atol=1e-9)


def test_the_learned_block_does_not_depend_on_the_load_frequency():
    # the load states are uncontrollable, so the (theta, J'e) block of either player's value solves the game of that
    # block alone: a load model moved online leaves the learner's ground truth as it was
    kw = {"discount": 1e-2, "q_scale": 2.0, "follower_weight": 3.0}
    a, b = (disturbance_game(EXACT, "stackelberg", omega=w, **kw) for w in (1.0, 5.2))
    for P in ("P_leader", "P_follower"):
        np.testing.assert_allclose(getattr(a, P)[:6, :6], getattr(b, P)[:6, :6], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.K_leader[:, :6], b.K_leader[:, :6], rtol=1e-9, atol=1e-12)
    assert not np.allclose(a.K_leader[:, 6:], b.K_leader[:, 6:], atol=0.1)  # the feedforward does


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"load_frequency": 0.5}, "load_frequency 0.5 must lie in frequency_range"),
        ({"frequency_range": (3.0, 2.0)}, "frequency_range must be"),
        ({"frequency_range": (1.0,)}, "frequency_range must be a list of 2"),
        ({"adaptive_frequency": 1}, "adaptive_frequency must be a bool"),
        ({"frequency_window": 0.0}, "frequency_window"),
        ({"frequency_tolerance": -1.0}, "frequency_tolerance"),
        ({"frequency_tolerance": 0.001}, "frequency_tolerance must be in"),
        ({"frequency_range": (1.0, float("inf"))}, "frequency_range"),
    ],
)
def test_bad_frequency_settings_are_named(settings, match):
    with pytest.raises(ValueError, match=match):
        DisturbanceConfig(**settings)
    DisturbanceConfig(load_frequency=0.5, adaptive_frequency=False)  # a fixed model may lie anywhere


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"frequency_window": 0.001}, "frequency_window .0.001 s. must be at least"),
        ({"frequency_range": (1.0, 400.0)}, "Nyquist"),
    ],
)
def test_frequency_settings_the_scenario_cannot_hold_are_named(settings, match):
    with pytest.raises(ValueError, match=match):
        IRLController(EXACT, USVIRLConfig.for_split("disturbance", disturbance=DisturbanceConfig(**settings)))
    fixed = DisturbanceConfig(adaptive_frequency=False, **settings)  # unused without adaptation: not checked
    assert IRLController(EXACT, USVIRLConfig.for_split("disturbance", disturbance=fixed)).disturbance.frequency is None


def test_a_file_written_before_the_load_model_adapted_runs_as_it_was_trained(tmp_path):
    ctrl = IRLController("paper", USVIRLConfig.for_split("disturbance"))
    payload = ctrl.state()
    for key in ("adaptive_frequency", "frequency_range", "frequency_window", "frequency_tolerance"):
        del payload["config"]["disturbance"][key]  # the settings of such a file
    save_sealed_torch(payload, tmp_path / "old.pt")
    assert IRLController.load(tmp_path / "old.pt").config.disturbance.adaptive_frequency is False
    ctrl.save(tmp_path / "new.pt")
    assert IRLController.load(tmp_path / "new.pt").config.disturbance.adaptive_frequency is True


def test_a_model_switch_keeps_the_harmonics_phase_and_amplitude_and_each_run_its_own_model():
    ds = IRLController(EXACT, USVIRLConfig.for_split("disturbance")).disturbance
    ds.start(3)
    rng = np.random.default_rng(5)
    ds._loads(rng.normal(size=(3, 3)))
    ds.u_in = rng.normal(size=(3, 3))
    ds._loads(rng.normal(size=(3, 3)))
    before = ds.z.copy()
    ds._set_frequency(np.array([1, 2]), np.array([2.0, 5.2]))
    np.testing.assert_array_equal(ds.z[:, :, :3], before[:, :, :3])
    np.testing.assert_allclose(ds.z[:, :, 3] / ds.omega[:, None], before[:, :, 3] / 1.0, rtol=1e-15)
    # one step of the three runs together: each row is the step of its own model (load_observer at its omega)
    q, z = rng.normal(size=(3, 3)), ds.z.copy()
    out = ds._loads(q)
    for i, w in enumerate((1.0, 2.0, 5.2)):
        Ao, L = load_observer(w, ds.d.observer_bandwidth)
        row = z[i] + ds.dt * (z[i] @ Ao.T + (q[i] - z[i, :, 0])[:, None] * L)
        row[:, 0] += ds.dt * ds.u_in[i]
        np.testing.assert_allclose(out[i], row, rtol=1e-13, atol=1e-15)
        np.testing.assert_array_equal(ds.K_run[i], ds.model(w)[0])
    ds.start(2)  # a new episode: every run back at load_frequency, its filter bank at rest
    assert (ds.omega == ds.d.load_frequency).all() and not ds.frequency.power.any() and not ds.frequency.x.any()


def test_estimates_are_snapped_to_the_grid_and_capped_at_the_range():
    ds = IRLController(EXACT, USVIRLConfig.for_split("disturbance")).disturbance
    ds.start(3)
    ds.frequency.estimate = lambda: np.array([8.0, 3.0, 1.02])  # the last within the tolerance of 1 rad/s
    ds._adapt(np.zeros((3, 3)), np.full(3, ds.d.frequency_window - ds.dt))
    assert (ds.omega == 1.0).all()  # not before the window
    ds._adapt(np.zeros((3, 3)), np.full(3, ds.d.frequency_window))
    step = 1.0 + 0.5 * ds.d.frequency_tolerance  # the grid's ratio, from the range's floor
    for i, w in enumerate((8.0, 3.0)):
        k = round(np.log(w) / np.log(step))
        assert ds.omega[i] == pytest.approx(step**k, rel=1e-12) and abs(np.log(ds.omega[i] / w)) <= 0.5 * np.log(step)
    assert ds.omega[0] <= 8.0 and ds.omega[2] == 1.0


def test_the_interpolated_peak_of_a_line_is_within_one_and_a_half_percent():
    # the exact steady-state band powers of a unit line at w, 1/2 |H_k(e^{j w dt})|^2 of the discretized filters,
    # put in the estimator: between the outer bands' crossovers its parabola places the line within 1.5 %; within
    # half a band of an end of the range the estimate is that end band's centre
    est = LoadFrequencyEstimator(1.0, 8.0, 0.01, 10.0)
    est.reset(1)
    c = est.centers
    worst = 0.0
    for w in np.concatenate(
        [[1.0, 1.08, 7.4, 8.0], np.geomspace(1.001 * np.sqrt(c[0] * c[1]), 0.999 * np.sqrt(c[-2] * c[-1]), 400)]
    ):
        zinv = np.exp(-1j * w * 0.01)
        H = [C @ np.linalg.solve(np.eye(2) / zinv - A, B) + D for A, B, C, D in zip(est.Ad, est.Bd, est.Cd, est.Dd)]
        est.power[0] = 0.5 * np.abs(np.array(H)) ** 2
        if w in (1.0, 1.08, 7.4, 8.0):
            assert est.estimate()[0] == (1.0 if w < 2 else 8.0)
        else:
            worst = max(worst, abs(est.estimate()[0] / w - 1))
    assert 0.001 < worst < 0.015
