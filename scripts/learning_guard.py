"""Does training the IRL leader make it worse? ``train irl`` with and without its guard, against learning off.

For each scenario: ``train irl`` (the library's :func:`~stackelberg_irl.experiments.training.train_irl`, its
defaults unless a flag says otherwise) with the guard and without it; each trained model is then evaluated as
``evaluate irl --model`` would (it goes on learning within the episode) beside the untrained ``irl`` (online
from the prior) and ``irl-no-learning`` (the prior, frozen), on the evaluation seeds (``paper``: the paper's
exact experiment, seed 0; otherwise seeds 0-9). Reports J2, the position RMSE after 30 s and the learned
value's ``value_error`` (against its game's analytic value), and the training runs' held-out checks. Within an
episode the guard does not act: ``irl-monotone`` is the untrained ``irl`` with ``IRLConfig.ls_monotone`` (a leader
update its own next evaluation finds worse is reverted), the check of whether the learner's own evidence catches
the harm there. ``--value-split disturbance`` runs the same for the disturbance split (``irl-disturbance``; its
frozen prior in place of ``irl-no-learning``; each trained model also evaluated frozen, ``trained_*_frozen``;
no ``irl-monotone``). ``--guard on`` (``off``) trains with the guard (without it) only. Writes JSON.

    python scripts/learning_guard.py --scenarios paper realistic --episodes 30 20 --json results/learning_guard.json
    python scripts/learning_guard.py --value-split disturbance --json results/learning_guard_disturbance.json
    python scripts/learning_guard.py --value-split disturbance --scenarios realistic --episodes 20 --guard on \
        --json results/learning_guard_disturbance_realistic.json
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.experiments.evaluation import evaluate
from stackelberg_irl.experiments.training import train_irl
from stackelberg_irl.vessel import IRLController, USVIRLConfig, value_error
from usv_envs.files import atomic_write_text
from usv_envs.scenario import load_scenario


def _summary(result: dict) -> dict:
    runs = result["runs"]
    late = [r["rmse_position_after_30s"] for r in runs]
    return {
        "J2": float(np.mean([r["J2"] for r in runs])),
        "rmse_position_after_30s": float(np.mean(late)),
        "diverged": int(sum(r["diverged"] for r in runs)),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenarios", nargs="+", default=["paper", "realistic"])
    p.add_argument("--episodes", nargs="+", type=int, default=[30, 20], help="per scenario")
    p.add_argument("--average", action="store_true", help="train with --average")
    p.add_argument("--prior-gain", type=float)
    p.add_argument("--value-split", choices=("learned-feedback", "disturbance"), default="learned-feedback")
    p.add_argument("--guard", choices=("both", "on", "off"), default="both", help="train with it, without, or both")
    p.add_argument("--out", default="runs/learning_guard", help="training folders")
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    if len(args.episodes) != len(args.scenarios):
        p.error("--episodes: one number per scenario")
    report = {"command": "python scripts/learning_guard.py " + " ".join(sys.argv[1:] if argv is None else argv)}
    for name, episodes in zip(args.scenarios, args.episodes):
        sc = load_scenario(name)
        test = sc.without_randomization() if name == "paper" else sc
        seeds = [0] if name == "paper" else list(range(10))
        row = {"episodes": episodes, "evaluated_on": "paper exact, seed 0" if name == "paper" else "seeds 0-9"}
        split = args.value_split
        base = USVIRLConfig.for_split(split)
        online = "irl" if split == "learned-feedback" else "irl-disturbance"  # and f"{online}-no-learning"
        row[online] = _summary(evaluate(IRLController(test, base), test, seeds, compute="off"))
        frozen = IRLController(test, replace(base, learning=False))
        row[f"{online}-no-learning"] = _summary(evaluate(frozen, test, seeds, compute="off"))
        if split == "learned-feedback":
            mono = IRLController(test, replace(base, learner=replace(base.learner, ls_monotone=True)))
            row["irl-monotone"] = _summary(evaluate(mono, test, seeds, compute="off"))
            row["irl-monotone"]["reverted"] = mono.learner.reverted
        for guard in {"both": (True, False), "on": (True,), "off": (False,)}[args.guard]:
            out = Path(args.out) / f"{name}_{split}_{'guard' if guard else 'no-guard'}"
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                kw = {"guard": guard, "average": args.average, "prior_gain": args.prior_gain, "value_split": split}
                ctrl = train_irl(sc, episodes, out=out, **kw)
            progress = list(csv.DictReader(open(out / "progress.csv")))
            trained = make_controller("irl", test, model=out / "model.pt")
            key = "trained_guard" if guard else "trained_no_guard"
            row[key + "_frozen"] = _summary(evaluate(trained.copy(learning=False), test, seeds, compute="off"))
            row[key] = {
                **_summary(evaluate(trained, test, seeds, compute="off")),
                "value_error": float(value_error(ctrl.copy())[0]),
                "accepted": sum(int(r["accepted"]) for r in progress),
                "heldout_J2_first": float(progress[0]["heldout_J2"]),
                "heldout_J2_last": float(progress[-1]["heldout_J2"]),
                "warnings": [str(w.message) for w in caught],
            }
        row["value_error_prior"] = float(value_error(IRLController(sc, base))[0])
        report[name] = row
        print(name, json.dumps(row, indent=1), flush=True)
    atomic_write_text(Path(args.json), json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
