"""Model-free leaders: Stable-Baselines3 PPO and SAC trained on ``USVStackelberg-v0``.

Training runs on the batched core (:class:`usv_envs.sb3.USVStackelbergSB3VecEnv`), with
SB3's own tools for normalization: actions are rescaled from ``[-1, 1]`` to the
physical limits by :class:`VecRescaleAction` (an SB3 ``VecEnvWrapper``; the env itself
keeps physical units) and observations and rewards by ``VecNormalize``.
Hyperparameters are YAML files in the rl-zoo3 format (``baselines/hyperparams/``).

Followers during training (``follower=``):

- ``"none"``: only the scenario's disturbances;
- a fixed policy ``f(obs) -> (n, 3)``, e.g. the worst-case follower of the linear-quadratic
  game (``stackelberg_irl.experiments.model_free.lq_worst_case_follower``, the CLI's
  ``--follower fixed``);
- ``"adversarial"``: a PPO follower trained in alternation with the leader (robust
  adversarial RL, Pinto et al. 2017), so the model-free side plays the game too.

A trained leader is saved as a folder: ``policy.pt`` (the policy's ``state_dict``, read
back with ``weights_only=True``), ``normalization.npz`` (the observation statistics,
read with ``allow_pickle=False``) and ``config.json`` (algorithm, hyperparameters,
scenario, seed, library versions). No pickle is ever loaded. :class:`SB3Leader`
implements the project's controller interface.
"""

from __future__ import annotations

import ast
import copy
import json
import platform
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import stable_baselines3
import torch
import yaml
from gymnasium import spaces
from numba import njit
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
from stable_baselines3.common.utils import LinearSchedule
from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor, VecNormalize

from usv_envs import __version__ as usv_version
from usv_envs.files import (
    atomic_folder,
    atomic_write_text,
    check_finite,
    check_format,
    load_json,
    load_torch,
    one_line,
    seal_files,
    verify_files,
)
from usv_envs.rollout import late_rmse, rollout, run_metrics
from usv_envs.sb3 import USVStackelbergSB3VecEnv
from usv_envs.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
from usv_envs.seeds import training_seed
from usv_envs.tracking import OBS_FRAMES, body_frame_observation
from usv_envs.validation import choice, number

__all__ = [
    "ALGORITHMS",
    "FOLLOWERS",
    "OWN_KEYS",
    "NormalizedPolicy",
    "ObsStats",
    "SB3Leader",
    "VecRescaleAction",
    "VecScaleReward",
    "algorithm",
    "build_model",
    "env_options",
    "export_zoo",
    "load_training_state",
    "save_training_state",
    "load_adversary_hyperparams",
    "load_hyperparams",
    "physical_box",
    "pretrained_path",
    "train_sb3",
    "wrap_env",
]

ENV_ID = "USVStackelberg-v0"
ALGORITHMS = ("ppo", "sac")
FOLLOWERS = ("none", "adversarial")  # or a fixed policy object (see train_sb3)
ADVERSARY_ENVS = 50_000  # a trained adversary's envs: env seeds from training_seed(seed, this)
FORMAT = "usv-stackelberg/sb3-leader"
# 3: config.json names the observation layout (obs_frame); 2: it carries the checksums of the folder's files
# (read as the world layout, or as its hyperparameters' env_kwargs say); 1: no checksums (loads with a warning)
FORMAT_VERSION = 3
_FILES = ("policy.pt", "normalization.npz")
OWN_KEYS = {
    "n_envs", "n_timesteps", "policy", "normalize", "max_episode_steps", "adversarial_rounds", "env_kwargs",
    "reward_scale",
}  # fmt: skip
# what env_kwargs may set (rl-zoo3's place)
ENV_KWARGS = ("control_period", "normalize_actions", "obs_dtype", "obs_frame")


def env_options(hp: dict) -> dict:
    """The env options of rl-zoo3 style hyperparameters (``env_kwargs``), checked: ``control_period`` (s,
    the agent acts every that often: a frame skip of the env, :func:`usv_envs.gym_env.frame_steps`),
    ``obs_dtype``, ``obs_frame`` (``world`` or ``body``: the policy sees
    :func:`usv_envs.tracking.body_frame_observation`; :class:`NormalizedPolicy` applies the same map to
    the raw observations it is given); ``normalize_actions`` is accepted for rl-zoo3's runs and is what training here
    always does (:class:`VecRescaleAction`)."""
    if "control_period" in hp:
        raise ValueError("hyperparameter control_period moved to env_kwargs (rl-zoo3's env options): "
                         "env_kwargs: {control_period: ...}")  # fmt: skip
    kw = hp.get("env_kwargs") or {}
    if not isinstance(kw, dict) or not set(kw) <= set(ENV_KWARGS):
        raise ValueError(f"hyperparameter env_kwargs must be a mapping with keys among {list(ENV_KWARGS)}, got {kw!r}")
    if "obs_frame" in kw:
        choice("hyperparameter env_kwargs.obs_frame", kw["obs_frame"], OBS_FRAMES)
    if kw.get("normalize_actions", True) is not True:
        raise ValueError(f"hyperparameter env_kwargs.normalize_actions must be true (training here always acts in "
                         f"[-1, 1]), got {kw['normalize_actions']!r}")  # fmt: skip
    return {k: v for k, v in kw.items() if k != "normalize_actions"}


