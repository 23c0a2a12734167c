"""The online IRL controller on the vessel, persistence, and the Pi option."""

import numpy as np
import pytest
import torch
import yaml

from stackelberg_irl.laws import matrix_to_weights, weights_to_matrix
from stackelberg_irl.learner import IRLConfig, StackelbergIRL
from stackelberg_irl.vessel import IRLController, USVIRLConfig, canceled_game, value_error
from stackelberg_irl.vessel.upgrade import upgrade_checkpoint
from usv_envs import load_scenario
from usv_envs.files import save_sealed_torch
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


def test_weights_stay_put_without_excitation(paper_irl):
    # one online episode without probing: the regularized, sign-checked least squares keep the critics from
    # drifting (docs/method.md: without leakage or projection they drift) and the weights end finite
    ctrl, _ = paper_irl
    for name in ("W1c", "W2c", "W2a"):
        w = np.asarray(ctrl.history[name])
        assert np.isfinite(w).all()
        late = np.abs(w[-1] - w[5000]).max()  # last 50 s
        assert late < 0.02 * max(1.0, np.abs(w[-1]).max()), name
    P2 = weights_to_matrix(ctrl.learner.W2c, 3)[0]
    P1 = weights_to_matrix(ctrl.learner.W1c, 3)[0]
    assert np.linalg.eigvalsh(P2).min() > 0 and np.linalg.eigvalsh(P1).max() < 0  # definite_values holds
    # it did learn: the exciting windows of the transient updated the critics (the rest were skipped)
    lrn = ctrl.learner
    assert lrn.iterations == 24 and 0 < lrn.iterations - lrn.unexcited and lrn.unexcited > 0
    assert not np.array_equal(ctrl.history["W2c"][-1], ctrl.history["W2c"][0])
    assert np.isfinite(ctrl.history["Wf_norm"]).all() and ctrl.history["Wf_norm"][-1] > 0


def test_follower_is_eq_11_to_the_leaders_input_as_the_learner_sees_it(paper_irl):
    # w = -1/2 G^-1 (g' dV1 + C' u), dV1 = 2 P1 theta with P1 from the follower's actor weights, g = M^-1
    # of the nominal model, C = R, u the leader's input beyond the cancellation of f_hat (the learned-feedback
    # split's learner input); clipped only where it exceeds the budget
    ctrl, traj = paper_irl
    sc = load_scenario("paper")
    g = np.linalg.inv(sc.nominal.mass_matrix)
    P1 = weights_to_matrix(np.asarray(ctrl.history["W1a"]), 3)
    theta = traj["theta"][: len(P1)]
    u = np.asarray(ctrl.history["tau_learner"])
    eq11 = -0.5 * (np.einsum("ij,kjl,kl->ki", g.T, 2 * P1, theta) + u @ sc.R) @ np.linalg.inv(sc.G).T
    pi_rd = np.asarray(ctrl.history["pi_rd"])
    lim = np.array(sc.follower_limits)
    inside = np.abs(eq11) < lim
    assert inside.mean() > 0.9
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
    a._start(1)  # the first act of an episode starts it from the starting weights (the prior)
    np.testing.assert_array_equal(a.learner.W2a, IRLController(sc).learner.W2a)


def test_save_load_frozen_and_warm_start(tmp_path):
    sc = short(horizon=20.0)
    ctrl = IRLController(sc, USVIRLConfig(probing=2.0))  # probing acts only while learning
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
    save_sealed_torch(payload, wrong)  # a consistent checksum over a wrong shape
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


# ---------------------------------------------------------------- the value split and the leader modes (issue 10)
def test_the_learned_feedback_prior_is_v_equal_minus_k_M_theta_in_every_mode():
    sc = load_scenario("paper")
    M = sc.nominal.mass_matrix
    theta = np.array([[0.3, -0.2, 0.1], [1.0, 0.5, -0.4]])
    for mode in ("nash", "stackelberg"):
        cfg = USVIRLConfig(prior_gain=0.7, learner=IRLConfig(leader=mode, critic="least_squares"))
        ctrl = IRLController(sc, cfg)
        ctrl._start(2)
        v, _ = ctrl.learner.act(theta, ctrl.g)
        np.testing.assert_allclose(v, -0.7 * theta @ M.T, rtol=1e-12, atol=1e-12)


