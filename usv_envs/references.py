"""Reference trajectories ``eta_d(t)`` with analytic first and second derivatives.

A reference is called with a time ``t`` (float, or array for a batch) and returns
nine components: ``(x, y, psi, x', y', psi', x'', y'', psi'')``. Planar paths
give position derivatives up to third order; the heading reference is the path
tangent ``psi_d = atan2(y', x')`` with its exact derivatives unless a constant
``heading`` is given. The second derivative of the heading needs the path's jerk,
which is why every path here is analytic.

Types (config ``type`` key): ``paper``, ``sinusoid``, ``circle``, ``figure8``,
``line``, ``piecewise``. Build one from a config dict with :func:`make_reference`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .frames import ops_for
from .validation import check_keys, choice, number, vector

__all__ = [
    "REFERENCES",
    "Circle",
    "Figure8",
    "Line",
    "Piecewise",
    "Reference",
    "Sinusoid",
    "make_reference",
    "paper_reference",
]


def _check_finite(owner: str, name: str, value: Any, positive: bool = False) -> None:
    field = f"reference.{name} ({owner})"
    if isinstance(value, (tuple, list)):
        vector(field, value, len(value), positive=positive)
    else:
        number(field, value, positive=positive)


def _check_fields(ref: Reference) -> None:
    """Every field a subclass lists in ``_finite`` is finite, every one in ``_positive`` > 0 (named errors)."""
    for name in ref._finite:
        _check_finite(ref.type_name, name, getattr(ref, name))
    for name in ref._positive:
        _check_finite(ref.type_name, name, getattr(ref, name), positive=True)


class Reference:
    """Base class: subclasses give the planar path; the heading is derived here."""

    heading: float | None = None
    type_name = "base"
    _finite: tuple[str, ...] = ()  # fields checked finite at construction
    _positive: tuple[str, ...] = ()  # fields checked > 0

    def __post_init__(self) -> None:
        _check_fields(self)

    def path(self, t) -> tuple:
        """``(x, y, x', y', x'', y'', x''', y''')`` at ``t``."""
        raise NotImplementedError

    def __call__(self, t) -> tuple:
        x, y, dx, dy, ddx, ddy, d3x, d3y = self.path(t)
        if self.heading is not None:
            zero = 0.0 * dx
            return (x, y, zero + self.heading, dx, dy, zero, ddx, ddy, zero)
        xp = ops_for(dx)
        psi = xp.atan2(dy, dx)
        s2 = dx * dx + dy * dy
        cross = dx * ddy - dy * ddx  # psi' = cross / s2
        dpsi = cross / s2
        # psi'' = (cross' s2 - cross s2') / s2^2, cross' = x' y''' - y' x''', s2' = 2 (x' x'' + y' y'')
        ddpsi = ((dx * d3y - dy * d3x) * s2 - cross * 2.0 * (dx * ddx + dy * ddy)) / (s2 * s2)
        return (x, y, psi, dx, dy, dpsi, ddx, ddy, ddpsi)


@dataclass(frozen=True)
class Sinusoid(Reference):
    """``x = x0 + speed t``, ``y = y0 + amplitude sin(omega t + phase)``, rotated by ``direction``."""

    type_name = "sinusoid"
    _finite = ("speed", "amplitude", "omega", "phase", "direction")

    speed: float = 0.23  # m/s along the path's axis
    amplitude: float = 4.0  # m
    omega: float = 1.0 / 6.8  # rad/s
    phase: float = 0.0  # rad
    start: tuple[float, float] = (0.0, 0.0)  # (x0, y0), m
    direction: float = 0.0  # rotation of the path's axis from earth x (rad)
    heading: float | None = None  # constant heading (rad) instead of the tangent

    def __post_init__(self) -> None:
        _check_fields(self)
        if self.heading is None and self.speed == 0 and self.amplitude * self.omega == 0:
            raise ValueError("reference: a sinusoid with speed 0 and no motion needs a constant 'heading'")

    def path(self, t):
        xp = ops_for(t)
        w, a = self.omega, self.amplitude
        arg = w * t + self.phase
        sn, cs = xp.sin(arg), xp.cos(arg)
        z = 0.0 * t
        aw = a * w
        aww = aw * w
        return _rotate(
            self.direction,
            self.start,
            (self.speed * t, a * sn),
            (self.speed + z, aw * cs),
            (z, -aww * sn),
            (z, -aww * w * cs),
        )


@dataclass(frozen=True)
class Line(Reference):
    """Straight line from ``start`` along ``course`` at ``speed``; heading = course unless given."""

    type_name = "line"
    _finite = ("speed", "course")

    speed: float = 0.25  # m/s
    course: float = 0.0  # rad, earth frame
    start: tuple[float, float] = (0.0, 0.0)  # m
    heading: float | None = None

    def __post_init__(self) -> None:
        _check_fields(self)
        if self.heading is None and self.speed <= 0:
            raise ValueError("reference.speed (line) must be > 0 for a tangent heading, or give 'heading'")

    def path(self, t):
        z = 0.0 * t
        return _rotate(self.course, self.start, (self.speed * t, z), (self.speed + z, z), (z, z), (z, z))


@dataclass(frozen=True)
class Circle(Reference):
    """Circle of ``radius`` about ``center`` at constant ``speed``; counter-clockwise unless ``clockwise``."""

    type_name = "circle"
    _finite = ("center",)
    _positive = ("radius", "speed")

    radius: float = 5.0  # m
    speed: float = 0.25  # m/s
    center: tuple[float, float] = (0.0, 0.0)  # m
    phase: float = 0.0  # initial polar angle (rad)
    clockwise: bool = False
    heading: float | None = None

    def path(self, t):
        xp = ops_for(t)
        w = (-1.0 if self.clockwise else 1.0) * self.speed / self.radius
        R = self.radius
        arg = w * t + self.phase
        c, s = xp.cos(arg), xp.sin(arg)
        cx, cy = self.center
        return (
            cx + R * c,
            cy + R * s,
            -R * w * s,
            R * w * c,
            -R * w * w * c,
            -R * w * w * s,
            R * w * w * w * s,
            -R * w * w * w * c,
        )


@dataclass(frozen=True)
class Figure8(Reference):
    """Lemniscate of Gerono: ``x = A sin(w t)``, ``y = (A/2) sin(2 w t)``, ``w = 2 pi / period``."""

    type_name = "figure8"
    _finite = ("center",)
    _positive = ("size", "period")

    size: float = 5.0  # A, half the width (m)
    period: float = 120.0  # s for one full figure eight
    center: tuple[float, float] = (0.0, 0.0)  # m
    heading: float | None = None

    def path(self, t):
        xp = ops_for(t)
        A, w = self.size, 2.0 * math.pi / self.period
        s1, c1 = xp.sin(w * t), xp.cos(w * t)
        s2, c2 = xp.sin(2.0 * w * t), xp.cos(2.0 * w * t)
        B = 0.5 * A
        cx, cy = self.center
        return (
            cx + A * s1,
            cy + B * s2,
            A * w * c1,
            2.0 * B * w * c2,
            -A * w * w * s1,
            -4.0 * B * w * w * s2,
            -A * w**3 * c1,
            -8.0 * B * w**3 * c2,
        )


@dataclass(frozen=True)
class Piecewise(Reference):
    """Time-piecewise reference: segment ``i`` is active for ``starts[i] <= t < starts[i+1]``.

    Each segment is evaluated at the global time ``t`` (so a segment may continue a
    formula across the switch, as the paper's two branches at t = 50 s do).
    """

    starts: tuple[float, ...] = ()
    segments: tuple[Reference, ...] = field(default=())

    def __post_init__(self) -> None:
        if len(self.starts) != len(self.segments) or not self.segments:
            raise ValueError("reference.segments (piecewise) must be a non-empty list of {start, reference}")
        if self.starts[0] != 0.0:
            raise ValueError("reference.segments[0].start (piecewise) must be 0")
        if any(b <= a for a, b in zip(self.starts, self.starts[1:])):
            raise ValueError("reference.segments (piecewise): starts must increase strictly")

    def __call__(self, t):
        if isinstance(t, float):
            i = int(np.searchsorted(self.starts, t, side="right")) - 1
            return self.segments[i](t)
        t = np.asarray(t, dtype=float)
        idx = np.searchsorted(self.starts, t, side="right") - 1
        outs = [seg(t) for seg in self.segments]
        return tuple(np.choose(idx, [o[k] for o in outs]) for k in range(9))


def _rotate(theta, start, p, v, a, j):
    """A planar path's position ``p``, velocity ``v``, acceleration ``a`` and jerk ``j`` (each an ``(x, y)``
    pair, in the path's own frame) rotated by ``theta`` and the position shifted to ``start``: 8 components."""
    x0, y0 = start
    if theta == 0.0:
        return (x0 + p[0], y0 + p[1], *v, *a, *j)
    c, s = math.cos(theta), math.sin(theta)
    px, py = p
    rotated = [(c * x - s * y, s * x + c * y) for x, y in (v, a, j)]
    return (x0 + c * px - s * py, y0 + s * px + c * py, *rotated[0], *rotated[1], *rotated[2])


def paper_reference() -> Sinusoid:
    """Meng et al. (2025) section 4: ``x_d = 0.23 t``, ``y_d = 4 sin(t / 6.8)``, tangent heading.

    The paper switches formula at t = 50 s but the second branch is illegible in the
    OCR; docs/method.md section 7 reconstructs it as the same formula for the whole run.
    """
    return Sinusoid(speed=0.23, amplitude=4.0, omega=1.0 / 6.8)


REFERENCES: dict[str, type] = {
    "sinusoid": Sinusoid,
    "line": Line,
    "circle": Circle,
    "figure8": Figure8,
}


def make_reference(config: Mapping[str, Any] | Reference) -> Reference:
    """Build a reference from ``{type: ..., **fields}``; unknown types or keys are errors."""
    if isinstance(config, Reference):
        return config
    if not isinstance(config, Mapping) or "type" not in config:
        raise ValueError(f"reference must be a mapping with a 'type' key, got {config!r}")
    cfg = dict(config)
    kind = choice("reference.type", cfg.pop("type"), [*REFERENCES, "paper", "piecewise"])
    if kind == "paper":
        if cfg:
            raise ValueError(f"reference (paper) takes no other keys, got {sorted(cfg)}")
        return paper_reference()
    if kind == "piecewise":
        segs = cfg.pop("segments", None)
        if cfg:
            raise ValueError(f"reference (piecewise): unknown keys {sorted(cfg)}; expected 'segments'")
        if not isinstance(segs, list) or not segs:
            raise ValueError("reference.segments (piecewise) must be a non-empty list")
        starts, refs = [], []
        for i, seg in enumerate(segs):
            if not isinstance(seg, Mapping) or set(seg) != {"start", "reference"}:
                raise ValueError(f"reference.segments[{i}] must have exactly the keys 'start' and 'reference'")
            starts.append(number(f"reference.segments[{i}].start", seg["start"]))
            refs.append(make_reference(seg["reference"]))
        return Piecewise(starts=tuple(starts), segments=tuple(refs))
    cls = REFERENCES[kind]
    cfg = check_keys(f"reference ({kind})", cfg, {f.name for f in fields(cls)})
    for key, value in cfg.items():
        field = f"reference.{key} ({kind})"
        if key in ("start", "center"):
            cfg[key] = vector(field, value, 2)
        elif key == "clockwise":
            if not isinstance(value, bool):
                raise ValueError(f"{field} must be true or false, got {value!r}")
        elif value is not None:
            cfg[key] = number(field, value)
    return cls(**cfg)
