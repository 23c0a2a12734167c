"""The training state ``train --resume`` continues from: a folder written without pickles.

``policy.pt`` (the policy's ``state_dict``), ``optimizers.pt`` (the optimizers' state dicts and
SAC's ``log_ent_coef``), ``normalization.npz`` (``VecNormalize``'s running statistics) and
``state.json`` (:data:`TRAINING_FORMAT` version 2: the step count, the learning curve so far, the
run's identity and the checksums of the three other files). It is read as a model folder is
(:mod:`usv_envs.reading`: regular files of bounded sizes, every checksum verified before anything is
unpacked); a version-1 state (no checksums) is refused, and rewritten only by :func:`upgrade_training_state`
(``usv-stackelberg upgrade-model``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.vec_env import VecNormalize

from usv_envs import files, reading

__all__ = ["TRAINING_FORMAT", "load_training_state", "save_training_state", "upgrade_training_state"]

TRAINING_FORMAT = "usv-stackelberg/sb3-training-state"
_STATS = ("obs_rms", "ret_rms")  # VecNormalize's running statistics (obs_rms exists only with norm_obs)
_CAPS = {
    "policy.pt": reading.MAX_MODEL_BYTES,
    "optimizers.pt": reading.MAX_MODEL_BYTES,
    "normalization.npz": reading.MAX_ARRAYS_BYTES,
}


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


def _read_meta(folder: Path, upgrading: bool = False) -> tuple[dict, dict]:
    """The checked ``state.json`` (a version-1 one refused unless ``upgrading``) and the files' bytes, their
    checksums verified (version 2)."""
    if not (folder / "state.json").exists() and not (folder / "state.json").is_symlink():
        raise ValueError(f"--resume {folder}: no state.json (not a training state folder)")
    reading.read_folder(folder, {})  # every entry a regular file
    raw = reading.read_capped(folder / "state.json", reading.MAX_JSON_BYTES, "training state")
    meta = reading.parse_json(raw, folder / "state.json", "training state")
    version = reading.format_version(meta, TRAINING_FORMAT)
    if version == 1 and not upgrading:
        raise reading.old_version(folder, "SB3 training state", 1)
    old = version == 1
    files.check_format({**meta, "version": 2} if old else meta, folder, TRAINING_FORMAT, 2, "SB3 training state")
    data = reading.read_folder(folder, _CAPS)
    if not old:
        files.verify_files(folder, meta, data)
    return meta, data


def _check_identity(folder: Path, meta: dict, identity: dict) -> None:
    """A run whose ``identity`` differs from the saved one is refused."""
    for key, value in identity.items():
        if json.loads(json.dumps(meta.get(key), default=float)) != json.loads(json.dumps(value, default=float)):
            raise ValueError(f"--resume {folder}: it was trained with another {key} than this run's")


def _restore_weights(folder: Path, data: dict, model) -> dict:
    """Load the policy, the optimizers (and SAC's entropy coefficient) into ``model`` (``None``: only read
    and check them); returns the saved normalization statistics. Any malformed content is one named error."""
    with reading.named_errors(folder, "training state"):
        weights = reading.load_torch_bytes(data["policy.pt"], folder / "policy.pt")
        if not isinstance(weights, dict) or not all(isinstance(v, torch.Tensor) for v in weights.values()):
            raise ValueError(f"{folder / 'policy.pt'}: not a state dict of tensors")
        files.check_finite(weights, folder / "policy.pt")
        saved = reading.load_torch_bytes(data["optimizers.pt"], folder / "optimizers.pt")
        if not isinstance(saved, dict) or not all(isinstance(v, (dict, torch.Tensor)) for v in saved.values()):
            raise ValueError(f"{folder / 'optimizers.pt'}: not the optimizers' state dicts")
        files.check_finite(saved, folder / "optimizers.pt")
        stats = reading.load_arrays_bytes(data["normalization.npz"], folder / "normalization.npz")
        if model is not None:
            model.policy.load_state_dict(weights)
            for name, opt in _optimizers(model).items():
                opt.load_state_dict(saved[name])
            if "log_ent_coef" in saved:
                with torch.no_grad():
                    model.log_ent_coef.copy_(saved["log_ent_coef"])
        return stats


def _progress(folder: Path, meta: dict) -> tuple[int, list]:
    """``state.json``'s step count and learning curve, checked."""
    steps, curve = meta.get("num_timesteps"), meta.get("eval_curve") or []
    if type(steps) is not int or steps < 0 or not isinstance(curve, list):
        raise ValueError(f"--resume {folder}: state.json's num_timesteps must be a count, its eval_curve a list")
    return steps, curve


def load_training_state(folder: str | Path, model, env, identity: dict) -> list:
    """Restore a :func:`save_training_state` folder into a freshly built ``model`` and its ``env``; returns
    the learning curve so far. A foreign, corrupt or mismatched folder is a clear error."""
    folder = Path(folder)
    meta, data = _read_meta(folder)
    _check_identity(folder, meta, identity)
    stats = _restore_weights(folder, data, model)
    if isinstance(env, VecNormalize) and stats:
        for name in _STATS:
            rms = vars(env).get(name)
            if rms is not None and f"{name}_mean" in stats:
                rms.mean, rms.var = stats[f"{name}_mean"], stats[f"{name}_var"]
                rms.count = float(stats[f"{name}_count"])
    steps, curve = _progress(folder, meta)
    model.num_timesteps = steps
    if isinstance(model, SAC):  # an empty buffer: refill before the updates resume
        model.learning_starts = model.num_timesteps + model.learning_starts
    return list(curve)


def upgrade_training_state(folder: str | Path) -> str:
    """Rewrite a training state of version 1 (no checksums) as version 2 (``state.json`` atomically, sealed
    over the files as they are), after reading and checking every file (state dicts of finite tensors, a step
    count and a learning curve; the shapes are checked against the policy only when training resumes);
    whether they are the files that were written cannot be verified."""
    folder = Path(folder)
    meta, data = _read_meta(folder, upgrading=True)
    if meta["version"] == 2:
        _restore_weights(folder, data, None)
        return "already version 2 (checksums verified); left as it is"
    _restore_weights(folder, data, None)
    _progress(folder, meta)
    meta = files.seal_files(folder, tuple(_CAPS), {**meta, "version": 2})
    files.atomic_write_text(folder / "state.json", json.dumps(meta, indent=2, default=float) + "\n")
    _read_meta(folder)
    return (
        "upgraded version 1 -> 2; NOT verified: version 1 carries no checksums, so whether its files are the "
        "ones that were written cannot be checked (they load and are finite)"
    )