def test_the_commitment_leader_applies_the_canceled_games_commitment_gain():
    sc = load_scenario("paper")
    ctrl = IRLController(sc, USVIRLConfig(learner=IRLConfig(leader="commitment", critic="least_squares")))
    K = canceled_game(sc, "commitment").K_leader
    np.testing.assert_allclose(ctrl.learner.K2[0], K, atol=1e-12)
    theta = np.array([[0.3, -0.2, 0.1]])
    v, _ = ctrl.learner.act(theta, ctrl.g)
    np.testing.assert_allclose(v, theta @ K.T, atol=1e-12)
    traj = rollout(ctrl, short(), seed=0)
    assert not traj["diverged"]


def test_canceled_game_is_the_lq_game_with_a_zero_drift():
    from stackelberg_irl.lq import solve_lq_game

    sc = load_scenario("calm")
    g = np.linalg.inv(sc.nominal.mass_matrix)
    exact = solve_lq_game(np.zeros((3, 3)), g, sc.Q, sc.R, sc.G, sc.R, "nash")
    np.testing.assert_allclose(canceled_game(sc, "nash").P_leader, exact.P_leader)
    np.testing.assert_allclose(np.diag(exact.P_leader), [126.53, 165.76, 13.54], atol=0.01)  # docs/method.md section 4


def test_value_error_is_zero_for_the_analytic_value_and_refuses_the_backstepping_split():
    sc = short("calm")
    ctrl = IRLController(sc, USVIRLConfig(learner=IRLConfig(leader="nash", critic="least_squares")))
    ctrl.learner.W2c = matrix_to_weights(canceled_game(sc, "nash").P_leader)[None]
    np.testing.assert_allclose(value_error(ctrl), 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="backstepping split learns a residual"):
        value_error(IRLController(sc, USVIRLConfig(value_split="backstepping")))


def test_one_online_episode_with_probing_learns_the_canceled_games_value_on_calm():
    # ground truth on the vessel: from the prior (value error 0.25), one 100 s episode of the default
    # least-squares policy iteration, Nash leader, with 2 N probing reaches the analytic P of the canceled game
    # (measured 0.065); without probing the data excite too little and the value stays at the prior's
    base = USVIRLConfig()
    cfg = USVIRLConfig(probing=2.0, learner=IRLConfig(**{**base.learner.to_dict(), "leader": "nash"}))
    sc = load_scenario("calm").without_randomization()  # the paper's start (seeds of the built-in vary it)
    ctrl = IRLController(sc, cfg)
    before = value_error(ctrl)[0]
    traj = rollout(ctrl, sc, seed=0)
    assert not traj["diverged"]
    assert before > 0.25 and value_error(ctrl)[0] < 0.10


def _first_command(split: str):
    """The first command on ``calm`` (nominal model M and C, no damping) and its known-answer parts."""
    from usv_envs.dynamics import vessel_derivative
    from usv_envs.frames import rotation
    from usv_envs.gym_env import USVStackelbergEnv
    from usv_envs.tracking import virtual_control_derivative

    sc = load_scenario("calm")
    env = USVStackelbergEnv(sc)
    obs, info = env.reset(seed=0)
    ctrl = IRLController(sc, USVIRLConfig(value_split=split, learning=False))
    tau = ctrl.act(obs, info)
    M = sc.nominal.mass_matrix
    ref = [*info["eta_ref"], *info["eta_ref_dot"], *info["eta_ref_ddot"]]
    drift = np.array(vessel_derivative(0.0, [*info["eta"], *info["nu"]], [0.0, 0.0, 0.0], sc.nominal)[3:])
    f = drift - np.array(virtual_control_derivative(info["eta"], info["nu"], ref, sc.gamma1))
    jte = rotation(info["eta"][2]).T @ np.asarray(info["e"])  # J(psi)' e
    return tau, M, np.asarray(info["theta"]), jte, f


