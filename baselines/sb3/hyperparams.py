"""rl-zoo3 style hyperparameters: the YAML files of ``baselines/hyperparams/``, read safely and checked.

A file holds one ``USVStackelberg-v0`` entry. rl-zoo3's forms are accepted: ``policy_kwargs`` and
``normalize`` as Python-literal strings (parsed with :mod:`ast`, never ``eval``'ed), ``lin_X``
schedules (:data:`SCHEDULED`), the env's options in ``env_kwargs`` (:func:`env_options`). The keys
:data:`OWN_KEYS` are this project's own (removed before the SB3 constructor sees the rest,
:func:`sb3_kwargs`); the rl-zoo3 keys training here cannot honour (:data:`UNSUPPORTED`) are named errors.
A file is read by :mod:`usv_envs.yamlfile` (size, aliases, one document) and its entry checked against
:mod:`baselines.sb3.hyperparams_schema` (every key, its type and bounds) before anything is built.
"""

from __future__ import annotations

import ast
import copy
from importlib import resources
from pathlib import Path

import torch
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.utils import LinearSchedule

from usv_envs.tracking import OBS_FRAMES
from usv_envs.yamlfile import read_text, safe_yaml

from .hyperparams_schema import check_entry, show

__all__ = [
    "ALGORITHMS",
    "ENV_ID",
    "OWN_KEYS",
    "algorithm",
    "env_options",
    "load_adversary_hyperparams",
    "load_hyperparams",
    "normalize_options",
    "sb3_kwargs",
]

ENV_ID = "USVStackelberg-v0"
ALGORITHMS = ("ppo", "sac")
OWN_KEYS = {
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "max_episode_steps",
    "adversarial_rounds",
    "env_kwargs",
    "reward_scale",
}
# what env_kwargs may set (rl-zoo3's place)
ENV_KWARGS = ("control_period", "normalize_actions", "obs_dtype", "obs_frame")
SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")  # rl-zoo3's "lin_X" schedules
ACTIVATIONS = {"ReLU", "Tanh"}  # the torch.nn activations policy_kwargs may name (those Float64Actor evaluates)
MAX_LITERAL_CHARS = 10_000  # a policy_kwargs or normalize string: rl-zoo3's are under 200 characters
UNSUPPORTED = {  # rl-zoo3 keys train_sb3 cannot honour: one-line errors instead of silently ignoring them
    "env_wrapper": "its envs are the batched VecEnv with fixed wrappers",
    "vec_env_wrapper": "its VecEnv wrappers are fixed (action rescaling, monitor, VecNormalize)",
    "frame_stack": "the observation is a full state; use rl_zoo3.train for frame stacking",
    "callback": "it installs its own callbacks",
    "replay_buffer_class": "it uses SB3's default buffer",
    "replay_buffer_kwargs": "it uses SB3's default buffer",
    "noise_type": "action noise is not wired in; use rl_zoo3.train",
    "noise_std": "action noise is not wired in; use rl_zoo3.train",
    "action_noise": "action noise is not wired in; use rl_zoo3.train",
    "rollout_buffer_class": "it uses SB3's default buffer",
    "rollout_buffer_kwargs": "it uses SB3's default buffer",
}


def env_options(hp: dict) -> dict:
    """The env options of rl-zoo3 style hyperparameters (``env_kwargs``), checked: ``control_period`` (s,
    the agent acts every that often: a frame skip of the env, :func:`usv_envs.gym_env.frame_steps`),
    ``obs_dtype``, ``obs_frame`` (``world`` or ``body``: the policy sees
    :func:`usv_envs.tracking.body_frame_observation`; :class:`baselines.sb3.NormalizedPolicy` applies the same
    map to the raw observations it is given); ``normalize_actions`` is accepted for rl-zoo3's runs and is what
    training here always does (:class:`baselines.sb3.VecRescaleAction`)."""
    if "control_period" in hp:
        raise ValueError(
            "hyperparameter control_period moved to env_kwargs (rl-zoo3's env options): "
            "env_kwargs: {control_period: ...}"
        )
    kw = hp.get("env_kwargs") or {}
    if not isinstance(kw, dict) or not set(kw) <= set(ENV_KWARGS):
        keys = list(ENV_KWARGS)
        raise ValueError(f"hyperparameter env_kwargs must be a mapping with keys among {keys}, got {show(kw)}")
    if "obs_frame" in kw and (not isinstance(kw["obs_frame"], str) or kw["obs_frame"] not in OBS_FRAMES):
        frames = sorted(OBS_FRAMES)
        raise ValueError(f"hyperparameter env_kwargs.obs_frame must be one of {frames}, got {show(kw['obs_frame'])}")
    if kw.get("normalize_actions", True) is not True:
        raise ValueError(
            f"hyperparameter env_kwargs.normalize_actions must be true (training here always acts in "
            f"[-1, 1]), got {show(kw['normalize_actions'])}"
        )
    return {k: v for k, v in kw.items() if k != "normalize_actions"}


