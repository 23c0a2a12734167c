"""The trained leader behind the project's controller interface, and its folder format.

A leader is saved as a folder: ``policy.pt`` (the policy's ``state_dict``, read back with
``weights_only=True``), ``normalization.npz`` (the action box and the observation statistics, read
with ``allow_pickle=False``) and ``config.json`` (:data:`FORMAT` version :data:`FORMAT_VERSION`:
algorithm, hyperparameters, scenario, seed, library versions, the observation layout and the
checksums of the two other files). No pickle is ever loaded.

Loading reads only regular files of a bounded size (:mod:`usv_envs.reading`), verifies every checksum
before anything is unpacked, checks the declared architecture against stated limits and the saved tensors'
shapes against it before any network is built (:func:`~baselines.sb3.policy.policy_shapes`), and reads the
scenario as a built-in name or an embedded mapping only. A version-1 folder (no checksums) is refused; only
:func:`upgrade_leader` (``usv-stackelberg upgrade-model``) rewrites it, saying what it could not verify.
"""

from __future__ import annotations

import json
import os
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
    INTEGRITY,
    atomic_folder,
    atomic_write_text,
    check_finite,
    check_format,
    seal_files,
    verify_files,
)
from usv_envs.reading import (
    MAX_ARRAYS_BYTES,
    MAX_JSON_BYTES,
    MAX_MODEL_BYTES,
    format_version,
    load_arrays_bytes,
    load_torch_bytes,
    named_errors,
    old_version,
    parse_json,
    read_capped,
    read_folder,
    scenario_field,
)
from usv_envs.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario

from .hyperparams import algorithm, sb3_kwargs
from .policy import NormalizedPolicy, ObsStats, policy_shapes

__all__ = ["FORMAT", "FORMAT_VERSION", "SB3Leader", "pretrained_path", "upgrade_leader"]

FORMAT = "usv-stackelberg/sb3-leader"
# 3: config.json names the observation layout (obs_frame); 2: it carries the checksums of the folder's files
# (read as the world layout, or as its hyperparameters' env_kwargs say); 1: no checksums (refused; upgrade-model)
FORMAT_VERSION = 3
_FILES = ("policy.pt", "normalization.npz")
_CAPS = {"policy.pt": MAX_MODEL_BYTES, "normalization.npz": MAX_ARRAYS_BYTES}