def algorithm(name: str):
    """The SB3 class of ``ppo`` or ``sac``."""
    table = {"ppo": PPO, "sac": SAC}
    if name not in table:
        raise ValueError(f"algorithm must be one of {list(ALGORITHMS)}, got {name!r}")
    return table[name]


SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")  # rl-zoo3's "lin_X" schedules
ACTIVATIONS = {"ReLU", "Tanh"}  # the torch.nn activations policy_kwargs may name (those Float64Actor evaluates)
UNSUPPORTED = {  # rl-zoo3 keys train_sb3 cannot honour: one-line errors instead of silently ignoring them
    "env_wrapper": "its envs are the batched VecEnv with fixed wrappers",
    "vec_env_wrapper": "its VecEnv wrappers are fixed (action rescaling, monitor, VecNormalize)",
    "frame_stack": "the observation is a full state; use rl_zoo3.train for frame stacking",
    "callback": "it installs its own callbacks",
    "replay_buffer_class": "it uses SB3's default buffer",
    "replay_buffer_kwargs": "it uses SB3's default buffer",
    "noise_type": "action noise is not wired in; use rl_zoo3.train",
    "noise_std": "action noise is not wired in; use rl_zoo3.train",
}


def _literal(node, where: str):
    """A policy_kwargs value: a literal, a list/tuple/dict of them, ``dict(k=v, ...)``, or an activation
    ``nn.NAME`` (kept as the string ``"nn.NAME"``); anything else (a call, a name, an operator) is refused."""
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        return {kw.arg: _literal(kw.value, where) for kw in node.keywords if kw.arg is not None}
    if isinstance(node, ast.Dict):
        return {_literal(k, where): _literal(v, where) for k, v in zip(node.keys, node.values)}
    if isinstance(node, (ast.List, ast.Tuple)):
        return [_literal(e, where) for e in node.elts]
    if isinstance(node, ast.Attribute) and node.attr in ACTIVATIONS:
        base = ast.unparse(node.value)
        if base in ("nn", "th.nn", "torch.nn"):
            return f"nn.{node.attr}"
    try:
        return ast.literal_eval(node)
    except ValueError:
        raise ValueError(
            f"{where}: {ast.unparse(node)!r} is not a literal or nn.{{{','.join(sorted(ACTIVATIONS))}}} "
            f"(policy_kwargs strings are parsed, never eval'ed)"
        ) from None


def _zoo_conventions(hp: dict, source: str) -> dict:
    """rl-zoo3's forms, read safely: ``policy_kwargs`` and ``normalize`` as Python-literal strings
    (parsed with :mod:`ast`, never ``eval``'ed), ``lin_X`` schedules (checked here, built by
    :func:`build_model`); keys train_sb3 cannot honour are named errors."""
    for key, why in UNSUPPORTED.items():
        if key in hp:
            raise ValueError(f"{source}: hyperparameter {key} is not supported by train ppo|sac ({why})")
    for key in ("policy_kwargs", "normalize"):
        value = hp.get(key)
        if isinstance(value, str):
            try:
                tree = ast.parse(value, mode="eval").body
            except SyntaxError:
                raise ValueError(f"{source}: {key} {value!r} is not a Python literal") from None
            hp[key] = _literal(tree, f"{source}: {key}")
    if "normalize" in hp:
        _normalize_options(hp["normalize"])  # checked now, before any training starts
    if "reward_scale" in hp:
        hp["reward_scale"] = number(f"{source}: hyperparameter reward_scale", hp["reward_scale"], positive=True)
    if "policy_kwargs" in hp and not isinstance(hp["policy_kwargs"], dict):
        raise ValueError(f"{source}: policy_kwargs must be a mapping (YAML, or a dict(...) string), "
                         f"got {hp['policy_kwargs']!r}")  # fmt: skip
    for key in SCHEDULED:
        value = hp.get(key)
        if isinstance(value, str):
            kind, _, start = value.partition("_")
            try:
                ok = kind == "lin" and float(start) > 0
            except ValueError:
                ok = False
            if not ok:
                raise ValueError(f"{source}: {key} {value!r} must be a number or rl-zoo3's linear schedule 'lin_X'")
    return hp