def algorithm(name: str):
    """The SB3 class of ``ppo`` or ``sac``."""
    table = {"ppo": PPO, "sac": SAC}
    if name not in table:
        raise ValueError(f"algorithm must be one of {list(ALGORITHMS)}, got {name!r}")
    return table[name]


def normalize_options(value) -> dict:
    """The hyperparameter ``normalize``: true/false (observations and rewards), or a mapping
    ``{norm_obs: bool, norm_reward: bool}`` (rl-zoo3's form, as YAML rather than a Python string)."""
    if isinstance(value, bool):
        return {"norm_obs": value, "norm_reward": value}
    if (
        isinstance(value, dict)
        and set(value) <= {"norm_obs", "norm_reward"}
        and all(isinstance(v, bool) for v in value.values())
    ):
        return {"norm_obs": value.get("norm_obs", True), "norm_reward": value.get("norm_reward", True)}
    raise ValueError(
        f"hyperparameter normalize must be true, false or {{norm_obs: bool, norm_reward: bool}}, got {show(value)}"
    )


def _literal(node, where: str):
    """A policy_kwargs value: a literal, a list/tuple/dict of them, ``dict(k=v, ...)``, or an activation
    ``nn.NAME`` (kept as the string ``"nn.NAME"``); anything else (a call, a name, an operator) is refused."""
    if node is None:  # a ``**`` in a dict display
        raise ValueError(f"{where}: '**' is not a literal (policy_kwargs strings are parsed, never eval'ed)")
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        if any(kw.arg is None for kw in node.keywords):  # dict(**{...})
            raise ValueError(f"{where}: '**' is not a literal (policy_kwargs strings are parsed, never eval'ed)")
        return {kw.arg: _literal(kw.value, where) for kw in node.keywords}  # a repeated keyword: a SyntaxError
    if isinstance(node, ast.Dict):
        keys = [_literal(k, where) for k in node.keys]
        twice = next((k for i, k in enumerate(keys) if k in keys[:i]), None)
        if twice is not None:  # {'net_arch': [99999], 'net_arch': [64]} would keep the last silently
            raise ValueError(f"{where}: the key {show(twice)} is given twice")
        return dict(zip(keys, (_literal(v, where) for v in node.values)))
    if isinstance(node, (ast.List, ast.Tuple)):
        return [_literal(e, where) for e in node.elts]
    if isinstance(node, ast.Attribute) and node.attr in ACTIVATIONS:
        base = ast.unparse(node.value)
        if base in ("nn", "th.nn", "torch.nn"):
            return f"nn.{node.attr}"
    try:
        return ast.literal_eval(node)
    except (ValueError, TypeError):  # TypeError: an unhashable element of a set
        raise ValueError(
            f"{where}: {show(ast.unparse(node))} is not a literal or nn.{{{','.join(sorted(ACTIVATIONS))}}} "
            f"(policy_kwargs strings are parsed, never eval'ed)"
        ) from None


def _parse_literal(key: str, value: str, source: str):
    """A ``policy_kwargs`` or ``normalize`` string: a Python literal, parsed (never ``eval``'ed)."""
    if len(value) > MAX_LITERAL_CHARS:
        raise ValueError(f"{source}: {key} is a string of {len(value):,} characters; at most {MAX_LITERAL_CHARS:,}")
    try:
        tree = ast.parse(value, mode="eval").body
        return _literal(tree, f"{source}: {key}")
    except (SyntaxError, MemoryError, RecursionError):  # MemoryError, RecursionError: nesting the parser refuses
        raise ValueError(f"{source}: {key} {show(value)} is not a Python literal") from None
    except TypeError:  # an unhashable key of a dict
        raise ValueError(f"{source}: {key} {show(value)} has a key that is not a number or a string") from None


