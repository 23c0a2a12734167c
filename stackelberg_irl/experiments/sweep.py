"""Hyperparameter and seed sweeps for the SB3 leaders, and gain sweeps for DOB-SMC, in a local process
pool or on Ray Tune.

A search space is a YAML mapping from a hyperparameter to a distribution (a dotted key
reaches into ``policy_kwargs``)::

    learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
    gamma: {uniform: [0.98, 0.995]}
    n_steps: {choice: [256, 512, 1024]}
    batch_size: {randint: [64, 257]}        # integers in [low, high)
    policy_kwargs.net_arch: {choice: [[64, 64], [128, 128]]}

``samples`` configurations are drawn from it by a NumPy generator seeded with ``seed``
(so every executor tries the same ones); ``samples=0`` runs the base hyperparameters
only (a seed sweep). Each configuration is trained once per training seed, and each
trained leader is scored by the mean position RMSE after 10 s (over the run if the
horizon is shorter) of deterministic episodes on the evaluation seeds, which are kept
apart from the training seeds. A configuration's objective is the mean over its training
seeds; a diverged evaluation makes it ``None`` (ranked last).

``executor="local"`` runs the trials in a process pool (no Ray needed);
``executor="ray"`` runs them as Ray Tune trials (one CPU each) on a running cluster
(``address``) or a local one, and with ``scheduler="asha"`` Tune's asynchronous
successive halving stops poor trials early on the intermediate evaluations
(``eval_every``). With the FIFO scheduler both executors give the same numbers.

``algo="dob-smc"`` and ``algo="irl"`` sweep the controllers that need no offline training with the
same machinery, sampler, evaluation seeds and objective, so "tuned against tuned" is one command per
method. A DOB-SMC configuration is a set of arguments of :meth:`baselines.DOBSMCGains.matched`
(``theta_gain``, ``observer_gain``, ``gamma1``, ``eps_scale``, ``phi``); an IRL configuration sets
fields of :class:`stackelberg_irl.usv.USVIRLConfig` (``prior_gain``, ``observer_gain``,
``identifier_gain``, ..., and ``learner.NAME`` for its :class:`~stackelberg_irl.learner.IRLConfig`:
``ls_ridge``, ``interval_steps``, ...), and each of its evaluation episodes learns online from the
configuration's start, as the benchmark's ``irl`` row does. Default spaces:
``baselines/hyperparams/{dob-smc,irl}_space.yml``. Nothing is trained offline (one training seed),
and each trial is the evaluation alone.

Outputs of :func:`write_sweep`: ``sweep.json`` (every trial), ``report.md`` (the
configurations ranked) and ``best.yml`` (the best configuration as an rl-zoo3 file for
``usv-stackelberg train ALGO --hyperparams best.yml``), or for DOB-SMC ``best.json`` (the best
gains as a DOB-SMC model file: ``evaluate --controller dob-smc --model best.json``,
``benchmark --model dob-smc=best.json``) and for IRL ``best.pt`` (the configuration with its
starting weights: ``--model irl=best.pt``).
"""

from __future__ import annotations

import copy
import inspect
import json
import math
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
import torch
import yaml

from baselines.dob_smc import DOBSMC, DOBSMCGains
from baselines.sb3_leaders import ENV_ID, OWN_KEYS, algorithm, load_hyperparams, train_sb3
from usv_envs.files import atomic_write_text
from usv_envs.rollout import late_rmse
from usv_envs.scenario import load_scenario
from usv_envs.seeds import TRAINING_SEEDS_FROM

from ..vessel import IRLController, USVIRLConfig
from .evaluation import evaluate
from .executors import EXECUTORS, Interrupted, imap_local, job_key, ray_session, run_resumable
from .report import markdown_table

__all__ = [
    "DISTRIBUTIONS", "SweepPlan", "Trial", "apply_overrides", "execute_sweep", "load_space", "plan_sweep",
    "run_sweep", "run_trial", "sample_configs", "write_sweep",
]  # fmt: skip

