"""Realism options: sensors (what the players measure), thruster lag and slew-rate limits, and the
``realistic`` built-in; each against its exact answer."""

import math

import numpy as np
import pytest

from usv_envs import load_scenario
from usv_envs.rollout import rollouts
from usv_envs.simulator import Simulator

CALM = {"reference": {"type": "paper"}, "horizon": 20.0}


def _run(cfg, forces, seeds=(0,)):
    """The states of a batch under a fixed leader force sequence (T, n, 3) or (T, 3)."""
    sim = Simulator(load_scenario(cfg), len(seeds))
    s = sim.reset([np.random.default_rng(x) for x in seeds])
    out = [s]
    for f in forces:
        s = sim.step(s, np.broadcast_to(f, (len(seeds), 3)), None)
        out.append(s)
    return out


def test_sensors_change_what_the_players_see_and_nothing_else():
    noisy = {
        **CALM,
        "sensors": {
            "eta_noise": [0.01, 0.02, 0.003],
            "nu_noise": [0.05, 0.0, 0.01],
            "eta_bias": [0.1, 0.0, -0.02],
            "nu_bias": 0.0,
        },
    }
    forces = np.random.default_rng(1).normal(scale=5.0, size=(2000, 3))
    a, b = _run(CALM, forces), _run(noisy, forces)
    for s0, s1 in zip(a, b):  # the physics, the costs and the true errors do not see the sensors
        np.testing.assert_array_equal(s0.data[:, 0:33], s1.data[:, 0:33])
        np.testing.assert_array_equal(s0.eta_meas, s0.eta)  # without sensors the players see the truth
        np.testing.assert_array_equal(s0.theta_meas, s0.theta)
    err = np.array([np.r_[s.eta_meas[0] - s.eta[0], s.nu_meas[0] - s.nu[0]] for s in b])
    std, bias = np.array([0.01, 0.02, 0.003, 0.05, 0.0, 0.01]), np.array([0.1, 0.0, -0.02, 0, 0, 0])
    np.testing.assert_allclose(err.mean(0), bias, atol=4 * std.max() / math.sqrt(len(err)))
    np.testing.assert_allclose(err.std(0), std, rtol=0.05)
    assert abs(np.corrcoef(err[:-1, 0], err[1:, 0])[0, 1]) < 0.1  # white: a fresh draw every step
    # the players' errors are the tracking errors of the measured state; the observation is built from them
    s = b[-1]
    sim = Simulator(load_scenario(CALM))
    exact = sim.with_vessel(s, eta=s.eta_meas, nu=s.nu_meas)
    np.testing.assert_allclose(s.e_meas, exact.e, atol=1e-12)
    np.testing.assert_allclose(s.theta_meas, exact.theta, atol=1e-12)
    np.testing.assert_allclose(s.obs, exact.obs, atol=1e-12)


def test_sensor_noise_repeats_per_seed_and_does_not_depend_on_the_batch():
    noisy = {**CALM, "sensors": {"eta_noise": 0.01, "nu_noise": 0.02}}
    forces = np.zeros((300, 3))
    batch = _run(noisy, forces, seeds=(3, 4, 5))
    alone = _run(noisy, forces, seeds=(4,))
    again = _run(noisy, forces, seeds=(4,))
    for s, t, u in zip(batch, alone, again):
        np.testing.assert_array_equal(s.data[1], t.data[0])
        np.testing.assert_array_equal(t.data, u.data)
    assert not np.array_equal(batch[5].eta_meas[0], batch[5].eta_meas[1])


def test_the_thruster_lag_is_the_exact_first_order_response():
    T = 0.25
    cfg = {**CALM, "actuators": {"time_constant": T}}
    c = np.array([12.0, -7.0, 3.0])  # within the limits
    states = _run(cfg, np.tile(c, (200, 1)))
    dt = load_scenario(cfg).dt
    for k, s in enumerate(states[1:], start=1):  # the force over step k-1 -> k: f_k = c (1 - exp(-k dt / T))
        np.testing.assert_allclose(s.tau[0], c * (1.0 - math.exp(-k * dt / T)), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(s.tau_command[0], c)
        assert not s.leader_saturated.any()


def test_the_slew_rate_limit_ramps_the_force_and_is_reported():
    cfg = {**CALM, "actuators": {"rate_limits": [100.0, 50.0, 10.0]}}
    c = np.array([30.0, -20.0, 4.0])  # above the surge limit of 20 N: saturated, then ramped
    states = _run(cfg, np.tile(c, (100, 1)))
    dt, target = load_scenario(cfg).dt, np.array([20.0, -20.0, 4.0])
    for k, s in enumerate(states[1:], start=1):
        ramp = np.minimum(np.array([100.0, 50.0, 10.0]) * dt * k, np.abs(target)) * np.sign(target)
        np.testing.assert_allclose(s.tau[0], ramp, rtol=0, atol=1e-12)
        # an axis is flagged while its command is above the limit or its force is still slewing
        slewing = np.abs(ramp) < np.abs(target) - 1e-9
        np.testing.assert_array_equal(s.leader_saturated[0], slewing | (np.abs(c) > [20.0, 20.0, 10.0]))


def test_the_realistic_builtin_uses_every_realism_option():
    sc = load_scenario("realistic")
    assert sc.sensing and any(sc.sensor_noise) and any(sc.sensor_bias)
    assert sc.thruster_time_constant > 0 and sc.rate_limits is not None
    assert sc.randomized
    assert not np.allclose(sc.nominal.mass_matrix, sc.vessel.mass_matrix)  # the controllers' model differs
    paper = load_scenario("paper")
    for key in ("reference", "disturbances", "costs", "initial", "randomize", "vessel"):
        assert sc.config[key] == paper.config[key]


@pytest.mark.parametrize("controller", ["dob-smc", "irl"])
def test_controllers_run_on_the_realistic_builtin(controller):
    # a controller sees only the measurements: its trajectory differs from the noise-free one, tracks,
    # and repeats per seed
    from stackelberg_irl.experiments.controllers import make_controller
    from usv_envs.rollout import run_metrics

    a, b = (rollouts(make_controller(controller, "realistic"), "realistic", [0, 1], max_steps=3000) for _ in range(2))
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x["eta"], y["eta"])
    quiet = {**load_scenario("realistic").config, "sensors": {}}  # the same task with exact measurements
    c = rollouts(make_controller(controller, quiet), quiet, [0, 1], max_steps=3000)
    assert not np.array_equal(a[0]["eta"], c[0]["eta"])  # what the controller measured changed what it did
    m = run_metrics(a[0])
    assert not m["diverged"] and m["rmse_position_after_10s"] < 0.2
