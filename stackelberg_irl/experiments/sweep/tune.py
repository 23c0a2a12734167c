"""A sweep's trials as Ray Tune trials (one CPU each), with the FIFO scheduler or ASHA, which stops poor
trials early on their intermediate evaluations."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

from ..executors import ray_session
from .trials import Trial, run_trial, trial_record

__all__ = ["run_tune"]


def _tune_trainable(config: dict, trials: list[Trial]) -> None:
    from ray import tune

    trial = trials[config["trial"]]

    def intermediate(steps: int, rmse: float) -> None:
        if steps < trial.steps:  # the last rung is the final result below (ASHA stops a trial at max_t)
            tune.report({"rmse": rmse, "env_steps": steps})

    record = run_trial(trial, on_eval=intermediate)
    final = record["objective"]
    tune.report({"rmse": math.inf if final is None else final, "env_steps": trial.steps, "record": json.dumps(record)})


def _scheduler(trials: list[Trial], scheduler: str):
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    if scheduler != "asha":
        return FIFOScheduler()
    steps = max(t.steps for t in trials)
    grace = min(t.eval_every for t in trials)
    return ASHAScheduler(time_attr="env_steps", max_t=steps, grace_period=grace, reduction_factor=2)


def _stopped_early(trial: Trial, metrics: dict) -> dict:
    """The record of a trial the scheduler stopped after an intermediate evaluation."""
    return trial_record(
        trial,
        objective=None,
        eval_runs=[],
        eval_curve=None,
        model=None,
        stopped_early=True,
        stopped_at_steps=metrics.get("env_steps"),
        last_eval_rmse=metrics.get("rmse"),
    )


def run_tune(
    trials: list[Trial],
    *,
    workers: int | None,
    address: str | None,
    scheduler: str,
    storage: Path,
    on_result: Callable[[], None] | None,
) -> list[dict]:
    """Run ``trials`` as Ray Tune trials (on the cluster at ``address`` or a local one of ``workers``
    CPUs), Tune's experiment folder in ``storage``; the records in trial order."""
    with ray_session(workers, address, need="ray[tune]"):
        from ray import tune

        tuner = tune.Tuner(
            tune.with_resources(tune.with_parameters(_tune_trainable, trials=trials), {"cpu": 1}),
            param_space={"trial": tune.grid_search(list(range(len(trials))))},
            tune_config=tune.TuneConfig(
                metric="rmse",
                mode="min",
                scheduler=_scheduler(trials, scheduler),
                max_concurrent_trials=workers or None,
            ),
            run_config=tune.RunConfig(name="sweep", storage_path=str(storage.resolve()), verbose=0),
        )
        grid = tuner.fit()
        records: dict[int, dict] = {}
        for res in grid:
            if res.error is not None:
                raise RuntimeError(f"sweep trial {res.config.get('trial')} failed: {res.error}")
            i = int(res.config["trial"])
            m = res.metrics or {}
            records[i] = json.loads(m["record"]) if "record" in m else _stopped_early(trials[i], m)
            if on_result:
                on_result()
        return [records[i] for i in range(len(trials))]
