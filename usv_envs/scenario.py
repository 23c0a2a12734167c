"""Scenarios: vessel, nominal model, reference, disturbances, limits and cost weights.

A :class:`Scenario` is built from a dict with the YAML schema below; the built-in
scenarios are YAML files in ``usv_envs/scenarios/`` (``paper`` is the default).
:func:`load_scenario` takes a built-in name, a path to a YAML file, a dict or a
scenario. Unknown keys and invalid values are errors at construction that name the
field.

.. code-block:: yaml

    name: example
    vessel: {model: cybership2, mass_scale: 1.0, damping: paper, damping_scale: 1.0}
    nominal: {damping: none}           # what model-based controllers are told; unset keys = vessel's
    integrator: {method: rk4, dt: 0.01, substeps: 1}
    horizon: 100.0                     # s
    initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0], spread: {eta: [0, 0, 0], nu: [0, 0, 0]}}
    reference: {type: paper}
    disturbances: [{type: sinusoid, amplitude: [-7.5, 0.0, -3.0], omega: 1.0}]
    actuator_limits: [20.0, 20.0, 10.0]   # N, N, N m (leader)
    follower_limits: [10.0, 10.0, 5.0]    # N, N, N m (follower)
    costs: {Q: 20.3, R: 0.38, G: 0.89}    # scalar = multiple of I, list of 3 = diagonal, 3x3 = full
    gamma1: 2.9                           # virtual-control gain Gamma1 (same forms)
    max_position_error: 50.0              # m; optional, past it an episode ends as diverged

``initial.spread`` (optional) draws the initial state uniformly in
``eta +- spread.eta`` and ``nu +- spread.nu`` from the environment's generator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .disturbances import make_disturbance
from .dynamics import INTEGRATORS
from .references import Reference, make_reference
from .vessel import VESSEL_MODELS, VesselParams

__all__ = ["BUILTIN_SCENARIOS", "Scenario", "load_scenario", "weight_matrix"]

BUILTIN_SCENARIOS = ("paper", "calm", "waves", "current", "gusts")

_TOP_KEYS = {
    "name", "vessel", "nominal", "integrator", "horizon", "initial", "reference", "disturbances",
    "actuator_limits", "follower_limits", "costs", "gamma1", "max_position_error",
}  # fmt: skip
_VESSEL_KEYS = {"model", "mass_scale", "damping", "damping_scale"}


def _check_keys(section: str, cfg: Any, allowed: set[str], required: set[str] = frozenset()) -> dict:
    if not isinstance(cfg, Mapping):
        raise ValueError(f"scenario.{section} must be a mapping, got {cfg!r}")
    unknown = set(cfg) - allowed
    if unknown:
        raise ValueError(f"scenario.{section}: unknown keys {sorted(unknown)}; expected some of {sorted(allowed)}")
    missing = required - set(cfg)
    if missing:
        raise ValueError(f"scenario.{section}: missing keys {sorted(missing)}")
    return dict(cfg)


def _number(section: str, value: Any, positive: bool = False) -> float:
    if isinstance(value, bool):
        raise ValueError(f"scenario.{section} must be a number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"scenario.{section} must be a number, got {value!r}") from None
    if not math.isfinite(x) or (positive and x <= 0):
        raise ValueError(f"scenario.{section} must be {'a positive' if positive else 'a finite'} number, got {value!r}")
    return x


def _vector3(section: str, value: Any, positive: bool = False) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        raise ValueError(f"scenario.{section} must be a list of 3 numbers, got {value!r}")
    return tuple(_number(f"{section}[{i}]", v, positive) for i, v in enumerate(value))  # type: ignore[return-value]


def weight_matrix(section: str, value: Any) -> np.ndarray:
    """Scalar -> multiple of I3, list of 3 -> diagonal, 3x3 -> as given; must be symmetric positive definite."""
    arr = np.asarray(value, dtype=float) if not isinstance(value, bool) else None
    if arr is None or arr.dtype.kind != "f":
        raise ValueError(f"scenario.{section} must be a number, a list of 3 or a 3x3 matrix, got {value!r}")
    if arr.ndim == 0:
        arr = float(arr) * np.eye(3)
    elif arr.shape == (3,):
        arr = np.diag(arr)
    elif arr.shape != (3, 3):
        raise ValueError(f"scenario.{section} must be a number, a list of 3 or a 3x3 matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"scenario.{section} must be finite, got {value!r}")
    if not np.allclose(arr, arr.T):
        raise ValueError(f"scenario.{section} must be symmetric, got {arr.tolist()}")
    if np.min(np.linalg.eigvalsh(arr)) <= 0:
        raise ValueError(f"scenario.{section} must be positive definite, got eigenvalues {np.linalg.eigvalsh(arr)}")
    arr.setflags(write=False)
    return arr


def _vessel(section: str, cfg: Mapping, defaults: Mapping | None = None) -> VesselParams:
    cfg = _check_keys(section, cfg, _VESSEL_KEYS)
    merged = {"model": "cybership2", "mass_scale": 1.0, "damping": "skjetne2004", "damping_scale": 1.0}
    merged.update(defaults or {})
    merged.update(cfg)
    if merged["model"] not in VESSEL_MODELS:
        raise ValueError(f"scenario.{section}.model must be one of {sorted(VESSEL_MODELS)}, got {merged['model']!r}")
    try:
        return VESSEL_MODELS[merged["model"]](
            damping=merged["damping"],
            mass_scale=_number(f"{section}.mass_scale", merged["mass_scale"], positive=True),
            damping_scale=_number(f"{section}.damping_scale", merged["damping_scale"]),
        )
    except ValueError as err:
        raise ValueError(f"scenario.{section}: {err}") from None


@dataclass(frozen=True, eq=False)
class Scenario:
    """Everything that defines one tracking task. Build with :meth:`from_dict` or :func:`load_scenario`."""

    name: str
    vessel: VesselParams  # the true plant
    nominal: VesselParams  # what model-based controllers are told
    integrator: str
    dt: float  # s, environment step (forces held over it)
    substeps: int
    horizon: float  # s
    eta0: tuple[float, float, float]
    nu0: tuple[float, float, float]
    spread_eta: tuple[float, float, float]
    spread_nu: tuple[float, float, float]
    reference: Reference
    disturbances: tuple[dict, ...]  # validated configs; built per env by build_disturbances
    actuator_limits: tuple[float, float, float]
    follower_limits: tuple[float, float, float]
    Q: np.ndarray
    R: np.ndarray
    G: np.ndarray
    gamma1: np.ndarray
    max_position_error: float | None
    config: dict = field(repr=False)  # the dict this scenario was built from

    @property
    def horizon_steps(self) -> int:
        """Number of environment steps in one episode."""
        return int(round(self.horizon / self.dt))

    @classmethod
    def from_dict(cls, config: Mapping[str, Any]) -> Scenario:
        """Validate ``config`` (the YAML schema in the module docstring) and build a scenario."""
        cfg = _check_keys("", config, _TOP_KEYS, required={"reference"})
        name = str(cfg.get("name", "custom"))
        vessel_cfg = cfg.get("vessel", {})
        vessel = _vessel("vessel", vessel_cfg)
        nominal = _vessel("nominal", cfg.get("nominal", {}), defaults=_check_keys("vessel", vessel_cfg, _VESSEL_KEYS))

        integ = _check_keys("integrator", cfg.get("integrator", {}), {"method", "dt", "substeps"})
        method = integ.get("method", "rk4")
        if method not in INTEGRATORS:
            raise ValueError(f"scenario.integrator.method must be one of {sorted(INTEGRATORS)}, got {method!r}")
        dt = _number("integrator.dt", integ.get("dt", 0.01), positive=True)
        substeps = integ.get("substeps", 1)
        if not isinstance(substeps, int) or isinstance(substeps, bool) or substeps < 1:
            raise ValueError(f"scenario.integrator.substeps must be a positive integer, got {substeps!r}")

        horizon = _number("horizon", cfg.get("horizon", 100.0), positive=True)
        steps = horizon / dt
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            raise ValueError(f"scenario.horizon ({horizon}) must be a whole number of steps of dt = {dt}")

        init = _check_keys("initial", cfg.get("initial", {}), {"eta", "nu", "spread"})
        eta0 = _vector3("initial.eta", init.get("eta", [0.0, 0.0, 0.0]))
        nu0 = _vector3("initial.nu", init.get("nu", [0.0, 0.0, 0.0]))
        spread = _check_keys("initial.spread", init.get("spread", {}), {"eta", "nu"})
        spread_eta = _vector3("initial.spread.eta", spread.get("eta", [0.0, 0.0, 0.0]))
        spread_nu = _vector3("initial.spread.nu", spread.get("nu", [0.0, 0.0, 0.0]))
        if min(spread_eta + spread_nu) < 0:
            raise ValueError("scenario.initial.spread values must be >= 0")

        try:
            reference = make_reference(cfg["reference"])
        except ValueError as err:
            raise ValueError(f"scenario.{err}") from None

        dist_cfg = cfg.get("disturbances", [])
        if not isinstance(dist_cfg, list):
            raise ValueError(f"scenario.disturbances must be a list, got {dist_cfg!r}")
        for entry in dist_cfg:  # validate now, build per environment later
            try:
                make_disturbance(entry, vessel, None, dt)
            except ValueError as err:
                raise ValueError(f"scenario.{err}") from None

        act = _vector3("actuator_limits", cfg.get("actuator_limits", [20.0, 20.0, 10.0]), positive=True)
        fol = _vector3("follower_limits", cfg.get("follower_limits", [10.0, 10.0, 5.0]), positive=True)
        costs = _check_keys("costs", cfg.get("costs", {}), {"Q", "R", "G"})
        Q = weight_matrix("costs.Q", costs.get("Q", 20.3))
        R = weight_matrix("costs.R", costs.get("R", 0.38))
        G = weight_matrix("costs.G", costs.get("G", 0.89))
        gamma1 = weight_matrix("gamma1", cfg.get("gamma1", 2.9))
        mpe = cfg.get("max_position_error", None)
        mpe = None if mpe is None else _number("max_position_error", mpe, positive=True)
        return cls(
            name=name, vessel=vessel, nominal=nominal, integrator=method, dt=dt, substeps=substeps,
            horizon=horizon, eta0=eta0, nu0=nu0, spread_eta=spread_eta, spread_nu=spread_nu,
            reference=reference, disturbances=tuple(dict(d) for d in dist_cfg), actuator_limits=act,
            follower_limits=fol, Q=Q, R=R, G=G, gamma1=gamma1, max_position_error=mpe,
            config=dict(config),
        )  # fmt: skip

    def build_disturbances(self, batch: int | None = None) -> list:
        """Fresh disturbance objects for one environment (``batch=None``) or a batch."""
        return [make_disturbance(d, self.vessel, batch, self.dt) for d in self.disturbances]

    def to_yaml(self) -> str:
        """The config this scenario was built from, as YAML."""
        return yaml.safe_dump(self.config, sort_keys=False)


def _builtin_path(name: str):
    return resources.files("usv_envs").joinpath("scenarios", f"{name}.yaml")


def load_scenario(scenario: str | Path | Mapping | Scenario | None = "paper") -> Scenario:
    """A scenario from a built-in name, a YAML path, a dict, or a :class:`Scenario` (returned as is)."""
    if scenario is None:
        scenario = "paper"
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, Mapping):
        return Scenario.from_dict(scenario)
    if isinstance(scenario, (str, Path)):
        text_name = str(scenario)
        if text_name in BUILTIN_SCENARIOS:
            text = _builtin_path(text_name).read_text()
            source = f"built-in scenario {text_name!r}"
        else:
            path = Path(scenario)
            if not path.is_file():
                raise ValueError(
                    f"scenario must be a built-in name {list(BUILTIN_SCENARIOS)} or a path to a YAML file; "
                    f"{text_name!r} is neither"
                )
            text = path.read_text()
            source = str(path)
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ValueError(f"scenario file {source} is not valid YAML: {err}") from None
        if not isinstance(data, Mapping):
            raise ValueError(f"scenario file {source} must hold a mapping at the top level")
        return Scenario.from_dict(data)
    raise ValueError(f"scenario must be a name, a path, a dict or a Scenario, got {type(scenario).__name__}")
