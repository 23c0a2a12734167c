"""One evaluation path for every controller: per-run tracking metrics over seeds.

A controller is anything with ``reset()`` and ``act(obs, info)``
(:class:`usv_envs.controller.Controller`). :func:`evaluate` runs it on a scenario for each
seed (``reset()`` before each run, so an online learner starts every run from the same
weights) and returns the JSON-ready result of ``usv-stackelberg evaluate``, with the controller's own
compute time per step and per update (:func:`usv_envs.compute_time.compute_time`: one seed, batch size 1,
a separate step-by-step pass with a warm-up) for the first seed, every seed or none (``compute``).
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from usv_envs.compute_time import COMPUTE_KEYS, compute_time
from usv_envs.rollout import METRIC_KEYS, rollouts, run_metrics
from usv_envs.scenario import load_scenario

__all__ = ["COMPUTE_MODES", "METRICS", "evaluate", "flat_metrics", "parse_seeds", "summarize"]

METRICS = (
    "J2",
    "rmse_position",
    "rmse_position_after_30s",
    "rmse_heading",
    "iae",
    "max_position_error",
    "control_energy",
    "saturation_fraction",
    "diverged",
)


def flat_metrics(run: dict) -> dict:
    """A run's metrics with the per-axis lists (``peak_command``, ``peak_force``) as ``key_X``, ``key_Y``,
    ``key_N``."""
    out = {}
    for k, v in run.items():
        if isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) for x in v):
            out.update({f"{k}_{a}": float(x) for a, x in zip("XYN", v)})
        else:
            out[k] = v
    return out


def summarize(runs: list[dict], keys=None, skip=("seed", "diverged")) -> dict[str, dict]:
    """Mean, std, min and max over ``runs`` of each numeric key (None values left out; per-axis lists
    as ``key_X``, ``key_Y``, ``key_N``, :func:`flat_metrics`)."""
    runs = [flat_metrics(r) for r in runs]
    out = {}
    for key in keys or runs[0]:
        if key in skip:
            continue
        v = np.array([r[key] for r in runs if r.get(key) is not None], dtype=float)
        if v.size:
            out[key] = {"mean": float(v.mean()), "std": float(v.std()), "min": float(v.min()), "max": float(v.max())}
    return out


COMPUTE_MODES = ("first", "all", "off")  # which seeds evaluate() times (the first, every one, none)


def evaluate(controller, scenario, seeds, on_step=None, compute: str = "first") -> dict:
    """Run ``controller`` on ``scenario`` once per seed, all seeds as one batch
    (:func:`usv_envs.rollout.rollouts`; each run's numbers are those of its seed alone);
    per-run metrics and a summary. ``on_step()`` is called once per batch step.

    ``compute``: which runs carry the controller's compute time (``compute_ms_per_step``, the mean of its
    act over the run's steps, ``compute_ms_per_update``, the median over its update steps, and
    ``compute_updates``; :func:`usv_envs.compute_time.compute_time` says exactly what is measured):
    ``"first"`` the first seed's run (the other runs carry None), ``"all"`` every run (one more pass per
    seed, the cost where seeds are many), ``"off"`` none (no such keys). Each timed seed is a separate pass
    before the batch (one vessel, the step-by-step act, after an untimed warm-up episode), so the batch's
    metrics are untouched; its numbers are wall-clock, not deterministic (keep them out of comparisons).
    ``result["compute"]`` says which seeds were timed."""
    if compute not in COMPUTE_MODES:
        raise ValueError(f"evaluate: compute must be one of {list(COMPUTE_MODES)}, got {compute!r}")
    sc = load_scenario(scenario)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("evaluate: seeds must not be empty")
    timed = {"first": seeds[:1], "all": seeds, "off": []}[compute]
    times = {seed: compute_time(controller, sc, seed) for seed in dict.fromkeys(timed)}
    trajs = rollouts(controller, sc, seeds, on_step=on_step, record=METRIC_KEYS)
    runs = [{"seed": seed, **run_metrics(traj)} for seed, traj in zip(seeds, trajs)]
    if compute != "off":
        for i, run in enumerate(runs):  # "first": the first run alone, even if its seed comes again
            run.update(times[run["seed"]] if compute == "all" or i == 0 else dict.fromkeys(COMPUTE_KEYS))
    summary: dict[str, Any] = {"runs": len(runs), "diverged": int(sum(r["diverged"] for r in runs))}
    summary.update(summarize(runs))
    out = {
        "controller": getattr(controller, "name", type(controller).__name__),
        "scenario": sc.name,
        "runs": runs,
        "summary": summary,
    }
    if compute != "off":
        out["compute"] = {"seeds": list(times), "batch": 1, "warmup": True, "measures": "act (usv_envs.compute_time)"}
    return out


MAX_SEEDS = 100_000  # seeds one command may ask for (each is at least one episode)


def parse_seeds(text: str) -> list[int]:
    """``"0,1,2"`` or ``"0-9"`` (or a mix, ``"0-3,7"``) to a list of ints; at most :data:`MAX_SEEDS`."""
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)-(\d+)", part)
        if m:
            lo, hi = int(m.group(1)), int(m.group(2))
            if hi < lo:
                raise ValueError(f"--seeds range {part!r} must be increasing")
            if len(seeds) + hi - lo + 1 > MAX_SEEDS:
                raise ValueError(f"--seeds {text!r} asks for more than {MAX_SEEDS:,} seeds")
            seeds.extend(range(lo, hi + 1))
        elif re.fullmatch(r"\d+", part):
            seeds.append(int(part))
        else:
            raise ValueError(f"--seeds must look like '0,1,2' or '0-9', got {text!r}")
    if len(seeds) > MAX_SEEDS:
        raise ValueError(f"--seeds {text!r} asks for more than {MAX_SEEDS:,} seeds")
    return seeds
