"""NMPC baseline (baselines.nmpc): known answers for the prediction, its sensitivities, the box QP, the
observer, the oracle against the optimum; determinism, persistence, settings and batching.

Everything runs in CasADi's virtual machine (``compiled=False``) with short horizons, so no C is compiled."""

import json

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from baselines._nmpc_model import PARAMS, interval_function, rollout_function
from baselines._nmpc_solve import Observer, box_qp, dense_qp, gauss_newton_step, nominal_forces
from baselines.nmpc import NMPC, NMPCSettings, OracleUnavailable
from stackelberg_irl.experiments.controllers import REGISTRY, make_controller
from stackelberg_irl.experiments.evaluation import evaluate
from usv_envs.rollout import leader_cost, rollout
from usv_envs.scenario import load_scenario
from usv_envs.timegrid import TimeGrid

SHORT = NMPCSettings(horizon=0.5)  # 5 intervals of 0.1 s


def exact(horizon: float = 2.0, name: str = "paper"):
    """The paper's exact experiment (randomization off), ``horizon`` seconds long."""
    sc = load_scenario(name).without_randomization()
    return load_scenario({**sc.config, "horizon": horizon})


class Replay:
    """Plays the commands ``U`` (K, 3), each held ``m`` steps, then zero."""

    name = "replay"

    def __init__(self, U, m):
        self.U, self.m, self.k = np.asarray(U), m, 0

    def reset(self):
        self.k = 0

    def act(self, obs, info):
        j = self.k // self.m
        self.k += 1
        return self.U[j].copy() if j < len(self.U) else np.zeros(3)


def grid_parameters(sc, steps):
    """(steps, PARAMS): the reference and the time-only force of the first ``steps`` simulation steps."""
    grid = TimeGrid(sc.reference, [d for d in sc.build_disturbances(None) if d.time_only], sc.dt)
    return grid.compute(np.arange(steps)).T[:, 1:]


@pytest.mark.parametrize("Qe", [0.0, [170.723, 50.0, 3.0]])
def test_prediction_on_the_true_model_is_the_simulator_to_rounding(Qe):
    # the interval function on the plant, fed the episode's own reference and force, reproduces the
    # simulator's states at every interval's end and its J2 over the intervals (with costs.Qe too: the
    # tracking error is then a residual of NMPC's stage cost, as it is a term of the simulator's r2)
    sc = exact(1.0)
    sc = load_scenario({**sc.config, "costs": {**sc.config["costs"], "Qe": Qe}})
    m, K = 10, 8
    U = np.random.default_rng(3).uniform(-0.8, 0.8, (K, 3)) * sc.actuator_limits
    traj = rollout(Replay(U, m), sc, seed=0, max_steps=K * m)
    F = interval_function(sc, sc.vessel, m)
    P = grid_parameters(sc, K * m).reshape(K, m * PARAMS)
    x, cost = np.concatenate([traj["eta"][0], traj["nu"][0]]), 0.0
    for j in range(K):
        xn, *_, c = F(x, U[j], P[j])
        x = xn.full().ravel()
        cost += float(c)
        np.testing.assert_allclose(x, np.concatenate([traj["eta"][(j + 1) * m], traj["nu"][(j + 1) * m]]), atol=1e-10)
    assert cost == pytest.approx(leader_cost(traj), rel=1e-10)


def test_sensitivities_and_gradient_equal_finite_differences():
    sc = exact(1.0)
    rng = np.random.default_rng(4)
    F = interval_function(sc, sc.nominal, 10)
    x, u, p = rng.normal(size=6), rng.normal(size=3), rng.normal(size=10 * PARAMS)
    _, A, B, *_ = (v.full() for v in F(x, u, p))
    h = 1e-6
    for i in range(6):
        dx = np.eye(6)[i] * h
        fd = (F(x + dx, u, p)[0].full() - F(x - dx, u, p)[0].full()).ravel() / (2 * h)
        np.testing.assert_allclose(A[:, i], fd, rtol=1e-6, atol=1e-8)
    for i in range(3):
        du = np.eye(3)[i] * h
        fd = (F(x, u + du, p)[0].full() - F(x, u - du, p)[0].full()).ravel() / (2 * h)
        np.testing.assert_allclose(B[:, i], fd, rtol=1e-6, atol=1e-8)
    # the condensed gradient is the horizon cost's gradient in the commands
    N = 4
    G = rollout_function(sc, sc.nominal, intervals=N, steps=10, compiled=False)
    U, P = rng.normal(size=(N, 3)), rng.normal(size=(N, 10 * PARAMS))
    H, g, _ = G(x, U, P)
    fd = np.array([(G(x, U + E, P)[2] - G(x, U - E, P)[2]) / (2 * h) for E in np.eye(3 * N).reshape(-1, N, 3) * h])
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6)
    assert np.allclose(H, H.T) and np.linalg.eigvalsh(H).min() > 0


