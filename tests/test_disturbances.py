"""Disturbances: spectra, wave kinematics and forces, Gauss-Markov statistics, config errors."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from usv_envs import cybership2
from usv_envs.disturbances import Current, Gusts, SinusoidForce, Waves, make_disturbance, spectrum_density

V = cybership2()


@pytest.mark.parametrize("hs, tp", [(0.04, 1.2), (2.5, 9.0)])
def test_pierson_moskowitz_equals_closed_form(hs, tp):
    wp = 2 * math.pi / tp
    w = np.linspace(0.3 * wp, 5 * wp, 50)
    closed = 5.0 / 16.0 * hs**2 * wp**4 * w**-5 * np.exp(-1.25 * (wp / w) ** 4)
    np.testing.assert_allclose(spectrum_density(w, "pm", hs, tp), closed, rtol=1e-12)


@pytest.mark.parametrize("spectrum", ["pm", "jonswap"])
def test_spectrum_zeroth_moment_is_hs_squared_over_16(spectrum):
    hs, tp = 0.5, 2.0
    m0 = quad(lambda w: float(spectrum_density(w, spectrum, hs, tp)), 1e-3, 60.0, limit=400)[0]
    assert m0 == pytest.approx(hs**2 / 16, rel=1e-4)


def test_jonswap_peaks_at_the_peak_frequency():
    tp = 1.5
    w = np.linspace(2.0, 8.0, 60001)
    assert w[np.argmax(spectrum_density(w, "jonswap", 0.1, tp))] == pytest.approx(2 * math.pi / tp, rel=1e-3)


@pytest.mark.parametrize("spectrum", ["pm", "jonswap"])
def test_wave_elevation_variance_matches_spectrum(spectrum):
    hs = 0.2
    t = np.arange(0.0, 3000.0, 0.05)
    variances = []
    for seed in range(4):
        w = Waves(None, 0.05, vessel=V, spectrum=spectrum, hs=hs, tp=1.2, components=200, omega_range=(0.3, 6.0))
        w.reset(np.random.default_rng(seed))
        variances.append(np.var(w.elevation(t)))
    assert np.mean(variances) == pytest.approx(hs**2 / 16, rel=0.05)


def test_wave_forces_vanish_where_the_hull_is_symmetric():
    w = Waves(None, 0.01, vessel=V, hs=0.05, tp=1.2, direction=0.0)
    w.reset(np.random.default_rng(0))
    for t in (0.0, 1.3, 7.9):
        X, Y, N = w.force(t, (0.0, 0.0, 0.0), None)  # head-on / following: no sway, no yaw
        assert abs(Y) < 1e-12 and abs(N) < 1e-12 and abs(X) > 0
        X, Y, N = w.force(t, (0.0, 0.0, math.pi / 2), None)  # beam seas: no surge, no yaw
        assert abs(X) < 1e-12 and abs(N) < 1e-12 and abs(Y) > 0


def test_wave_force_long_wave_limit_is_froude_krylov_on_a_box():
    # one component; for k L << 1 the surge force amplitude tends to rho g a k B T L (pressure
    # gradient times displaced volume): -2 rho g a Dk B sin(kL/2) -> rho g a k B T L
    w = Waves(None, 0.01, vessel=V, spectrum="pm", hs=0.01, tp=60.0, components=1, omega_range=(1.0, 1.0001))
    w.reset(np.random.default_rng(0))
    k, a = float(w.k[0]), float(w.amp[0])
    amp = max(abs(w.force(t, (0.0, 0.0, 0.0), None)[0]) for t in np.linspace(0, 60, 6001))
    assert amp == pytest.approx(1025 * 9.81 * a * k * V.beam * V.draft * V.length, rel=1e-3)


def test_waves_batch_equals_single():
    batch = Waves(3, 0.01, vessel=V)
    singles = [Waves(None, 0.01, vessel=V) for _ in range(3)]
    for i, s in enumerate(singles):
        s.reset(np.random.default_rng(i))
        batch.reset(np.random.default_rng(i), i)
    eta = (np.array([0.0, 1.0, -2.0]), np.array([0.5, 0.0, 3.0]), np.array([0.1, 2.0, -1.0]))
    t = np.array([1.0, 2.0, 3.0])
    fb = batch.force(t, eta, None)
    for i, s in enumerate(singles):
        fs = s.force(float(t[i]), tuple(float(c[i]) for c in eta), None)
        assert [float(c[i]) for c in fb] == list(fs)


def test_sinusoid_matches_paper_disturbance():
    d2 = [SinusoidForce(None, 0.01, amplitude=[0, 2.6, 0], omega=[1, w, 1]) for w in (1.1, 0.9)]
    for t in (0.3, 5.0, 42.0):
        y = sum(d.force(t, None, None)[1] for d in d2)
        assert y == pytest.approx(5.2 * math.sin(t) * math.cos(0.1 * t), abs=1e-12)
    d = SinusoidForce(None, 0.01, amplitude=[-7.5, 0, -3], omega=1.0, bias=[0.5, 0, 0])
    assert d.force(2.0, None, None)[0] == pytest.approx(0.5 - 7.5 * math.sin(2.0))


def test_gauss_markov_gusts_have_the_configured_statistics():
    dt, T, sigma = 0.1, 2.0, np.array([2.0, 1.0, 0.5])
    g = Gusts(None, dt, mean=[1.0, -0.5, 0.2], intensity=sigma, time_constant=T)
    st = g.start(np.random.default_rng(3))
    xs = []
    for _ in range(100_000):
        xs.append(g.force(0.0, None, None, st))
        st = g.advance(st)
    xs = np.array(xs)
    np.testing.assert_allclose(xs.mean(axis=0), [1.0, -0.5, 0.2], atol=0.1)
    np.testing.assert_allclose(xs.std(axis=0), sigma, rtol=0.05)
    lag1 = [np.corrcoef(xs[:-1, i], xs[1:, i])[0, 1] for i in range(3)]
    np.testing.assert_allclose(lag1, math.exp(-dt / T), atol=0.01)


def test_gauss_markov_batch_draws_the_same_numbers_as_single_runs():
    batch = Gusts(2, 0.01, intensity=1.0)
    singles = [Gusts(None, 0.01, intensity=1.0) for _ in range(2)]
    sb = batch.start(np.random.default_rng(10), 0)
    sb = batch.start(np.random.default_rng(11), 1, sb)
    ss = [g.start(np.random.default_rng(10 + i)) for i, g in enumerate(singles)]
    for k in range(300):  # crosses two noise blocks; run 1 restarts mid-block, as after a vector env's autoreset
        if k == 50:
            sb = batch.start(np.random.default_rng(12), 1, sb)
            ss[1] = singles[1].start(np.random.default_rng(12))
        fb = batch.force(0.0, None, None, sb)
        for i in range(2):
            assert [float(c[i]) for c in fb] == list(singles[i].force(0.0, None, None, ss[i]))
        sb = batch.advance(sb)
        ss = [g.advance(s) for g, s in zip(singles, ss)]


def test_current_velocity_and_variation():
    c = Current(None, 0.01, speed=0.2, direction=math.pi / 2)
    vx, vy = c.current(c.start(np.random.default_rng(0)))
    assert vx == pytest.approx(0.0, abs=1e-15) and vy == pytest.approx(0.2)
    assert c.force(0.0, None, None) is None
    cv = Current(None, 0.01, speed=0.2, direction=0.0, speed_sigma=0.05, time_constant=1.0)
    st = cv.start(np.random.default_rng(0))
    speeds = []
    for _ in range(20000):
        st = cv.advance(st)
        speeds.append(math.hypot(*cv.current(st)))
    assert np.std(speeds) == pytest.approx(0.05, rel=0.15)


@pytest.mark.parametrize(
    "config, match",
    [
        ({"type": "tsunami"}, "type"),
        ({"type": "sinusoid", "amplitud": 1.0}, "unknown keys"),
        ({"type": "sinusoid", "amplitude": [1.0, 2.0]}, "amplitude"),
        ({"type": "waves", "hs": -1.0}, "hs"),
        ({"type": "waves", "spectrum": "bretschneider"}, "spectrum"),
        ({"type": "waves", "components": 0}, "components"),
        ({"type": "gusts", "time_constant": 0.0}, "time_constant"),
        ({"type": "current", "speed": float("nan")}, "speed"),
        ({"amplitude": 1.0}, "type"),
    ],
)
def test_invalid_disturbance_configs_name_the_field(config, match):
    with pytest.raises(ValueError, match=match):
        make_disturbance(config, V)


def test_the_step_is_pure_with_gusts_current_and_sensor_noise():
    # the disturbance processes and the sensors' noise stream live in the state: stepping a copied state
    # twice gives the same numbers, and the state it was given is left as it was (blocks refilled too)
    import copy

    from usv_envs import Simulator, load_scenario

    base = load_scenario("paper").config
    sc = load_scenario(
        {
            **base,
            "disturbances": [
                {"type": "gusts", "intensity": [1.0, 1.0, 0.2], "time_constant": 2.0},
                {"type": "current", "speed": 0.1, "speed_sigma": 0.05, "direction_sigma": 0.2, "time_constant": 5.0},
            ],
            "sensors": {
                "eta_noise": [0.01, 0.01, 0.005],
                "nu_noise": [0.02, 0.02, 0.01],
                "eta_bias": [0.0, 0.01, 0.0],
                "nu_bias": 0.0,
            },
        }
    )
    for batch in (None, 3):
        sim = Simulator(sc, batch)
        rng = np.random.default_rng(1) if batch is None else [np.random.default_rng(i) for i in range(3)]
        s = sim.reset(rng)
        u = np.full((sim.n, 3), 0.5)
        for _ in range(120):  # close to the end of a noise block
            s = sim.step(s, u, None)
        before = copy.deepcopy(s)
        a, b = s, copy.deepcopy(s)
        for _ in range(20):  # across a refill
            a, b = sim.step(a, u, None), sim.step(b, u, None)
        again = s
        for _ in range(20):
            again = sim.step(again, u, None)
        for x in (b, again):
            np.testing.assert_array_equal(a.data, x.data)
            np.testing.assert_array_equal(a.current, x.current)
            np.testing.assert_array_equal(a.meas, x.meas)
        np.testing.assert_array_equal(s.data, before.data)
        np.testing.assert_array_equal(s.noise.buf, before.noise.buf)
        assert not np.array_equal(a.meas, s.meas) and not np.array_equal(a.current, s.current)