def _read_hyperparams(text: str, source: str) -> dict:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(f"{source}: not valid YAML ({err})") from None
    if not isinstance(data, dict) or ENV_ID not in data or not isinstance(data[ENV_ID], dict):
        raise ValueError(f"{source}: expected a mapping with a {ENV_ID!r} entry (rl-zoo3 format)")
    return _zoo_conventions(dict(data[ENV_ID]), source)


def _sb3_kwargs(hp: dict) -> dict:
    """The SB3 constructor's keyword arguments from checked hyperparameters: schedules and activation
    classes built, this project's own keys removed (a deep copy: SB3 edits policy_kwargs in place)."""
    kwargs = copy.deepcopy({k: v for k, v in hp.items() if k not in OWN_KEYS})
    for key in SCHEDULED:
        if isinstance(kwargs.get(key), str):  # "lin_X": X at the start, 0 at the end (rl-zoo3's linear schedule)
            kwargs[key] = LinearSchedule(float(kwargs[key].partition("_")[2]), 0.0, 1.0)
    pk = kwargs.get("policy_kwargs")
    if isinstance(pk, dict) and isinstance(pk.get("activation_fn"), str):
        pk["activation_fn"] = getattr(torch.nn, pk["activation_fn"].removeprefix("nn."))
    return kwargs


def _shipped_hyperparams(name: str) -> dict:
    text = resources.files("baselines").joinpath("hyperparams", f"{name}.yml").read_text()
    return _read_hyperparams(text, f"baselines/hyperparams/{name}.yml")


def load_hyperparams(algo: str, path: str | Path | None = None) -> dict:
    """The ``USVStackelberg-v0`` entry of an rl-zoo3 style YAML file (default: the shipped one)."""
    algorithm(algo)
    if path is None:
        return _shipped_hyperparams(algo)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"--hyperparams {path}: cannot read it ({getattr(err, 'strerror', None) or err})") from None
    return _read_hyperparams(text, str(path))


def load_adversary_hyperparams() -> dict:
    """The PPO follower's hyperparameters (``baselines/hyperparams/ppo_adversary.yml``): one setting
    for every adversary, the one trained in alternation (``follower="adversarial"``) and the
    worst-case follower of the robustness evaluation."""
    return _shipped_hyperparams("ppo_adversary")


class VecScaleReward(VecEnvWrapper):
    """Rewards times a constant ``scale`` (the hyperparameter ``reward_scale``): the game's ``-r2 dt`` in
    other units, the same optimum; the episode statistics ``VecMonitor`` logs below it stay physical."""

    def __init__(self, venv, scale: float) -> None:
        super().__init__(venv)
        self.scale = number("VecScaleReward.scale", scale, positive=True)

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, reward, done, infos = self.venv.step_wait()
        return obs, (np.asarray(reward, dtype=np.float64) * self.scale).astype(np.float32), done, infos


class VecRescaleAction(VecEnvWrapper):
    """Expose ``Box(-1, 1)`` actions and rescale them to the wrapped env's physical box."""

    def __init__(self, venv) -> None:
        self.low = np.asarray(venv.action_space.low, dtype=np.float64)
        self.high = np.asarray(venv.action_space.high, dtype=np.float64)
        box = spaces.Box(-1.0, 1.0, shape=venv.action_space.shape, dtype=np.float32)
        super().__init__(venv, action_space=box)

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions, dtype=np.float64)
        self.venv.step_async(self.low + 0.5 * (a + 1.0) * (self.high - self.low))

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


class ObsStats:
    """Saved observation statistics, applied like ``VecNormalize.normalize_obs``."""

    def __init__(self, mean, var, clip_obs: float, epsilon: float) -> None:
        self.mean = np.asarray(mean, dtype=np.float64)
        self.var = np.asarray(var, dtype=np.float64)
        self.clip_obs, self.epsilon = float(clip_obs), float(epsilon)
        self._std = np.sqrt(self.var + self.epsilon)  # the same numbers as computing it per call

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        z = (obs - self.mean) / self._std
        return np.clip(z, -self.clip_obs, self.clip_obs)

    @classmethod
    def of(cls, venv) -> ObsStats | None:
        """A frozen copy of a ``VecNormalize``'s statistics (None without normalization)."""
        if not isinstance(venv, VecNormalize) or not venv.norm_obs:
            return None
        return cls(venv.obs_rms.mean.copy(), venv.obs_rms.var.copy(), venv.clip_obs, venv.epsilon)


@njit(cache=True)
def _dense(x, W, b):
    """``x W' + b`` row by row, each dot product summed in input order (compiled: the same numbers for a
    row whatever the batch size)."""
    B, n = x.shape
    m = W.shape[0]
    out = np.empty((B, m))
    for r in range(B):
        for j in range(m):
            acc = 0.0
            for i in range(n):
                acc += x[r, i] * W[j, i]
            out[r, j] = acc + b[j]
    return out