DISTRIBUTIONS = ("choice", "uniform", "loguniform", "randint")
SCHEDULERS = ("fifo", "asha")
ALGOS = ("ppo", "sac", "dob-smc", "irl")
DOB_SMC_KEYS = ("theta_gain", "observer_gain", "gamma1", "eps_scale", "phi")  # DOBSMCGains.matched's arguments
IRL_KEYS = ("prior_gain", "gamma_theta", "gamma_gamma", "gamma_h", "identifier_gain", "identifier_leak",
            "observer_gain", "probing")  # fmt: skip
IRL_LEARNER_KEYS = ("interval_steps", "ls_intervals", "ls_ridge", "ls_min_excitation", "ls_actor_step")
UNTRAINED = ("dob-smc", "irl")  # the configuration is the controller: nothing to train offline


def _dob_smc(sc, overrides: dict):
    return DOBSMC(sc, DOBSMCGains.matched(sc, **overrides))


def _irl(sc, overrides: dict):
    base = USVIRLConfig()
    top = {k: v for k, v in overrides.items() if not k.startswith("learner.")}
    inner = {k.split(".", 1)[1]: v for k, v in overrides.items() if k.startswith("learner.")}
    return IRLController(sc, replace(base, learner=replace(base.learner, **inner), **top))


BUILD = {"dob-smc": (_dob_smc, "best.json"), "irl": (_irl, "best.pt")}  # controller, and its best file


def _algo(algo: str) -> str:
    if algo not in ALGOS:
        raise ValueError(f"a sweep's algorithm must be one of {list(ALGOS)}, got {algo!r}")
    return algo


def _allowed_keys(algo: str) -> set[str]:
    if _algo(algo) == "dob-smc":
        return set(DOB_SMC_KEYS)
    if algo == "irl":
        return set(IRL_KEYS) | {f"learner.{k}" for k in IRL_LEARNER_KEYS}
    params = inspect.signature(algorithm(algo).__init__).parameters
    return {k for k in params if k not in ("self", "env", "policy", "seed", "device", "tensorboard_log")} | OWN_KEYS


def load_space(algo: str, source: str | Path | dict | None = None) -> dict[str, tuple[str, list]]:
    """The search space from a YAML file or mapping (default: ``baselines/hyperparams/ALGO_space.yml``),
    validated: each key a hyperparameter of ``algo`` (or ``policy_kwargs.NAME``), each value one
    distribution with valid bounds."""
    if source is None:
        text = resources.files("baselines").joinpath("hyperparams", f"{algo}_space.yml").read_text()
        data, where = yaml.safe_load(text), f"baselines/hyperparams/{algo}_space.yml"
    elif isinstance(source, dict):
        data, where = source, "search space"
    else:
        where = str(source)
        try:
            data = yaml.safe_load(Path(source).read_text())
        except OSError as err:
            raise ValueError(f"--space {source}: cannot read it ({err.strerror})") from None
        except yaml.YAMLError as err:
            raise ValueError(f"--space {source}: not valid YAML ({err})") from None
    if not isinstance(data, dict) or not data:
        raise ValueError(f"{where}: expected a non-empty mapping of hyperparameter -> distribution")
    allowed = _allowed_keys(algo)
    space: dict[str, tuple[str, list]] = {}
    for key, spec in data.items():
        nested = algo not in UNTRAINED and isinstance(key, str) and key.startswith("policy_kwargs.")
        if not isinstance(key, str) or not (key in allowed or nested):
            raise ValueError(f"{where}: {key!r} is not a hyperparameter of {algo} (expected one of {sorted(allowed)})")
        if not isinstance(spec, dict) or len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
            raise ValueError(f"{where}: {key}: expected one of {{choice: [...]}}, {{uniform: [lo, hi]}}, "
                             f"{{loguniform: [lo, hi]}}, {{randint: [lo, hi]}}, got {spec!r}")  # fmt: skip
        kind, args = next(iter(spec.items()))
        if not isinstance(args, list) or not args:
            raise ValueError(f"{where}: {key}: {kind} needs a non-empty list, got {args!r}")
        if kind != "choice":
            ok = len(args) == 2 and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args)
            if not ok or not args[0] < args[1]:
                raise ValueError(f"{where}: {key}: {kind} needs [low, high] numbers with low < high, got {args!r}")
            if kind == "loguniform" and args[0] <= 0:
                raise ValueError(f"{where}: {key}: loguniform needs low > 0, got {args[0]!r}")
            if kind == "randint" and not all(isinstance(a, int) for a in args):
                raise ValueError(f"{where}: {key}: randint needs integer bounds, got {args!r}")
        space[key] = (kind, list(args))
    return space


