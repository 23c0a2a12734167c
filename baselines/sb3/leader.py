"""The trained leader behind the project's controller interface, and its folder format.

A leader is saved as a folder: ``policy.pt`` (the policy's ``state_dict``, read back with
``weights_only=True``), ``normalization.npz`` (the action box and the observation statistics, read
with ``allow_pickle=False``) and ``config.json`` (:data:`FORMAT` version :data:`FORMAT_VERSION`:
algorithm, hyperparameters, scenario, seed, library versions, the observation layout and the
checksums of the two other files). No pickle is ever loaded.
"""

from __future__ import annotations

import json
import platform
from importlib import resources
from pathlib import Path

import gymnasium
import numpy as np
import stable_baselines3
import torch
from gymnasium import spaces

from usv_envs import __version__ as usv_version
from usv_envs.files import (
    atomic_folder,
    check_finite,
    check_format,
    load_json,
    load_torch,
    one_line,
    seal_files,
    verify_files,
)
from usv_envs.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario

from .hyperparams import algorithm, sb3_kwargs
from .policy import NormalizedPolicy, ObsStats

__all__ = ["FORMAT", "FORMAT_VERSION", "SB3Leader", "pretrained_path"]

FORMAT = "usv-stackelberg/sb3-leader"
# 3: config.json names the observation layout (obs_frame); 2: it carries the checksums of the folder's files
# (read as the world layout, or as its hyperparameters' env_kwargs say); 1: no checksums (loads with a warning)
FORMAT_VERSION = 3
_FILES = ("policy.pt", "normalization.npz")


def pretrained_path(algo: str, scenario) -> Path | None:
    """The shipped pre-trained leader for a built-in scenario (``baselines/pretrained/ALGO_SCENARIO``), or None.

    ``scenario`` must be a built-in one exactly (a name, or a scenario whose config equals
    the built-in's): a file that merely reuses a built-in's name gets no model. Each model
    was made by ``usv-stackelberg train ALGO --scenario SCENARIO --seed 0`` with the shipped
    hyperparameters, in 0.2, when the built-ins did not yet randomize their seeds (its
    ``config.json`` records that scenario, the command and library versions); it is used on the
    randomized built-in as it is.
    """
    algorithm(algo)
    name = scenario if isinstance(scenario, str) else scenario.name
    if name not in BUILTIN_SCENARIOS:
        return None
    if not isinstance(scenario, str) and scenario.config != load_scenario(name).config:
        return None
    path = Path(str(resources.files("baselines").joinpath("pretrained", f"{algo}_{name}")))
    return path if (path / "config.json").is_file() else None


def _versions() -> dict:
    """The library versions recorded in a saved leader's ``config.json``."""
    return {
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gymnasium.__version__,
        "usv_stackelberg": usv_version,
    }


def _build_policy(algo: str, policy_name: str, policy_kwargs: dict):
    """An untrained SB3 policy of the saved architecture (14 observations, 3 actions in ``[-1, 1]``)."""
    cls = algorithm(algo)
    obs_space = spaces.Box(-np.inf, np.inf, shape=(14,), dtype=np.float64)
    act_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    policy_cls = cls.policy_aliases[policy_name]
    kwargs = sb3_kwargs({"policy_kwargs": policy_kwargs})["policy_kwargs"]  # activation names -> torch.nn classes
    return policy_cls(obs_space, act_space, lambda _: 0.0, **kwargs)


def _read_files(path: Path, meta: dict):
    """The folder's SB3 policy (weights loaded) and its ``normalization.npz`` arrays, checked finite; any
    malformed content is one named error."""
    try:
        hp = meta["hyperparams"]
        policy = _build_policy(meta["algo"], hp.get("policy", "MlpPolicy"), dict(hp.get("policy_kwargs", {})))
        weights = load_torch(path / "policy.pt")
        check_finite(weights, path / "policy.pt")
        policy.load_state_dict(weights)
        with np.load(path / "normalization.npz", allow_pickle=False) as z:
            norm = {k: z[k] for k in z.files}
        check_finite(norm, path / "normalization.npz")
        for key in ("low", "high"):
            if norm[key].shape != (3,):
                raise ValueError(f"normalization.npz {key}: expected shape (3,), got {norm[key].shape}")
    except Exception as err:  # a legacy folder is not checksummed: any malformed content is one named error
        raise ValueError(f"{path}: invalid SB3 leader ({type(err).__name__}: {one_line(err)})") from None
    policy.set_training_mode(False)
    return policy, norm