def test_box_qp_is_scipys_bounded_least_squares_and_satisfies_kkt():
    rng = np.random.default_rng(5)
    n = 24
    L = rng.normal(size=(n, n)) + n**0.5 * np.eye(n)
    H, g = L @ L.T, 5 * rng.normal(size=n)
    lo, hi = -rng.uniform(0.1, 1, n), rng.uniform(0.1, 1, n)
    ref = lsq_linear(L.T, -np.linalg.solve(L, g), bounds=(lo, hi), tol=1e-14, method="bvls").x  # same objective
    d, _ = box_qp(H, g, lo, hi)
    np.testing.assert_allclose(d, ref, atol=1e-8)
    grad = H @ d + g
    free = (d > lo + 1e-9) & (d < hi - 1e-9)
    assert free.any() and (~free).any()  # the instance has both kinds
    assert np.abs(grad[free]).max() < 1e-7
    assert (grad[d <= lo + 1e-9] >= -1e-7).all() and (grad[d >= hi - 1e-9] <= 1e-7).all()
    qp = dense_qp(n)
    if qp is not None:
        np.testing.assert_allclose(qp(H, g, lo, hi), ref, atol=1e-7)
    # the Gauss-Newton step: the unconstrained step where it is inside the limits, else the QP's
    limits = np.array([1.0, 0.5, 0.7])
    lim = np.tile(limits, n // 3)
    for scale in (1e-3, 5.0):  # no limit binds; some bind
        gs = scale * g
        ref = lsq_linear(L.T, -np.linalg.solve(L, gs), bounds=(-lim, lim), tol=1e-14, method="bvls").x
        for solver in (None, qp):
            step = gauss_newton_step(np.zeros((n // 3, 3)), H, gs, limits, solver).ravel()
            np.testing.assert_allclose(step, ref, atol=1e-7)


def test_the_observers_model_forces_are_the_simulators():
    # n(nu) = C(nu) nu + D(nu) nu of usv_envs.model, for the nominal model and the plant's damping
    from usv_envs.model import coriolis_matrix, damping_matrix

    sc = exact(1.0)
    nu = np.random.default_rng(6).normal(size=(7, 3))
    for model in (sc.nominal, sc.vessel):
        want = np.einsum("nij,nj->ni", coriolis_matrix(model, nu) + damping_matrix(model, nu), nu)
        np.testing.assert_allclose(nominal_forces(model.coefficients, nu), want, rtol=1e-12, atol=1e-12)


def test_observer_locks_onto_a_sinusoid_and_a_constant():
    # q_dot = u + d exactly: the harmonic observer at the sinusoid's frequency estimates and predicts
    # d = c + a sin(w t + phi) exactly in the limit; the constant one a constant
    dt, w = 0.01, 1.3
    c, a, phi = np.array([0.5, -1.0, 2.0]), np.array([3.0, 1.0, -2.0]), np.array([0.3, 1.0, 2.0])
    obs = Observer("harmonic", bandwidth=2.0, omega=w, dt=dt)
    t = np.arange(3001) * dt
    q = c * t[:, None] - (a / w) * (np.cos(w * t[:, None] + phi) - np.cos(phi))  # the integral of d, u = 0
    obs.start(q[:1])
    for k in range(1, t.size):
        obs.update(q[k : k + 1], np.zeros((1, 3)))
    d = c + a * np.sin(w * t[-1] + phi)
    np.testing.assert_allclose(obs.d_hat[0], d, atol=1e-6)
    s = np.array([0.0, 0.5, 2.0])
    ahead = obs.transitions(s) @ obs.z[0, :, 1:].T
    np.testing.assert_allclose(ahead, c + a * np.sin(w * (t[-1] + s[:, None]) + phi), atol=1e-6)
    const = Observer("constant", bandwidth=5.0, omega=1.0, dt=dt)
    const.start(np.zeros((1, 3)))
    u = np.array([[1.0, -1.0, 0.5]])
    for k in range(1, 500):
        const.update((u + c) * k * dt, u)
    np.testing.assert_allclose(const.d_hat[0], c, atol=1e-9)


def test_oracle_is_within_a_few_percent_of_the_optimum_on_a_short_exact_episode():
    from stackelberg_irl.experiments.optimum import optimum

    # 3 s of the paper's exact experiment: 2764.8 against 2716.5 (+1.8 %); the optimum also knows the
    # episode ends (a receding horizon plans past it), so short episodes favour it
    sc = exact(3.0)
    opt = optimum(sc, 0, steps=300, cache=False, compiled=False)
    ctrl = NMPC(sc, NMPCSettings(horizon=2.0), oracle=True, compiled=False)
    J2 = evaluate(ctrl, sc, [0], compute="off")["runs"][0]["J2"]
    assert opt.J2_optimal <= J2 <= 1.03 * opt.J2_optimal  # the optimum is a lower bound


def test_same_seed_same_numbers_and_save_load_round_trip(tmp_path):
    sc = exact(1.0)
    a = evaluate(NMPC(sc, SHORT, compiled=False), sc, [0], compute="off")["runs"][0]
    ctrl = NMPC(sc, SHORT, compiled=False)
    assert evaluate(ctrl, sc, [0], compute="off")["runs"][0] == a
    path = tmp_path / "nmpc.json"
    ctrl.save(path)
    assert not list(tmp_path.glob("*.tmp*"))  # written atomically: no partial file left
    back = NMPC.load(path, compiled=False)
    assert back.settings == SHORT and not back.oracle and back.scenario.config == sc.config
    assert evaluate(back, sc, [0], compute="off")["runs"][0] == a
    assert REGISTRY["nmpc"].load(str(path), sc).settings == SHORT
    with pytest.raises(ValueError, match="not nmpc-oracle"):
        REGISTRY["nmpc-oracle"].load(str(path), sc)
    foreign = tmp_path / "foreign.json"
    foreign.write_text(json.dumps({"format": "usv-stackelberg/dob-smc", "version": 1}))
    with pytest.raises(ValueError, match="usv-stackelberg/nmpc"):
        NMPC.load(foreign)
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text(path.read_text()[:40])
    with pytest.raises(ValueError, match="corrupt.json"):
        NMPC.load(corrupt)
    bad = json.loads(path.read_text())
    bad["settings"]["omega"] = -1.0
    corrupt.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="NMPCSettings.omega must be a positive number"):
        NMPC.load(corrupt)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"horizon": -1.0}, "NMPCSettings.horizon must be a positive number"),
        ({"interval": 0.015}, "NMPCSettings.interval must be a positive multiple of the scenario's dt"),
        ({"horizon": 0.25}, "NMPCSettings.horizon must be a positive multiple of the interval"),
        ({"disturbance_model": "cubic"}, "NMPCSettings.disturbance_model"),
        ({"iterations": 0}, "NMPCSettings.iterations must be a positive integer"),
        ({"integration_steps": 3}, "integration_steps must divide"),
    ],
)
def test_bad_settings_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NMPC(exact(1.0), NMPCSettings(**{"horizon": 0.5, **kwargs}), compiled=False)


