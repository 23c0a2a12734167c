"""The IRL controller's file format: what :meth:`IRLController.save` writes and :func:`read_checkpoint`
reads, with the migrations of older versions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from usv_envs.files import check_format, check_sealed_bytes, load_torch_bytes, read_model_bytes, verify

from .identifier import N_FEATURES

__all__ = ["FORMAT", "FORMAT_VERSION", "read_checkpoint", "read_weights"]

FORMAT = "usv-stackelberg/irl-controller"
# 2: the learner settings nested under config["learner"]; 3: value_split (2 and 1: backstepping); 4: an integrity
# record (checksum of the content, library versions), verified on load (1-3 load unverified, with a warning)
FORMAT_VERSION = 4

_LEARNER_KEYS = ("leader", "interval_steps", "k1c", "k1a", "k2c", "k2a", "pi_coupling")


def read_checkpoint(path: str | Path) -> dict:
    """The payload of an IRL controller file, checked: a ``weights_only`` load, the format and version, the
    checksum (version 4; :func:`usv_envs.files.verify`) and finite weights. Files of versions 1-3 (before
    the checksum) load with a warning. Version 1 files (flat learner settings) are read by nesting them
    under ``learner``; versions 1 and 2 (before the value split was a setting) ran the backstepping split
    with the gradient critic, which their missing keys are given."""
    raw = read_model_bytes(path)
    payload = load_torch_bytes(raw, path)
    if isinstance(payload, dict) and payload.get("format") == FORMAT:
        version = payload.get("version")
        if version in (1, 2, 3):
            verify(payload, path, legacy=True)
            payload = {**payload, "version": FORMAT_VERSION}
        elif version == FORMAT_VERSION:
            check_sealed_bytes(payload, raw, path)  # the checksum, finite weights, and the file's exact bytes
        if version in (1, 2):
            cfg = dict(payload.get("config") or {})
            if version == 1:
                cfg["learner"] = {k: cfg.pop(k) for k in _LEARNER_KEYS if k in cfg}
            if isinstance(cfg.get("learner"), dict):
                cfg["learner"] = {"critic": "gradient", **cfg["learner"]}
            cfg.setdefault("value_split", "backstepping")
            payload = {**payload, "config": cfg}
    return check_format(payload, path, FORMAT, FORMAT_VERSION)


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