class SB3Leader:
    """A trained PPO or SAC leader behind the project's controller interface.

    ``act(obs, info)`` maps the env's physical observation to a physical force with the
    saved normalization; ``reset()`` does nothing (the policy is stateless).
    """

    def __init__(self, algo: str, policy, config: dict, scenario: Scenario) -> None:
        self.name = algo
        self.config = config
        self.scenario = scenario
        self.policy = policy

    def reset(self) -> None:
        """Stateless policy: nothing to reset."""

    def act(self, obs, info=None) -> np.ndarray:
        return self.policy(obs)

    def __call__(self, obs):  # batched use as "the other player" of a vector env
        return self.policy(obs)

    def save(self, path: str | Path) -> None:
        """Write the folder ``path`` atomically (a temporary folder renamed into place)."""
        with atomic_folder(path) as tmp:
            torch.save(self.policy.policy.state_dict(), tmp / "policy.pt")
            p = self.policy
            stats = p.normalizer if isinstance(p.normalizer, ObsStats) else ObsStats.of(p.normalizer)
            norm = {}
            if stats is not None:
                norm = {"mean": stats.mean, "var": stats.var, "clip_obs": stats.clip_obs, "epsilon": stats.epsilon}
            np.savez(tmp / "normalization.npz", low=p.low, high=p.high, **norm)
            meta = {
                "format": FORMAT,
                "version": FORMAT_VERSION,
                **self.config,
                "obs_frame": p.obs_frame,
                "versions": _versions(),
            }
            meta = seal_files(tmp, _FILES, meta)
            (tmp / "config.json").write_text(json.dumps(meta, indent=2, default=float) + "\n")

    @classmethod
    def load(cls, path: str | Path, scenario=None) -> SB3Leader:
        """Read a folder written by :meth:`save`; missing, corrupt or foreign folders are clear errors."""
        path = Path(path)
        if path.is_file() and path.name == "config.json":
            path = path.parent
        if not (path / "config.json").is_file():
            raise ValueError(f"{path}: not an SB3 leader folder (no config.json)")
        raw = load_json(path / "config.json", FORMAT)
        ours = isinstance(raw, dict) and raw.get("format") == FORMAT
        older = ours and raw.get("version") in (1, 2)  # 1: no checksums; 2: no obs_frame field
        upgraded = {**raw, "version": FORMAT_VERSION} if older else raw
        meta = check_format(upgraded, path, fmt=FORMAT, version=FORMAT_VERSION, what=f"{FORMAT} folder's")
        # every file's checksum before anything is unpacked (over the record as written, its version included)
        verify_files(path, raw, legacy=raw.get("version") == 1)
        policy, norm = _read_files(path, meta)
        stats = None
        if "mean" in norm:
            stats = ObsStats(norm["mean"], norm["var"], float(norm["clip_obs"]), float(norm["epsilon"]))
        trained = (meta["hyperparams"].get("env_kwargs") or {}).get("obs_frame", "world")
        frame = trained if older else meta.get("obs_frame")
        if frame != trained:
            raise ValueError(
                f"{path}: config.json's obs_frame {frame!r} is not the one its hyperparameters trained "
                f"with (env_kwargs.obs_frame {trained!r})"
            )
        np_policy = NormalizedPolicy(
            policy, low=norm["low"], high=norm["high"], normalizer=stats, float64=True, obs_frame=frame
        )
        sc = load_scenario(meta["scenario"] if scenario is None else scenario)
        return cls(meta["algo"], np_policy, {k: v for k, v in meta.items() if k not in ("format", "version")}, sc)
