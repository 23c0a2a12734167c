"""Known answers for the vessel model and the integrators."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from usv_envs import cybership2, integrate, model, scaled, vessel_derivative
from usv_envs.dynamics import INTEGRATORS
from usv_envs.model import coriolis_matrix, damping_matrix, mass_matrix
from usv_envs.vessel import DAMPING_SETS


def test_cybership2_mass_matrix_matches_skjetne():
    M = mass_matrix(cybership2())
    np.testing.assert_allclose(M, [[25.8, 0, 0], [0, 33.8, 1.0948], [0, 1.0948, 2.76]], rtol=1e-12)
    np.testing.assert_allclose(mass_matrix(cybership2(mass_scale=1.2)), 1.2 * M)


def test_coriolis_is_skew_symmetric_and_matches_method():
    p = cybership2()
    nu = [0.4, -0.2, 0.3]
    C = coriolis_matrix(p, nu)
    np.testing.assert_allclose(C, -C.T)
    assert C[0, 2] == pytest.approx(-33.8 * -0.2 - 1.0948 * 0.3)
    assert C[1, 2] == pytest.approx(25.8 * 0.4)


def test_damping_sets_and_scaling():
    nu = [0.5, -0.1, 0.2]
    D = damping_matrix(cybership2("skjetne2004"), nu)
    assert D[0, 0] == pytest.approx(0.72253 + 1.32742 * 0.5 + 5.86643 * 0.25)
    assert D[1, 1] == pytest.approx(0.88965 + 36.47287 * 0.1 + 0.805 * 0.2)
    assert D[2, 1] == pytest.approx(-0.0313 - 3.95645 * 0.1 - 0.130 * 0.2)
    Dp = damping_matrix(cybership2("paper"), nu)
    assert Dp[1, 2] == pytest.approx(-0.11 + 0.832 * 0.1 + 3.27 * 0.2)
    np.testing.assert_allclose(damping_matrix(cybership2("paper", damping_scale=0.8), nu), 0.8 * Dp)
    np.testing.assert_allclose(damping_matrix(cybership2("none"), nu), np.zeros((3, 3)))
    assert set(DAMPING_SETS) == {"skjetne2004", "paper", "none"}
    s = scaled(cybership2(), mass=1.1, damping=0.9)
    assert (s.mass_scale, s.damping_scale) == (1.1, 0.9)


def test_derivative_equals_matrix_form():
    p = cybership2("skjetne2004")
    state = [1.0, -2.0, 0.7, 0.4, -0.15, 0.25]
    tau = [3.0, -1.0, 0.5]
    d = vessel_derivative(0.0, state, tau, p)
    nu = np.array(state[3:])
    nudot = np.linalg.solve(mass_matrix(p), tau - coriolis_matrix(p, nu) @ nu - damping_matrix(p, nu) @ nu)
    c, s = math.cos(0.7), math.sin(0.7)
    J = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(d[:3], J @ nu, rtol=1e-13)
    np.testing.assert_allclose(d[3:], nudot, rtol=1e-12)


def test_derivative_batch_equals_single_bitwise():
    p = cybership2("paper")
    rng = np.random.default_rng(0)
    S = rng.normal(size=(6, 50))
    T = rng.normal(size=(3, 50))
    batch = vessel_derivative(0.0, S, T, p, current=(0.1, -0.05))
    for i in range(50):
        single = vessel_derivative(0.0, [float(x) for x in S[:, i]], [float(x) for x in T[:, i]], p, (0.1, -0.05))
        assert [float(b[i]) for b in batch] == list(single)


def test_kinetic_energy_is_conserved_without_damping():
    # M symmetric, C(nu) skew-symmetric: d/dt (nu' M nu / 2) = nu' (tau - D nu) = 0 for tau = 0, D = 0.
    p = cybership2("none")
    M = mass_matrix(p)
    s = [0.0, 0.0, 0.0, 0.6, -0.3, 0.4]
    e0 = 0.5 * np.array(s[3:]) @ M @ np.array(s[3:])
    f = lambda t, x: vessel_derivative(t, x, (0.0, 0.0, 0.0), p)  # noqa: E731
    for k in range(2000):
        s = integrate("rk4", f, k * 0.01, s, 0.01)
    nu = np.array(s[3:])
    assert 0.5 * nu @ M @ nu == pytest.approx(e0, rel=1e-9)


def test_surge_only_linear_damping_matches_exact_solution():
    # d11 = a0 only: m11 u' = X - a0 u  =>  u(t) = X/a0 + (u0 - X/a0) exp(-a0 t / m11)
    p = dataclasses.replace(cybership2("none"), damping_surge=(2.0, 0.0, 0.0), damping_name="custom")
    m11, a0, X, u0 = 25.8, 2.0, 4.0, 0.3
    s = [0.0, 0.0, 0.0, u0, 0.0, 0.0]
    f = lambda t, x: vessel_derivative(t, x, (X, 0.0, 0.0), p)  # noqa: E731
    T, dt = 10.0, 0.05
    for k in range(int(T / dt)):
        s = integrate("rk4", f, k * dt, s, dt)
    us = X / a0
    u_exact = us + (u0 - us) * math.exp(-a0 * T / m11)
    x_exact = us * T + (u0 - us) * m11 / a0 * (1 - math.exp(-a0 * T / m11))
    assert s[3] == pytest.approx(u_exact, abs=1e-10)
    assert s[0] == pytest.approx(x_exact, abs=1e-9)
    assert s[1] == 0.0 and s[5] == 0.0


@pytest.mark.parametrize("damping", ["skjetne2004", "paper"])
def test_steady_surge_speed_is_root_of_damping_balance(damping):
    p = cybership2(damping)
    X = 2.0
    a0, a1, a2 = p.damping_surge
    u_star = brentq(lambda u: (a0 + a1 * abs(u) + a2 * u * u) * u - X, 0.0, 5.0)
    s = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    f = lambda t, x: vessel_derivative(t, x, (X, 0.0, 0.0), p)  # noqa: E731
    for k in range(6000):
        s = integrate("rk4", f, k * 0.01, s, 0.01)
    assert s[3] == pytest.approx(u_star, rel=1e-6)
    assert abs(s[4]) < 1e-12 and abs(s[5]) < 1e-12


def test_current_enters_as_relative_velocity():
    p = cybership2("skjetne2004")
    a0, a1, a2 = p.damping_surge
    Vc, X = 0.15, 1.0
    # no thrust: moving with a current along the heading is an equilibrium ...
    d = vessel_derivative(0.0, [0.0, 0.0, 0.0, Vc, 0.0, 0.0], (0.0, 0.0, 0.0), p, (Vc, 0.0))
    assert d[3:] == (0.0, 0.0, 0.0)
    # ... and at rest the current pushes with the damping force of the relative velocity
    d = vessel_derivative(0.0, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (0.0, 0.0, 0.0), p, (Vc, 0.0))
    assert d[3] == pytest.approx((a0 + a1 * Vc + a2 * Vc * Vc) * Vc / 25.8, rel=1e-12)
    # a beam current seen from a vessel heading north (psi = pi/2): current along earth x
    d = vessel_derivative(0.0, [0.0, 0.0, math.pi / 2, 0.0, -Vc, 0.0], (0.0, 0.0, 0.0), p, (Vc, 0.0))
    assert max(abs(x) for x in d[3:]) < 1e-15
    # thrust into a head current: d11(u_r) u_r = X with u_r = u + Vc
    ur = brentq(lambda u: (a0 + a1 * abs(u) + a2 * u * u) * u - X, 0.0, 5.0)
    s = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    f = lambda t, x: vessel_derivative(t, x, (X, 0.0, 0.0), p, (-Vc, 0.0))  # noqa: E731
    for k in range(4000):
        s = integrate("rk4", f, k * 0.05, s, 0.05)
    assert s[3] == pytest.approx(ur - Vc, rel=1e-6)


def _final_error(method, dt, T=4.0):
    # linear damping only (the |u|, |v|, |r| terms make the right-hand side non-smooth where a
    # velocity crosses zero, which caps any method's observed order); Coriolis and the
    # rotation keep it nonlinear
    p = dataclasses.replace(
        cybership2("skjetne2004"),
        damping_surge=(0.72253, 0.0, 0.0),
        damping_sway_yaw=((0.88965, 0, 0), (7.25, 0, 0), (-0.0313, 0, 0), (1.9, 0, 0)),
    )
    s0 = [0.0, 0.0, 0.2, 0.5, 0.1, 0.2]
    tau = (2.0, 1.0, 0.3)
    f = lambda t, x: vessel_derivative(t, x, tau, p)  # noqa: E731
    ref = solve_ivp(lambda t, x: np.array(f(t, x)), (0, T), s0, rtol=1e-12, atol=1e-13, method="DOP853").y[:, -1]
    s = list(s0)
    for k in range(int(round(T / dt))):
        s = integrate(method, f, k * dt, s, dt)
    return np.linalg.norm(np.array(s) - ref)


@pytest.mark.parametrize("method", sorted(INTEGRATORS))
def test_integrator_order_of_convergence(method):
    dt = 0.1 if method == "rk4" else 0.01
    e1, e2 = _final_error(method, dt), _final_error(method, dt / 2)
    order = math.log2(e1 / e2)
    assert order == pytest.approx(INTEGRATORS[method].order, abs=0.3)


def test_substeps_equal_smaller_steps():
    p = cybership2()
    f = lambda t, x: vessel_derivative(t, x, (1.0, 0.0, 0.0), p)  # noqa: E731
    s0 = [0.0, 0.0, 0.0, 0.1, 0.0, 0.0]
    a = integrate("rk4", f, 0.0, s0, 0.1, substeps=4)
    b = s0
    for k in range(4):
        b = integrate("rk4", f, k * 0.025, b, 0.025)
    assert a == b


def test_unknown_integrator_is_an_error():
    with pytest.raises(ValueError, match="integrator.method"):
        integrate("rk45", lambda t, x: x, 0.0, [0.0], 0.1)


def test_invalid_vessel_parameters_are_rejected():
    with pytest.raises(ValueError, match="mass"):
        cybership2(mass_scale=-1.0)
    with pytest.raises(ValueError, match="vessel.damping"):
        cybership2("linear")


@pytest.mark.parametrize("method", sorted(INTEGRATORS))
def test_the_compiled_vessel_integrator_is_integrate_bit_for_bit(method):
    # the simulator's kernel (n vessels, forces and current held over the step) does the same
    # arithmetic as integrate() with vessel_derivative, substeps included
    from usv_envs.dynamics import integrate_vessels

    p = cybership2("paper")
    rng = np.random.default_rng(7)
    X = rng.normal(size=(5, 6))
    T = rng.normal(scale=5.0, size=(5, 3))
    C = rng.normal(scale=0.1, size=(5, 2))
    for substeps in (1, 3):
        out = integrate_vessels(method, X, T, C, p, dt=0.05, substeps=substeps)
        for i in range(5):
            tau, cur = T[i].tolist(), C[i].tolist()
            f = lambda t, x, tau=tau, cur=cur: vessel_derivative(t, x, tau, p, cur)  # noqa: E731
            ref = integrate(method, f, 0.0, X[i].tolist(), 0.05, substeps)
            np.testing.assert_array_equal(out[i], ref)


def test_the_compiled_model_is_the_numpy_specification():
    # usv_envs.model (matrices, np.linalg.solve) against the compiled model (M^-1 precomputed, the
    # products written out): the order of the operations differs, so equal to 1e-12, not bit for bit
    rng = np.random.default_rng(3)
    for damping in ("skjetne2004", "paper"):
        p = cybership2(damping, mass_scale=1.1, damping_scale=0.9)
        for _ in range(50):
            x, tau, cur = rng.normal(size=6), rng.normal(scale=5.0, size=3), rng.normal(scale=0.2, size=2)
            spec = model.vessel_derivative(0.0, x, tau, p, cur)
            fast = vessel_derivative(0.0, x.tolist(), tau.tolist(), p, cur.tolist())
            np.testing.assert_allclose(fast, spec, rtol=1e-12, atol=1e-12)
        nu = rng.normal(size=(4, 3))  # the batched matrices are the single ones
        for i in range(4):
            np.testing.assert_array_equal(coriolis_matrix(p, nu)[i], coriolis_matrix(p, nu[i]))
            np.testing.assert_array_equal(damping_matrix(p, nu)[i], damping_matrix(p, nu[i]))
    from usv_envs._fast import coriolis_damping_force

    p = cybership2("paper")
    nu = np.array([0.3, -0.2, 0.4])
    cd = coriolis_matrix(p, nu) @ nu + damping_matrix(p, nu) @ nu
    np.testing.assert_allclose(coriolis_damping_force(*nu, p.coefficients.array), cd, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(model.J(0.3) @ model.J(0.3).T, np.eye(3), atol=1e-15)


def test_an_integrator_without_a_kernel_is_refused_not_replaced(monkeypatch):
    from usv_envs import Simulator, load_scenario
    from usv_envs.dynamics import Integrator, MissingKernelError, integrate_vessels

    bare = Integrator("heun", INTEGRATORS["euler"].step, 2)  # a Python step, no compiled kernel
    with pytest.raises(MissingKernelError, match="heun"):
        integrate_vessels(bare, np.zeros((1, 6)), np.zeros((1, 3)), np.zeros((1, 2)), cybership2(), dt=0.1)
    monkeypatch.setitem(INTEGRATORS, "heun", bare)  # a table entry without a kernel, and a scenario naming it
    sc = load_scenario({**load_scenario("paper").config, "integrator": {"method": "heun", "dt": 0.01, "substeps": 1}})
    with pytest.raises(MissingKernelError, match="no compiled kernel"):
        Simulator(sc)


def test_an_entry_that_reuses_a_name_runs_its_own_kernel():
    # the compiled builds are keyed on (name, kernel): a table entry named "rk4" with euler's kernel
    # integrates by euler, never by the rk4 build made first (review of 0.7)
    from usv_envs.dynamics import Integrator, integrate_vessels

    x0, tau, cur = np.array([[0.0, 0.0, 0.3, 0.5, 0.1, 0.2]]), np.array([[2.0, 1.0, 0.5]]), np.zeros((1, 2))
    rk4 = integrate_vessels("rk4", x0, tau, cur, cybership2(), dt=0.1)
    euler = integrate_vessels("euler", x0, tau, cur, cybership2(), dt=0.1)
    impostor = Integrator("rk4", INTEGRATORS["euler"].step, 1, INTEGRATORS["euler"].kernel)
    assert impostor.compiled().step is INTEGRATORS["euler"].kernel
    np.testing.assert_array_equal(integrate_vessels(impostor, x0, tau, cur, cybership2(), dt=0.1), euler)
    assert not np.array_equal(rk4, euler)


def test_two_controllers_whose_episode_kernels_share_a_name_get_their_own_loops():
    # the compiled episode is keyed on the controller's kernel itself, not its short name
    from numba import njit

    from baselines._fast.dob_smc import episode_act
    from usv_envs import Simulator, load_scenario
    from usv_envs._fast.episode import episode_kernel

    def other(eta, nu, ref, memory, start, P):
        return np.zeros((eta.shape[0], 3)), memory

    other.__name__ = other.__qualname__ = "episode_act"  # the natural name, copied from DOB-SMC
    other = njit(other)
    step = Simulator(load_scenario("paper"))._step
    mine, theirs = episode_kernel(step, episode_act), episode_kernel(step, other)
    assert mine is not theirs and mine is episode_kernel(step, episode_act)
    assert theirs.py_func.__globals__["ACT"] is other and mine.py_func.__globals__["ACT"] is episode_act
    assert mine.py_func.__name__ != theirs.py_func.__name__  # numba's disk cache keeps them apart too


def test_the_parallel_step_kernel_gives_each_run_the_serial_numbers():
    # from PARALLEL_RUNS runs up Simulator.step splits the runs over threads; each run must get the
    # serial kernel's numbers bit for bit (so a large batch equals its runs alone), and the state part
    # is the vessel integrator's
    from usv_envs import load_scenario
    from usv_envs._fast import PARALLEL_RUNS
    from usv_envs.dynamics import integrate_vessels
    from usv_envs.simulator import COLUMNS, WIDTH, Simulator

    sim = Simulator(load_scenario("paper"), PARALLEL_RUNS + 9)
    _step = sim._step
    rng = np.random.default_rng(11)
    n = sim.n
    D0 = rng.normal(size=(n, WIDTH))
    lead, fol = rng.normal(scale=30.0, size=(n, 3)), rng.normal(scale=10.0, size=(n, 3))
    env, cur, ref = rng.normal(size=(n, 3)), rng.normal(scale=0.1, size=(n, 2)), rng.normal(size=(n, 9))
    meas = np.zeros((n, 6))
    fast = _step.parallel(D0, lead, fol, env, cur, ref, meas, sim._P)
    slow = _step.serial(D0, lead, fol, env, cur, ref, meas, sim._P)
    np.testing.assert_array_equal(fast, slow)
    one = _step.serial(D0[4:5], lead[4:5], fol[4:5], env[4:5], cur[4:5], ref[4:5], meas[4:5], sim._P)
    np.testing.assert_array_equal(fast[4:5], one)
    a, b = COLUMNS["tau"]
    force = fast[:, a:b] + fast[:, COLUMNS["tau_follower"][0] : COLUMNS["tau_follower"][1]] + env
    lim = np.array(sim.act_limits)
    np.testing.assert_array_equal(fast[:, a:b], np.clip(lead, -lim, lim))
    x1 = integrate_vessels(sim.integrator, D0[:, 0:6], force, cur, sim.params, dt=sim.dt, substeps=sim.substeps)
    np.testing.assert_array_equal(fast[:, 0:6], x1)


def test_the_simulators_constants_and_record_are_read_by_name():
    # the packed arrays of the kernels are named layouts: what Simulator packs reads back by name
    from usv_envs import Simulator, load_scenario
    from usv_envs._fast import REC, SIM
    from usv_envs.simulator import COLUMNS, WIDTH

    sc = load_scenario("paper")
    sim = Simulator(sc)
    assert SIM.read(sim._P, "dt") == sc.dt and SIM.read(sim._P, "substeps") == sc.substeps
    np.testing.assert_array_equal(SIM.read(sim._P, "coefficients"), sc.vessel.coefficients.array)
    np.testing.assert_array_equal(SIM.read(sim._P, "limits")[0], sc.actuator_limits)
    np.testing.assert_array_equal(SIM.read(sim._P, "weights")[1], sc.R)
    assert WIDTH == REC.size and COLUMNS["obs"] == (REC.obs, REC.obs_end) and COLUMNS["r1"] == (REC.r1, REC.r1 + 1)
    s = sim.reset(np.random.default_rng(0))
    np.testing.assert_array_equal(REC.read(s.data[0], "eta"), s.eta[0])