def sample_configs(space: dict[str, tuple[str, list]], n: int, seed: int) -> list[dict]:
    """``n`` configurations drawn from ``space`` (keys in sorted order, one generator)."""
    if n < 0:
        raise ValueError(f"samples must be >= 0, got {n}")
    rng = np.random.default_rng(seed)
    configs = []
    for _ in range(n):
        cfg = {}
        for key in sorted(space):
            kind, args = space[key]
            if kind == "choice":
                cfg[key] = copy.deepcopy(args[int(rng.integers(len(args)))])
            elif kind == "uniform":
                cfg[key] = float(rng.uniform(args[0], args[1]))
            elif kind == "loguniform":
                cfg[key] = float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))
            else:
                cfg[key] = int(rng.integers(args[0], args[1]))
        configs.append(cfg)
    return configs


def apply_overrides(hyperparams: dict, overrides: dict) -> dict:
    """A copy of ``hyperparams`` with ``overrides`` set (``policy_kwargs.NAME`` sets a policy kwarg)."""
    hp = copy.deepcopy(hyperparams)
    for key, value in overrides.items():
        if key.startswith("policy_kwargs."):
            hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), key.split(".", 1)[1]: copy.deepcopy(value)}
        else:
            hp[key] = copy.deepcopy(value)
    return hp


@dataclass(frozen=True)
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


# what a trial minimizes over its evaluation seeds: the mean position RMSE after 10 s (m), or the mean of the
# leader's game cost J2 = int r2 dt (the paper's criterion, which also charges the control effort)
OBJECTIVES = {
    "rmse": "mean over training seeds of the mean position RMSE after 10 s (m) on the evaluation seeds",
    "J2": "mean over training seeds of the mean leader cost J2 = int r2 dt on the evaluation seeds",
}


def _objective(runs: list[dict], objective: str = "rmse") -> float | None:
    if any(r["diverged"] for r in runs):
        return None
    return float(np.mean([late_rmse(r) if objective == "rmse" else r["J2"] for r in runs]))


def _untrained_trial(trial: Trial) -> tuple[dict, None, str | None]:
    """A DOB-SMC or IRL configuration scored on the evaluation seeds (nothing to train offline); the
    controller saved with ``out``."""
    sc = load_scenario(trial.scenario)
    build, best = BUILD[trial.algo]
    try:
        ctrl = build(sc, trial.overrides)
    except (TypeError, ValueError) as err:
        raise ValueError(f"sweep {trial.algo}: configuration {trial.overrides}: {err}") from None
    model = None
    if trial.out:
        Path(trial.out).mkdir(parents=True, exist_ok=True)
        model = str(Path(trial.out) / ("model" + Path(best).suffix))
        ctrl.save(model)
    return evaluate(ctrl, sc, trial.eval_seeds), None, model


def run_trial(trial: Trial, on_eval: Callable[[int, float], object] | None = None) -> dict:
    """Train one leader (DOB-SMC: none) and score it on the evaluation seeds; the trial's JSON-ready record."""
    torch.set_num_threads(1)
    if trial.algo in UNTRAINED:
        result, curve, model = _untrained_trial(trial)
    else:
        result, curve, model = _sb3_trial(trial, on_eval)
    runs = [{k: r[k] for k in ("seed", "rmse_position", "rmse_position_after_10s", "J2", "diverged")}
            for r in result["runs"]]  # fmt: skip
    return {
        "trial": trial.index, "config": trial.config, "seed": trial.seed, "overrides": trial.overrides,
        "steps": trial.steps, "objective": _objective(runs, trial.objective), "eval_runs": runs,
        "eval_curve": curve, "model": model, "stopped_early": False,
    }  # fmt: skip


def _sb3_trial(trial: Trial, on_eval) -> tuple[dict, list | None, str | None]:
    with tempfile.TemporaryDirectory(prefix="usv-sweep-") as tmp:
        out = Path(trial.out) if trial.out else Path(tmp)
        leader = train_sb3(trial.algo, trial.scenario, seed=trial.seed, steps=trial.steps, out=out,
                           hyperparams=trial.hyperparams, eval_every=trial.eval_every, on_eval=on_eval)  # fmt: skip
        result = evaluate(leader, load_scenario(trial.scenario), trial.eval_seeds)
    return result, leader.config.get("eval_curve"), str(out / "model") if trial.out else None


