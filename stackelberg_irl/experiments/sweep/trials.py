"""One trial of a sweep: a configuration trained at one seed (an SB3 leader) or built directly (a
configurable controller), then scored on the evaluation seeds."""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from baselines.sb3 import train_sb3
from usv_envs.rollout import late_rmse
from usv_envs.scenario import load_scenario

from ..controllers import REGISTRY
from ..evaluation import evaluate
from .space import untrained

__all__ = ["OBJECTIVES", "Trial", "run_trial", "trial_record"]

# what a trial minimizes over its evaluation seeds: the mean position RMSE after 10 s (m), or the mean of the
# leader's game cost J2 = int r2 dt (the paper's criterion, which also charges the control effort)
OBJECTIVES = {
    "rmse": "mean over training seeds of the mean position RMSE after 10 s (m) on the evaluation seeds",
    "J2": "mean over training seeds of the mean leader cost J2 = int r2 dt on the evaluation seeds",
}


@dataclass(frozen=True, kw_only=True)
class Trial:
    """One training run of a sweep: configuration ``config`` (index into the sampled list) at ``seed``."""

    index: int
    config: int
    algo: str
    scenario: dict  # the scenario's config (so a worker anywhere rebuilds it)
    hyperparams: dict  # the full hyperparameters (base with the overrides applied)
    overrides: dict
    seed: int
    steps: int
    eval_seeds: tuple[int, ...]
    eval_every: int = 0
    out: str | None = None  # where the trained leader goes (None: a temporary folder, not kept)
    objective: str = "rmse"  # OBJECTIVES


def _objective(runs: list[dict], objective: str = "rmse") -> float | None:
    if any(r["diverged"] for r in runs):
        return None
    return float(np.mean([late_rmse(r) if objective == "rmse" else r["J2"] for r in runs]))


def _untrained_trial(trial: Trial) -> tuple[dict, None, str | None]:
    """A configurable controller's configuration scored on the evaluation seeds (nothing to train
    offline); the controller saved with ``out``."""
    sc = load_scenario(trial.scenario)
    spec = REGISTRY[trial.algo]
    try:
        ctrl = spec.configure(sc, trial.overrides)
    except (TypeError, ValueError) as err:
        raise ValueError(f"sweep {trial.algo}: configuration {trial.overrides}: {err}") from None
    model = None
    if trial.out:
        Path(trial.out).mkdir(parents=True, exist_ok=True)
        model = str(Path(trial.out) / ("model" + Path(spec.best_file).suffix))
        ctrl.save(model)
    return evaluate(ctrl, sc, trial.eval_seeds, compute="off"), None, model  # a trial is scored, not timed


def _sb3_trial(trial: Trial, on_eval) -> tuple[dict, list | None, str | None]:
    with tempfile.TemporaryDirectory(prefix="usv-sweep-") as tmp:
        out = Path(trial.out) if trial.out else Path(tmp)
        leader = train_sb3(
            REGISTRY[trial.algo].sb3_algorithm,
            trial.scenario,
            seed=trial.seed,
            steps=trial.steps,
            out=out,
            hyperparams=trial.hyperparams,
            eval_every=trial.eval_every,
            on_eval=on_eval,
        )
        result = evaluate(leader, load_scenario(trial.scenario), trial.eval_seeds, compute="off")
    return result, leader.config.get("eval_curve"), str(out / "model") if trial.out else None


def trial_record(trial: Trial, **fields) -> dict:
    """A trial's JSON-ready record: its identity, then ``fields`` (the outcome)."""
    head = {"trial": trial.index, "config": trial.config, "seed": trial.seed, "overrides": trial.overrides}
    return {**head, "steps": trial.steps, **fields}


def run_trial(trial: Trial, on_eval: Callable[[int, float], object] | None = None) -> dict:
    """Train one leader (a configurable controller: none) and score it on the evaluation seeds; the trial's
    JSON-ready record. ``on_eval(steps, rmse)`` after each intermediate evaluation of an SB3 leader."""
    torch.set_num_threads(1)
    if untrained(trial.algo):
        result, curve, model = _untrained_trial(trial)
    else:
        result, curve, model = _sb3_trial(trial, on_eval)
    keys = ("seed", "rmse_position", "rmse_position_after_10s", "J2", "diverged")
    runs = [{k: r[k] for k in keys} for r in result["runs"]]
    return trial_record(
        trial,
        objective=_objective(runs, trial.objective),
        eval_runs=runs,
        eval_curve=curve,
        model=model,
        stopped_early=False,
    )
