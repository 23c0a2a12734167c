r"""Train the online IRL leader on your own scenario, then compare it with the untrained one on held-out seeds.

    python examples/train_irl_on_my_scenario.py                    # examples/my_scenario.yaml, 10 episodes
    python examples/train_irl_on_my_scenario.py --episodes 1 --horizon 5 --out /tmp/irl

Training runs episodes on the scenario's randomized seeds (usv_envs.seeds.training_seed), checks each
episode's result on held-out training seeds and keeps it only when it does no worse there; the model is
written atomically to OUT/model.pt, with OUT/progress.csv (J2, value error, held-out J2 per episode) and
checkpoints to resume from. The comparison runs on evaluation seeds (0, 1, ...), which training never
sees. The same as commands:

    usv-stackelberg train irl --scenario examples/my_scenario.yaml --episodes 10 --out runs/my_irl
    usv-stackelberg evaluate --controller irl --model runs/my_irl/model.pt --scenario examples/my_scenario.yaml \
        --seeds 0-4
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from stackelberg_irl.experiments import evaluate, make_controller, parse_seeds
from stackelberg_irl.experiments.training import train_irl
from usv_envs import load_scenario

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=str(HERE / "my_scenario.yaml"))
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seeds", default="0-4", help="evaluation seeds")
    p.add_argument("--horizon", type=float, help="s: shorten every episode (a quick look)")
    p.add_argument("--out", default="runs/my_irl")
    args = p.parse_args(argv)
    sc = load_scenario(args.scenario)
    if args.horizon is not None:
        sc = load_scenario({**sc.config, "horizon": args.horizon})
    train_irl(sc, episodes=args.episodes, out=args.out)
    with open(Path(args.out) / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    kept = sum(r["accepted"] == "1" for r in rows)
    print(f"trained {args.episodes} episodes on {sc.name} ({kept} results kept); wrote {Path(args.out) / 'model.pt'}")
    seeds = parse_seeds(args.seeds)
    model = Path(args.out) / "model.pt"  # both go on learning online in the evaluation, as "irl" does
    for label, ctrl in (("untrained", make_controller("irl", sc)), ("trained", make_controller("irl", sc, model))):
        summary = evaluate(ctrl, sc, seeds)["summary"]
        print(f"{label:10s} J2 {summary['J2']['mean']:10.1f}   position RMSE {summary['rmse_position']['mean']:.3f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