def test_the_first_commands_are_the_known_laws_of_both_splits():
    # backstepping (the 0.2 controller): -M (2.2 theta + J'e + f_hat); learned-feedback: the cancellation
    # -M (J'e + f_hat) plus the prior -0.5 M theta; f_hat = the nominal drift at the first step (Wf = 0)
    tau, M, theta, jte, f = _first_command("backstepping")
    np.testing.assert_allclose(tau, -M @ (2.2 * theta + jte + f), rtol=1e-9)
    tau, M, theta, jte, f = _first_command("learned-feedback")
    np.testing.assert_allclose(tau, -M @ (jte + f) - 0.5 * M @ theta, rtol=1e-9)


def test_old_checkpoints_are_refused_and_upgrade_to_the_backstepping_split(tmp_path):
    ctrl = IRLController(short(), USVIRLConfig(value_split="backstepping"))
    payload = ctrl.state()
    payload["version"] = 2
    cfg = payload["config"]
    del cfg["value_split"], cfg["prior_gain"]
    for key in ("critic", "ls_ridge", "definite_values", "ls_actor_step"):
        del cfg["learner"][key]
    path = tmp_path / "v2.pt"
    torch.save(payload, path)
    with pytest.raises(
        ValueError, match=rf"^{path}: IRL controller file version 2 has no checksum .*upgrade-model {path}$"
    ):
        IRLController.load(path)  # version 2 files carry no checksum: never loaded unverified
    assert "NOT verified" in upgrade_checkpoint(path)
    old = IRLController.load(path)  # now sealed, in the current layout
    assert old.config.value_split == "backstepping" and old.config.learner.critic == "gradient"
    assert old.config.learner.ls_ridge == 0.0 and not old.config.learner.definite_values


def test_bad_value_split_settings_are_clear_errors():
    with pytest.raises(ValueError, match="value_split"):
        USVIRLConfig(value_split="magic")
    with pytest.raises(ValueError, match="prior_gain must be > 0"):
        USVIRLConfig(prior_gain=0.0)
    with pytest.raises(ValueError, match="commitment leader needs value_split"):
        USVIRLConfig(value_split="backstepping", learner=IRLConfig(leader="commitment"))
    with pytest.raises(ValueError, match="leader_gain is for the commitment"):
        IRLController("paper", leader_gain=np.eye(3))
    with pytest.raises(ValueError, match="ls_actor_step"):
        IRLConfig(ls_actor_step=1.5)
    with pytest.raises(ValueError, match="definite_values"):
        IRLConfig(definite_values=1)


def _step_inputs(B, seed=5):
    """Random inputs of the vessel step: meas, ref, theta_hat, Wf and the previous step's four arrays."""
    rng = np.random.default_rng(seed)

    def r(*shape):
        return rng.normal(size=(B, *shape))

    return r(12), r(9), r(3), 0.1 * r(13, 3), (r(3), r(13), r(3), 10.0 * r(3))


def test_the_parallel_vessel_step_kernel_gives_each_run_the_serial_numbers():
    from stackelberg_irl._fast.vessel import FIRST_STEP, NEXT_STEP, NO_PREVIOUS
    from usv_envs._fast import PARALLEL_RUNS

    B = PARALLEL_RUNS + 3
    ctrl = IRLController("paper")
    meas, ref, theta_hat, Wf, prev = _step_inputs(B)

    def run(fn, rows, first):
        th, W = theta_hat[rows].copy(), Wf[rows].copy()
        previous = NO_PREVIOUS if first else (a[rows] for a in prev)
        return (*fn(meas[rows], ref[rows], th, W, *previous, ctrl._step_P), th, W)

    for kernel, first in ((NEXT_STEP, False), (FIRST_STEP, True)):
        fast, slow = run(kernel.parallel, slice(None), first), run(kernel.serial, slice(None), first)
        one = run(kernel.serial, slice(9, 10), first)
        for a, b, c in zip(fast, slow, one):
            np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(a[9:10], c)


