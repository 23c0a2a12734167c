"""Evaluate every shipped pre-trained leader on its own scenario and write the index.

For each folder ``baselines/pretrained/ALGO_SCENARIO`` this runs one deterministic
episode (seed 0) and records the command that made the model (from its config.json)
and its metrics in ``baselines/pretrained/index.json``; ``tests/test_pretrained.py``
checks that the shipped models still give these numbers.

    python scripts/pretrained_index.py            # rewrite the index
    python scripts/pretrained_index.py --check    # compare with it, exit 1 on a difference
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from importlib import resources
from pathlib import Path

from baselines.sb3 import SB3Leader
from usv_envs.files import atomic_write_text
from usv_envs.rollout import rollout, run_metrics

KEYS = ("rmse_position", "rmse_position_after_10s", "rmse_heading", "control_energy", "saturation_fraction")


def training_command(meta: dict) -> str:
    cmd = f"usv-stackelberg train {meta['algo']} --scenario {meta['scenario']['name']} --seed {meta['seed']}"
    if meta.get("torch_threads") == 1:  # recorded since the SAC leaders; the first PPO ones used 2 threads
        cmd = "OMP_NUM_THREADS=1 " + cmd
    curve = meta.get("eval_curve")
    if curve:
        cmd += f" --eval-every {int(curve[0][0])}"
    return cmd


def entry(path: Path) -> dict:
    meta = json.loads((path / "config.json").read_text())
    leader = SB3Leader.load(path)
    m = run_metrics(rollout(leader, leader.scenario, seed=0))
    return {
        "algo": meta["algo"], "scenario": meta["scenario"]["name"], "steps": meta["steps"],
        "command": training_command(meta), "eval_seed": 0, "diverged": m["diverged"],
        **{k: m[k] for k in KEYS},
    }  # fmt: skip


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--check", action="store_true", help="compare with the index instead of writing it")
    args = p.parse_args()
    root = Path(str(resources.files("baselines").joinpath("pretrained")))
    index = {p.name: entry(p) for p in sorted(root.iterdir()) if (p / "config.json").is_file()}
    target = root / "index.json"
    if args.check:
        old = json.loads(target.read_text())
        bad = [
            n for n in index
            if n not in old or any(not math.isclose(index[n][k], old[n][k], rel_tol=1e-6) for k in KEYS)
        ]  # fmt: skip
        print("index matches" if not bad and set(old) == set(index) else f"differences: {bad or set(old) ^ set(index)}")
        return 0 if not bad and set(old) == set(index) else 1
    atomic_write_text(target, json.dumps(index, indent=2) + "\n")
    for name, e in index.items():
        print(f"{name:12s} RMSE after 10 s {e['rmse_position_after_10s']:.4f} m   {e['command']}")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
