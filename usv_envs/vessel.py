"""Vessel parameters for the 3-DOF surface-vessel model (surge, sway, yaw); the equations that use
them are :mod:`usv_envs.model` (the specification) and :mod:`usv_envs._fast.dynamics` (compiled).

The model class is Fossen's port-starboard symmetric vessel::

    M nu_dot + C(nu) nu + D(nu) nu = tau

with ``M = [[m11, 0, 0], [0, m22, m23], [0, m32, m33]]`` (rigid body plus added mass),
the skew-symmetric ``C(nu)`` built from ``M`` (c13 = -m22 v - m23 r, c23 = m11 u,
with m23 the mean of the off-diagonal pair), and the damping structure of
Skjetne, Smogeli and Fossen (2004) for CyberShip II::

    d11 = a0 + a1 |u| + a2 u^2
    d_ij = b0 + b1 |v| + b2 |r|        for ij in (22, 23, 32, 33)

Another vessel of this class is added by parameters alone: build a
:class:`VesselParams` with its own numbers. Randomizing a vessel is a function
``params -> params`` (:func:`scaled`), never mutation.

References:
    R. Skjetne, O. Smogeli, T. I. Fossen, "Modeling, identification, and adaptive
    maneuvering of CyberShip II", Modeling, Identification and Control 25(1), 2004.
    T. I. Fossen, "Handbook of Marine Craft Hydrodynamics and Motion Control", 2011.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from .validation import choice, number, vector

__all__ = [
    "DAMPING_SETS",
    "DynamicsCoefficients",
    "VesselParams",
    "cybership2",
    "scaled",
]

# Damping coefficient sets: (surge (a0, a1, a2), sway-yaw rows d22, d23, d32, d33 as
# (b0, b1, b2)). Units: N s/m (surge, sway), N s (cross terms), N m s (yaw).
DAMPING_SETS: dict[str, tuple[tuple[float, float, float], tuple[tuple[float, float, float], ...]]] = {
    # Skjetne, Smogeli, Fossen (2004), CyberShip II (docs/method.md section 1).
    "skjetne2004": (
        (0.72253, 1.32742, 5.86643),
        (
            (0.88965, 36.47287, 0.805),
            (7.250, 0.845, 3.450),
            (-0.0313, -3.95645, -0.130),
            (1.900, -0.080, 0.750),
        ),
    ),
    # The paper's uncertainty matrix Delta(nu) (Meng et al. 2025, section 4; OCR).
    "paper": (
        (0.68, 1.29, 5.86),
        (
            (0.89, 36.2, 8.1),
            (-0.11, 0.832, 3.27),
            (-0.11, -5.04, -0.13),
            (1.9, -0.08, 0.75),
        ),
    ),
    "none": ((0.0, 0.0, 0.0), ((0.0, 0.0, 0.0),) * 4),
}


@dataclass(frozen=True)
class VesselParams:
    """Physical parameters of a 3-DOF vessel. Frozen: derive new ones with :func:`scaled`."""

    name: str
    mass: float  # m, rigid-body mass (kg)
    inertia_z: float  # Iz, yaw moment of inertia about the CO (kg m^2)
    x_g: float  # longitudinal position of the centre of gravity (m)
    X_udot: float  # surge added mass (kg)
    Y_vdot: float  # sway added mass (kg)
    Y_rdot: float  # sway-yaw added mass (kg m)
    N_vdot: float  # yaw-sway added mass (kg m)
    N_rdot: float  # yaw added inertia (kg m^2)
    damping_surge: tuple[float, float, float]  # d11 = a0 + a1|u| + a2 u^2
    damping_sway_yaw: tuple[tuple[float, float, float], ...]  # d22, d23, d32, d33: b0 + b1|v| + b2|r|
    damping_name: str = "custom"  # which coefficient set, for reports
    mass_scale: float = 1.0  # factor applied to M (rigid body and added mass)
    damping_scale: float = 1.0  # factor applied to every damping coefficient
    length: float = 1.255  # hull length for the wave-force model (m)
    beam: float = 0.29  # hull beam (m)
    draft: float = 0.064  # draft of the equivalent box hull (m)

    def __post_init__(self) -> None:
        for name in ("mass", "inertia_z", "length", "beam", "draft", "mass_scale"):
            number(f"VesselParams.{name}", getattr(self, name), positive=True)
        for name in ("x_g", "X_udot", "Y_vdot", "Y_rdot", "N_vdot", "N_rdot"):
            number(f"VesselParams.{name}", getattr(self, name))
        number("VesselParams.damping_scale", self.damping_scale, nonneg=True)
        vector("VesselParams.damping_surge", self.damping_surge)
        rows = self.damping_sway_yaw
        if not isinstance(rows, (tuple, list)) or len(rows) != 4:
            raise ValueError("VesselParams.damping_sway_yaw must be 4 rows (d22, d23, d32, d33) of 3 coefficients")
        for i, row in enumerate(rows):
            vector(f"VesselParams.damping_sway_yaw[{i}]", row)
        m = self.mass_matrix
        if not np.all(np.linalg.eigvalsh(0.5 * (m + m.T)) > 0):
            raise ValueError(f"VesselParams {self.name!r}: the mass matrix M is not positive definite")

    @cached_property
    def mass_matrix(self) -> np.ndarray:
        """M = M_RB + M_A, scaled by ``mass_scale`` (3x3, SI units)."""
        m, xg = self.mass, self.x_g
        M = np.array(
            [
                [m - self.X_udot, 0.0, 0.0],
                [0.0, m - self.Y_vdot, m * xg - self.Y_rdot],
                [0.0, m * xg - self.N_vdot, self.inertia_z - self.N_rdot],
            ]
        )
        return self.mass_scale * M

    @cached_property
    def coefficients(self) -> DynamicsCoefficients:
        """The numbers the equations of motion use, by name (derived once)."""
        M = self.mass_matrix
        Minv = np.linalg.inv(M)
        k = self.damping_scale
        masses = (float(M[0, 0]), float(M[1, 1]), float(0.5 * (M[1, 2] + M[2, 1])))
        inverse = (float(Minv[i, j]) for i, j in ((0, 0), (1, 1), (1, 2), (2, 1), (2, 2)))
        damping = (float(k * c) for c in (*self.damping_surge, *(c for row in self.damping_sway_yaw for c in row)))
        return DynamicsCoefficients(*masses, *inverse, *damping)


class DynamicsCoefficients(NamedTuple):
    """The numbers the compiled model (:mod:`usv_envs._fast.dynamics`) reads, derived once from
    :class:`VesselParams`. ``array`` is the same numbers as a float64 array, in field order (the layout
    :data:`usv_envs._fast.dynamics.COEF` names its slots), for the compiled kernels."""

    m11: float  # M entries (kg, kg m); m23 the mean of the off-diagonal pair
    m22: float
    m23: float
    i11: float  # M^-1 entries
    i22: float
    i23: float
    i32: float
    i33: float
    a0: float  # d11 = a0 + a1 |u| + a2 u^2 (scaled)
    a1: float
    a2: float
    b220: float  # d22 = b220 + b221 |v| + b222 |r|, and so on for d23, d32, d33 (scaled)
    b221: float
    b222: float
    b230: float
    b231: float
    b232: float
    b320: float
    b321: float
    b322: float
    b330: float
    b331: float
    b332: float

    @property
    def array(self) -> np.ndarray:
        return np.array(self, dtype=np.float64)


def cybership2(damping: str = "skjetne2004", mass_scale: float = 1.0, damping_scale: float = 1.0) -> VesselParams:
    """CyberShip II (1:70 supply-ship model, NTNU), Skjetne et al. 2004.

    Args:
        damping: coefficient set, one of ``DAMPING_SETS`` (``skjetne2004``, ``paper``, ``none``).
        mass_scale: factor on the mass matrix (model mismatch studies).
        damping_scale: factor on all damping coefficients.
    """
    choice("vessel.damping", damping, DAMPING_SETS)  # (an unhashable value is the same named error)
    surge, sway_yaw = DAMPING_SETS[damping]
    return VesselParams(
        name="cybership2",
        mass=23.8,
        inertia_z=1.76,
        x_g=0.046,
        X_udot=-2.0,
        Y_vdot=-10.0,
        Y_rdot=0.0,
        N_vdot=0.0,
        N_rdot=-1.0,
        damping_surge=surge,
        damping_sway_yaw=sway_yaw,
        damping_name=damping,
        mass_scale=float(mass_scale),
        damping_scale=float(damping_scale),
    )


VESSEL_MODELS = {"cybership2": cybership2}


def scaled(params: VesselParams, mass: float = 1.0, damping: float = 1.0) -> VesselParams:
    """A copy of ``params`` with the mass matrix and the damping multiplied by the factors."""
    return dataclasses.replace(
        params, mass_scale=params.mass_scale * mass, damping_scale=params.damping_scale * damping
    )
