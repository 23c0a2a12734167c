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
    initial: {eta: [-1.41, -1.98, 0.0], nu: [0.5, 0.0, 0.0]}
    randomize: {eta: [0.5, 0.5, 0.2], nu: [0.1, 0.1, 0.05], time_offset: 6.0, disturbance_scale: 0.2}
    reference: {type: paper}
    disturbances: [{type: sinusoid, amplitude: [-7.5, 0.0, -3.0], omega: 1.0}]
    actuator_limits: [20.0, 20.0, 10.0]   # N, N, N m (leader)
    follower_limits: [10.0, 10.0, 5.0]    # N, N, N m (follower)
    costs: {Q: 20.3, R: 0.38, G: 0.89}    # scalar = multiple of I, list of 3 = diagonal, 3x3 = full
                                          # optional Qe: a weight on e in r2 (default 0, the paper's r2)
    gamma1: 2.9                           # virtual-control gain Gamma1 (same forms)
    max_position_error: 50.0              # m; optional, past it an episode ends as diverged
    sensors: {eta_noise: [0.01, 0.01, 0.005], nu_noise: [0.01, 0.01, 0.005], eta_bias: [0, 0, 0], nu_bias: [0, 0, 0]}
    actuators: {time_constant: 0.1, rate_limits: [100.0, 100.0, 50.0]}

``randomize`` (optional; all zero by default) makes each seed a different episode, drawn from
the environment's generator at reset: the initial state uniformly in ``eta +- randomize.eta`` and
``nu +- randomize.nu``; a time offset of the exogenous signals (the reference and the time-only
disturbances are evaluated at ``t + offset``, the offset drawn on the step grid in
``[0, time_offset]`` s: the reference's phase and the sinusoids' phases); and a scale of every
disturbance force, uniform in ``1 +- disturbance_scale``. Waves, gusts and currents draw their own
phases and noise from the same generator. (``initial.spread`` of 0.2 is ``randomize.eta`` / ``.nu``.)

