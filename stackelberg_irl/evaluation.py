"""One evaluation path for every controller: per-run tracking metrics over seeds.

A controller is anything with ``reset()`` and ``act(obs, info)`` (IRL, DOB-SMC, and
the model-free leaders to come). :func:`evaluate` runs it on a scenario for each seed
(``reset()`` before each run, so an online learner starts every run from the same
weights) and returns the JSON-ready result of ``usv-stackelberg evaluate``.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from usv_envs.rollout import rollout, tracking_metrics
from usv_envs.scenario import load_scenario

__all__ = ["CONTROLLERS", "METRICS", "evaluate", "late_rmse", "make_controller", "parse_seeds", "run_metrics"]

METRICS = (
    "rmse_position", "rmse_heading", "iae", "max_position_error", "control_energy", "saturation_fraction", "diverged",
)  # fmt: skip
CONTROLLERS = ("irl", "dob-smc", "ppo", "sac")


def make_controller(name: str, scenario, model: str | None = None, record: bool = False):
    """A controller by name for ``scenario``; with ``model``, loaded from that file (ppo and sac
    without one use the pre-trained leader shipped for a built-in scenario, if any)."""
    sc = load_scenario(scenario)
    if name == "irl":
        from .usv import IRLController

        return IRLController.load(model, scenario=sc, record=record) if model else IRLController(sc, record=record)
    if name == "dob-smc":
        from baselines import DOBSMC

        return DOBSMC.load(model, scenario=sc) if model else DOBSMC(sc)
    if name in ("ppo", "sac"):
        from baselines.sb3_leaders import SB3Leader, pretrained_path

        if not model:
            model = pretrained_path(name, sc)
        if not model:
            raise ValueError(
                f"controller {name} needs --model (a folder written by 'usv-stackelberg train {name}'); "
                f"no pre-trained {name} leader ships for scenario {sc.name!r}"
            )

        leader = SB3Leader.load(model, scenario=sc)
        if leader.name != name:
            raise ValueError(f"{model} holds a {leader.name} leader, not {name}")
        return leader
    raise ValueError(f"controller must be one of {list(CONTROLLERS)}, got {name!r}")


def run_metrics(traj: dict) -> dict[str, Any]:
    """The evaluation metrics of one run, plus ``rmse_position_after_10s`` (None for a run that
    ends before 10 s)."""
    m = tracking_metrics(traj)
    late = traj["t"][-1] >= 10.0
    m["rmse_position_after_10s"] = tracking_metrics(traj, after=10.0)["rmse_position"] if late else None
    return m


def late_rmse(metrics: dict) -> float:
    """Position RMSE after 10 s of a :func:`run_metrics` result, or over the whole run when it is shorter."""
    late = metrics["rmse_position_after_10s"]
    return float(metrics["rmse_position"] if late is None else late)


def evaluate(controller, scenario, seeds, on_step=None) -> dict:
    """Run ``controller`` on ``scenario`` once per seed; per-run metrics and a summary."""
    sc = load_scenario(scenario)
    runs = []
    for seed in seeds:
        if hasattr(controller, "reset"):
            controller.reset()
        traj = rollout(controller, sc, seed=int(seed), on_step=on_step)
        runs.append({"seed": int(seed), **run_metrics(traj)})
    summary: dict[str, Any] = {"runs": len(runs), "diverged": int(sum(r["diverged"] for r in runs))}
    for key in runs[0]:
        if key in ("seed", "diverged"):
            continue
        v = np.array([r[key] for r in runs if r[key] is not None], dtype=float)
        if v.size:
            summary[key] = {
                "mean": float(v.mean()),
                "std": float(v.std()),
                "min": float(v.min()),
                "max": float(v.max()),
            }
    return {"controller": getattr(controller, "name", type(controller).__name__), "scenario": sc.name,
            "runs": runs, "summary": summary}  # fmt: skip


def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` or ``"0-9"`` (or a mix, ``"0-3,7"``) to a list of ints."""
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)-(\d+)", part)
        if m:
            lo, hi = int(m.group(1)), int(m.group(2))
            if hi < lo:
                raise ValueError(f"--seeds range {part!r} must be increasing")
            seeds.extend(range(lo, hi + 1))
        elif re.fullmatch(r"\d+", part):
            seeds.append(int(part))
        else:
            raise ValueError(f"--seeds must look like '0,1,2' or '0-9', got {text!r}")
    return seeds
