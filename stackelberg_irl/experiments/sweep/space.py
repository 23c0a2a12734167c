"""A sweep's search space: which controllers a sweep accepts, the YAML space validated against what each
one's configuration sets, the configurations drawn from it, and overrides applied to hyperparameters."""

from __future__ import annotations

import copy
import inspect
import math
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from baselines.sb3 import OWN_KEYS, algorithm
from usv_envs.yamlfile import read_text, safe_yaml

from ..controllers import REGISTRY, ControllerSpec, sweepable

__all__ = ["DISTRIBUTIONS", "apply_overrides", "load_space", "sample_configs", "sweep_target", "untrained"]

DISTRIBUTIONS = ("choice", "uniform", "loguniform", "randint")


def sweep_target(algo: str) -> ControllerSpec:
    """The registry entry of a sweep's ``algo`` (an SB3 leader or a configurable controller)."""
    names = sweepable()
    if algo not in names:
        raise ValueError(f"a sweep's algorithm must be one of {list(names)}, got {algo!r}")
    return REGISTRY[algo]


def untrained(algo: str) -> bool:
    """Whether ``algo``'s configuration is the controller (nothing to train offline), not an SB3 leader's."""
    return sweep_target(algo).sb3_algorithm is None


def _allowed_keys(algo: str) -> set[str]:
    spec = sweep_target(algo)
    if spec.sb3_algorithm is None:
        return set(spec.sweep_keys)
    params = inspect.signature(algorithm(spec.sb3_algorithm).__init__).parameters
    return {k for k in params if k not in ("self", "env", "policy", "seed", "device", "tensorboard_log")} | OWN_KEYS


def _read_space(algo: str, source: str | Path | dict | None) -> tuple[object, str]:
    """The space's data and where it came from (for the errors)."""
    if source is None:
        text = resources.files("baselines").joinpath("hyperparams", f"{algo}_space.yml").read_text()
        return yaml.safe_load(text), f"baselines/hyperparams/{algo}_space.yml"
    if isinstance(source, dict):
        return source, "search space"
    name = f"--space {source}"  # the reader of scenario files: capped, one document, one-line errors
    return safe_yaml(read_text(source, name), name), str(source)


def _check_bounds(where: str, key: str, kind: str, args) -> None:
    if not isinstance(args, list) or not args:
        raise ValueError(f"{where}: {key}: {kind} needs a non-empty list, got {args!r}")
    if kind == "choice":
        return
    ok = len(args) == 2 and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args)
    if not ok or not args[0] < args[1]:
        raise ValueError(f"{where}: {key}: {kind} needs [low, high] numbers with low < high, got {args!r}")
    if kind == "loguniform" and args[0] <= 0:
        raise ValueError(f"{where}: {key}: loguniform needs low > 0, got {args[0]!r}")
    if kind == "randint" and not all(isinstance(a, int) for a in args):
        raise ValueError(f"{where}: {key}: randint needs integer bounds, got {args!r}")


def load_space(algo: str, source: str | Path | dict | None = None) -> dict[str, tuple[str, list]]:
    """The search space from a YAML file or mapping (default: ``baselines/hyperparams/ALGO_space.yml``),
    validated: each key a hyperparameter of ``algo`` (or ``policy_kwargs.NAME``), each value one
    distribution with valid bounds."""
    data, where = _read_space(algo, source)
    if not isinstance(data, dict) or not data:
        raise ValueError(f"{where}: expected a non-empty mapping of hyperparameter -> distribution")
    allowed = _allowed_keys(algo)
    space: dict[str, tuple[str, list]] = {}
    for key, spec in data.items():
        nested = not untrained(algo) and isinstance(key, str) and key.startswith("policy_kwargs.")
        if not isinstance(key, str) or not (key in allowed or nested):
            raise ValueError(f"{where}: {key!r} is not a hyperparameter of {algo} (expected one of {sorted(allowed)})")
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
            raise ValueError(
                f"{where}: {key}: expected one of {{choice: [...]}}, {{uniform: [lo, hi]}}, "
                f"{{loguniform: [lo, hi]}}, {{randint: [lo, hi]}}, got {spec!r}"
            )
        kind, args = next(iter(spec.items()))
        _check_bounds(where, key, kind, args)
        space[key] = (kind, list(args))
    return space


def sample_configs(space: dict[str, tuple[str, list]], n: int, seed: int) -> list[dict]:
    """``n`` configurations drawn from ``space`` (keys in sorted order, one generator)."""
    if n < 0:
        raise ValueError(f"samples must be >= 0, got {n}")
    rng = np.random.default_rng(seed)
    configs = []
    for _ in range(n):
        cfg = {}
        for key in sorted(space):
            kind, args = space[key]
            if kind == "choice":
                cfg[key] = copy.deepcopy(args[int(rng.integers(len(args)))])
            elif kind == "uniform":
                cfg[key] = float(rng.uniform(args[0], args[1]))
            elif kind == "loguniform":
                cfg[key] = float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))
            else:
                cfg[key] = int(rng.integers(args[0], args[1]))
        configs.append(cfg)
    return configs


def apply_overrides(hyperparams: dict, overrides: dict) -> dict:
    """A copy of ``hyperparams`` with ``overrides`` set (``policy_kwargs.NAME`` sets a policy kwarg)."""
    hp = copy.deepcopy(hyperparams)
    for key, value in overrides.items():
        if key.startswith("policy_kwargs."):
            hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), key.split(".", 1)[1]: copy.deepcopy(value)}
        else:
            hp[key] = copy.deepcopy(value)
    return hp
