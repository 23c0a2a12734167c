"""What the learning and the leader modes do, measured, as JSON.

Sections (every number of the tables in docs/findings.md):

- ``lq_modes``: the leader's cost trace(P2) against a best-responding follower of the three
  leader modes, model-based (:func:`stackelberg_irl.lq.solve_lq_game`) and learned model-free
  (:func:`~stackelberg_irl.experiments.lq_learning.learn_lq_game`,
  :func:`~stackelberg_irl.experiments.lq_learning.learn_lq_commitment`), on the docs/method.md test vector,
  the CyberShip II linearization and the canceled nominal model (A = 0).
- ``vessel_modes``: the IRL controller in each leader mode on ``paper`` (one online episode), with
  no follower and with the follower applied as its best response to that mode's gain in the
  canceled game (``w = clip(Kw theta)``).
- ``ablation``: learning on vs off (``irl`` vs ``irl-no-learning``) and the backstepping split, one
  online episode on every built-in scenario: J2 and the position RMSE after 30 s.
- ``fixed_gains``: J2 on ``paper`` of fixed feedback laws ``v = -k M theta`` and of the canceled
  game's LQ gains (no learning): how much any theta feedback can change J2.
- ``training``: ``episodes`` training episodes (``train_irl``, probing ``--probing`` N, env seeds from 1,000,000:
  randomized episodes) on ``paper``, ``calm`` and ``waves`` (``training_without_residual_input``:
  ``paper`` and ``calm`` with ``residual_input`` off): after each episode the weights run frozen on a
  held-out seed (J2 of the policy, comparable across episodes) and the learned leader value is
  compared with the analytic P of the canceled game; the settling checks over the last 10 episodes.
- ``training_averaged``: the same with ``train irl --average`` (each episode starts from the running
  mean of the episodes' final weights) on ``paper``, ``calm`` and ``waves``.

    usv-stackelberg study irl-vessel --out results/bench_irl_vessel.json
    usv-stackelberg study irl-vessel --sections training_averaged   # one section, the others kept
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from usv_envs import cybership2
from usv_envs.files import machine, write_json
from usv_envs.rollout import rollout
from usv_envs.scenario import BUILTIN_SCENARIOS, load_scenario

from ...laws import matrix_to_weights
from ...lq import solve_lq_game, velocity_error_linearization
from ...vessel import canceled_game
from ..controllers import make_controller
from ..lq_learning import learn_lq_commitment, learn_lq_game
from .common import add_sections_argument, fixed_linear_law, previous_result
from .irl_training import TRAINING_SECTIONS, best_response, metrics, training

MODES = ("stackelberg", "nash", "commitment")


def lq_modes(seed: int) -> dict:
    M = cybership2().mass_matrix
    paper_weights = dict(Q=20.3, R=0.38, G=0.89)
    systems = {
        "test_vector": (
            np.array([[0.0, 1.0], [-1.0, -0.5]]),
            np.array([[0.0], [1.0]]),
            dict(Q=np.eye(2), R=1.0, G=4.0, cross=0.6),
        ),
        "cybership2_linearization": (*velocity_error_linearization(cybership2("skjetne2004")), paper_weights),
        "canceled_nominal_A0": (np.zeros((3, 3)), np.linalg.inv(M), paper_weights),
    }
    # A = 0 is not Hurwitz: the learner starts there from the vessel controller's prior v = -0.5 M theta
    start = {"canceled_nominal_A0": {"leader_weights": matrix_to_weights(0.5 * M @ (0.38 * M))}}
    out = {}
    for name, (A, B, w) in systems.items():
        row = {}
        for mode in MODES:
            t0 = time.perf_counter()
            exact = float(np.trace(solve_lq_game(A, B, **w, leader=mode).P_leader))
            opts = start.get(name, {})
            if mode == "commitment":
                learned = learn_lq_commitment(A, B, **w, seed=seed, **opts)
            else:
                learned = learn_lq_game(A, B, **w, leader=mode, seed=seed, **opts)
            learned_trace = float(np.trace(learned.P_leader))
            row[mode] = {"model_based": exact, "learned": learned_trace, "wall_time_s": time.perf_counter() - t0}
            print(f"{name:26s} {mode:12s} model-based {exact:12.6f}  learned {learned_trace:12.6f}", flush=True)
        out[name] = row
    return out


def vessel_modes(seed: int) -> dict:
    sc = load_scenario("paper")
    lim = np.asarray(sc.follower_limits)
    out = {}
    for mode in MODES:
        follower = best_response(canceled_game(sc, mode).K_follower, lim)
        row = {}
        for label, fol in (("no_follower", None), ("best_response_follower", follower)):
            ctrl = make_controller("irl" if mode == "stackelberg" else f"irl-{mode}", sc)
            row[label] = metrics(rollout(ctrl, sc, seed=seed, follower=fol))
        out[mode] = row
        alone, attacked = row["no_follower"]["J2"], row["best_response_follower"]["J2"]
        print(f"paper {mode:12s} J2 {alone:9.1f} (no follower)  {attacked:9.1f} (best-response follower)", flush=True)
    return out


def ablation(seed: int) -> dict:
    out = {}
    names = ("irl", "irl-no-learning", "irl-backstepping")
    for name in BUILTIN_SCENARIOS:
        sc = load_scenario(name)
        row = {c: metrics(rollout(make_controller(c, sc), sc, seed=seed)) for c in names}
        on, off = row["irl"]["J2"], row["irl-no-learning"]["J2"]
        row["J2_change_with_learning"] = on / off - 1.0
        out[name] = row
        rmse = " / ".join(f"{row[c]['rmse_position_after_30s']:.4f}" for c in names)
        print(
            f"{name:8s} J2 irl {on:9.1f}  no-learning {off:9.1f} ({100 * (on / off - 1):+.2f} %)  backstepping "
            f"{row['irl-backstepping']['J2']:9.1f}   RMSE30 {rmse} m",
            flush=True,
        )
    return out


def fixed_gains(seed: int) -> dict:
    sc = load_scenario("paper")
    M = sc.nominal.mass_matrix
    laws = {f"-{k:g} M": -k * M for k in (0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.2)}
    laws.update({f"canceled-game {m}": canceled_game(sc, m).K_leader for m in MODES})
    out = {}
    for label, K in laws.items():
        out[label] = metrics(rollout(fixed_linear_law(sc, K), sc, seed=seed))
        rmse = out[label]["rmse_position_after_30s"]
        print(f"fixed law {label:26s} J2 {out[label]['J2']:9.1f}  RMSE30 {rmse:.4f}", flush=True)
    return out


ONE_RUN_SECTIONS = {
    "lq_modes": lq_modes,
    "vessel_modes": vessel_modes,
    "ablation": ablation,
    "fixed_gains": fixed_gains,
}
SECTIONS = (*ONE_RUN_SECTIONS, *TRAINING_SECTIONS)


def section(name: str, args: argparse.Namespace):
    """The result of section ``name`` with the command line's seed, episodes and probing."""
    if name in TRAINING_SECTIONS:
        scenarios, options = TRAINING_SECTIONS[name]
        run = {"episodes": args.episodes, "probing": args.probing, "seed": args.seed, **options}
        return {sc: training(sc, **run) for sc in scenarios}
    return ONE_RUN_SECTIONS[name](args.seed)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="results/bench_irl_vessel.json")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=30)
    p.add_argument("--probing", type=float, default=1.0, help="exploration amplitude (N) of the training episodes")
    add_sections_argument(p, SECTIONS)


def run(args: argparse.Namespace) -> None:
    t0 = time.perf_counter()
    out = Path(args.out)
    result = previous_result(out, args.sections, SECTIONS)
    result.update({"machine": machine(), "seed": args.seed})
    for name in args.sections:
        result[name] = section(name, args)
    result["wall_time_s"] = time.perf_counter() - t0
    write_json(out, result)
    print(f"wrote {out}")
