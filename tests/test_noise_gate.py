"""The disturbance split's noise gate (DisturbanceConfig.noise_gate, DisturbanceSplit._quiet) against known answers:
the second-difference estimate of white noise's variance and of a sinusoid's exact second differences, runs
independent of their batch, and on the vessel: a noisy scenario's windows all left out (the prior kept, its probing
stopped), a noise-free one's never."""

from dataclasses import replace

import numpy as np
import pytest

from stackelberg_irl.vessel import IRLController, USVIRLConfig
from stackelberg_irl.vessel.config import DisturbanceConfig
from usv_envs.files import save_sealed_torch
from usv_envs.rollout import rollouts
from usv_envs.scenario import load_scenario

EXACT = load_scenario("paper").without_randomization()


def _split(gate: float = 1e-3, **settings):
    cfg = USVIRLConfig.for_split("disturbance", **settings)
    return IRLController(EXACT, replace(cfg, disturbance=replace(cfg.disturbance, noise_gate=gate))).disturbance


def _feed(ds, s: np.ndarray) -> np.ndarray:
    """``s`` (T, B, 6) through the gate step by step; the last step's quiet flags."""
    ds.start(s.shape[1])
    for sk in s:
        quiet = ds._quiet(sk)
    return quiet


def test_white_noise_power_is_its_variance_and_a_sinusoids_is_its_exact_second_difference():
    ds = _split()
    window = 1.0 / ds._noise_alpha  # steps of the averages' time constant (a least-squares window: 2000)
    dt, T = EXACT.dt, int(12 * window)
    t = np.arange(T) * dt
    omega, amplitude, sigma = 1.3, 0.5, 0.01
    smooth = amplitude * np.sin(omega * t)
    noise = sigma * np.random.default_rng(0).standard_normal(T)
    s = np.zeros((T, 2, 6))
    s[:, 0, :] = (smooth + noise)[:, None]
    s[:, 1, :] = smooth[:, None]
    quiet = _feed(ds, s)
    # white noise: var(n_k - 2 n_(k-1) + n_(k-2)) = 6 sigma^2, so the estimate is sigma^2 (the smooth part adds 1e-9)
    np.testing.assert_allclose(ds.noise_power[0], sigma**2, rtol=0.06)
    np.testing.assert_allclose(ds.state_power[0], amplitude**2 / 2 + sigma**2, rtol=0.05)
    # a sinusoid's second difference is exactly -4 sin^2(omega dt / 2) times its middle sample
    ratio = 16 * np.sin(omega * dt / 2) ** 4 / 6
    np.testing.assert_allclose(ds.noise_power[1] / ds.state_power[1], ratio, rtol=0.05)
    # the noise's power is 8e-4 of the state's here: above a gate of 1e-4, below one of 1e-3
    assert quiet.tolist() == [True, True]
    assert _feed(_split(gate=1e-4), s).tolist() == [False, True]


def test_a_runs_gate_is_the_one_it_has_alone():
    rng = np.random.default_rng(1)
    s = rng.standard_normal((500, 3, 6)).cumsum(axis=0) * np.array([1.0, 0.1, 3.0])[None, :, None]
    ds = _split()
    together = _feed(ds, s)
    noise, state = ds.noise_power.copy(), ds.state_power.copy()
    for i in range(3):
        alone = _feed(ds, s[:, i : i + 1])
        assert alone[0] == together[i]
        np.testing.assert_array_equal(ds.noise_power[0], noise[i])
        np.testing.assert_array_equal(ds.state_power[0], state[i])


def test_on_a_noisy_vessel_every_window_is_left_out_and_on_a_noise_free_one_none():
    sc = load_scenario("realistic")  # sensor noise: 4e-4 to 2e-2 of the learner's state's power at settled steps
    ctrl = IRLController(sc, USVIRLConfig.for_split("disturbance"))
    prior = np.repeat(ctrl.learner.W2c, 2, axis=0)
    rollouts(ctrl, sc, seeds=[0, 1])
    ds = ctrl.disturbance
    assert ctrl.learner.iterations == 4 and ctrl.learner.excluded == 8  # every window of both runs left out
    assert ds.noisy > 0 and ds.gated.all()
    np.testing.assert_array_equal(ctrl.learner.W2c, prior)
    # without the gate run 1 learns from the same episode
    open_gate = IRLController(sc, USVIRLConfig.for_split("disturbance", disturbance=DisturbanceConfig(noise_gate=0.0)))
    rollouts(open_gate, sc, seeds=[0, 1])
    assert open_gate.disturbance.noisy == 0 and open_gate.learner.excluded < 8
    assert not np.allclose(open_gate.learner.W2c[1], prior[1])
    # on the noise-free paper scenario the gate never closes
    clean = IRLController("paper", USVIRLConfig.for_split("disturbance"))
    rollouts(clean, "paper", seeds=[3], max_steps=6000)
    assert clean.disturbance.noisy == 0 and not clean.disturbance.gated.any()


@pytest.mark.parametrize("value, match", [(-0.1, "must be a number >= 0"), (1.0, r"must be in \[0, 1\)"), ("x", "")])
def test_bad_noise_gates_are_named(value, match):
    with pytest.raises(ValueError, match=f"^DisturbanceConfig.noise_gate {match}"):
        DisturbanceConfig(noise_gate=value)


def test_a_run_the_gate_has_closed_on_probes_no_more():
    ds = _split()
    ds.start(2)
    ds.game_on[:], ds.gated[:] = True, [True, False]
    st = {"x_load": np.zeros((2, 6)), **{k: np.zeros((2, 3)) for k in ("base", "cancel", "h", "drift")}}
    tau, _, _ = ds.command(st, np.zeros((2, 3)), np.full((2, 3), 0.3))
    np.testing.assert_array_equal(tau, [[0.0] * 3, [0.3] * 3])


def test_a_file_written_before_the_noise_gate_runs_as_it_was_trained(tmp_path):
    ctrl = IRLController("paper", USVIRLConfig.for_split("disturbance"))
    payload = ctrl.state()
    del payload["config"]["disturbance"]["noise_gate"]
    save_sealed_torch(payload, tmp_path / "old.pt")
    assert IRLController.load(tmp_path / "old.pt").config.disturbance.noise_gate == 0.0
    ctrl.save(tmp_path / "new.pt")
    assert IRLController.load(tmp_path / "new.pt").config.disturbance.noise_gate == DisturbanceConfig().noise_gate > 0


@pytest.mark.parametrize("split", ["learned-feedback", "backstepping"])
def test_a_file_of_another_split_written_before_the_gate_loads(tmp_path, split):
    ctrl = IRLController("paper", USVIRLConfig.for_split(split))
    payload = ctrl.state()
    for key in ("noise_gate", "adaptive_frequency"):
        del payload["config"]["disturbance"][key]  # its (unused) disturbance settings, as an older version wrote them
    save_sealed_torch(payload, tmp_path / "old.pt")
    assert IRLController.load(tmp_path / "old.pt").config == ctrl.config