class Float64Actor:
    """The deterministic action of a trained SB3 policy, evaluated in float64.

    PPO (``ActorCriticPolicy``): the mean ``action_net(policy_net(obs))``; SAC (its ``Actor``):
    ``tanh(mu(latent_pi(obs)))``. Each linear layer is a compiled loop (:func:`_dense`) that sums
    every dot product in input order, so every row of a batch gets the numbers it gets alone:
    torch's float32 kernels depend on the batch size (measured: a 3 s closed loop drifted 2.5e-5
    relative between a batch of three and one run), which would make a batched evaluation
    differ from per-seed runs.
    """

    def __init__(self, layers: list, squash: bool) -> None:
        self.layers = layers  # ("linear", W, b) | ("tanh",) | ("relu",)
        self.squash = squash

    @classmethod
    def of(cls, policy) -> Float64Actor:
        import torch.nn as nn

        if hasattr(policy, "actor") and hasattr(policy.actor, "mu"):  # SAC
            seq, head, squash = list(policy.actor.latent_pi), policy.actor.mu, True
        elif hasattr(policy, "mlp_extractor") and hasattr(policy, "action_net"):  # PPO
            seq, head, squash = list(policy.mlp_extractor.policy_net), policy.action_net, False
        else:
            raise ValueError(f"unsupported SB3 policy {type(policy).__name__} (expected PPO's or SAC's MlpPolicy)")
        layers = []
        for m in [*seq, head]:
            if isinstance(m, nn.Linear):
                layers.append(("linear", m.weight.detach().double().numpy().copy(), m.bias.detach().double().numpy()))
            elif isinstance(m, (nn.Tanh, nn.ReLU)):
                layers.append((type(m).__name__.lower(),))
            else:
                raise ValueError(f"unsupported layer {type(m).__name__} in the SB3 policy")
        return cls(layers, squash)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=np.float64)
        for layer in self.layers:
            if layer[0] == "linear":
                x = _dense(x, layer[1], layer[2])
            elif layer[0] == "tanh":
                x = np.tanh(x)
            else:
                x = np.maximum(x, 0.0)
        return np.tanh(x) if self.squash else x


class NormalizedPolicy:
    """A trained SB3 policy as a map from physical observations to physical forces (batched or not).

    ``normalizer`` is an :class:`ObsStats`, a live ``VecNormalize`` (while training) or None.
    ``float64``: evaluate the actor with :class:`Float64Actor` (a frozen policy: a loaded leader),
    else with SB3's ``predict`` (float32 torch; while training, as the weights change).
    ``obs_frame``: the observation layout the policy was trained on; it is always given the raw
    (``world``) observation and maps it to ``body`` itself (:func:`body_frame_observation`).
    """

    def __init__(self, policy, low, high, normalizer=None, float64: bool = False, obs_frame: str = "world") -> None:
        self.policy = policy
        self.low, self.high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        self.normalizer = normalizer
        self.actor = Float64Actor.of(policy) if float64 else None
        self.obs_frame = choice("obs_frame", obs_frame, OBS_FRAMES)

    @classmethod
    def from_training(cls, model, venv, live: bool = True) -> NormalizedPolicy:
        """Bind ``model.policy`` to a training env: its action box, its observation layout and its live
        ``VecNormalize`` (``live=False``: a snapshot of the statistics, :meth:`ObsStats.of`), if any."""
        norm = (venv if isinstance(venv, VecNormalize) else None) if live else ObsStats.of(venv)
        return cls(model.policy, *physical_box(venv), norm, obs_frame=training_obs_frame(venv))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if self.obs_frame == "body":
            batch = body_frame_observation(batch)
        if self.normalizer is not None:
            batch = self.normalizer.normalize_obs(batch)
        if self.actor is not None:
            a = self.actor(batch)
        else:
            a, _ = self.policy.predict(batch.astype(np.float32), deterministic=True)
        a = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
        phys = self.low + 0.5 * (a + 1.0) * (self.high - self.low)
        return phys[0] if single else phys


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


def _wrapped(venv, cls):
    """The ``cls`` instance inside ``venv``'s wrappers (``venv`` itself included)."""
    v = venv
    while not isinstance(v, cls):
        if not hasattr(v, "venv"):
            raise ValueError(f"{type(venv).__name__}: no {cls.__name__} inside its wrappers")
        v = v.venv
    return v


def physical_box(venv):
    """``(low, high)`` of the physical action box behind a :class:`VecRescaleAction` in ``venv``'s wrappers."""
    v = _wrapped(venv, VecRescaleAction)
    return v.low, v.high


def training_obs_frame(venv) -> str:
    """The ``obs_frame`` of the :class:`USVStackelbergSB3VecEnv` inside ``venv``'s wrappers (the layout a policy
    trained in it sees)."""
    return _wrapped(venv, USVStackelbergSB3VecEnv).obs_frame