def test_the_oracle_refuses_what_it_cannot_know():
    for sc in (load_scenario("paper"), exact(1.0, "waves")):  # randomized; a state-dependent disturbance
        with pytest.raises(OracleUnavailable, match="nmpc-oracle knows the future only") as err:
            make_controller("nmpc-oracle", sc)
        assert isinstance(err.value, ValueError)


def test_compute_time_counts_one_update_per_solve():
    # a 1 s episode at a 0.1 s control period: 10 solves, each an update of usv_envs.compute_time
    sc = exact(1.0)
    run = evaluate(NMPC(sc, SHORT, compiled=False), sc, [0])["runs"][0]
    assert run["compute_updates"] == 10
    assert run["compute_ms_per_update"] > run["compute_ms_per_step"] > 0


def test_a_batch_is_its_runs_one_by_one():
    sc = load_scenario({**load_scenario("paper").config, "horizon": 1.0})  # randomized: the runs differ
    batch = evaluate(NMPC(sc, SHORT, compiled=False), sc, [0, 1, 2], compute="off")["runs"]
    assert batch[0]["J2"] != batch[1]["J2"]
    for seed, run in zip((0, 1, 2), batch):
        assert evaluate(NMPC(sc, SHORT, compiled=False), sc, [seed], compute="off")["runs"][0] == run


def test_the_sweep_space_names_the_settings_and_every_draw_builds():
    from dataclasses import fields

    from stackelberg_irl.experiments.sweep import load_space, sample_configs

    space = load_space("nmpc")
    assert set(space) == set(REGISTRY["nmpc"].sweep_keys) <= {f.name for f in fields(NMPCSettings)}
    sc = exact(1.0)
    for cfg in sample_configs(space, 4, seed=1):
        assert REGISTRY["nmpc"].configure(sc, cfg).settings == NMPCSettings(**cfg)
    with pytest.raises(ValueError, match="'gamma1' is not a hyperparameter of nmpc"):
        load_space("nmpc", {"gamma1": {"uniform": [0.1, 0.2]}})