def _zoo_conventions(hp: dict, source: str, algo: str) -> dict:
    """rl-zoo3's forms, read safely: ``policy_kwargs`` and ``normalize`` as Python-literal strings
    (parsed with :mod:`ast`, never ``eval``'ed), ``lin_X`` schedules (checked here, built by
    :func:`sb3_kwargs`); keys train_sb3 cannot honour are named errors; then every key against the
    schema (:func:`baselines.sb3.hyperparams_schema.check_entry`)."""
    for key, why in UNSUPPORTED.items():
        if key in hp:
            raise ValueError(f"{source}: hyperparameter {key} is not supported by train ppo|sac ({why})")
    for key in ("policy_kwargs", "normalize"):
        value = hp.get(key)
        if isinstance(value, str):
            hp[key] = _parse_literal(key, value, source)
    if "policy_kwargs" in hp and not isinstance(hp["policy_kwargs"], dict):
        raise ValueError(
            f"{source}: policy_kwargs must be a mapping (YAML, or a dict(...) string), got {show(hp['policy_kwargs'])}"
        )
    try:
        if "normalize" in hp:
            normalize_options(hp["normalize"])
        env_options(hp)
    except ValueError as err:
        raise ValueError(f"{source}: {err}") from None
    return check_entry(algo, hp, source)


def _read_hyperparams(text: str, source: str, algo: str) -> dict:
    """The checked ``USVStackelberg-v0`` entry of the YAML ``text`` for ``algo`` (``source`` names it in errors)."""
    data = safe_yaml(text, source)
    if not isinstance(data, dict) or ENV_ID not in data or not isinstance(data[ENV_ID], dict):
        raise ValueError(f"{source}: expected a mapping with a {ENV_ID!r} entry (rl-zoo3 format)")
    return _zoo_conventions(dict(data[ENV_ID]), source, algo)


def sb3_kwargs(hp: dict) -> dict:
    """The SB3 constructor's keyword arguments from checked hyperparameters: schedules and activation
    classes built, this project's own keys removed (a deep copy: SB3 edits policy_kwargs in place)."""
    kwargs = copy.deepcopy({k: v for k, v in hp.items() if k not in OWN_KEYS})
    for key in SCHEDULED:
        if isinstance(kwargs.get(key), str):  # "lin_X": X at the start, 0 at the end (rl-zoo3's linear schedule)
            kwargs[key] = LinearSchedule(float(kwargs[key].partition("_")[2]), 0.0, 1.0)
    if isinstance(kwargs.get("train_freq"), list):  # YAML's [1, episode]: SB3 takes a tuple (as rl-zoo3 converts it)
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    pk = kwargs.get("policy_kwargs")
    if isinstance(pk, dict) and isinstance(pk.get("activation_fn"), str):
        name = pk["activation_fn"].removeprefix("nn.")
        if name not in ACTIVATIONS:
            raise ValueError(f"policy_kwargs.activation_fn must be one of {sorted(ACTIVATIONS)}, got {show(name)}")
        pk["activation_fn"] = getattr(torch.nn, name)
    return kwargs


def _shipped_hyperparams(name: str) -> dict:
    """The checked entry of the shipped file ``baselines/hyperparams/NAME.yml`` (``ppo_adversary``: a PPO's)."""
    text = resources.files("baselines").joinpath("hyperparams", f"{name}.yml").read_text()
    return _read_hyperparams(text, f"baselines/hyperparams/{name}.yml", name.partition("_")[0])


def load_hyperparams(algo: str, path: str | Path | None = None) -> dict:
    """The ``USVStackelberg-v0`` entry of an rl-zoo3 style YAML file (default: the shipped one)."""
    algorithm(algo)
    if path is None:
        return _shipped_hyperparams(algo)
    text = read_text(path, f"--hyperparams {path}")
    return _read_hyperparams(text, str(path), algo)


def load_adversary_hyperparams() -> dict:
    """The PPO follower's hyperparameters (``baselines/hyperparams/ppo_adversary.yml``): one setting
    for every adversary, the one trained in alternation (``follower="adversarial"``) and the
    worst-case follower of the robustness evaluation."""
    return _shipped_hyperparams("ppo_adversary")
