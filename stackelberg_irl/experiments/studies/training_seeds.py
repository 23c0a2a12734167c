r"""Training-seed spread of trained leaders: each model on the same evaluation seeds, as JSON.

For every model folder given (the same controller trained with different ``--seed``), the model runs
on ``--scenario`` for every evaluation seed; the report gives each model's mean metrics and, across
the models, their mean and standard deviation (the spread due to the training seed):

    usv-stackelberg study training-seeds --controller ppo \\
        --models runs/ppo_s0/model,runs/ppo_s1/model,runs/ppo_s2/model \\
        --scenario paper --seeds 0-9 --out results/seed_study_ppo.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from usv_envs.files import write_json
from usv_envs.scenario import load_scenario

from ..controllers import make_controller
from ..evaluation import evaluate, parse_seeds

KEYS = ("J2", "rmse_position_after_30s", "rmse_heading_after_30s", "settling_time", "saturated_time")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controller", required=True, help="registry name (ppo, sac, ...)")
    p.add_argument("--models", required=True, help="comma list of model folders or files")
    p.add_argument("--scenario", default="paper")
    p.add_argument("--seeds", default="0-9", help="evaluation seeds")
    p.add_argument("--out", required=True)


def _mean(values: list) -> float | None:
    """The mean of the values that are not None (None if there are none)."""
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def model_row(controller: str, path: str, sc, seeds: list[int]) -> dict:
    """One model's evaluation: its training seed (from its ``config.json``), diverged and settled run
    counts, and the mean of each of :data:`KEYS` over the seeds."""
    runs = evaluate(make_controller(controller, sc, path), sc, seeds, compute="off")["runs"]
    config = Path(path) / "config.json"
    seed = json.loads(config.read_text()).get("seed") if config.is_file() else None
    return {
        "model": path,
        "training_seed": seed,
        "diverged": sum(r["diverged"] for r in runs),
        "settled_runs": sum(r["settling_time"] is not None for r in runs),
        "mean": {k: _mean([r[k] for r in runs]) for k in KEYS},
    }


def spread(models: list[dict]) -> dict:
    """Per key, the mean and sample standard deviation (0 for one model) of the models' means."""
    out = {}
    for k in KEYS:
        vals = [m["mean"][k] for m in models if m["mean"][k] is not None]
        std = float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
        out[k] = {"mean": float(np.mean(vals)), "std": std, "models_with_a_value": len(vals)} if vals else None
    return out


def run(args: argparse.Namespace) -> None:
    sc, seeds = load_scenario(args.scenario), parse_seeds(args.seeds)
    paths = [m.strip() for m in args.models.split(",") if m.strip()]
    models = [model_row(args.controller, path, sc, seeds) for path in paths]
    across = spread(models)
    result = {
        "controller": args.controller,
        "scenario": sc.name,
        "seeds": seeds,
        "models": models,
        "across_training_seeds": across,
    }
    write_json(args.out, result)
    for m in models:
        row = "  ".join(f"{k} {m['mean'][k]:.4g}" if m["mean"][k] is not None else f"{k} -" for k in KEYS)
        print(f"{args.controller} training seed {m['training_seed']}: {row}  settled {m['settled_runs']}/{len(seeds)}")
    for k, v in across.items():
        if v is not None:
            print(f"  {k:26s} {v['mean']:.4g} +- {v['std']:.3g} (sd over {v['models_with_a_value']} training seeds)")
    print(f"wrote {args.out}")