def _tune_trainable(config: dict, trials: list[Trial]) -> None:
    from ray import tune

    trial = trials[config["trial"]]

    def intermediate(steps: int, rmse: float) -> None:
        if steps < trial.steps:  # the last rung is the final result below (ASHA stops a trial at max_t)
            tune.report({"rmse": rmse, "env_steps": steps})

    record = run_trial(trial, on_eval=intermediate)
    final = record["objective"]
    tune.report({"rmse": math.inf if final is None else final, "env_steps": trial.steps,
                 "record": json.dumps(record)})  # fmt: skip


def _run_tune(trials: list[Trial], workers, address, scheduler: str, storage: Path, on_result) -> list[dict]:
    with ray_session(workers, address, need="ray[tune]"):
        from ray import tune
        from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

        if scheduler == "asha":
            steps = max(t.steps for t in trials)
            grace = min(t.eval_every for t in trials)
            sched = ASHAScheduler(time_attr="env_steps", max_t=steps, grace_period=grace, reduction_factor=2)
        else:
            sched = FIFOScheduler()
        tuner = tune.Tuner(
            tune.with_resources(tune.with_parameters(_tune_trainable, trials=trials), {"cpu": 1}),
            param_space={"trial": tune.grid_search(list(range(len(trials))))},
            tune_config=tune.TuneConfig(
                metric="rmse", mode="min", scheduler=sched, max_concurrent_trials=workers or None
            ),  # fmt: skip
            run_config=tune.RunConfig(name="sweep", storage_path=str(storage.resolve()), verbose=0),
        )
        grid = tuner.fit()
        records: dict[int, dict] = {}
        for res in grid:
            if res.error is not None:
                raise RuntimeError(f"sweep trial {res.config.get('trial')} failed: {res.error}")
            i = int(res.config["trial"])
            m = res.metrics or {}
            if "record" in m:
                records[i] = json.loads(m["record"])
            else:  # stopped by the scheduler after an intermediate evaluation
                t = trials[i]
                records[i] = {
                    "trial": i, "config": t.config, "seed": t.seed, "overrides": t.overrides, "steps": t.steps,
                    "objective": None, "eval_runs": [], "eval_curve": None, "model": None, "stopped_early": True,
                    "stopped_at_steps": m.get("env_steps"), "last_eval_rmse": m.get("rmse"),
                }  # fmt: skip
            if on_result:
                on_result()
        return [records[i] for i in range(len(trials))]


@dataclass(frozen=True)
class SweepPlan:
    """A validated sweep: the drawn configurations, the trials and where and how they run."""

    settings: dict
    configs: list
    trials: list
    out: Path
    address: str | None = None


