"""Training-seed spread of trained leaders: each model on the same evaluation seeds, as JSON.

For every model folder given (the same controller trained with different ``--seed``), the model runs
on ``--scenario`` for every evaluation seed; the report gives each model's mean metrics and, across
the models, their mean and standard deviation (the spread due to the training seed):

    python scripts/seed_study.py --controller ppo --models runs/ppo_s0/model,runs/ppo_s1/model,runs/ppo_s2/model \\
        --scenario paper --seeds 0-9 --out results/seed_study_ppo.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.experiments.evaluation import evaluate, parse_seeds
from usv_envs.files import atomic_write_text
from usv_envs.scenario import load_scenario

KEYS = ("J2", "rmse_position_after_30s", "rmse_heading_after_30s", "settling_time", "saturated_time")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--controller", required=True, help="registry name (ppo, sac, ...)")
    p.add_argument("--models", required=True, help="comma list of model folders or files")
    p.add_argument("--scenario", default="paper")
    p.add_argument("--seeds", default="0-9", help="evaluation seeds")
    p.add_argument("--out", required=True)
    args = p.parse_args()
    sc, seeds = load_scenario(args.scenario), parse_seeds(args.seeds)
    models = []
    for path in (m.strip() for m in args.models.split(",") if m.strip()):
        runs = evaluate(make_controller(args.controller, sc, path), sc, seeds)["runs"]
        config = Path(path) / "config.json"
        seed = json.loads(config.read_text()).get("seed") if config.is_file() else None
        means = {}
        for k in KEYS:
            vals = [r[k] for r in runs if r[k] is not None]
            means[k] = float(np.mean(vals)) if vals else None
        models.append({"model": path, "training_seed": seed, "diverged": sum(r["diverged"] for r in runs),
                       "settled_runs": sum(r["settling_time"] is not None for r in runs), "mean": means})  # fmt: skip
    spread = {}
    for k in KEYS:
        vals = [m["mean"][k] for m in models if m["mean"][k] is not None]
        spread[k] = {"mean": float(np.mean(vals)), "std": float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0,
                     "models_with_a_value": len(vals)} if vals else None  # fmt: skip
    result = {"controller": args.controller, "scenario": sc.name, "seeds": seeds, "models": models,
              "across_training_seeds": spread}  # fmt: skip
    atomic_write_text(args.out, json.dumps(result, indent=2) + "\n")
    for m in models:
        row = "  ".join(f"{k} {m['mean'][k]:.4g}" if m["mean"][k] is not None else f"{k} -" for k in KEYS)
        print(f"{args.controller} training seed {m['training_seed']}: {row}  settled {m['settled_runs']}/{len(seeds)}")
    for k, v in spread.items():
        if v is not None:
            print(f"  {k:26s} {v['mean']:.4g} +- {v['std']:.3g} (sd over {v['models_with_a_value']} training seeds)")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
