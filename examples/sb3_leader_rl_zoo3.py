"""A Stable-Baselines3 leader through rl-zoo3: train it, play it with rl-zoo3's own enjoy, score it here.

    python examples/sb3_leader_rl_zoo3.py                              # PPO on calm, 200,000 env steps
    python examples/sb3_leader_rl_zoo3.py --steps 256 --out /tmp/ppo   # a smoke run

usv-stackelberg train ppo reads an rl-zoo3 hyperparameter file (baselines/hyperparams/ppo.yml unless
--hyperparams) and writes two things: the project's own unpickle-free leader (OUT/model, what
evaluate --model loads) and rl-zoo3's layout (OUT/zoo/ppo/USVStackelberg-v0_1), which
python -m rl_zoo3.enjoy plays as it plays any zoo agent (pip install '.[zoo]' installs it).
Going the other way, python -m rl_zoo3.train --algo ppo --env USVStackelberg-v0 -conf
baselines/hyperparams/ppo.yml trains with the zoo itself (docs/guides/ecosystem.md).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path


def run(argv: list[str]) -> None:
    print("$ " + " ".join(argv), flush=True)
    subprocess.run(argv, check=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algo", choices=("ppo", "sac"), default="ppo")
    p.add_argument("--scenario", default="calm")
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--out", default="runs/my_ppo")
    args = p.parse_args(argv)
    out = Path(args.out)
    cli = [sys.executable, "-m", "stackelberg_irl.cli"]
    run([*cli, "train", args.algo, "--scenario", args.scenario, "--steps", str(args.steps), "--out", str(out)])
    env = ["--algo", args.algo, "--env", "USVStackelberg-v0", "-f", str(out / "zoo"), "--exp-id", "1"]
    run([sys.executable, "-m", "rl_zoo3.enjoy", *env, "-n", "200", "--no-render"])
    run([*cli, "evaluate", "--controller", args.algo, "--model", str(out / "model"), "--scenario", args.scenario])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