class _Slot:
    """A callable whose target can be swapped while an env holds it (alternating training)."""

    def __init__(self, fn: Callable | None = None) -> None:
        self.fn = fn

    def __call__(self, obs):
        return np.zeros((len(obs), 3)) if self.fn is None else self.fn(obs)


def _versions() -> dict:
    return {
        "python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__,
        "stable_baselines3": stable_baselines3.__version__, "gymnasium": gymnasium.__version__,
        "usv_stackelberg": usv_version,
    }  # fmt: skip


def _build_policy(algo: str, policy_name: str, policy_kwargs: dict):
    cls = algorithm(algo)
    obs_space = spaces.Box(-np.inf, np.inf, shape=(14,), dtype=np.float64)
    act_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    policy_cls = cls.policy_aliases[policy_name]
    kwargs = _sb3_kwargs({"policy_kwargs": policy_kwargs})["policy_kwargs"]  # activation names -> torch.nn classes
    return policy_cls(obs_space, act_space, lambda _: 0.0, **kwargs)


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
            norm = {} if stats is None else {
                "mean": stats.mean, "var": stats.var, "clip_obs": stats.clip_obs, "epsilon": stats.epsilon,
            }  # fmt: skip
            np.savez(tmp / "normalization.npz", low=p.low, high=p.high, **norm)
            meta = {"format": FORMAT, "version": FORMAT_VERSION, **self.config, "obs_frame": p.obs_frame,
                    "versions": _versions()}  # fmt: skip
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
        meta = check_format({**raw, "version": FORMAT_VERSION} if older else raw, path, FORMAT, FORMAT_VERSION,
                            f"{FORMAT} folder's")  # fmt: skip
        # every file's checksum before anything is unpacked (over the record as written, its version included)
        verify_files(path, raw, legacy=raw.get("version") == 1)
        try:
            policy = _build_policy(meta["algo"], meta["hyperparams"].get("policy", "MlpPolicy"),
                                   dict(meta["hyperparams"].get("policy_kwargs", {})))  # fmt: skip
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
        stats = None
        if "mean" in norm:
            stats = ObsStats(norm["mean"], norm["var"], float(norm["clip_obs"]), float(norm["epsilon"]))
        trained = (meta["hyperparams"].get("env_kwargs") or {}).get("obs_frame", "world")
        frame = trained if older else meta.get("obs_frame")
        if frame != trained:
            raise ValueError(f"{path}: config.json's obs_frame {frame!r} is not the one its hyperparameters trained "
                             f"with (env_kwargs.obs_frame {trained!r})")  # fmt: skip
        np_policy = NormalizedPolicy(policy, norm["low"], norm["high"], stats, float64=True, obs_frame=frame)
        sc = load_scenario(meta["scenario"] if scenario is None else scenario)
        return cls(meta["algo"], np_policy, {k: v for k, v in meta.items() if k not in ("format", "version")}, sc)


def _normalize_options(value) -> dict:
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
    raise ValueError(f"hyperparameter normalize must be true, false or {{norm_obs: bool, norm_reward: bool}}, "
                     f"got {value!r}")  # fmt: skip


def _eval_rmse(model, env, sc, seed: int) -> float:
    """Position RMSE after 10 s (over the run if shorter) of one deterministic episode of the policy."""
    policy = NormalizedPolicy.from_training(model, env, live=False)
    return late_rmse(run_metrics(rollout(policy, sc, seed=seed)))


def wrap_env(venv, hp: dict):
    """The wrappers every SB3 agent here trains in: actions in ``[-1, 1]`` (:class:`VecRescaleAction`),
    episode statistics (``VecMonitor``), a constant reward scale (:class:`VecScaleReward`, the
    hyperparameter ``reward_scale``, if given) and ``VecNormalize`` as the hyperparameter ``normalize`` says."""
    env = VecMonitor(VecRescaleAction(venv))  # episode return and length (physical) in TensorBoard
    norm = _normalize_options(hp.get("normalize", True))
    if "reward_scale" in hp:
        scale = number("hyperparameter reward_scale", hp["reward_scale"], positive=True)
        if norm["norm_reward"] and scale != 1.0:  # VecNormalize divides by a running return std: the scale cancels
            raise ValueError("hyperparameter reward_scale has no effect with normalize's norm_reward (VecNormalize "
                             "rescales the reward itself); set normalize: "
                             "{norm_obs: true, norm_reward: false}")  # fmt: skip
        env = VecScaleReward(env, scale) if scale != 1.0 else env
    if norm["norm_obs"] or norm["norm_reward"]:
        env = VecNormalize(env, gamma=float(hp.get("gamma", 0.99)), **norm)
    return env


