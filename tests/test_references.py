"""References: analytic derivatives against finite differences, and the paper's formula."""

import math

import numpy as np
import pytest

from usv_envs.references import Circle, Figure8, Line, Sinusoid, make_reference, paper_reference

REFS = {
    "paper": paper_reference(),
    "sinusoid": Sinusoid(speed=0.3, amplitude=2.0, omega=0.2, phase=0.4, start=(1.0, -1.0), direction=0.5),
    "circle": Circle(radius=5.0, speed=0.25, center=(1.0, 2.0), phase=0.3),
    "circle_cw": Circle(radius=3.0, speed=0.4, clockwise=True),
    "figure8": Figure8(size=5.0, period=60.0),
    "line": Line(speed=0.25, course=0.7, start=(2.0, 1.0)),
    "fixed_heading": Sinusoid(heading=0.3),
}


def _unwrap_fd(f, t, h):
    a, b = f(t - h), f(t + h)
    d = np.array(b) - np.array(a)
    d[2] = (d[2] + math.pi) % (2 * math.pi) - math.pi  # heading may wrap
    return d / (2 * h)


@pytest.mark.parametrize("name", sorted(REFS))
def test_analytic_derivatives_match_finite_differences(name):
    ref = REFS[name]
    h = 1e-4
    for t in np.linspace(0.5, 90.0, 23):
        pos = lambda s: ref(float(s))[0:3]  # noqa: E731
        vel = lambda s: ref(float(s))[3:6]  # noqa: E731
        np.testing.assert_allclose(_unwrap_fd(pos, t, h), ref(float(t))[3:6], atol=1e-7)
        np.testing.assert_allclose(
            (np.array(vel(t + h)) - np.array(vel(t - h))) / (2 * h), ref(float(t))[6:9], atol=1e-7
        )


@pytest.mark.parametrize("name", sorted(REFS))
def test_batch_evaluation_equals_scalar(name):
    ref = REFS[name]
    t = np.linspace(0.0, 50.0, 11)
    batch = ref(t)
    for i, ti in enumerate(t):
        single = ref(float(ti))
        np.testing.assert_allclose([np.broadcast_to(c, t.shape)[i] for c in batch], single, rtol=1e-14, atol=1e-15)


def test_paper_reference_formula():
    ref = paper_reference()
    for t in (0.0, 13.0, 77.7):
        x, y, psi, dx, dy, *_ = ref(t)
        assert x == pytest.approx(0.23 * t)
        assert y == pytest.approx(4.0 * math.sin(t / 6.8))
        assert psi == pytest.approx(math.atan((4.0 / 6.8) * math.cos(t / 6.8) / 0.23))
    assert make_reference({"type": "paper"}) == ref


def test_heading_is_path_tangent_and_circle_rate():
    c = Circle(radius=4.0, speed=0.5)
    _, _, psi, dx, dy, dpsi, *_ = c(3.0)
    assert psi == pytest.approx(math.atan2(dy, dx))
    assert dpsi == pytest.approx(0.5 / 4.0)
    assert Line(speed=0.2, course=1.1)(5.0)[2] == pytest.approx(1.1)


def test_piecewise_switches_segments_at_start_times():
    ref = make_reference(
        {
            "type": "piecewise",
            "segments": [
                {"start": 0.0, "reference": {"type": "line", "speed": 0.2, "course": 0.0}},
                {"start": 50.0, "reference": {"type": "line", "speed": 0.2, "course": 0.0, "start": [0.0, 1.0]}},
            ],
        }
    )
    assert ref(49.99)[1] == 0.0
    assert ref(50.0)[1] == 1.0
    batch = ref(np.array([10.0, 60.0]))
    np.testing.assert_allclose(batch[1], [0.0, 1.0])


@pytest.mark.parametrize(
    "config, match",
    [
        ({"type": "spiral"}, "reference.type"),
        ({"type": "circle", "radius": 2.0, "rate": 1.0}, "unknown keys"),
        ({"type": "circle", "radius": -2.0}, "radius"),
        ({"type": "line", "speed": 0.0}, "speed"),
        ({"type": "circle", "center": [1.0]}, "center"),
        ({"type": "piecewise", "segments": [{"start": 1.0, "reference": {"type": "paper"}}]}, "start"),
        ({"radius": 2.0}, "type"),
    ],
)
def test_invalid_reference_configs_name_the_field(config, match):
    with pytest.raises(ValueError, match=match):
        make_reference(config)