def pretrained_path(algo: str, scenario) -> Path | None:
    """The shipped pre-trained leader for a built-in scenario (``baselines/pretrained/ALGO_SCENARIO``), or None.

    ``scenario`` must be a built-in one exactly (a name, or a scenario whose config equals
    the built-in's): a file that merely reuses a built-in's name gets no model. Each model
    was made by ``usv-stackelberg train ALGO --scenario SCENARIO --seed 0`` with the shipped
    hyperparameters; its ``config.json`` records the training scenario (with its randomization), the seed,
    the steps and the library versions (``baselines/pretrained/README.md``).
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


def _build_policy(algo: str, policy_name: str, policy_kwargs: dict, use_sde: bool = False):
    """An untrained SB3 policy of the saved architecture (14 observations, 3 actions in ``[-1, 1]``; ``use_sde``:
    with gSDE's exploration matrix, which the deterministic action does not use but the state dict holds)."""
    cls = algorithm(algo)
    obs_space = spaces.Box(-np.inf, np.inf, shape=(14,), dtype=np.float64)
    act_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    policy_cls = cls.policy_aliases[policy_name]
    kwargs = sb3_kwargs({"policy_kwargs": policy_kwargs})["policy_kwargs"]  # activation names -> torch.nn classes
    return policy_cls(obs_space, act_space, lambda _: 0.0, use_sde=use_sde, **kwargs)


def _check_weights(weights, shapes: dict, file: Path) -> None:
    """``policy.pt``'s state dict: float32 tensors of exactly the architecture's shapes, all finite."""
    if not isinstance(weights, dict) or not all(isinstance(v, torch.Tensor) for v in weights.values()):
        raise ValueError(f"{file}: not a state dict of tensors")
    got = {str(k): tuple(v.shape) for k, v in weights.items()}
    if got != shapes:
        k = next((k for k in shapes if got.get(k) != shapes[k]), None) or sorted(set(got) - set(shapes))[0]
        raise ValueError(
            f"{file}: its tensors do not match the architecture config.json declares "
            f"({k[:60]}: {got.get(k)} saved, {shapes.get(k)} expected)"
        )
    if any(v.dtype != torch.float32 for v in weights.values()):
        raise ValueError(f"{file}: its tensors must be float32")
    check_finite(weights, file)


def _check_norm(norm: dict, file: Path) -> None:
    """``normalization.npz``: the action box (3,) and, with observation statistics, mean and var (14,),
    clip_obs and epsilon (scalars), all finite floats, var, clip_obs and epsilon not negative."""
    expected = {"low": (3,), "high": (3,)}
    if "mean" in norm:
        expected.update({"mean": (14,), "var": (14,), "clip_obs": (), "epsilon": ()})
    got = {k: v.shape for k, v in norm.items()}
    if got != expected or any(v.dtype.kind != "f" for v in norm.values()):
        raise ValueError(f"{file}: expected float arrays {expected}, got {str(got)[:120]}")
    check_finite(norm, file)
    if "mean" in norm and min(norm["var"].min(), norm["clip_obs"], norm["epsilon"]) < 0:
        raise ValueError(f"{file}: var, clip_obs and epsilon must not be negative")


def _hint(path: Path) -> str:
    """What a path that is not an SB3 leader folder probably was, for the error."""
    if path.is_dir() and (path / "model" / "config.json").is_file():
        return f"; it is a 'train' output folder, whose leader is {path / 'model'}"
    if path.suffix == ".zip":
        return (
            "; an SB3 zip (rl-zoo3's layout) is a pickle and is not loaded: give the folder OUT/model written beside it"
        )
    if path.suffix == ".pt" and path.is_file():
        return "; a .pt file is an IRL model (it loads as --controller irl)"
    return ""


def _read_config(path, upgrading: bool = False) -> tuple[Path, dict]:
    """The folder (``path``, or the folder of ``path``/config.json) and its ``config.json``: a regular file of at
    most :data:`MAX_JSON_BYTES`, nested at most 64 levels, of this format (version 1: a one-line refusal
    naming the upgrade command, unless ``upgrading``)."""
    path = Path(path)
    if path.name == "config.json" and not path.is_dir():
        path = path.parent
    if not os.path.lexists(path / "config.json"):
        raise ValueError(f"{path}: not an SB3 leader folder (no config.json){_hint(path)}")
    read_folder(path, {})  # every entry of the folder a regular file
    record = read_capped(path / "config.json", MAX_JSON_BYTES, "model record")
    raw = parse_json(record, path / "config.json", FORMAT)
    version = format_version(raw, FORMAT)
    if version == 1 and not upgrading:
        raise old_version(path, f"{FORMAT} folder", 1)
    older = version in (1, 2)  # 1: no checksums; 2: no obs_frame field
    check_format(
        {**raw, "version": FORMAT_VERSION} if older else raw, path, FORMAT, FORMAT_VERSION, f"{FORMAT} folder's"
    )
    return path, raw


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
        """Read a folder written by :meth:`save` (``scenario``: run it on another scenario); a missing,
        damaged, foreign, older (version 1) or malformed folder is one ``ValueError`` naming it."""
        path, raw = _read_config(path)
        data = read_folder(path, _CAPS)
        verify_files(path, raw, data)  # every checksum before anything is unpacked (the record as written)
        return cls._from_files(path, raw, data, scenario)

    @classmethod
    def _from_files(cls, path: Path, raw: dict, data: dict, scenario=None) -> SB3Leader:
        """The leader of a folder's record ``raw`` and files' bytes ``data``, every field checked: the
        architecture within its limits and the tensors' shapes against it before the policy is built."""
        with named_errors(path, "SB3 leader"):
            meta = {**raw, "version": FORMAT_VERSION}
            algo, hp = meta.get("algo"), meta.get("hyperparams")
            algorithm(algo if isinstance(algo, str) else repr(algo)[:40])
            if not isinstance(hp, dict) or hp.get("policy", "MlpPolicy") != "MlpPolicy":
                raise ValueError(f"{path}: config.json's hyperparams must be a mapping, its policy MlpPolicy")
            with named_errors(path / "config.json", "architecture"):  # within the stated limits
                shapes = policy_shapes(algo, hp, str(path / "config.json"))
            env_kwargs = hp.get("env_kwargs") or {}
            trained = env_kwargs.get("obs_frame", "world") if isinstance(env_kwargs, dict) else None
            frame = trained if raw["version"] == 2 else meta.get("obs_frame")
            if frame != trained or not isinstance(frame, str):
                raise ValueError(
                    f"{path}: config.json's obs_frame {frame!r:.40} is not the one its hyperparameters trained "
                    f"with (env_kwargs.obs_frame {trained!r:.40})"
                )
            saved_scenario = scenario_field(meta.get("scenario"), path / "config.json")
            weights = load_torch_bytes(data["policy.pt"], path / "policy.pt")
            _check_weights(weights, shapes, path / "policy.pt")
            norm = load_arrays_bytes(data["normalization.npz"], path / "normalization.npz")
            _check_norm(norm, path / "normalization.npz")
            sde = bool(hp.get("use_sde"))  # sizes checked above: as large as the saved tensors, read within a cap
            policy = _build_policy(algo, "MlpPolicy", dict(hp.get("policy_kwargs", {})), sde)
            policy.load_state_dict(weights)
            policy.set_training_mode(False)
            stats = None
            if "mean" in norm:
                stats = ObsStats(norm["mean"], norm["var"], float(norm["clip_obs"]), float(norm["epsilon"]))
            np_policy = NormalizedPolicy(
                policy, low=norm["low"], high=norm["high"], normalizer=stats, float64=True, obs_frame=frame
            )
            saved = load_scenario(saved_scenario)  # checked whether or not the caller runs another scenario
            if scenario is None:
                scenario = saved
        sc = load_scenario(scenario)  # the caller's scenario: its errors are its own
        return cls(algo, np_policy, {k: v for k, v in meta.items() if k not in ("format", "version")}, sc)


def upgrade_leader(path: str | Path) -> str:
    """Rewrite an SB3 leader folder of an older format version in the current one (its ``config.json``
    atomically; the other files unchanged) and say what could not be verified. Version 2: its checksums
    verified, the observation layout its hyperparameters trained with recorded. Version 1 (no checksums):
    every file read and checked as loading does (the architecture, the tensors' shapes, finite values);
    whether they are the files that were written cannot be verified."""
    folder, raw = _read_config(path, upgrading=True)
    data = read_folder(folder, _CAPS)
    version = raw["version"]
    if version != 1:
        verify_files(folder, raw, data)
    if version == FORMAT_VERSION:
        SB3Leader._from_files(folder, raw, data)
        return f"already version {FORMAT_VERSION} (checksums verified); left as it is"
    body = {k: v for k, v in raw.items() if k != INTEGRITY}
    leader = SB3Leader._from_files(folder, {**body, "version": 2}, data)  # every field checked; obs_frame as trained
    meta = seal_files(folder, _FILES, {**body, "version": FORMAT_VERSION, "obs_frame": leader.policy.obs_frame})
    atomic_write_text(folder / "config.json", json.dumps(meta, indent=2, default=float) + "\n")
    SB3Leader.load(folder)
    if version == 2:
        return f"upgraded version 2 -> {FORMAT_VERSION} (its checksums verified first)"
    return (
        f"upgraded version 1 -> {FORMAT_VERSION}; NOT verified: version 1 carries no checksums, so whether its files "
        f"are the ones that were written cannot be checked (they parse, match its architecture and are finite)"
    )
