"""The oracle (stackelberg_irl.experiments.optimum) against known answers: the finite-horizon LQR of an exactly
linear vessel (the Riccati difference and differential equations), its own replay through the simulator, every
controller's J2 on the same episode (a property), its cache, and its errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.experiments.optimum import OptimumError, optimum, record_episode, replay
from stackelberg_irl.experiments.optimum import oracle as oracle_mod
from stackelberg_irl.experiments.optimum import problem as problem_mod
from usv_envs import load_scenario
from usv_envs.rollout import leader_cost, rollouts
from usv_envs.scenario import BUILTIN_SCENARIOS, Scenario

T_LQ, X0, U0, SPEED = 5.0, -1.0, 0.5, 0.2


def surge_lq(dt: float) -> Scenario:
    """A vessel without damping moving along a straight line at heading 0, from rest in sway and yaw: the surge
    channel alone moves and it is linear, ``z = (e_x, u - c)``, ``z' = [[0, 1], [0, 0]] z + [0, 1 / m11] X``,
    ``theta_u = z_2 + Gamma1 z_1``, with the limits far away: a finite-horizon LQR problem."""
    return Scenario.from_dict({
        "name": "surge-lq", "vessel": {"damping": "none"}, "integrator": {"method": "rk4", "dt": dt},
        "horizon": T_LQ, "initial": {"eta": [X0, 0.0, 0.0], "nu": [U0, 0.0, 0.0]},
        "reference": {"type": "line", "speed": SPEED, "course": 0.0}, "actuator_limits": [1e4, 1e4, 1e4],
    })  # fmt: skip


def _lq(sc: Scenario):
    m11, g = sc.vessel.mass_matrix[0, 0], float(sc.gamma1[0, 0])
    A, B = np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0 / m11]])
    Qz, R = float(sc.Q[0, 0]) * np.array([[g * g, g], [g, 1.0]]), np.array([[float(sc.R[0, 0])]])
    return A, B, Qz, R, np.array([X0, U0 - SPEED])


def test_lq_oracle_equals_the_riccati_difference_equation():
    """The simulator's J2 is a left sum over RK4 steps with forces held: its exact LQ answer is the discrete
    Riccati recursion of that discretization; the oracle must find it."""
    sc = surge_lq(0.01)
    A, B, Qz, R, z0 = _lq(sc)
    h, Id = sc.dt, np.eye(2)
    Ad, Bd = Id + h * A + h * h * A @ A / 2.0, h * (Id + h * A / 2.0) @ B  # RK4 of this A (A^3 = 0)
    P = np.zeros((2, 2))
    for _ in range(round(T_LQ / h)):
        S = h * R + Bd.T @ P @ Bd
        P = h * Qz + Ad.T @ P @ Ad - Ad.T @ P @ Bd @ np.linalg.solve(S, Bd.T @ P @ Ad)
    opt = optimum(sc, 0, interval=h, cache=False)
    assert opt.J2_optimal == pytest.approx(float(z0 @ P @ z0), rel=1e-9)


def test_lq_oracle_converges_to_the_riccati_differential_equation():
    """The continuous finite-horizon LQR cost ``z0' P(0) z0`` (``-P' = A'P + PA - PBR^-1B'P + Q``, ``P(T) = 0``):
    the left sum's error is first order in dt, so the Richardson extrapolation of dt = 0.01 and 0.005 must agree
    within 1e-4 (it does to 6e-6), and each dt alone within its first-order error."""
    A, B, Qz, R, z0 = _lq(surge_lq(0.01))

    def rde(t, p):
        P = p.reshape(2, 2)
        return -(A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Qz).ravel()

    P0 = solve_ivp(rde, [T_LQ, 0.0], np.zeros(4), rtol=1e-12, atol=1e-12).y[:, -1].reshape(2, 2)
    continuous = float(z0 @ P0 @ z0)
    J = {dt: optimum(surge_lq(dt), 0, interval=dt, cache=False).J2_optimal for dt in (0.01, 0.005)}
    assert 2.0 * J[0.005] - J[0.01] == pytest.approx(continuous, rel=1e-4)
    assert J[0.005] == pytest.approx(continuous, rel=4e-3) and J[0.01] > J[0.005] > continuous


def test_the_optimums_forces_replayed_through_the_simulator_reproduce_its_J2():
    sc = load_scenario("paper").without_randomization()
    opt = optimum(sc, 0, steps=300, cache=False)
    assert opt.status == "Solve_Succeeded"
    for gain in (0.0, 0.5):
        run = replay(opt, sc, gain=gain, steps=300)
        assert not run["diverged"]
        assert run["J2"] == pytest.approx(opt.J2_optimal, rel=1e-6)


def test_a_lagged_slew_limited_scenario_is_modelled_exactly():
    """realistic: thruster lag and slew limits (the oracle's state carries the delivered force); the replay of
    its commands through the simulator gives its J2; the slew limit is active in the optimum (the test covers it)."""
    sc = load_scenario("realistic")
    opt = optimum(sc, 4, steps=200, cache=False)
    assert opt.states.shape[1] == 9
    run = replay(opt, sc, steps=200)
    assert run["J2"] == pytest.approx(opt.J2_optimal, rel=1e-6)
    alpha = 1.0 - np.exp(-sc.dt / sc.thruster_time_constant)
    slew = np.abs(alpha * (opt.commands - opt.states[:-1, 6:9])) / (np.asarray(sc.rate_limits) * sc.dt)
    assert slew.max() == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("name", ["calm", "current", "gusts", "waves"])
def test_every_disturbance_is_recorded_as_the_simulator_draws_it(name):
    """The replay of the optimum's commands (the real simulator, the seed's own draws: gust processes, the
    current's variation, the wave field at the vessel's position) gives the oracle's J2: the recorded episode
    is the simulator's, for a randomized start (seed 11)."""
    sc = load_scenario(name)
    opt = optimum(sc, 11, steps=80, cache=False)
    run = replay(opt, sc, steps=80)
    assert not run["diverged"] and run["J2"] == pytest.approx(opt.J2_optimal, rel=1e-6)