``sensors`` (optional) is what the players measure: their observation and the info's ``eta``, ``nu``,
``e`` and ``theta`` are computed from the pose and velocity plus a constant bias plus white Gaussian
noise (std per channel, a fresh draw every step from a per-run stream seeded at reset after the
disturbances). ``costs.Qe`` (optional, positive semidefinite, default 0) adds ``e' Qe e`` to the leader's
running cost, ``r2 = theta' Q theta + tau' R tau + e' Qe e`` (``e`` with the heading error wrapped; the
follower's r1 is unchanged): every J2, reward, metric and the optimum then carry it. The running costs,
divergence, the recorded trajectories and every metric use the
true state. ``actuators`` (optional) sits between the leader's command and the force on the hull: the
command is saturated at ``actuator_limits`` (as without it), then passes a first-order lag
``f <- f + (1 - exp(-dt / time_constant)) (sat(command) - f)`` and a slew-rate limit ``|f - f_prev| <=
rate_limits * dt``; ``tau`` is the delivered force ``f`` (zero at reset), and ``leader_saturated``
flags an axis whose command hit its limit or whose force hit its rate limit. The follower
(the disturbance player) has no actuator dynamics. ``nominal`` (mass_scale, damping, damping_scale)
is the model the model-based controllers are told, so it can differ from the plant.
"""

from __future__ import annotations

import copy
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
from .validation import check_keys, choice, number, positive_int, symmetric_positive_definite, vector
from .vessel import VESSEL_MODELS, VesselParams
from .yamlfile import read_text, safe_yaml

__all__ = ["BUILTIN_SCENARIOS", "Scenario", "load_scenario", "resolve"]

MAX_SUBSTEPS = 1000  # integrator substeps per env step
MAX_STEPS = 10_000_000  # env steps per episode (horizon / dt)
BUILTIN_SCENARIOS = ("paper", "calm", "waves", "current", "gusts", "realistic")

_VESSEL_KEYS = {"model", "mass_scale", "damping", "damping_scale"}


def _defaults() -> dict:
    """The defaults of every field (``scenarios/defaults.yaml``); a scenario sets what differs."""
    return yaml.safe_load(resources.files("usv_envs").joinpath("scenarios", "defaults.yaml").read_text())


def resolve(config: Mapping[str, Any]) -> dict:
    """``config`` over the defaults: a section that is a mapping in both (``vessel``, ``initial``,
    ``randomize``, ...) is merged key by key, anything else replaces the default."""
    out = _defaults()
    for key, value in config.items():
        base = out.get(key)
        if not (isinstance(base, dict) and isinstance(value, Mapping)):
            out[key] = copy.deepcopy(value)
            continue
        merged = dict(base)
        for k, v in value.items():
            inner = merged.get(k)
            merged[k] = {**inner, **v} if isinstance(inner, dict) and isinstance(v, Mapping) else copy.deepcopy(v)
        out[key] = merged
    return out


def _scale(field: str, value: Any, positive: bool = False) -> float:
    """A model scale factor: a number within [-1000, 1000] (mass: (0, 1000]); beyond, the matrices overflow."""
    x = number(field, value, positive=positive)
    if abs(x) > 1000.0:
        raise ValueError(f"{field} must be at most 1000 in magnitude, got {value!r}")
    return x


def _vessel(section: str, cfg: Any, defaults: Mapping | None = None) -> VesselParams:
    merged = {**(defaults or {}), **check_keys(f"scenario.{section}", cfg, _VESSEL_KEYS)}
    model = choice(f"scenario.{section}.model", merged["model"], VESSEL_MODELS)
    try:
        return VESSEL_MODELS[model](
            damping=merged["damping"],
            mass_scale=_scale(f"scenario.{section}.mass_scale", merged["mass_scale"], positive=True),
            damping_scale=_scale(f"scenario.{section}.damping_scale", merged["damping_scale"]),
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
    spread_eta: tuple[float, float, float]  # randomize.eta
    spread_nu: tuple[float, float, float]  # randomize.nu
    time_offset_steps: int  # randomize.time_offset, in steps
    disturbance_scale: float  # randomize.disturbance_scale
    reference: Reference
    disturbances: tuple[dict, ...]  # validated configs; built per env by build_disturbances
    actuator_limits: tuple[float, float, float]
    follower_limits: tuple[float, float, float]
    Q: np.ndarray
    R: np.ndarray
    G: np.ndarray
    Qe: np.ndarray  # costs.Qe, the weight on e in r2 (zero: the paper's r2)
    gamma1: np.ndarray
    max_position_error: float | None
    sensor_noise: tuple[float, ...]  # sensors: eta_noise + nu_noise (6,)
    sensor_bias: tuple[float, ...]  # sensors: eta_bias + nu_bias (6,)
    thruster_time_constant: float  # actuators.time_constant, s (0: no lag)
    rate_limits: tuple[float, float, float] | None  # actuators.rate_limits (None: no slew limit)
    config: dict = field(repr=False)  # the resolved dict this scenario was built from (every field)

    @property
    def horizon_steps(self) -> int:
        """Number of environment steps in one episode."""
        return int(round(self.horizon / self.dt))

    @classmethod
    def from_dict(cls, config: Mapping[str, Any]) -> Scenario:
        """Validate ``config`` (the YAML schema in the module docstring) over the defaults and build a
        scenario; its :attr:`config` is the resolved dict (every field)."""
        check_keys("scenario", config, _defaults().keys() | {"reference"}, required={"reference"})
        cfg = resolve(config)
        name = str(cfg["name"])
        vessel = _vessel("vessel", cfg["vessel"])
        nominal = _vessel("nominal", cfg["nominal"], defaults=cfg["vessel"])

        integ = check_keys("scenario.integrator", cfg["integrator"], {"method", "dt", "substeps"})
        method = choice("scenario.integrator.method", integ["method"], INTEGRATORS)
        dt = number("scenario.integrator.dt", integ["dt"], positive=True)
        substeps = positive_int("scenario.integrator.substeps", integ["substeps"])
        if substeps > MAX_SUBSTEPS:  # work multipliers are bounded: a scenario file cannot hang a run
            raise ValueError(f"scenario.integrator.substeps must be at most {MAX_SUBSTEPS}, got {substeps}")

        horizon = number("scenario.horizon", cfg["horizon"], positive=True)
        if horizon > MAX_STEPS * dt:  # checked before any arithmetic on it
            raise ValueError(
                f"scenario.horizon / integrator.dt must be at most {MAX_STEPS:,} steps, got {horizon} / {dt}"
            )
        steps = horizon / dt
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            raise ValueError(f"scenario.horizon ({horizon}) must be a whole number of steps of dt = {dt}")

        if isinstance(cfg["initial"], Mapping) and "spread" in cfg["initial"]:
            raise ValueError("scenario.initial.spread moved to scenario.randomize (randomize: {eta: [...], nu: [...]})")
        init = check_keys("scenario.initial", cfg["initial"], {"eta", "nu"})
        eta0 = vector("scenario.initial.eta", init["eta"])
        nu0 = vector("scenario.initial.nu", init["nu"])
        rnd = check_keys("scenario.randomize", cfg["randomize"], {"eta", "nu", "time_offset", "disturbance_scale"})
        spread_eta = vector("scenario.randomize.eta", rnd["eta"], nonneg=True, scalar_ok=True)
        spread_nu = vector("scenario.randomize.nu", rnd["nu"], nonneg=True, scalar_ok=True)
        offset = number("scenario.randomize.time_offset", rnd["time_offset"], nonneg=True)
        if offset > 1e6:
            raise ValueError(f"scenario.randomize.time_offset must be at most 1e6 s, got {offset!r}")
        scale = number("scenario.randomize.disturbance_scale", rnd["disturbance_scale"], nonneg=True)
        if scale >= 1.0:
            raise ValueError(
                f"scenario.randomize.disturbance_scale must be in [0, 1) (a force scale 1 +- it), got {scale!r}"
            )

        try:
            with np.errstate(over="raise", invalid="raise", divide="raise"):  # overflow (a period of 1e-300 s) ...
                reference = make_reference(cfg["reference"])
                reference(np.linspace(0.0, horizon, 5))
        except ValueError as err:
            raise ValueError(f"scenario.{err}") from None
        except (OverflowError, FloatingPointError, ZeroDivisionError) as err:
            raise ValueError(f"scenario.reference: its values do not give a finite reference ({err})") from None

        dist_cfg = cfg["disturbances"]
        if not isinstance(dist_cfg, list):
            raise ValueError(f"scenario.disturbances must be a list, got {dist_cfg!r}")
        for entry in dist_cfg:  # validate now, build per environment later
            try:
                with np.errstate(over="raise", invalid="raise", divide="raise"):  # ... is the field's error
                    make_disturbance(entry, vessel, None, dt)
            except ValueError as err:
                raise ValueError(f"scenario.{err}") from None
            except (OverflowError, FloatingPointError, ZeroDivisionError) as err:
                kind = entry.get("type") if isinstance(entry, Mapping) else entry
                raise ValueError(
                    f"scenario.disturbances[{kind}]: its values do not give a finite force ({err})"
                ) from None

        act = vector("scenario.actuator_limits", cfg["actuator_limits"], positive=True)
        fol = vector("scenario.follower_limits", cfg["follower_limits"], positive=True)
        costs = check_keys("scenario.costs", cfg["costs"], {"Q", "R", "G", "Qe"})
        Q, R, G = (symmetric_positive_definite(f"scenario.costs.{k}", costs[k]) for k in ("Q", "R", "G"))
        Qe = symmetric_positive_definite("scenario.costs.Qe", costs.get("Qe", 0.0), semidefinite=True)
        gamma1 = symmetric_positive_definite("scenario.gamma1", cfg["gamma1"])
        mpe = cfg["max_position_error"]
        mpe = None if mpe is None else number("scenario.max_position_error", mpe, positive=True)
        sen = check_keys("scenario.sensors", cfg["sensors"], {"eta_noise", "nu_noise", "eta_bias", "nu_bias"})
        noise = sum(
            (vector(f"scenario.sensors.{k}", sen[k], nonneg=True, scalar_ok=True) for k in ("eta_noise", "nu_noise")),
            (),
        )
        bias = sum((vector(f"scenario.sensors.{k}", sen[k], scalar_ok=True) for k in ("eta_bias", "nu_bias")), ())
        act_cfg = check_keys("scenario.actuators", cfg["actuators"], {"time_constant", "rate_limits"})
        lag = number("scenario.actuators.time_constant", act_cfg["time_constant"], nonneg=True)
        rates = act_cfg["rate_limits"]
        rates = None if rates is None else vector("scenario.actuators.rate_limits", rates, positive=True)
        return cls(
            name=name,
            vessel=vessel,
            nominal=nominal,
            integrator=method,
            dt=dt,
            substeps=substeps,
            horizon=horizon,
            eta0=eta0,
            nu0=nu0,
            spread_eta=spread_eta,
            spread_nu=spread_nu,
            time_offset_steps=int(round(offset / dt)),
            disturbance_scale=scale,
            reference=reference,
            disturbances=tuple(dict(d) for d in dist_cfg),
            actuator_limits=act,
            follower_limits=fol,
            Q=Q,
            R=R,
            G=G,
            Qe=Qe,
            gamma1=gamma1,
            max_position_error=mpe,
            sensor_noise=noise,
            sensor_bias=bias,
            thruster_time_constant=lag,
            rate_limits=rates,
            config=cfg,
        )

    @property
    def tracking_weight(self) -> bool:
        """Whether r2 weights the position error (``costs.Qe`` nonzero)."""
        return bool(np.any(self.Qe))

    @property
    def sensing(self) -> bool:
        """Whether the players measure the state with noise or bias (``sensors``)."""
        return bool(any(self.sensor_noise) or any(self.sensor_bias))

    @property
    def actuator_dynamics(self) -> bool:
        """Whether the leader's force passes a thruster lag or a rate limit (``actuators``)."""
        return bool(self.thruster_time_constant > 0 or self.rate_limits is not None)

    @property
    def randomized(self) -> bool:
        """Whether seeds give different episodes through ``randomize`` (disturbances may too)."""
        return bool(any(self.spread_eta) or any(self.spread_nu) or self.time_offset_steps or self.disturbance_scale)

    def without_randomization(self) -> Scenario:
        """The same scenario with its ``randomize`` section off (e.g. the paper's exact experiment)."""
        return Scenario.from_dict({**self.config, "randomize": {}})

    def build_disturbances(self, batch: int | None = None) -> list:
        """Fresh disturbance objects for one environment (``batch=None``) or a batch."""
        return [make_disturbance(d, self.vessel, batch, self.dt) for d in self.disturbances]

    def to_yaml(self) -> str:
        """The resolved config (every field), as YAML: loading it gives the same scenario."""
        return yaml.safe_dump(self.config, sort_keys=False)


