"""The training state ``train --resume`` continues from: a folder written without pickles.

``policy.pt`` (the policy's ``state_dict``), ``optimizers.pt`` (the optimizers' state dicts and
SAC's ``log_ent_coef``), ``normalization.npz`` (``VecNormalize``'s running statistics) and
``state.json`` (:data:`TRAINING_FORMAT` version 2: the step count, the learning curve so far, the
run's identity and the checksums of the three other files).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import VecNormalize

from usv_envs import files

__all__ = ["TRAINING_FORMAT", "load_training_state", "save_training_state"]

TRAINING_FORMAT = "usv-stackelberg/sb3-training-state"
_STATS = ("obs_rms", "ret_rms")  # VecNormalize's running statistics (obs_rms exists only with norm_obs)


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
    with files.atomic_folder(folder) as tmp:
        torch.save(model.policy.state_dict(), tmp / "policy.pt")
        extra = {} if getattr(model, "log_ent_coef", None) is None else {"log_ent_coef": model.log_ent_coef.detach()}
        torch.save({**{k: o.state_dict() for k, o in _optimizers(model).items()}, **extra}, tmp / "optimizers.pt")
        stats = {}
        if isinstance(env, VecNormalize):
            for name in _STATS:
                rms = vars(env).get(name)
                if rms is not None:
                    stats.update({f"{name}_mean": rms.mean, f"{name}_var": rms.var, f"{name}_count": rms.count})
        np.savez(tmp / "normalization.npz", **stats)
        meta = {
            "format": TRAINING_FORMAT,
            "version": 2,
            "num_timesteps": int(model.num_timesteps),
            "eval_curve": [list(c) for c in curve],
            **identity,
        }
        meta = files.seal_files(tmp, ("policy.pt", "optimizers.pt", "normalization.npz"), meta)
        (tmp / "state.json").write_text(json.dumps(meta, indent=2, default=float) + "\n")


def _read_meta(folder: Path, identity: dict) -> dict:
    """The checked ``state.json`` (version 1 read as 2, every file's checksum verified); a run whose
    ``identity`` differs from the saved one is refused."""
    meta = files.load_json(folder / "state.json", "training state")
    legacy = isinstance(meta, dict) and meta.get("format") == TRAINING_FORMAT and meta.get("version") == 1
    meta = files.check_format(
        {**meta, "version": 2} if legacy else meta, folder, fmt=TRAINING_FORMAT, version=2, what="SB3 training state"
    )
    files.verify_files(folder, meta, legacy=legacy)
    for key, value in identity.items():
        if json.loads(json.dumps(meta.get(key), default=float)) != json.loads(json.dumps(value, default=float)):
            raise ValueError(f"--resume {folder}: it was trained with another {key} than this run's")
    return meta


def _restore_weights(folder: Path, model) -> dict:
    """Load the policy, the optimizers (and SAC's entropy coefficient) into ``model``; returns the saved
    normalization statistics. Any malformed content is one named error."""
    try:
        weights = files.load_torch(folder / "policy.pt")
        files.check_finite(weights, folder / "policy.pt")
        model.policy.load_state_dict(weights)
        saved = files.load_torch(folder / "optimizers.pt")
        for name, opt in _optimizers(model).items():
            opt.load_state_dict(saved[name])
        if "log_ent_coef" in saved:
            with torch.no_grad():
                model.log_ent_coef.copy_(saved["log_ent_coef"])
        with np.load(folder / "normalization.npz", allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except Exception as err:  # one named error for any malformed content
        raise ValueError(
            f"--resume {folder}: not a readable training state ({type(err).__name__}: {files.one_line(err)})"
        ) from None


def load_training_state(folder: str | Path, model, env, identity: dict) -> list:
    """Restore a :func:`save_training_state` folder into a freshly built ``model`` and its ``env``; returns
    the learning curve so far. A foreign, corrupt or mismatched folder is a clear error."""
    folder = Path(folder)
    meta = _read_meta(folder, identity)
    stats = _restore_weights(folder, model)
    if isinstance(env, VecNormalize) and stats:
        for name in _STATS:
            rms = vars(env).get(name)
            if rms is not None and f"{name}_mean" in stats:
                rms.mean, rms.var = stats[f"{name}_mean"], stats[f"{name}_var"]
                rms.count = float(stats[f"{name}_count"])
    model.num_timesteps = int(meta["num_timesteps"])
    if isinstance(model, SAC):  # an empty buffer: refill before the updates resume
        model.learning_starts = model.num_timesteps + model.learning_starts
    return list(meta.get("eval_curve") or [])
