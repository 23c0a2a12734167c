"""``usv-stackelberg train NAME``: one subcommand per controller the registry says is trainable, with the
arguments of its trainer (online IRL over episodes, or a Stable-Baselines3 leader)."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from .choices import FOLLOWERS, HELDOUT_EPISODES, LEADER_MODES, TRAINABLE_EPISODES, TRAINABLE_SB3, VALUE_SPLITS
from .common import NONNEG, POSITIVE, SCENARIO_HELP, bar, one_of

__all__ = ["add_train"]


def cmd_train_episodes(args: argparse.Namespace) -> int:
    from usv_envs.scenario import load_scenario
    from usv_envs.seeds import training_seed

    from ..experiments.training import LearningMadeWorse, train_irl

    sc = load_scenario(args.scenario)
    training_seed(args.seed, args.episodes - 1)  # the episodes' env seeds exist: checked before any work
    checks = args.episodes + 1 if args.heldout else 0  # held-out checks: a batch each (the start's, each episode's)
    with bar((args.episodes + checks) * sc.horizon_steps, f"train {args.algo} on {sc.name}") as b:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", LearningMadeWorse)
            train_irl(
                sc,
                episodes=args.episodes,
                seed=args.seed,
                out=args.out,
                leader=args.leader,
                resume=args.resume,
                on_step=lambda: b.update(1),
                probing=args.probing,
                value_split=args.value_split,
                average=args.average,
                guard=args.guard,
                heldout=args.heldout,
                prior_gain=args.prior_gain,
            )
    out = Path(args.out)
    print(f"wrote {out / 'model.pt'}, {out / 'progress.csv'}, checkpoints in {out / 'checkpoints'}")
    for w in caught:
        if issubclass(w.category, LearningMadeWorse):
            print(f"usv-stackelberg: warning: {w.message}", file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    return 0


def cmd_train_sb3(args: argparse.Namespace) -> int:
    from baselines.sb3 import load_hyperparams

    from ..experiments.controllers import REGISTRY
    from ..experiments.model_free import train_model_free

    algo = REGISTRY[args.algo].sb3_algorithm
    hp = load_hyperparams(algo, args.hyperparams)
    if args.resume is not None and not (Path(args.resume) / "state.json").is_file():
        raise ValueError(
            f"--resume {args.resume}: not a training state folder (no state.json; it is "
            f"OUT/checkpoints/last of an earlier run)"
        )
    steps = int(args.steps if args.steps is not None else hp.get("n_timesteps", 100_000))
    against = "no follower" if args.follower == "none" else f"the {args.follower} follower"
    with bar(steps, f"train {args.algo} on {args.scenario} against {against}") as b:
        train_model_free(
            algo,
            args.scenario,
            follower=args.follower,
            seed=args.seed,
            steps=steps,
            out=args.out,
            hyperparams=hp,
            on_steps=b.update,
            eval_every=args.eval_every,
            resume=args.resume,
        )
    out = Path(args.out)
    print(
        f"wrote {out / 'model'} (policy.pt, normalization.npz, config.json: what --model loads), rl-zoo3's layout "
        f"in {out / 'zoo'}, TensorBoard logs in {out / 'tensorboard'}, the training state in "
        f"{out / 'checkpoints' / 'last'}"
    )
    return 0


def _add_episodes(algos, name: str) -> None:
    t = algos.add_parser(name, help="episodes of online IRL learning; progress CSV, TensorBoard, checkpoints")
    t.add_argument("--scenario", default="paper", help=SCENARIO_HELP)
    t.add_argument(
        "--seed", type=NONNEG, default=0, help="seed; episode i runs env seed 1,000,000 + 100,000 SEED + i (default: 0)"
    )
    t.add_argument("--episodes", type=POSITIVE, default=5, help="number of episodes (default: 5)")
    t.add_argument("--leader", choices=LEADER_MODES, default="stackelberg", help="leader mode (default: stackelberg)")
    t.add_argument(
        "--probing",
        type=float,
        help="exploration amplitude in N of the training episodes (default: 0, 0.3 with --value-split disturbance; a "
        "resumed run keeps its own)",
    )
    t.add_argument(
        "--value-split",
        choices=VALUE_SPLITS,
        default="learned-feedback",
        help="the leader's value decomposition (default: learned-feedback)",
    )
    t.add_argument(
        "--average",
        action="store_true",
        help="start each episode from the running average of the episodes' final weights "
        "(a decreasing step 1/(k+1): the weights settle as episodes accumulate)",
    )
    t.add_argument(
        "--prior-gain",
        type=float,
        help="the learned-feedback split's initial policy v = -PRIOR_GAIN M theta, in 1/s (default: 0.5)",
    )
    t.add_argument(
        "--heldout",
        type=NONNEG,
        default=HELDOUT_EPISODES,
        help="held-out episodes that check the weights before the first episode and after each one: their J2, "
        f"RMSE and the value error go to progress.csv (0: no check; default: {HELDOUT_EPISODES})",
    )
    t.add_argument(
        "--no-guard",
        dest="guard",
        action="store_false",
        help="keep an episode's result even when it does worse on the held-out episodes than the weights it "
        "replaces (by default such a result is rejected)",
    )
    t.add_argument("--resume", help="continue from a checkpoint written by an earlier run")
    t.add_argument("--out", default="runs/train", help="output folder (default: runs/train)")
    t.set_defaults(func=cmd_train_episodes)


def _add_sb3(algos, name: str) -> None:
    t = algos.add_parser(name, help=f"a Stable-Baselines3 {name.upper()} leader; TensorBoard, checkpoints")
    t.add_argument("--scenario", default="paper", help=SCENARIO_HELP)
    seed = "seed; the training envs run env seeds from 1,000,000 + 100,000 SEED (default: 0)"
    t.add_argument("--seed", type=NONNEG, default=0, help=seed)
    t.add_argument("--steps", type=POSITIVE, help="env steps (default: the hyperparameter file's n_timesteps)")
    t.add_argument("--follower", choices=FOLLOWERS, default="none", help="the follower during training (default: none)")
    t.add_argument("--hyperparams", help="an rl-zoo3 style YAML file (default: the shipped one)")
    every = "evaluate every N steps: the learning curve in config.json and TensorBoard (default: 0)"
    t.add_argument("--eval-every", type=NONNEG, default=0, help=every)
    t.add_argument(
        "--resume",
        help="continue from OUT/checkpoints/last of an earlier run (a continuation, not bit-identical: the envs "
        "restart, SAC's buffer refills)",
    )
    t.add_argument("--out", default="runs/train", help="output folder (default: runs/train)")
    t.set_defaults(func=cmd_train_sb3)


def add_train(sub) -> None:
    episodes, sb3 = TRAINABLE_EPISODES, TRAINABLE_SB3
    what = one_of([*(f"{n} (episodes of online learning)" for n in episodes), *sb3])
    s = sub.add_parser("train", help=f"train a controller: {what}")
    algos = s.add_subparsers(dest="algo", required=True, metavar="{" + ",".join((*episodes, *sb3)) + "}")
    for name in episodes:
        _add_episodes(algos, name)
    for name in sb3:
        _add_sb3(algos, name)