@pytest.mark.parametrize("split", ["learned-feedback", "backstepping"])
def test_the_compiled_vessel_step_equals_its_numpy_specification(split):
    # the kernels the controller runs (stackelberg_irl._fast.vessel) against the readable numpy of
    # stackelberg_irl.vessel.identifier and .split: equal to 1e-12 (numpy sums and multiplies matrices in its
    # own order; the spec computes C(nu) + D(nu) from the matrices, the kernel from their entries)
    from stackelberg_irl._fast.vessel import FIRST_STEP, MEASURED, NEXT_STEP, NO_PREVIOUS, STEP
    from stackelberg_irl.vessel.identifier import identifier_features, identifier_step, known_drift
    from stackelberg_irl.vessel.split import known_part

    close = dict(rtol=1e-12, atol=1e-12)
    ctrl = IRLController("paper", USVIRLConfig(value_split=split))
    P = ctrl._step_P
    c = {name: STEP.read(P, name) for name in STEP.SHAPES}
    meas, ref, theta_hat, Wf, prev = _step_inputs(6)
    theta, nu = meas[:, MEASURED.slot("theta")], meas[:, MEASURED.slot("nu")]
    gains = {k: c[k] for k in ("gamma_theta", "gamma_gamma", "gamma_h")}
    for first in (True, False):
        th, W = theta_hat.copy(), Wf.copy()
        if first:
            drift, sigma, kg, kv, uk, uf = FIRST_STEP.serial(meas, ref, th, W, *NO_PREVIOUS, P)
            np.testing.assert_array_equal(th, theta)  # the estimate starts at the measurement
            np.testing.assert_array_equal(W, Wf)
        else:
            drift, sigma, kg, kv, uk, uf = NEXT_STEP.serial(meas, ref, th, W, *prev, P)
            th_spec, W_spec = identifier_step(
                theta_hat,
                Wf,
                prev,
                Minv=c["Minv"],
                dt=c["dt"],
                observer_gain=c["observer_gain"],
                gain=c["identifier_gain"],
                leak=c["identifier_leak"],
            )
            np.testing.assert_allclose(th, th_spec, **close)
            np.testing.assert_allclose(W, W_spec, **close)
        np.testing.assert_allclose(drift, known_drift(meas, ref, ctrl.model, ctrl.scenario.gamma1), **close)
        np.testing.assert_array_equal(sigma, identifier_features(theta, nu))
        f_hat = drift + np.einsum("bp,bpj->bj", sigma, W)
        for a, b in zip((kg, kv, uk, uf), known_part(meas, f_hat, S=c["S"], M=c["M"], **gains)):
            np.testing.assert_allclose(a, b, **close)


@pytest.mark.parametrize("backstepping", [False, True])
@pytest.mark.parametrize("residual", [False, True])
@pytest.mark.parametrize("probing", [False, True])
def test_the_compiled_command_equals_its_numpy_specification(backstepping, residual, probing):
    from stackelberg_irl._fast.vessel import COMPOSE, compose_kernel
    from stackelberg_irl.vessel.split import compose

    rng = np.random.default_rng(7)
    v, w_v, uk, uf, theta, theta_hat, probe = (rng.normal(scale=3.0, size=(5, 3)) for _ in range(7))
    ctrl = IRLController("paper")
    P = COMPOSE.pack(
        **{
            **{k: COMPOSE.read(ctrl._compose_P, k) for k in COMPOSE.SHAPES},
            "backstepping": float(backstepping),
            "residual_input": float(residual),
        }
    )
    got = compose_kernel(probing)(v, w_v, uk, uf, theta, theta_hat, probe if probing else v, P)
    spec = compose(
        v, w_v, uk, uf, theta, theta_hat, probe if probing else None, P={k: COMPOSE.read(P, k) for k in COMPOSE.SHAPES}
    )
    for a, b in zip(got, spec):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(got[1], np.clip(got[0], -ctrl.limits, ctrl.limits))  # saturation is exact