CONTROLLERS = ("dob-smc", "dob-smc-paper", "irl-no-learning", "irl")


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(sorted(BUILTIN_SCENARIOS)), seed=st.integers(0, 10_000))
def test_the_optimum_is_at_most_every_controllers_J2(name, seed):
    """The property (small budget: 1 s episodes; scripts/optimum_grid.py runs seeds 0-9 over 100 s)."""
    sc, steps = load_scenario(name), 100
    opt = optimum(sc, seed, steps=steps)
    for controller in CONTROLLERS:
        run = rollouts(make_controller(controller, sc), sc, [seed], max_steps=steps)[0]
        assert opt.J2_optimal <= leader_cost(run) * (1.0 + 1e-9), (name, seed, controller)


def test_same_seed_same_numbers_and_a_cache_hit_is_the_miss():
    sc = load_scenario("gusts")
    a = optimum(sc, 7, steps=100, cache=False)
    b = optimum(sc, 7, steps=100)  # a miss, stored
    c = optimum(sc, 7, steps=100)  # the hit
    assert not a.cached and not b.cached and c.cached
    assert a.J2_optimal == b.J2_optimal == c.J2_optimal
    np.testing.assert_array_equal(b.commands, c.commands)
    assert optimum(sc, 8, steps=100).J2_optimal != c.J2_optimal  # another seed, another episode (no false hit)
    path = oracle_mod._cache_path(record_episode(sc, 7, 100), 0.1)
    path.write_bytes(b"not an npz")  # a corrupt entry is a miss, solved again and rewritten
    d = optimum(sc, 7, steps=100)
    assert not d.cached and d.J2_optimal == a.J2_optimal and optimum(sc, 7, steps=100).cached


def test_a_solver_failure_is_a_named_error(monkeypatch):
    monkeypatch.setattr(problem_mod, "MAX_ITER", 1)
    monkeypatch.setattr(problem_mod, "_PROGRAMS", {})
    with pytest.raises(OptimumError, match=r"IPOPT did not solve scenario 'paper' seed 0 \(Maximum_Iterations"):
        optimum(load_scenario("paper"), 0, steps=100, cache=False)


def test_bad_intervals_are_named_errors():
    sc = load_scenario("paper")
    with pytest.raises(ValueError, match="optimum interval must be a positive multiple of the scenario's dt"):
        optimum(sc, 0, steps=100, interval=0.015)
    with pytest.raises(ValueError, match="must divide the episode's 105 steps"):
        optimum(sc, 0, steps=105, interval=0.1)


@pytest.mark.skipif(problem_mod._compiler() is None, reason="no C compiler")
def test_the_compiled_program_gives_the_virtual_machines_numbers():
    sc = load_scenario("paper")
    vm = optimum(sc, 2, steps=60, cache=False, compiled=False)
    cc = optimum(sc, 2, steps=60, cache=False, compiled=True)
    assert cc.compiled and not vm.compiled
    assert cc.J2_optimal == pytest.approx(vm.J2_optimal, rel=1e-10)


def _cli(*args):
    cmd = [sys.executable, "-m", "stackelberg_irl.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def test_cli_optimum_and_evaluate_regret(tmp_path):
    from tests.conftest import write_short_scenarios

    (path,) = write_short_scenarios(tmp_path, ["paper"], horizon=1.0)
    out = tmp_path / "opt.json"
    done = _cli("optimum", "--scenario", path, "--seeds", "0-1", "--json", str(out))
    assert done.returncode == 0, done.stderr
    runs = json.loads(out.read_text())["runs"]
    assert [r["seed"] for r in runs] == [0, 1] and all(r["J2_optimal"] > 0 for r in runs)
    ev = tmp_path / "ev.json"
    done = _cli(
        "evaluate", "--controller", "dob-smc", "--scenario", path, "--seeds", "0-1", "--regret", "--json", str(ev)
    )
    assert done.returncode == 0, done.stderr
    res = json.loads(ev.read_text())
    for run, opt in zip(res["runs"], runs):
        assert run["J2_optimal"] == opt["J2_optimal"]  # the evaluation read the optimum's cache entry
        assert run["regret"] == pytest.approx(run["J2"] / opt["J2_optimal"] - 1.0) and run["regret"] > 0
    done = _cli("optimum", "--scenario", path, "--interval", "0.013")
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "optimum interval" in done.stderr


def test_benchmark_regret_rows_report_and_panel(tmp_path):
    from stackelberg_irl.cli import main
    from tests.conftest import write_short_scenarios

    (path,) = write_short_scenarios(tmp_path, ["gusts"], horizon=1.0)
    out = tmp_path / "bench"
    argv = ["benchmark", "--controllers", "dob-smc,irl-no-learning", "--scenarios", path, "--seeds", "0-2"]
    assert main([*argv, "--workers", "1", "--regret", "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    sc = load_scenario(path)
    for run in res["runs"]:
        J2_optimal = optimum(sc, run["seed"]).J2_optimal  # the benchmark's solve, now from the cache
        assert run["J2_optimal"] == J2_optimal
        assert run["regret"] == pytest.approx(run["J2"] / J2_optimal - 1.0) and run["regret"] > 0
    md = (out / "report.md").read_text()
    assert "The perfect-knowledge optimum of these episodes" in md and "| regret to the optimum" in md
    assert (out / "regret.png").stat().st_size > 10_000
