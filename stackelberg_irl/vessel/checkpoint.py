"""The IRL controller's file format: what :meth:`IRLController.save` writes and :func:`read_checkpoint`
reads; :func:`migrated` converts a file of an older version (before checksums) to the current layout, which
:func:`stackelberg_irl.vessel.upgrade.upgrade_checkpoint` rewrites.

A model file is read as :mod:`usv_envs.reading` reads one (a regular file, never a symbolic link, of at most
:data:`~usv_envs.reading.MAX_MODEL_BYTES`, its zip records checked before ``torch.load(..., weights_only=True)``);
its checksum and exact bytes are verified before anything is used, and its scenario is a built-in name or an
embedded mapping, never a path. A file of version 1-3 carries no checksum: it is refused with a one-line error
naming ``usv-stackelberg upgrade-model``, the one way to rewrite it (saying what it could not verify).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from usv_envs.files import INTEGRITY, check_format, check_sealed_bytes
from usv_envs.reading import (
    format_version,
    load_torch_bytes,
    old_version,
    read_model_bytes,
    scenario_field,
)

from .identifier import N_FEATURES

__all__ = ["FORMAT", "FORMAT_VERSION", "migrated", "read_checkpoint", "read_weights"]

FORMAT = "usv-stackelberg/irl-controller"
# 2: the learner settings nested under config["learner"]; 3: value_split (2 and 1: backstepping); 4: an integrity
# record (checksum of the content, library versions), verified on load (1-3: refused, upgraded explicitly)
FORMAT_VERSION = 4

_LEARNER_KEYS = ("leader", "interval_steps", "k1c", "k1a", "k2c", "k2a", "pi_coupling")


def read_checkpoint(path: str | Path) -> dict:
    """The payload of an IRL controller file, checked: a bounded ``weights_only`` load, the format and version,
    the checksum and the file's exact bytes (:func:`usv_envs.files.check_sealed_bytes`), finite weights, and a
    scenario field that is a built-in name or a mapping. Files of versions 1-3 (before the checksum) are
    refused, naming the upgrade command (:func:`stackelberg_irl.vessel.upgrade.upgrade_checkpoint`)."""
    _refuse_a_folder(path)
    raw = read_model_bytes(path)
    payload = load_torch_bytes(raw, path)
    if format_version(payload, FORMAT) in (1, 2, 3):
        raise old_version(path, "IRL controller file", payload["version"])
    payload = check_format(payload, path, FORMAT, FORMAT_VERSION)
    check_sealed_bytes(payload, raw, path)  # the checksum, finite weights, and the file's exact bytes
    scenario_field(payload.get("scenario"), path)
    return payload


def _refuse_a_folder(path) -> None:
    """A folder given for an IRL model file: a one-line error saying which file or controller was meant."""
    p = Path(path)
    if not p.is_dir() or p.is_symlink():
        return
    if (p / "model.pt").is_file():
        raise ValueError(f"{path}: a folder; the model a 'train irl' run writes is {p / 'model.pt'}")
    if (p / "config.json").is_file() or (p / "model" / "config.json").is_file():
        raise ValueError(f"{path}: an SB3 leader's folder, not an IRL model (it loads as --controller ppo or sac)")
    raise ValueError(
        f"{path}: a folder, not an IRL model file (a .pt file written by 'train irl' or IRLController.save)"
    )


def migrated(payload: dict) -> dict:
    """A version 1-3 payload in the current layout: version 1 files (flat learner settings) nest them under
    ``learner``; versions 1 and 2 (before the value split was a setting) ran the backstepping split with the
    gradient critic, which their missing keys are given."""
    version = payload["version"]
    payload = {**{k: v for k, v in payload.items() if k != INTEGRITY}, "version": FORMAT_VERSION}
    if version in (1, 2):
        cfg = dict(payload.get("config") or {})
        if version == 1:
            cfg["learner"] = {k: cfg.pop(k) for k in _LEARNER_KEYS if k in cfg}
        if isinstance(cfg.get("learner"), dict):
            cfg["learner"] = {"critic": "gradient", **cfg["learner"]}
        cfg.setdefault("value_split", "backstepping")
        payload = {**payload, "config": cfg}
    return payload


def read_weights(payload: dict) -> tuple[dict, np.ndarray]:
    """``(learner weights, identifier weights)`` of a checked payload: the learner's state as float64 arrays
    (and plain counters) and the identifier's ``Wf`` (1, 13, 3). Raises ``ValueError`` for a tensor that is
    not float64 or an identifier of another shape."""
    weights = {}
    for k, v in payload["weights"].items():
        if isinstance(v, torch.Tensor):
            if v.dtype != torch.float64:
                raise ValueError(f"weights {k}: expected float64, got {v.dtype}")
            v = v.numpy().copy()
        weights[k] = v
    Wf = payload["identifier"]
    if not isinstance(Wf, torch.Tensor) or Wf.shape != (N_FEATURES, 3) or Wf.dtype != torch.float64:
        raise ValueError(f"identifier weights must be float64 of shape ({N_FEATURES}, 3)")
    return weights, Wf.numpy()[None].copy()
