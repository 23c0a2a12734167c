"""A sweep's plan and run: :class:`SweepSpec` (what ``usv-stackelberg sweep`` asks for), checked and
drawn into a :class:`SweepPlan` (:func:`plan_sweep`), run by :func:`execute_sweep` in a local pool
(finished trials kept on disk, resume, interrupts) or on Ray Tune, and ranked."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from baselines.sb3 import load_hyperparams
from usv_envs.files import atomic_write_text
from usv_envs.scenario import load_scenario
from usv_envs.seeds import TRAINING_SEEDS_FROM

from ..executors import EXECUTORS, Interrupted, imap_local, job_key, run_resumable
from .space import apply_overrides, load_space, sample_configs, sweep_target, untrained
from .trials import OBJECTIVES, Trial, run_trial
from .tune import run_tune

__all__ = ["SCHEDULERS", "SweepInterrupted", "SweepPlan", "SweepSpec", "execute_sweep", "plan_sweep", "run_sweep"]

SCHEDULERS = ("fifo", "asha")


@dataclass(frozen=True)
class SweepSpec:
    """One sweep of ``algo`` on ``scenario``: ``samples`` configurations drawn from ``space`` (a YAML file
    or mapping; None: the shipped one) by a generator seeded with ``seed`` (0 samples: the base
    hyperparameters only), each trained ``steps`` env steps (SB3 leaders; default: the hyperparameter
    file's ``n_timesteps``) at each of ``train_seeds`` from ``hyperparams`` (None: the shipped ones), with
    an intermediate evaluation every ``eval_every`` steps, and scored by ``objective`` (:data:`OBJECTIVES`)
    on ``eval_seeds``; run by ``executor`` (``"local"`` or ``"ray"``, at ``address``) with ``scheduler``
    (``"fifo"`` or ``"asha"``), written to ``out`` (``keep_models``: every trial's model too)."""

    algo: str
    scenario: object = "paper"
    space: object = None
    samples: int = 8
    steps: int | None = None
    seed: int = 0
    train_seeds: tuple[int, ...] = (0,)
    eval_seeds: tuple[int, ...] = (1000, 1001, 1002)
    eval_every: int = 0
    hyperparams: dict | None = None
    executor: str = "local"
    scheduler: str = "fifo"
    address: str | None = None
    out: str | Path = "runs/sweep"
    keep_models: bool = False
    objective: str = "rmse"


@dataclass(frozen=True)
class SweepPlan:
    """A validated sweep: the drawn configurations, the trials and where and how they run."""

    settings: dict
    configs: list
    trials: list
    out: Path
    address: str | None = None


def _check_runner(spec: SweepSpec) -> None:
    """The executor, scheduler, objective and address of ``spec`` fit together."""
    if spec.executor not in EXECUTORS:
        raise ValueError(f"--executor must be one of {list(EXECUTORS)}, got {spec.executor!r}")
    if spec.scheduler not in SCHEDULERS:
        raise ValueError(f"--scheduler must be one of {list(SCHEDULERS)}, got {spec.scheduler!r}")
    if spec.scheduler == "asha" and (spec.executor != "ray" or spec.eval_every <= 0):
        raise ValueError("--scheduler asha needs --executor ray and --eval-every N > 0 (its intermediate results)")
    if spec.objective not in OBJECTIVES:
        raise ValueError(f"--objective must be one of {list(OBJECTIVES)}, got {spec.objective!r}")
    if spec.scheduler == "asha" and spec.objective != "rmse":
        raise ValueError("--scheduler asha stops trials on their intermediate position RMSE: it needs --objective rmse")
    if spec.address and spec.executor != "ray":
        raise ValueError("--address is for --executor ray")
    if spec.eval_every < 0:
        raise ValueError(f"--eval-every must be >= 0, got {spec.eval_every}")


def _seeds(spec: SweepSpec) -> tuple[list[int], list[int]]:
    """The training and evaluation seeds, checked apart (training draws its episodes from env seeds
    >= TRAINING_SEEDS_FROM, :mod:`usv_envs.seeds`)."""
    train_seeds, eval_seeds = [int(s) for s in spec.train_seeds], [int(s) for s in spec.eval_seeds]
    if not train_seeds or not eval_seeds:
        raise ValueError("a sweep needs at least one training seed and one evaluation seed")
    shared = sorted(s for s in eval_seeds if s >= TRAINING_SEEDS_FROM)
    if shared:
        raise ValueError(
            f"evaluation seeds {shared} are in the training episodes' env seeds (>= {TRAINING_SEEDS_FROM})"
        )
    return train_seeds, eval_seeds


def _base(spec: SweepSpec, train_seeds: list[int]) -> tuple[dict, int]:
    """The base hyperparameters and the training steps of each trial (none for a configurable controller)."""
    algo = spec.algo
    if untrained(algo):  # nothing to train: the configuration is the controller
        if spec.hyperparams is not None or spec.steps is not None or spec.eval_every:
            raise ValueError(f"sweep {algo} trains nothing: --hyperparams, --steps and --eval-every are for ppo/sac")
        if len(train_seeds) != 1:
            raise ValueError(
                f"sweep {algo} has no training seeds (nothing is trained offline): give one --seeds "
                f"value, got {train_seeds}"
            )
        return {}, 0
    base = dict(load_hyperparams(sweep_target(algo).sb3_algorithm) if spec.hyperparams is None else spec.hyperparams)
    total = int(spec.steps if spec.steps is not None else base.get("n_timesteps", 100_000))
    if total < 1:
        raise ValueError(f"--steps must be >= 1, got {total}")
    return base, total


def plan_sweep(spec: SweepSpec) -> SweepPlan:
    """Check every setting of ``spec`` and draw the configurations; nothing runs yet (see
    :func:`execute_sweep`)."""
    algo = spec.algo
    sweep_target(algo)
    _check_runner(spec)
    train_seeds, eval_seeds = _seeds(spec)
    sc = load_scenario(spec.scenario)
    base, total = _base(spec, train_seeds)
    configs = [{}] if spec.samples == 0 else sample_configs(load_space(algo, spec.space), spec.samples, spec.seed)
    out = Path(spec.out)
    trials = [
        Trial(
            index=c * len(train_seeds) + j,
            config=c,
            algo=algo,
            scenario=sc.config,
            hyperparams=apply_overrides(base, cfg),
            overrides=cfg,
            seed=s,
            steps=total,
            eval_seeds=tuple(eval_seeds),
            eval_every=spec.eval_every,
            out=str((out / "trials" / f"{c:03d}_seed{s}").resolve()) if spec.keep_models else None,
            objective=spec.objective,
        )
        for c, cfg in enumerate(configs)
        for j, s in enumerate(train_seeds)
    ]
    settings = {
        "algo": algo,
        "scenario": sc.name,
        "scenario_config": sc.config,
        "samples": spec.samples,
        "steps": total,
        "seed": spec.seed,
        "train_seeds": train_seeds,
        "eval_seeds": eval_seeds,
        "eval_every": spec.eval_every,
        "executor": spec.executor,
        "scheduler": spec.scheduler,
        "base_hyperparams": base,
        "objective": OBJECTIVES[spec.objective],
        "objective_key": spec.objective,
    }
    return SweepPlan(settings=settings, configs=configs, trials=trials, out=out, address=spec.address)


class SweepInterrupted(Exception):
    """A local sweep stopped by an interrupt; its finished trials are written (``sweep.json``)."""

    def __init__(self, finished: int, total: int, path: Path) -> None:
        self.finished, self.total, self.path = finished, total, path
        super().__init__(
            f"sweep interrupted: {finished} of {total} trials finished, written to {path}; run the "
            f"same command with --resume to complete it"
        )


def _run_local(plan: SweepPlan, workers: int | None, on_result, resume: bool) -> list[dict]:
    """The trials in a local pool, each finished one kept in ``OUT/done`` (:func:`run_resumable`)."""
    trials = plan.trials
    keys = [job_key(asdict(t)) for t in trials]
    try:
        return run_resumable(
            run_trial,
            trials,
            keys,
            folder=plan.out / "done",
            resume=resume,
            imap=lambda f, xs: imap_local(f, xs, workers),
            on_result=(lambda _: on_result()) if on_result else None,
        )
    except Interrupted as stop:
        done = [r for r in stop.results if r is not None]
        path = plan.out / "sweep.json"
        data = {"settings": dict(plan.settings), "configs": plan.configs, "trials": done, "complete": False}
        atomic_write_text(path, json.dumps(data, indent=2) + "\n")
        raise SweepInterrupted(len(done), len(trials), path) from None


def _ranking(configs: list, records: list[dict]) -> list[dict]:
    """The configurations by their objective, the mean over their training seeds (None, ranked last,
    where any is None)."""
    ranking = []
    for c, cfg in enumerate(configs):
        objs = [r["objective"] for r in records if r["config"] == c]
        ok = all(o is not None for o in objs)
        ranking.append(
            {"config": c, "overrides": cfg, "objective": float(np.mean(objs)) if ok else None, "per_seed": objs}
        )
    ranking.sort(key=lambda r: (r["objective"] is None, r["objective"] or 0.0, r["config"]))
    return ranking


def execute_sweep(
    plan: SweepPlan, *, workers: int | None = None, on_result: Callable[[], None] | None = None, resume: bool = False
) -> dict:
    """Run a plan's trials; returns ``{"settings", "configs", "trials", "ranking"}``. With the local
    executor each finished trial is written at once to ``OUT/done/KEY.json``; an interrupt writes
    ``sweep.json`` with the finished trials (``complete`` false) and raises :class:`SweepInterrupted`;
    ``resume`` reuses the finished trials of the same plan (the numbers of an uninterrupted sweep).
    Ray Tune keeps its own experiment folder (``OUT/tune``)."""
    plan.out.mkdir(parents=True, exist_ok=True)
    if plan.settings["executor"] == "ray":
        if resume:
            raise ValueError("--resume is for the local executor (Ray Tune keeps its own state in OUT/tune)")
        records = run_tune(
            plan.trials,
            workers=workers,
            address=plan.address,
            scheduler=plan.settings["scheduler"],
            storage=plan.out / "tune",
            on_result=on_result,
        )
    else:
        records = _run_local(plan, workers, on_result, resume)
    return {
        "settings": dict(plan.settings),
        "configs": plan.configs,
        "trials": records,
        "ranking": _ranking(plan.configs, records),
        "complete": True,
    }


def run_sweep(spec: SweepSpec, *, workers: int | None = None, on_result: Callable[[], None] | None = None) -> dict:
    """:func:`plan_sweep` then :func:`execute_sweep` (see the package docstring)."""
    return execute_sweep(plan_sweep(spec), workers=workers, on_result=on_result)
