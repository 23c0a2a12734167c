"""What the studies share: the machine record, the JSON writer, the ``--sections`` option of the
studies that run in parts, and the fixed linear leader law two of them evaluate."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from ...vessel import IRLController, USVIRLConfig


def add_sections_argument(p: argparse.ArgumentParser, names: tuple[str, ...]) -> None:
    """``--sections a,b``: some of ``names`` (default: all), parsed to a list; a study run on some
    sections keeps the others already in its ``--out`` file (:func:`previous_result`)."""

    def sections(text: str) -> list[str]:
        chosen = [x for x in text.split(",") if x]
        unknown = sorted(set(chosen) - set(names))
        if not chosen or unknown:
            raise argparse.ArgumentTypeError(f"unknown {unknown}; expected some of {list(names)}")
        return chosen

    p.add_argument(
        "--sections",
        type=sections,
        default=",".join(names),
        help=f"comma list of {', '.join(names)} (default: all); the others already in --out are kept",
    )


def previous_result(out: Path, sections: list[str], names: tuple[str, ...]) -> dict:
    """What ``out`` holds when only some of ``names`` run (so the others are kept), else ``{}``."""
    return json.loads(out.read_text()) if out.is_file() and set(sections) != set(names) else {}


def fixed_linear_law(sc, K: np.ndarray) -> IRLController:
    """The IRL controller with the fixed leader law ``v = K theta`` on top of its cancellation (no
    learning, no probing; ``K`` 3 x 3 in N per m/s)."""
    base = USVIRLConfig()
    cfg = replace(base, learning=False, learner=replace(base.learner, leader="commitment"))
    return IRLController(sc, cfg, leader_gain=K)
