"""The leader modes on the vessel's game against a trained PPO adversary (issue 22, part 4).

Two kinds of leader per mode, each against a PPO follower within the scenario's ``follower_limits`` trained for
``--steps`` env steps to maximize that leader's J2 (:func:`stackelberg_irl.experiments.adversarial.
adversarial_robustness`: the adversary of ``benchmark --adversary-steps``, PPO seed = the seed, on training
episodes), then run with and without it on the held-out evaluation episode ``seed``:

- ``analytic (MODE)``: the game's analytic leader of each mode (``stackelberg``, ``nash``, ``commitment``) as a
  frozen law, the one of ``scripts/vessel_game_modes.py`` (its nominal J2 and its worst case in the game are
  there): the law of ``scripts/vessel_game_split.py`` with the game's gain (``--q-scale``, ``--follower-weight``,
  the split's defaults), the load model fixed at 1 rad/s (the paper's);
- ``irl-disturbance (MODE)``: the disturbance split learning online from its prior, as deployed (``stackelberg``
  and ``nash``: the split refuses a commitment leader, whose gain is not a value's gradient).

``--reference`` adds registry controllers (``irl`` by default). Reports J2 with and without the adversary, their
ratio, the position RMSE both ways, and per leader the mean and range over seeds. Runs in ``--workers``
processes. Writes JSON.

    python scripts/vessel_game_adversary.py --seeds 0 1 2 --steps 100000 --json results/vessel_game_adversary.json
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np
from vessel_game_modes import LAW
from vessel_game_split import SplitLaw

from stackelberg_irl.experiments.adversarial import adversarial_robustness
from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.vessel import IRLController, USVIRLConfig
from stackelberg_irl.vessel.disturbance_game import disturbance_game
from usv_envs.files import atomic_write_text
from usv_envs.scenario import load_scenario

MODES = ("stackelberg", "nash", "commitment")
LEARNED = ("stackelberg", "nash")  # the modes the split learns (it refuses a commitment leader)
LABELS = {"split": "irl-disturbance ({})", "analytic": "analytic ({})", "registry": "{}"}  # a job's leader


def split_leader(scenario: str, mode: str) -> IRLController:
    """The disturbance split with leader ``mode``, untrained (its prior), learning online."""
    cfg = USVIRLConfig.for_split("disturbance")
    return IRLController(load_scenario(scenario), replace(cfg, learner=replace(cfg.learner, leader=mode)))


def analytic_law(scenario: str, mode: str) -> SplitLaw:
    """The game's analytic leader of ``mode`` as a frozen law (``scripts/vessel_game_modes.py``'s), the split's
    game settings."""
    sc, cfg = load_scenario(scenario), USVIRLConfig.for_split("disturbance")
    d, discount = cfg.disturbance, cfg.learner.discount
    sol = disturbance_game(sc, mode, discount=discount, q_scale=d.q_scale, follower_weight=d.follower_weight)
    return SplitLaw(sc, -sol.K_leader, **LAW)


def _run(job: tuple[str, str, int], scenario: str, steps: int) -> dict:
    name, kind, seed = job
    build = {"split": split_leader, "analytic": analytic_law}.get(kind)
    make = partial(build, scenario, name) if build else partial(make_controller, name, scenario)
    row = adversarial_robustness(make, scenario, seed=seed, steps=steps)
    row.update(leader=LABELS[kind].format(name), scenario=scenario)
    print(json.dumps(row), flush=True)
    return row


def _key(row: dict) -> tuple:
    return row["leader"], row["seed"], row["adversary_steps"], row["scenario"]


def summarize(rows: list[dict]) -> list[dict]:
    """Per leader: mean and range over seeds of the nominal and attacked J2 and of their ratio."""
    out = []
    for leader in dict.fromkeys(r["leader"] for r in rows):
        mine = [r for r in rows if r["leader"] == leader]
        entry = {"leader": leader, "seeds": [r["seed"] for r in mine]}
        for key in ("leader_cost", "leader_cost_adversarial", "cost_ratio", "rmse_position_adversarial"):
            v = np.array([r[key] for r in mine])
            entry[key] = {"mean": float(v.mean()), "min": float(v.min()), "max": float(v.max())}
        out.append(entry)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="paper")
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--steps", type=int, default=100_000, help="the adversary's PPO steps per leader and seed")
    p.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    p.add_argument("--reference", nargs="*", default=["irl"], help="registry controllers run beside the modes")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--resume", action="store_true", help="keep the rows of JSON.rows.jsonl (an interrupted run's)")
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    if args.steps < 1 or args.workers < 1:
        p.error(f"--steps and --workers must be >= 1, got {args.steps} and {args.workers}")
    jobs = [(m, "analytic", s) for m in args.modes for s in args.seeds]
    jobs += [(m, "split", s) for m in args.modes if m in LEARNED for s in args.seeds]
    jobs += [(c, "registry", s) for c in args.reference for s in args.seeds]
    run = partial(_run, scenario=args.scenario, steps=args.steps)
    sidecar = Path(args.json + ".rows.jsonl")  # each finished job's row; --resume keeps them
    done = {}
    if args.resume and sidecar.exists():
        done = {_key(r): r for r in map(json.loads, sidecar.read_text().splitlines())}
    todo = [j for j in jobs if (LABELS[j[1]].format(j[0]), j[2], args.steps, args.scenario) not in done]
    with ProcessPoolExecutor(args.workers) as pool, sidecar.open("a" if args.resume else "w") as out:
        for row in pool.map(run, todo):
            done[_key(row)] = row
            out.write(json.dumps(row) + "\n")
            out.flush()
    rows = [done[(LABELS[k].format(n), s, args.steps, args.scenario)] for n, k, s in jobs]
    report = {"command": "python scripts/vessel_game_adversary.py " + " ".join(sys.argv[1:] if argv is None else argv)}
    report.update(vars(args), rows=rows, summary=summarize(rows))
    atomic_write_text(Path(args.json), json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