def plan_sweep(
    algo: str,
    scenario="paper",
    space=None,
    samples: int = 8,
    steps: int | None = None,
    seed: int = 0,
    train_seeds=(0,),
    eval_seeds=(1000, 1001, 1002),
    eval_every: int = 0,
    hyperparams: dict | None = None,
    executor: str = "local",
    scheduler: str = "fifo",
    address: str | None = None,
    out: str | Path = "runs/sweep",
    keep_models: bool = False,
    objective: str = "rmse",
) -> SweepPlan:
    """Check every argument and draw the configurations; nothing runs yet (see :func:`execute_sweep`)."""
    untrained = _algo(algo) in UNTRAINED
    if executor not in EXECUTORS:
        raise ValueError(f"--executor must be one of {list(EXECUTORS)}, got {executor!r}")
    if scheduler not in SCHEDULERS:
        raise ValueError(f"--scheduler must be one of {list(SCHEDULERS)}, got {scheduler!r}")
    if scheduler == "asha" and (executor != "ray" or eval_every <= 0):
        raise ValueError("--scheduler asha needs --executor ray and --eval-every N > 0 (its intermediate results)")
    if objective not in OBJECTIVES:
        raise ValueError(f"--objective must be one of {list(OBJECTIVES)}, got {objective!r}")
    if scheduler == "asha" and objective != "rmse":
        raise ValueError("--scheduler asha stops trials on their intermediate position RMSE: it needs --objective rmse")
    if address and executor != "ray":
        raise ValueError("--address is for --executor ray")
    if eval_every < 0:
        raise ValueError(f"--eval-every must be >= 0, got {eval_every}")
    train_seeds, eval_seeds = [int(s) for s in train_seeds], [int(s) for s in eval_seeds]
    if not train_seeds or not eval_seeds:
        raise ValueError("a sweep needs at least one training seed and one evaluation seed")
    shared = sorted(s for s in eval_seeds if s >= TRAINING_SEEDS_FROM)
    if shared:  # training draws its episodes from env seeds >= TRAINING_SEEDS_FROM (usv_envs.seeds)
        raise ValueError(
            f"evaluation seeds {shared} are in the training episodes' env seeds (>= {TRAINING_SEEDS_FROM})"
        )
    sc = load_scenario(scenario)
    if untrained:  # nothing to train: the configuration is the controller
        if hyperparams is not None or steps is not None or eval_every:
            raise ValueError(f"sweep {algo} trains nothing: --hyperparams, --steps and --eval-every are for ppo/sac")
        if len(train_seeds) != 1:
            raise ValueError(f"sweep {algo} has no training seeds (nothing is trained offline): give one --seeds "
                             f"value, got {train_seeds}")  # fmt: skip
        base, total = {}, 0
    else:
        base = dict(load_hyperparams(algo) if hyperparams is None else hyperparams)
        total = int(steps if steps is not None else base.get("n_timesteps", 100_000))
        if total < 1:
            raise ValueError(f"--steps must be >= 1, got {total}")
    configs = [{}] if samples == 0 else sample_configs(load_space(algo, space), samples, seed)
    out = Path(out)
    trials = [
        Trial(
            c * len(train_seeds) + j,
            c,
            algo,
            sc.config,
            apply_overrides(base, cfg),
            cfg,
            s,
            total,
            tuple(eval_seeds),
            eval_every,
            str((out / "trials" / f"{c:03d}_seed{s}").resolve()) if keep_models else None,
            objective,
        )  # fmt: skip
        for c, cfg in enumerate(configs)
        for j, s in enumerate(train_seeds)
    ]
    settings = {
        "algo": algo, "scenario": sc.name, "scenario_config": sc.config, "samples": samples, "steps": total,
        "seed": seed, "train_seeds": train_seeds, "eval_seeds": eval_seeds, "eval_every": eval_every,
        "executor": executor, "scheduler": scheduler, "base_hyperparams": base,
        "objective": OBJECTIVES[objective], "objective_key": objective,
    }  # fmt: skip
    return SweepPlan(settings, configs, trials, out, address)


class SweepInterrupted(Exception):
    """A local sweep stopped by an interrupt; its finished trials are written (``sweep.json``)."""

    def __init__(self, finished: int, total: int, path: Path) -> None:
        self.finished, self.total, self.path = finished, total, path
        super().__init__(f"sweep interrupted: {finished} of {total} trials finished, written to {path}; run the "
                         f"same command with --resume to complete it")  # fmt: skip


def execute_sweep(plan: SweepPlan, workers: int | None = None, on_result: Callable[[], None] | None = None,
                  resume: bool = False) -> dict:  # fmt: skip
    """Run a plan's trials; returns ``{"settings", "configs", "trials", "ranking"}``. With the local
    executor each finished trial is written at once to ``OUT/done/KEY.json``; an interrupt writes
    ``sweep.json`` with the finished trials (``complete`` false) and raises :class:`SweepInterrupted`;
    ``resume`` reuses the finished trials of the same plan (the numbers of an uninterrupted sweep).
    Ray Tune keeps its own experiment folder (``OUT/tune``)."""
    trials = plan.trials
    plan.out.mkdir(parents=True, exist_ok=True)
    if plan.settings["executor"] == "ray":
        if resume:
            raise ValueError("--resume is for the local executor (Ray Tune keeps its own state in OUT/tune)")
        records = _run_tune(trials, workers, plan.address, plan.settings["scheduler"], plan.out / "tune", on_result)
    else:
        keys = [job_key(asdict(t)) for t in trials]
        try:
            records = run_resumable(run_trial, trials, keys, plan.out / "done", resume,
                                    lambda f, xs: imap_local(f, xs, workers),
                                    (lambda _: on_result()) if on_result else None)  # fmt: skip
        except Interrupted as stop:
            done = [r for r in stop.results if r is not None]
            path = plan.out / "sweep.json"
            data = {"settings": dict(plan.settings), "configs": plan.configs, "trials": done, "complete": False}
            atomic_write_text(path, json.dumps(data, indent=2) + "\n")
            raise SweepInterrupted(len(done), len(trials), path) from None
    ranking = []
    for c, cfg in enumerate(plan.configs):
        objs = [r["objective"] for r in records if r["config"] == c]
        ok = all(o is not None for o in objs)
        ranking.append({"config": c, "overrides": cfg, "objective": float(np.mean(objs)) if ok else None,
                        "per_seed": objs})  # fmt: skip
    ranking.sort(key=lambda r: (r["objective"] is None, r["objective"] or 0.0, r["config"]))
    return {"settings": dict(plan.settings), "configs": plan.configs, "trials": records, "ranking": ranking,
            "complete": True}  # fmt: skip


