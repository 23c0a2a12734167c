"""The controller registry: every name the CLI, the evaluation, the benchmark and the sweeps accept, as data.

Each entry (:class:`ControllerSpec`) says how to build the controller fresh for a scenario, how to load
a saved one, and what the controller needs, so that no code outside this module names a controller:

- ``needs_model``: there is no fresh form (``build`` is None); a trained model is required unless one
  ships for the scenario (``pretrained``, e.g. ``baselines/pretrained`` for ``ppo`` and ``sac``);
- ``train``: how ``usv-stackelberg train NAME`` trains it (:data:`TRAINERS`: ``"irl-episodes"``, the IRL
  vessel controller's online learning over episodes (:func:`~stackelberg_irl.experiments.training.train_irl`,
  so only an :class:`~stackelberg_irl.vessel.IRLController` variant may name it); ``"sb3"``, an offline
  Stable-Baselines3 leader), None where there is no such command;
- ``sb3_algorithm``: the Stable-Baselines3 algorithm of an SB3 leader (its hyperparameters are what a
  sweep samples, its learning curve is what the sample-efficiency measure reads);
- ``configure``, ``sweep_keys``, ``best_file``: a controller that needs no offline training is swept
  as a configuration: ``configure(scenario, overrides)`` builds it from the sampled settings
  (``sweep_keys``), and the sweep saves the best one as ``best_file``.

Every controller implements :class:`usv_envs.controller.Controller`. A new controller is one file (its
class) plus one entry: in :data:`BUILTINS` below, or at run time with :func:`register_controller` (or
:func:`register` with a whole :class:`ControllerSpec`; known to this process, so a controller registered at
run time runs with ``workers=1`` or registers in a module the workers import). Without any registration,
wherever a controller name is accepted (:func:`make_controller`, the benchmark, ``usv-stackelberg evaluate
--controller``, ``simulate``, ``benchmark --controllers``) so is

- a reference ``module:factory`` (``mypackage.control:MyController``): ``factory(scenario)`` builds the
  controller, ``factory.load(path, scenario=)`` (where it has one) loads a saved one, and an attribute that is
  a :class:`ControllerSpec` is used whole; the module is imported by name, in each worker too, so it must be
  importable there (installed, or on ``PYTHONPATH``). Importing it runs its code: name only modules you trust;
- the name of an entry point of the group :data:`ENTRY_POINT_GROUP` (``usv_stackelberg.controllers``) that
  an installed distribution declares, its value such a reference.

:func:`resolve` turns any of these into its :class:`ControllerSpec`.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from dataclasses import dataclass, replace
from importlib.metadata import entry_points
from pathlib import Path

from baselines import DOBSMC, DOBSMCGains
from baselines.nmpc import NMPC, NMPCSettings
from baselines.sb3 import SB3Leader, pretrained_path
from usv_envs.controller import Controller
from usv_envs.scenario import Scenario, load_scenario

from ..learner import IRLConfig
from ..vessel import IRLController, USVIRLConfig

__all__ = [
    "BUILTINS",
    "CONTROLLERS",
    "ENTRY_POINT_GROUP",
    "REGISTRY",
    "TRAINERS",
    "ControllerSpec",
    "make_controller",
    "register",
    "register_controller",
    "resolve",
    "sb3_leaders",
    "sweepable",
    "trainable",
]

TRAINERS = ("irl-episodes", "sb3")  # the kinds of ``usv-stackelberg train NAME`` (irl-episodes: train_irl)


@dataclass(frozen=True)
class ControllerSpec:
    """How to get one controller and what it needs (see the module docstring).

    ``build(scenario)`` a fresh one (None: a trained model is needed), ``load(path, scenario)`` a saved
    one; ``pretrained(scenario)`` the path of a model shipped for ``scenario`` (or None)."""

    name: str
    description: str
    build: Callable[[Scenario], Controller] | None
    load: Callable[[str, Scenario], Controller]
    train: str | None = None
    sb3_algorithm: str | None = None
    pretrained: Callable[[Scenario], Path | None] | None = None
    configure: Callable[[Scenario, dict], Controller] | None = None
    sweep_keys: tuple[str, ...] = ()
    best_file: str | None = None

    def __post_init__(self) -> None:
        if self.train is not None and self.train not in TRAINERS:
            raise ValueError(f"controller {self.name}: train must be one of {list(TRAINERS)}, got {self.train!r}")
        if self.configure is not None and (not self.sweep_keys or self.best_file is None):
            raise ValueError(f"controller {self.name}: a configure function needs sweep_keys and a best_file")

    @property
    def needs_model(self) -> bool:
        """No fresh form: a trained model is required (unless :meth:`shipped_model` finds one)."""
        return self.build is None

    def shipped_model(self, scenario: Scenario) -> Path | None:
        """The model shipped for ``scenario`` (trained on its nominal form), or None."""
        return None if self.pretrained is None else self.pretrained(scenario)


def _sb3_load(algo: str) -> Callable[[str, Scenario], Controller]:
    def load(path: str, scenario: Scenario) -> Controller:
        leader = SB3Leader.load(path, scenario=scenario)
        if leader.name != algo:
            raise ValueError(f"{path} holds a {leader.name} leader, not {algo}")
        return leader

    return load


def _sb3(algo: str) -> ControllerSpec:
    """A trained Stable-Baselines3 leader: no fresh form, the shipped leader of a built-in scenario."""
    return ControllerSpec(
        name=algo,
        description=f"a trained Stable-Baselines3 {algo.upper()} leader (baselines.sb3)",
        build=None,
        load=_sb3_load(algo),
        train="sb3",
        sb3_algorithm=algo,
        pretrained=lambda sc: pretrained_path(algo, sc),
    )


# what a DOB-SMC configuration sets: the arguments of DOBSMCGains.matched
DOB_SMC_KEYS = ("theta_gain", "observer_gain", "gamma1", "eps_scale", "phi")
# what an IRL configuration sets: fields of USVIRLConfig, and learner.NAME for its IRLConfig
IRL_KEYS = (
    "prior_gain",
    "gamma_theta",
    "gamma_gamma",
    "gamma_h",
    "identifier_gain",
    "identifier_leak",
    "observer_gain",
    "probing",
)
IRL_LEARNER_KEYS = ("interval_steps", "ls_intervals", "ls_ridge", "ls_min_excitation", "ls_actor_step")


# what an NMPC configuration sets: fields of NMPCSettings (the control period, integration and iterations are fixed)
NMPC_KEYS = ("horizon", "disturbance_model", "observer_bandwidth", "omega")


def configure_nmpc(sc: Scenario, overrides: dict) -> NMPC:
    """The causal NMPC with the default :class:`NMPCSettings` updated by ``overrides``."""
    return NMPC(sc, replace(NMPCSettings(), **overrides))


def _nmpc(name: str, description: str, oracle: bool, **needs) -> ControllerSpec:
    """An NMPC variant (``oracle``: the true model and the known future); ``needs``: more fields of its
    :class:`ControllerSpec`. A saved controller must be of the same variant."""

    def load(path: str, sc: Scenario) -> NMPC:
        ctrl = NMPC.load(path, scenario=sc)
        if ctrl.oracle != oracle:
            raise ValueError(f"{path} holds an {ctrl.name} controller, not {name}")
        return ctrl

    return ControllerSpec(
        name=name, description=description, build=lambda sc: NMPC(sc, oracle=oracle), load=load, **needs
    )


def configure_dob_smc(sc: Scenario, overrides: dict) -> DOBSMC:
    """DOB-SMC with the gains :meth:`DOBSMCGains.matched` gives for ``overrides``."""
    return DOBSMC(sc, DOBSMCGains.matched(sc, **overrides))


def configure_irl(sc: Scenario, overrides: dict) -> IRLController:
    """The IRL controller with the default :class:`USVIRLConfig` updated by ``overrides``
    (``learner.NAME`` sets a field of its :class:`IRLConfig`)."""
    base = USVIRLConfig()
    top = {k: v for k, v in overrides.items() if not k.startswith("learner.")}
    inner = {k.split(".", 1)[1]: v for k, v in overrides.items() if k.startswith("learner.")}
    return IRLController(sc, replace(base, learner=replace(base.learner, **inner), **top))


def _irl(name: str, description: str, needs: dict | None = None, **settings) -> ControllerSpec:
    """An IRL variant: the default :class:`USVIRLConfig` with ``settings`` (``leader`` goes to the learner);
    ``needs``: more fields of its :class:`ControllerSpec`. A saved model keeps its own settings, except that
    ``learning=False`` variants load frozen."""
    leader = settings.pop("leader", None)
    base = USVIRLConfig.for_split(settings.pop("value_split", "learned-feedback"))
    learner = settings.pop("learner", base.learner)
    cfg = replace(base, learner=learner if leader is None else replace(learner, leader=leader), **settings)
    frozen = False if cfg.learning is False else None
    return ControllerSpec(
        name=name,
        description=description,
        build=lambda sc: IRLController(sc, cfg),
        load=lambda path, sc: IRLController.load(path, learning=frozen, scenario=sc),
        **(needs or {}),
    )


def _dob_smc(
    name: str, description: str, gains: Callable[[Scenario], DOBSMCGains] | None = None, **needs
) -> ControllerSpec:
    """A DOB-SMC variant: ``gains(scenario)`` (None: :meth:`DOBSMCGains.matched`, DOBSMC's default);
    ``needs``: more fields of its :class:`ControllerSpec`."""
    return ControllerSpec(
        name=name,
        description=description,
        build=DOBSMC if gains is None else (lambda sc: DOBSMC(sc, gains(sc))),
        load=lambda path, sc: DOBSMC.load(path, scenario=sc),
        **needs,
    )


BUILTINS: tuple[ControllerSpec, ...] = (
    _irl(
        "irl",
        "online IRL, feedback Stackelberg leader (stackelberg_irl.vessel.IRLController; learned-feedback split from "
        "the prior)",
        needs={
            "train": "irl-episodes",
            "configure": configure_irl,
            "sweep_keys": (*IRL_KEYS, *(f"learner.{k}" for k in IRL_LEARNER_KEYS)),
            "best_file": "best.pt",
        },
    ),
    _irl("irl-nash", "online IRL, Nash leader (the paper's eq. 15)", leader="nash"),
    _irl(
        "irl-disturbance",
        "online IRL on the vessel's game with a load state (the disturbance split: load observer, the game's "
        "feedforward, the (theta, J'e) feedback learned; stackelberg_irl.vessel.disturbance_split)",
        value_split="disturbance",
    ),
    _irl(
        "irl-commitment",
        "IRL with the commitment leader: the nominal game's commitment gain, critics online",
        leader="commitment",
    ),
    _irl(
        "irl-no-learning",
        "the irl controller with its actor-critic learning off (the prior and the identifier alone)",
        learning=False,
    ),
    _irl(
        "irl-backstepping",
        "the 0.2 IRL controller: the backstepping value split (known part = a complete backstepping law, a "
        "learned residual on top) with the paper's gradient laws",
        value_split="backstepping",
        learner=IRLConfig(),
    ),
    _dob_smc(
        "dob-smc",
        "disturbance observer + sliding-mode control (baselines.DOBSMC), gains matched to the IRL loop "
        "(DOBSMCGains.matched)",
        configure=configure_dob_smc,
        sweep_keys=DOB_SMC_KEYS,
        best_file="best.json",
    ),
    _dob_smc(
        "dob-smc-paper",
        "DOB-SMC with docs/method.md section 6's gains (DOBSMCGains.paper)",
        gains=lambda sc: DOBSMCGains.paper(),
    ),
    _nmpc(
        "nmpc",
        "nonlinear MPC (baselines.nmpc): real-time Gauss-Newton iterations on the nominal model with a predicting "
        "disturbance observer",
        oracle=False,
        configure=configure_nmpc,
        sweep_keys=NMPC_KEYS,
        best_file="best.json",
    ),
    _nmpc(
        "nmpc-oracle",
        "NMPC on the true plant with the known future disturbance (time-only disturbances, no randomization: "
        "an upper bound, not a causal controller)",
        oracle=True,
    ),
    _sb3("ppo"),
    _sb3("sac"),
)
REGISTRY: dict[str, ControllerSpec] = {spec.name: spec for spec in BUILTINS}
CONTROLLERS = tuple(REGISTRY)  # the built-in names (REGISTRY also has those added by register())


def register(spec: ControllerSpec) -> ControllerSpec:
    """Add ``spec`` to :data:`REGISTRY` (a name already there is refused); returns it."""
    if spec.name in REGISTRY:
        raise ValueError(f"controller {spec.name!r} is already registered")
    REGISTRY[spec.name] = spec
    return spec


ENTRY_POINT_GROUP = "usv_stackelberg.controllers"  # installed plugins: name = "module:factory"
_REFERENCE = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")
_RESOLVED: dict[str, ControllerSpec] = {}  # references and plugins resolved in this process


def _summary(obj) -> str:
    doc = (getattr(obj, "__doc__", None) or "").strip()
    return doc.splitlines()[0] if doc else f"{getattr(obj, '__qualname__', type(obj).__name__)} (user-defined)"


def _loader(name: str, factory) -> Callable[[str, Scenario], Controller]:
    load = getattr(factory, "load", None)
    if callable(load):
        return lambda path, sc: load(path, scenario=sc)

    def refuse(path: str, sc: Scenario) -> Controller:
        raise ValueError(f"controller {name} cannot load --model {path}: its factory has no load(path, scenario=)")

    return refuse


def _spec_of(name: str, obj, where: str) -> ControllerSpec:
    if isinstance(obj, ControllerSpec):
        return replace(obj, name=name)
    if not callable(obj):
        raise ValueError(f"controller {name}: {where} is a {type(obj).__name__}, not a factory or a ControllerSpec")
    return ControllerSpec(name=name, description=_summary(obj), build=obj, load=_loader(name, obj))


def _from_reference(name: str, reference: str) -> ControllerSpec:
    """The spec of ``module:factory`` (see the module docstring), named ``name``."""
    if not _REFERENCE.match(reference):
        raise ValueError(f"controller {name}: {reference!r} is not a reference 'module:factory'")
    module_name, _, attr = reference.partition(":")
    try:
        obj = importlib.import_module(module_name)
    except ImportError as err:
        raise ValueError(f"controller {name}: cannot import module {module_name!r} ({err})") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"controller {name}: module {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return _spec_of(name, obj, reference)


def resolve(name: str) -> ControllerSpec:
    """The :class:`ControllerSpec` of ``name``: a registered name, a reference ``module:factory``, or an
    installed entry point of :data:`ENTRY_POINT_GROUP` (see the module docstring). Anything else is a
    ``ValueError`` naming what is accepted."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"controller must be a non-empty string, got {name!r}")
    if name in REGISTRY:
        return REGISTRY[name]
    if name not in _RESOLVED:
        if ":" in name:
            _RESOLVED[name] = _from_reference(name, name)
        else:
            found = [ep for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
            if not found:
                raise ValueError(
                    f"controller must be one of {list(REGISTRY)}, a reference 'module:factory' or an installed "
                    f"plugin of {ENTRY_POINT_GROUP!r}, got {name!r}"
                )
            _RESOLVED[name] = _from_reference(name, found[0].value)
    return _RESOLVED[name]


def register_controller(
    name: str,
    factory: Callable[[Scenario], Controller],
    *,
    description: str | None = None,
    load: Callable[[str, Scenario], Controller] | None = None,
    pretrained: Callable[[Scenario], Path | None] | None = None,
) -> ControllerSpec:
    """Register ``factory(scenario) -> Controller`` under ``name`` (a name already registered is refused):
    ``load(path, scenario)`` loads a saved one (default: ``factory.load(path, scenario=)`` where the factory
    has it); ``description`` defaults to the first line of the factory's docstring. Returns the spec."""
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][\w.+-]*", name):
        raise ValueError(f"register_controller: name must be letters, digits and . _ + -, got {name!r}")
    if not callable(factory):
        raise ValueError(f"register_controller: factory must be callable (scenario -> controller), got {factory!r}")
    spec = ControllerSpec(
        name=name,
        description=_summary(factory) if description is None else description,
        build=factory,
        load=_loader(name, factory) if load is None else load,
        pretrained=pretrained,
    )
    return register(spec)


def trainable(kind: str) -> tuple[str, ...]:
    """The names ``usv-stackelberg train`` trains with the trainer ``kind`` (:data:`TRAINERS`)."""
    return tuple(n for n, s in REGISTRY.items() if s.train == kind)


def sb3_leaders() -> tuple[str, ...]:
    """The names of the Stable-Baselines3 leaders."""
    return tuple(n for n, s in REGISTRY.items() if s.sb3_algorithm is not None)


def sweepable() -> tuple[str, ...]:
    """The names a sweep accepts: the SB3 leaders (their hyperparameters), then the configurable controllers
    (their settings), each group by name."""
    return (*sorted(sb3_leaders()), *sorted(n for n, s in REGISTRY.items() if s.configure is not None))


def make_controller(name: str, scenario, model: str | Path | None = None) -> Controller:
    """The controller ``name`` for ``scenario``; with ``model``, loaded from that file or folder
    (one that needs a model uses, without one, the model shipped for a built-in scenario, if any)."""
    spec = resolve(name)
    sc = load_scenario(scenario)
    if model is None and spec.needs_model:
        model = spec.shipped_model(sc)
        if model is None:
            made = f"a folder written by 'usv-stackelberg train {name}'" if spec.train else "a saved model of it"
            raise ValueError(
                f"controller {name} needs --model ({made}); no pre-trained {name} leader ships for scenario {sc.name!r}"
            )
    ctrl = spec.build(sc) if model is None else spec.load(str(model), sc)
    missing = [m for m in ("act", "reset") if not callable(getattr(ctrl, m, None))]
    if missing:
        raise ValueError(
            f"controller {name}: its factory returned a {type(ctrl).__name__} without {', '.join(missing)}"
        )
    return ctrl
