"""Every single-bit flip of an IRL model file, loaded: how many are refused (docs/guides/model-files.md), as JSON.

A fresh IRL controller is saved (a short paper scenario); for every byte of the file and each of
``--bits`` bit positions, the byte is flipped and the file loaded with ``IRLController.load``. A flip
that loads is counted, with whether its weights equal the original's. (It times nothing, so it runs
no Pendulum-v1 reference.)

    python scripts/bench.py model-flips --out results/bench_model_flips.json   # about a minute
"""

from __future__ import annotations

import json
import tempfile
import warnings
from pathlib import Path

import numpy as np
import yaml
from _bench import write_json

from stackelberg_irl.vessel import IRLController
from usv_envs import load_scenario

WEIGHTS = ("W1c", "W1a", "W2c", "W2a")


def add_arguments(p) -> None:
    p.add_argument("--bits", default="0,5", help="bit positions flipped in every byte (default: 0,5)")
    p.add_argument("--out", default="results/bench_model_flips.json")


def _same_weights(a: IRLController, b: IRLController) -> bool:
    same = all(np.array_equal(getattr(a.learner, k), getattr(b.learner, k)) for k in WEIGHTS)
    return same and np.array_equal(a.Wf, b.Wf)


def run(args) -> None:
    bits = [int(b) for b in args.bits.split(",")]
    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"] = 0.5
    with tempfile.TemporaryDirectory() as tmp:
        path, damaged = Path(tmp) / "model.pt", Path(tmp) / "damaged.pt"
        IRLController(load_scenario(cfg)).save(path)
        raw = path.read_bytes()
        ref = IRLController.load(path)
        refused = loaded_same = loaded_changed = 0
        for i in range(len(raw)):
            for bit in bits:
                b = bytearray(raw)
                b[i] ^= 1 << bit
                damaged.write_bytes(bytes(b))
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        c = IRLController.load(damaged)
                except ValueError:
                    refused += 1
                    continue
                same = _same_weights(c, ref)
                loaded_same += same
                loaded_changed += not same
    out = {
        "file_bytes": len(raw),
        "bits": bits,
        "flips": len(raw) * len(bits),
        "refused": refused,
        "loaded_same_weights": loaded_same,
        "loaded_changed_weights": loaded_changed,
    }
    print(json.dumps(out))
    write_json(args.out, out)