def run_sweep(algo: str, *args, workers: int | None = None, on_result: Callable[[], None] | None = None, **kwargs):
    """``plan_sweep(algo, *args, **kwargs)`` then :func:`execute_sweep` (see the module docstring)."""
    return execute_sweep(plan_sweep(algo, *args, **kwargs), workers, on_result)


def report_markdown(sweep: dict) -> str:
    s = sweep["settings"]
    rows = []
    for rank, r in enumerate(sweep["ranking"], 1):
        obj = "-" if r["objective"] is None else f"{r['objective']:.4g}"
        per = ", ".join("-" if o is None else f"{o:.4g}" for o in r["per_seed"])
        over = ", ".join(f"{k}={v}" for k, v in r["overrides"].items()) or "(base hyperparameters)"
        rows.append([str(rank), str(r["config"]), obj, per, over])
    head = [
        f"# {s['algo'].upper()} sweep on {s['scenario']}",
        "",
        f"{len(sweep['configs'])} configuration(s) x training seeds {s['train_seeds']}, "
        + (
            "nothing trained offline (the configuration is the controller)"
            if s["algo"] in UNTRAINED
            else f"{s['steps']:,} env steps each"
        )
        + f", scored on evaluation seeds {s['eval_seeds']} ({s['executor']} executor, {s['scheduler']} scheduler).",
        f"Objective: {s['objective']}; lower is better; '-' is a diverged or early-stopped run.",
        "",
    ]
    unit = "(m)" if s.get("objective_key", "rmse") == "rmse" else "(J2)"
    table = markdown_table(["rank", "config", f"objective {unit}", "per training seed", "overrides"], rows)
    return "\n".join(head) + table + "\n"


def write_sweep(sweep: dict, out: str | Path, command: str = "") -> list[Path]:
    """Write ``sweep.json``, ``report.md`` and ``best.yml`` (if any configuration has an objective)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = {**sweep, "command": command}
    paths = [out / "sweep.json", out / "report.md"]
    atomic_write_text(paths[0], json.dumps(data, indent=2) + "\n")
    atomic_write_text(paths[1], report_markdown(sweep) + (f"\nCommand: `{command}`\n" if command else ""))
    best = sweep["ranking"][0]
    algo = sweep["settings"]["algo"]
    if best["objective"] is not None and algo in UNTRAINED:
        build, name = BUILD[algo]
        build(load_scenario(sweep["settings"]["scenario_config"]), best["overrides"]).save(out / name)
        paths.append(out / name)
    elif best["objective"] is not None:
        hp = apply_overrides(sweep["settings"]["base_hyperparams"], best["overrides"])
        unit = " m" if sweep["settings"].get("objective_key", "rmse") == "rmse" else " (J2)"
        header = (f"# best of the sweep: config {best['config']}, objective {best['objective']:.4g}{unit} after "
                  f"{sweep['settings']['steps']:,} training steps (n_timesteps below is the base file's)\n"
                  + (f"# {command}\n" if command else ""))  # fmt: skip
        atomic_write_text(out / "best.yml", header + yaml.safe_dump({ENV_ID: hp}, sort_keys=False))
        paths.append(out / "best.yml")
    return paths