def build_model(algo: str, env, hp: dict, seed: int, tensorboard_log: str | None = None, env_seed: int | None = None):
    """An SB3 ``algo`` model on ``env`` from rl-zoo3 style hyperparameters (this project's own keys removed).
    SB3 seeds the env with the model's ``seed`` when it builds the model (``set_random_seed`` calls
    ``env.seed(seed)``, so env ``i`` would start on episode ``seed + i``, an evaluation seed); ``env_seed``
    seeds it again afterwards: env ``i`` starts on episode ``env_seed + i`` (the training seeds of
    :func:`usv_envs.seeds.training_seed`)."""
    cls = algorithm(algo)
    kwargs = _sb3_kwargs(hp)
    try:
        model = cls(hp.get("policy", "MlpPolicy"), env, seed=seed, device="cpu", tensorboard_log=tensorboard_log,
                    verbose=0, **kwargs)  # fmt: skip
    except TypeError as err:
        raise ValueError(f"hyperparameters for {algo}: {err}") from None
    if env_seed is not None:
        model.get_env().seed(env_seed)
    return model


def train_sb3(
    algo: str,
    scenario: str | Scenario | dict = "paper",
    seed: int = 0,
    steps: int | None = None,
    out: str | Path = "runs/sb3",
    follower: str | Callable = "none",
    hyperparams: dict | None = None,
    checkpoint_every: int = 50_000,
    on_steps: Callable[[int], Any] | None = None,
    eval_every: int = 0,
    on_eval: Callable[[int, float], Any] | None = None,
    resume: str | Path | None = None,
) -> SB3Leader:
    """Train a PPO or SAC leader; writes ``out/model/``, checkpoints and TensorBoard logs.

    ``follower``: ``"none"``, ``"adversarial"`` (a PPO follower trained in alternation, with
    :func:`load_adversary_hyperparams`) or a fixed batched policy ``f(obs) -> (n, 3)`` (its
    ``name`` attribute, default ``"fixed"``, is recorded).

    The training envs run on env seeds ``usv_envs.seeds.training_seed(seed, i)`` (and from
    ``training_seed(seed, 50_000)`` for an adversary's envs; each env's later episodes continue its
    generator), never on an evaluation seed below 1,000,000.

    ``eval_every > 0``: every that many env steps the current policy runs one deterministic
    episode of the training scenario on env seed ``seed`` (held out: no training env uses it); the
    learning curve ``[(steps, position RMSE after 10 s or over the run)]`` is saved in the model's ``config.json`` as
    ``eval_curve`` (the sample-efficiency measure of the benchmark).

    ``on_steps(n)`` is called as training advances by ``n`` env steps (a progress bar), and
    ``on_eval(steps, rmse)`` after each evaluation (a sweep's intermediate report).

    Every ``checkpoint_every`` steps (and at the end) ``out/checkpoints/last/`` is written atomically in an
    unpickle-free form (:func:`save_training_state`): the policy, its optimizers' states, SAC's entropy
    coefficient, the VecNormalize statistics and the step count. ``resume`` (such a folder) continues
    from there to ``steps`` in all: the same weights, optimizer moments and normalization, with fresh
    episodes (the envs restart) and, for SAC, an empty replay buffer that refills for ``learning_starts``
    steps before the updates go on; so a resumed run is a continuation, not bit-identical to an
    uninterrupted one. The settings must be the checkpoint's (seed, scenario, hyperparameters, follower).
    ``env_kwargs: {control_period: s}`` trains with the env's frame skip (the agent acts every
    ``control_period``, the simulator still steps every ``dt``; the adversary's envs alike);
    evaluations run on ``scenario`` itself, the policy acting every ``dt`` (a state feedback).
    """
    algorithm(algo)
    fixed = follower if callable(follower) else None
    if fixed is None and follower not in FOLLOWERS:
        raise ValueError(f"follower must be one of {list(FOLLOWERS)} or a policy f(obs) -> (n, 3), got {follower!r}")
    follower_name = getattr(fixed, "name", "fixed") if fixed is not None else follower
    target = load_scenario(scenario)
    hp = dict(load_hyperparams(algo) if hyperparams is None else hyperparams)
    sc, options = target, env_options(hp)
    n_envs = int(hp.get("n_envs", 1))
    total = int(steps if steps is not None else hp.get("n_timesteps", 100_000))
    if total < 1:
        raise ValueError(f"steps must be >= 1, got {total}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    def make_env(agent: str, other: Callable | None, env_hp: dict):
        base = USVStackelbergSB3VecEnv(
            n_envs, sc, agent=agent, max_episode_steps=hp.get("max_episode_steps"), **options,
            **({"follower": other} if agent == "leader" else {"leader": other}),
        )  # fmt: skip
        base.seed(training_seed(seed, 0 if agent == "leader" else ADVERSARY_ENVS))  # env i: that + i
        return wrap_env(base, env_hp)

    follower_slot = _Slot(fixed)
    env = make_env("leader", follower_slot, hp)
    tensorboard = str(out / "tensorboard")
    model = build_model(algo, env, hp, seed, tensorboard, env_seed=training_seed(seed, 0))
    identity = {"algo": algo, "seed": seed, "scenario": target.config, "hyperparams": hp, "follower": follower_name}
    if resume is not None:
        if follower == "adversarial":
            raise ValueError("train --resume: a run with an adversarial follower cannot be resumed (its adversary "
                             "is not checkpointed)")  # fmt: skip
        curve_saved = load_training_state(resume, model, env, identity)
        if model.num_timesteps >= total:
            raise ValueError(f"--resume {resume}: the checkpoint is at {model.num_timesteps} steps, not below the "
                             f"{total} asked for")  # fmt: skip

    curve: list[tuple[int, float]] = [] if resume is None else [tuple(c) for c in curve_saved]

    last = out / "checkpoints" / "last"

    class Progress(BaseCallback):
        def _on_step(self) -> bool:
            if on_steps is not None:
                on_steps(self.training_env.num_envs)
            if self.num_timesteps // max(1, checkpoint_every) > getattr(self, "_saved", 0):
                self._saved = self.num_timesteps // max(1, checkpoint_every)
                save_training_state(last, model, env, identity, curve)
            if eval_every and self.num_timesteps // eval_every > len(curve):
                curve.append((int(self.num_timesteps), _eval_rmse(model, env, target, seed)))
                self.logger.record("eval/position_rmse_after_10s_m", curve[-1][1])  # the curve in TensorBoard too
                if on_eval is not None:
                    on_eval(*curve[-1])
            return True

    ckpt = CheckpointCallback(  # SB3 zips, with the VecNormalize statistics beside them
        max(1, checkpoint_every // n_envs),
        str(out / "checkpoints"),
        name_prefix=f"{algo}_leader",
        save_vecnormalize=True,
    )
    run_name = f"{sc.name}__{algo}__{seed}"
    if follower != "adversarial":
        model.learn(total - model.num_timesteps, callback=CallbackList([ckpt, Progress()]), tb_log_name=run_name,
                    reset_num_timesteps=resume is None)  # fmt: skip
        save_training_state(last, model, env, identity, curve)
    else:
        rounds = int(hp.get("adversarial_rounds", 4))
        leader_slot = _Slot()
        adversary_hp = load_adversary_hyperparams()
        adv_env = make_env("follower", leader_slot, adversary_hp)
        adversary = build_model("ppo", adv_env, adversary_hp, seed + 1, tensorboard,
                                env_seed=training_seed(seed, ADVERSARY_ENVS))  # fmt: skip
        per_round = max(1, total // rounds)
        for r in range(rounds):
            follower_slot.fn = NormalizedPolicy.from_training(adversary, adv_env) if r else None
            model.learn(per_round, callback=CallbackList([ckpt, Progress()]), tb_log_name=run_name,
                        reset_num_timesteps=False)  # fmt: skip
            leader_slot.fn = NormalizedPolicy.from_training(model, env)
            adversary.learn(per_round, tb_log_name=run_name + "__adversary", reset_num_timesteps=False)
        follower_slot.fn = NormalizedPolicy.from_training(adversary, adv_env)
    policy = NormalizedPolicy.from_training(model, env, live=False)
    config = {
        "algo": algo, "scenario": target.config, "training_scenario": sc.config, "seed": seed, "steps": total,
        "follower": follower_name, "hyperparams": hp, "torch_threads": torch.get_num_threads(),
    }  # fmt: skip
    if eval_every:
        config["eval_curve"] = curve
    leader = SB3Leader(algo, policy, config, sc)
    leader.save(out / "model")
    export_zoo(model, env, algo, hp, target, options, seed, out / "zoo")
    return SB3Leader.load(out / "model")


TRAINING_FORMAT = "usv-stackelberg/sb3-training-state"


def _optimizers(model) -> dict:
    """The model's optimizers by name (PPO: the policy's; SAC: actor, critic and the entropy coefficient's)."""
    if isinstance(model, SAC):
        opts = {"actor": model.actor.optimizer, "critic": model.critic.optimizer}
        if model.ent_coef_optimizer is not None:
            opts["ent_coef"] = model.ent_coef_optimizer
        return opts
    return {"policy": model.policy.optimizer}


def save_training_state(folder: str | Path, model, env, identity: dict, curve=()) -> None:
    """What ``train --resume`` needs, unpickle-free, written atomically: ``policy.pt`` (the policy's
    state_dict), ``optimizers.pt`` (their state_dicts, SAC's ``log_ent_coef``), ``normalization.npz``
    (VecNormalize's running statistics) and ``state.json`` (step count, learning curve so far and the
    run's identity)."""
    with atomic_folder(folder) as tmp:
        torch.save(model.policy.state_dict(), tmp / "policy.pt")
        extra = {} if getattr(model, "log_ent_coef", None) is None else {"log_ent_coef": model.log_ent_coef.detach()}
        torch.save({**{k: o.state_dict() for k, o in _optimizers(model).items()}, **extra}, tmp / "optimizers.pt")
        stats = {}
        if isinstance(env, VecNormalize):
            for name in ("obs_rms", "ret_rms"):  # obs_rms exists only with norm_obs
                rms = vars(env).get(name)
                if rms is not None:
                    stats.update({f"{name}_mean": rms.mean, f"{name}_var": rms.var, f"{name}_count": rms.count})
        np.savez(tmp / "normalization.npz", **stats)
        meta = {"format": TRAINING_FORMAT, "version": 2, "num_timesteps": int(model.num_timesteps),
                "eval_curve": [list(c) for c in curve], **identity}  # fmt: skip
        meta = seal_files(tmp, ("policy.pt", "optimizers.pt", "normalization.npz"), meta)
        (tmp / "state.json").write_text(json.dumps(meta, indent=2, default=float) + "\n")


def load_training_state(folder: str | Path, model, env, identity: dict) -> list:
    """Restore a :func:`save_training_state` folder into a freshly built ``model`` and its ``env``; returns
    the learning curve so far. A foreign, corrupt or mismatched folder is a clear error."""
    folder = Path(folder)
    meta = load_json(folder / "state.json", "training state")
    legacy = isinstance(meta, dict) and meta.get("format") == TRAINING_FORMAT and meta.get("version") == 1
    meta = check_format({**meta, "version": 2} if legacy else meta, folder, TRAINING_FORMAT, 2, "SB3 training state")
    verify_files(folder, meta, legacy=legacy)
    for key, value in identity.items():
        if json.loads(json.dumps(meta.get(key), default=float)) != json.loads(json.dumps(value, default=float)):
            raise ValueError(f"--resume {folder}: it was trained with another {key} than this run's")
    try:
        weights = load_torch(folder / "policy.pt")
        check_finite(weights, folder / "policy.pt")
        model.policy.load_state_dict(weights)
        saved = load_torch(folder / "optimizers.pt")
        for name, opt in _optimizers(model).items():
            opt.load_state_dict(saved[name])
        if "log_ent_coef" in saved:
            with torch.no_grad():
                model.log_ent_coef.copy_(saved["log_ent_coef"])
        with np.load(folder / "normalization.npz", allow_pickle=False) as z:
            stats = {k: z[k] for k in z.files}
    except Exception as err:  # one named error for any malformed content
        raise ValueError(
            f"--resume {folder}: not a readable training state ({type(err).__name__}: {one_line(err)})"
        ) from None
    if isinstance(env, VecNormalize) and stats:
        for name in ("obs_rms", "ret_rms"):
            rms = vars(env).get(name)
            if rms is not None and f"{name}_mean" in stats:
                rms.mean, rms.var = stats[f"{name}_mean"], stats[f"{name}_var"]
                rms.count = float(stats[f"{name}_count"])
    model.num_timesteps = int(meta["num_timesteps"])
    if isinstance(model, SAC):  # an empty buffer: refill before the updates resume
        model.learning_starts = model.num_timesteps + model.learning_starts
    return list(meta.get("eval_curve") or [])


def export_zoo(model, env, algo: str, hp: dict, scenario: Scenario, options: dict, seed: int, folder: Path) -> Path:
    """The trained model in rl-zoo3's layout, for SB3's and rl-zoo3's own tools: ``FOLDER/ALGO/ENV_1/ENV.zip``
    (``PPO.load``/``SAC.load``), ``ENV_1/ENV/config.yml`` and ``args.yml`` (plain YAML: the hyperparameters
    and the env's kwargs, the scenario and the actions in [-1, 1] included) and ``vecnormalize.pkl``
    (``VecNormalize.load``) where observations are normalized. ``python -m rl_zoo3.enjoy --algo ALGO
    --env USVStackelberg-v0 -f FOLDER --exp-id 1`` plays it. These files hold pickles (SB3's format):
    this project never loads them; its own loader reads ``model/``."""
    run = Path(folder) / algo / f"{ENV_ID}_1"
    stats = run / ENV_ID
    stats.mkdir(parents=True, exist_ok=True)
    model.save(run / f"{ENV_ID}.zip")
    env_kwargs = {"scenario": scenario.config, **options, "normalize_actions": True}
    config = {**{k: v for k, v in hp.items() if k != "env_kwargs"}, "env_kwargs": env_kwargs}
    atomic_write_text(stats / "config.yml", yaml.safe_dump(config, sort_keys=True))
    atomic_write_text(stats / "args.yml", yaml.safe_dump({"algo": algo, "env": ENV_ID, "seed": seed,
                                                          "env_kwargs": env_kwargs}, sort_keys=True))  # fmt: skip
    if isinstance(env, VecNormalize):
        env.save(str(stats / "vecnormalize.pkl"))
    return run
