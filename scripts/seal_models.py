"""Add checksums to model files written before they carried one (in place, atomically).

An IRL controller file of format version 1-3 becomes version 4 (its content unchanged, plus the
integrity record of :func:`usv_envs.files.seal`); an SB3 leader folder or an SB3 training state of
version 1 becomes version 2 (its ``config.json`` / ``state.json`` gains the files' checksums).
Each file is first loaded the way the project loads it (a damaged file is refused, not sealed); an
IRL file of version 1 or 2 is sealed in the current layout with its settings converted as loading
converts them (checked: the loaded controller's settings are the same before and after).
Files that already carry a checksum are verified and left alone.

    python scripts/seal_models.py baselines/pretrained/* baselines/tuning/irl_paper_J2/best.pt
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import torch

from baselines.sb3_leaders import FORMAT as SB3_FORMAT
from baselines.sb3_leaders import FORMAT_VERSION as SB3_VERSION
from baselines.sb3_leaders import TRAINING_FORMAT, SB3Leader
from stackelberg_irl.vessel import FORMAT as IRL_FORMAT
from stackelberg_irl.vessel import FORMAT_VERSION as IRL_VERSION
from stackelberg_irl.vessel import IRLController, read_checkpoint
from usv_envs.files import INTEGRITY, atomic_write_text, digest, load_json, load_torch, save_sealed_torch, seal_files


def seal_irl(path: Path) -> str:
    payload = load_torch(path)
    if not isinstance(payload, dict) or payload.get("format") != IRL_FORMAT:
        raise ValueError(f"{path}: not an IRL controller file")
    if payload.get("version") == IRL_VERSION:
        try:
            IRLController.load(path)  # verifies the checksum and the file's bytes
            return "already sealed"
        except ValueError as err:
            record = payload.get(INTEGRITY) or {}
            if "canonical bytes" not in str(err) or record.get("sha256") != digest(payload):
                raise
        # sealed with a verified content but not written in the canonical form (before 0.5.0 was released)
        save_sealed_torch({k: v for k, v in payload.items() if k != INTEGRITY}, path)
        IRLController.load(path)
        return "rewritten in canonical form (content verified, unchanged)"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the unverified-file warning: that is what is being fixed
        before = IRLController.load(path)  # the content must load before it is sealed
        converted = read_checkpoint(path)  # versions 1 and 2 converted to the current layout (their settings kept)
    save_sealed_torch(converted, path)
    after = IRLController.load(path)
    if after.config != before.config:  # never silently change what the file means
        raise ValueError(f"{path}: sealing changed the controller's settings; restore it from a copy")
    return f"sealed (version {payload.get('version')} -> {IRL_VERSION})"


def seal_sb3(folder: Path) -> str:
    name = "config.json" if (folder / "config.json").is_file() else "state.json"
    meta = load_json(folder / name, "model folder record")
    fmt, version = meta.get("format"), meta.get("version")
    extra, upgradable = {}, (1,)
    if fmt == SB3_FORMAT:
        files, new = ("policy.pt", "normalization.npz"), SB3_VERSION
        if version == new:
            SB3Leader.load(folder)
            return "already sealed"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            SB3Leader.load(folder)  # version 2: its checksums verified first
        # version 3 names the observation layout, which versions 1-2 leave to the hyperparameters' env_kwargs
        extra = {"obs_frame": (meta["hyperparams"].get("env_kwargs") or {}).get("obs_frame", "world")}
        upgradable = (1, 2)
    elif fmt == TRAINING_FORMAT:
        files, new = ("policy.pt", "optimizers.pt", "normalization.npz"), 2
        if version == new:
            return "already sealed"
        for f in files[:2]:
            load_torch(folder / f)
    else:
        raise ValueError(f"{folder}: not an SB3 leader folder or training state (format {fmt!r})")
    if version not in upgradable:
        raise ValueError(f"{folder}: version {version!r}, expected one of {list(upgradable)} or {new}")
    meta = seal_files(folder, files, {**meta, **extra, "version": new})
    atomic_write_text(folder / name, json.dumps(meta, indent=2, default=float) + "\n")
    if fmt == SB3_FORMAT:
        SB3Leader.load(folder)
    return f"sealed (version {version} -> {new})"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="+", type=Path, help="IRL .pt files and SB3 model folders")
    args = p.parse_args()
    torch.set_num_threads(1)
    failed = 0
    for path in args.paths:
        try:
            print(f"{path}: {seal_irl(path) if path.is_file() else seal_sb3(path)}")
        except ValueError as err:
            print(f"error: {err}", file=sys.stderr)
            failed += 1
    return 2 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
