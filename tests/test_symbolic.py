"""The CasADi expressions of usv_envs.symbolic equal the simulator's compiled kernels (to 1e-12)."""

from __future__ import annotations

import numpy as np
import pytest

from usv_envs import load_scenario
from usv_envs._fast.dynamics import derivative as kernel_derivative
from usv_envs._fast.waves import wave_force as kernel_wave_force
from usv_envs.dynamics import integrate_vessels
from usv_envs.simulator import Simulator
from usv_envs.symbolic import casadi, derivative, step, theta, wave_coefficients, wave_force
from usv_envs.tracking import tracking_errors
from usv_envs.vessel import cybership2

ca = casadi()


def _numbers(exprs) -> np.ndarray:
    return np.array([float(ca.evalf(e)) if not isinstance(e, float) else e for e in exprs])


def _states(rng, n=20):
    x = rng.normal(size=(n, 6)) * [3.0, 3.0, 2.0, 0.6, 0.4, 0.5]
    x[: n // 4, 3:6] = 0.0  # at rest: the damping's |.| at its kink
    return x


@pytest.mark.parametrize("damping", ["skjetne2004", "paper"])
def test_derivative_equals_the_kernel(rng, damping):
    p = cybership2(damping)
    for x in _states(rng):
        tau, cur = rng.normal(size=3) * 5.0, rng.normal(size=2) * 0.2
        got = _numbers(derivative([float(a) for a in x], [float(a) for a in tau], [float(a) for a in cur], p))
        want = np.array(kernel_derivative(tuple(x), (*tau, *cur), p.coefficients.array))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_symbolic_step_equals_the_simulators_integration(rng):
    p = cybership2("paper")
    xs, u, c = ca.SX.sym("x", 6), ca.SX.sym("u", 3), ca.SX.sym("c", 2)
    for method, substeps in (("rk4", 1), ("rk4", 3), ("euler", 2)):
        f = ca.Function("f", [xs, u, c], [ca.vertcat(*step(method, [xs[i] for i in range(6)], [u[i] for i in range(3)],
                                                            [c[0], c[1]], p, dt=0.05, substeps=substeps))])  # fmt: skip
        X, T, C = _states(rng, 8), rng.normal(size=(8, 3)) * 5.0, rng.normal(size=(8, 2)) * 0.2
        want = integrate_vessels(method, X, T, C, p, dt=0.05, substeps=substeps)
        got = np.array([np.asarray(f(X[i], T[i], C[i])).ravel() for i in range(8)])
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_theta_equals_the_tracking_spec(rng):
    gamma1 = np.diag([2.9, 2.0, 1.5])
    for x in _states(rng):
        ref = rng.normal(size=9)
        ref[2] = x[2] + rng.choice([-1.0, 1.0]) * rng.uniform(3.0, 3.2)  # heading errors near +-pi (the wrap)
        e, th = theta([float(a) for a in x], [float(a) for a in ref], gamma1)
        e_want, _, th_want = tracking_errors(x[0:3], x[3:6], ref, gamma1)
        np.testing.assert_allclose(_numbers(e), e_want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(_numbers(th), th_want, rtol=1e-12, atol=1e-12)


def test_wave_force_equals_the_kernel(rng):
    sim = Simulator(load_scenario("waves"), None)
    sim.reset(np.random.default_rng(3))
    w = sim.disturbances[0]
    coef = wave_coefficients(w)
    for x in _states(rng, 6):
        t = float(rng.uniform(0.0, 100.0))
        got = _numbers(wave_force(t, [float(a) for a in x], [float(a) for a in coef], direction=w.direction,
                                  length=w.L, beam=w.B))  # fmt: skip
        arrays = [np.asarray(a, dtype=float).reshape(1, -1) for a in (w.omega, w.k, w.phase, w.rho_g_a_D)]
        want = kernel_wave_force(*(np.array([v]) for v in (t, x[0], x[1], x[2])), *arrays, w.direction, w.L, w.B)
        np.testing.assert_allclose(got, np.array(want).ravel(), rtol=1e-11, atol=1e-12)