def _builtin_path(name: str):
    return resources.files("usv_envs").joinpath("scenarios", f"{name}.yaml")


MAX_SHOWN_CHARS = 60  # of a string that is neither a name nor a path, the error shows this much
_YAML_TEXT_HINT = " (YAML text is not read as a scenario: pass yaml.safe_load(text), a mapping, or a file's path)"


def _is_file(name: str) -> bool:
    """Whether ``name`` is the path of a file; a name the OS refuses (too long, a NUL in it) is not."""
    try:
        return Path(name).is_file()
    except (OSError, ValueError):
        return False


def _yaml_like(text: str) -> bool:
    return "\n" in text or ": " in text or text.lstrip().startswith("{")


def _shown(text: str) -> str:
    """``text`` quoted on one line, cut to :data:`MAX_SHOWN_CHARS` characters (with its length) if longer."""
    if len(text) <= MAX_SHOWN_CHARS:
        return repr(text)
    return f"{text[:MAX_SHOWN_CHARS]!r}... ({len(text):,} characters)"


def load_scenario(scenario: str | Path | Mapping | Scenario | None = "paper") -> Scenario:
    """A scenario from a built-in name, a YAML path, a dict, or a :class:`Scenario` (returned as is). A file is
    read by :mod:`usv_envs.yamlfile` (a byte cap, one document, aliases bounded); a string that is neither a
    name nor an existing file (YAML text, a name the OS refuses) is a one-line error."""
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
            if not _is_file(text_name):
                raise ValueError(
                    f"scenario must be a built-in name {list(BUILTIN_SCENARIOS)} or a path to a YAML file; "
                    f"{_shown(text_name)} is neither{_YAML_TEXT_HINT if _yaml_like(text_name) else ''}"
                )
            source = text_name
            text = read_text(text_name, f"scenario file {source}")
        data = safe_yaml(text, f"scenario file {source}")
        if not isinstance(data, Mapping):
            raise ValueError(f"scenario file {source} must hold a mapping at the top level")
        return Scenario.from_dict(data)
    raise ValueError(f"scenario must be a name, a path, a dict or a Scenario, got {type(scenario).__name__}")
