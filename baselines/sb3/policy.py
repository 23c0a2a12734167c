"""A trained SB3 policy as a plain map from physical observations to physical forces.

:class:`NormalizedPolicy` does what SB3 does around its network (observation frame, the saved
``VecNormalize`` statistics :class:`ObsStats`, the action box); a loaded (frozen) policy evaluates
its actor in float64 with :class:`Float64Actor`, so a batched evaluation gives each row the numbers
it gets alone. :func:`policy_shapes`: the parameter shapes of a saved policy's architecture, checked against
the hyperparameter schema's limits, so that a saved folder's tensors are compared with them before any
network is built.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from stable_baselines3.common.vec_env import VecNormalize

from usv_envs.tracking import OBS_FRAMES, body_frame_observation
from usv_envs.validation import choice

from .architecture import architecture_shapes
from .wrappers import physical_box, training_obs_frame

__all__ = ["Float64Actor", "NormalizedPolicy", "ObsStats", "policy_shapes"]


def policy_shapes(algo: str, hyperparams: dict, source: str = "config.json") -> dict:
    """``{name: shape}`` of the state dict of SB3's ``MlpPolicy`` for ``algo`` built with ``hyperparams``'
    ``policy_kwargs`` and ``use_sde``, after checking both by the schema training checks them by
    (:func:`~baselines.sb3.hyperparams_schema.check_entry`: only the keys the saved leader honours, at most
    ``MAX_LAYERS`` layers of ``MAX_LAYER_WIDTH`` units, a known activation, ``MAX_N_CRITICS`` critics), so a
    folder's tensors are compared with them before anything is built. Computed, not built: arithmetic only.
    Raises a one-line ``ValueError`` starting with ``source`` for anything else."""
    from .hyperparams_schema import check_entry

    entry = {k: hyperparams[k] for k in ("policy_kwargs", "use_sde") if k in hyperparams}
    kwargs = dict(check_entry(algo, entry, source).get("policy_kwargs") or {})
    return architecture_shapes(algo, kwargs, bool(entry.get("use_sde")))


class ObsStats:
    """Saved observation statistics, applied like ``VecNormalize.normalize_obs``:
    ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``."""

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
        low, high = physical_box(venv)
        return cls(model.policy, low, high, norm, obs_frame=training_obs_frame(venv))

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
