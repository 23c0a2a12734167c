"""What the learning and the leader modes do, measured (issue 10), as JSON.

Sections (every number of the README's "What the learning does" tables):

- ``lq_modes``: the leader's cost trace(P2) against a best-responding follower of the three
  leader modes, model-based (:func:`stackelberg_irl.lq.solve_lq_game`) and learned model-free
  (:func:`~stackelberg_irl.lq.learn_lq_game`, :func:`~stackelberg_irl.lq.learn_lq_commitment`), on
  the method.md test vector, the CyberShip II linearization and the canceled nominal model (A = 0).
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

    python scripts/bench_irl_vessel.py --out results/bench_irl_vessel.json
    python scripts/bench_irl_vessel.py --sections training_averaged   # one section, the others kept
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from _bench import machine

from stackelberg_irl.experiments.controllers import make_controller
from stackelberg_irl.experiments.lq_learning import learn_lq_commitment, learn_lq_game
from stackelberg_irl.experiments.training import train_irl
from stackelberg_irl.laws import matrix_to_weights
from stackelberg_irl.lq import solve_lq_game, velocity_error_linearization
from stackelberg_irl.vessel import IRLController, USVIRLConfig, canceled_game, value_error
from usv_envs import cybership2
from usv_envs.files import atomic_write_text
from usv_envs.rollout import rollout, run_metrics
from usv_envs.scenario import BUILTIN_SCENARIOS, load_scenario

MODES = ("stackelberg", "nash", "commitment")


def lq_modes(seed: int) -> dict:
    M = cybership2().mass_matrix
    systems = {
        "test_vector": (np.array([[0.0, 1.0], [-1.0, -0.5]]), np.array([[0.0], [1.0]]),
                        dict(Q=np.eye(2), R=1.0, G=4.0, cross=0.6)),
        "cybership2_linearization": (*velocity_error_linearization(cybership2("skjetne2004")),
                                     dict(Q=20.3, R=0.38, G=0.89)),
        "canceled_nominal_A0": (np.zeros((3, 3)), np.linalg.inv(M), dict(Q=20.3, R=0.38, G=0.89)),
    }  # fmt: skip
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
            row[mode] = {"model_based": exact, "learned": float(np.trace(learned.P_leader)),
                         "wall_time_s": time.perf_counter() - t0}  # fmt: skip
            print(f"{name:26s} {mode:12s} model-based {exact:12.6f}  learned {row[mode]['learned']:12.6f}", flush=True)
        out[name] = row
    return out


def _metrics(traj) -> dict:
    m = run_metrics(traj)
    return {k: m[k] for k in ("J2", "rmse_position_after_30s", "diverged", "saturation_fraction")}


def _best_response(Kw, lim):
    def follower(obs):  # obs[3:6] is theta (usv_envs.simulator's observation layout)
        return np.clip(np.asarray(obs)[..., 3:6] @ Kw.T, -lim, lim)

    return follower


def vessel_modes(seed: int) -> dict:
    sc = load_scenario("paper")
    lim = np.asarray(sc.follower_limits)
    out = {}
    for mode in MODES:
        follower = _best_response(canceled_game(sc, mode).K_follower, lim)

        row = {}
        for label, fol in (("no_follower", None), ("best_response_follower", follower)):
            ctrl = make_controller("irl" if mode == "stackelberg" else f"irl-{mode}", sc)
            row[label] = _metrics(rollout(ctrl, sc, seed=seed, follower=fol))
        out[mode] = row
        print(f"paper {mode:12s} J2 {row['no_follower']['J2']:9.1f} (no follower)  "
              f"{row['best_response_follower']['J2']:9.1f} (best-response follower)", flush=True)  # fmt: skip
    return out


def ablation(seed: int) -> dict:
    out = {}
    for name in BUILTIN_SCENARIOS:
        sc = load_scenario(name)
        row = {c: _metrics(rollout(make_controller(c, sc), sc, seed=seed))
               for c in ("irl", "irl-no-learning", "irl-backstepping")}  # fmt: skip
        on, off = row["irl"]["J2"], row["irl-no-learning"]["J2"]
        row["J2_change_with_learning"] = on / off - 1.0
        out[name] = row
        print(f"{name:8s} J2 irl {on:9.1f}  no-learning {off:9.1f} ({100 * (on / off - 1):+.2f} %)  backstepping "
              f"{row['irl-backstepping']['J2']:9.1f}   RMSE30 {row['irl']['rmse_position_after_30s']:.4f} / "
              f"{row['irl-no-learning']['rmse_position_after_30s']:.4f} / "
              f"{row['irl-backstepping']['rmse_position_after_30s']:.4f} m", flush=True)  # fmt: skip
    return out


def fixed_gains(seed: int) -> dict:
    sc = load_scenario("paper")
    M = sc.nominal.mass_matrix
    laws = {f"-{k:g} M": -k * M for k in (0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.2)}
    laws.update({f"canceled-game {m}": canceled_game(sc, m).K_leader for m in MODES})
    out = {}
    for label, K in laws.items():
        base = USVIRLConfig()
        cfg = replace(base, learning=False, learner=replace(base.learner, leader="commitment"))
        ctrl = IRLController(sc, cfg, leader_gain=K)  # a fixed linear law on theta, on top of the cancellation
        out[label] = _metrics(rollout(ctrl, sc, seed=seed))
        print(f"fixed law {label:26s} J2 {out[label]['J2']:9.1f}  RMSE30 {out[label]['rmse_position_after_30s']:.4f}",
              flush=True)  # fmt: skip
    return out


EVAL_SEED = 10_000  # the held-out episode every training stage is evaluated on (training: usv_envs.seeds)


def _frozen(ctrl: IRLController) -> IRLController:
    """The weights the controller's next episode starts from (what its checkpoint holds), frozen (no
    learning, no probing)."""
    frozen = IRLController(ctrl.scenario, replace(ctrl.config, learning=False))
    weights, Wf = ctrl._initial
    frozen.learner.load_state_dict(weights)
    frozen.Wf = Wf.copy()
    frozen._initial = (frozen.learner.state_dict(), frozen.Wf.copy())
    frozen.reset()
    return frozen


def training(scenario: str, episodes: int, probing: float, seed: int, residual_input: bool = True,
             average: bool = False) -> dict:  # fmt: skip
    """``episodes`` training episodes (randomized episodes, ``usv_envs.seeds``); after each, the weights the
    next episode starts from are evaluated frozen on the held-out seed :data:`EVAL_SEED`, so J2 compares
    policies, not episodes. ``average``: ``train irl --average`` (the running mean of the episodes' final weights)."""
    evals, errors = [], []

    last_ctrl = []

    def after_episode(ctrl):
        last_ctrl[:] = [ctrl]
        frozen = _frozen(ctrl)
        errors.append(float(value_error(frozen)[0]))
        evals.append(_metrics(rollout(frozen, scenario, seed=EVAL_SEED))["J2"])

    with tempfile.TemporaryDirectory() as tmp:
        cfg = replace(USVIRLConfig(), probing=probing, residual_input=residual_input)
        train_irl(scenario, episodes, seed, tmp, on_episode=after_episode, config=cfg, average=average)
        rows = list(np.genfromtxt(Path(tmp) / "progress.csv", delimiter=",", names=True))
    prior = _metrics(rollout(make_controller("irl-no-learning", scenario), scenario, seed=EVAL_SEED))["J2"]
    # the last policy and the prior against the follower the game is about: the canceled game's best response
    sc = load_scenario(scenario)
    fol = _best_response(canceled_game(sc, "stackelberg").K_follower, np.asarray(sc.follower_limits))
    attacked = {name: _metrics(rollout(make(), sc, seed=EVAL_SEED, follower=fol))["J2"]
                for name, make in (("prior", lambda: make_controller("irl-no-learning", sc)),
                                   ("last", lambda: _frozen(last_ctrl[0])))}  # fmt: skip
    J2 = np.array(evals)
    norms = np.array([[r[f"norm_{k}"] for k in ("W1c", "W1a", "W2c", "W2a")] for r in rows])
    last = slice(max(0, episodes - 10), episodes)
    out = {
        "episodes": episodes, "probing_N": probing, "residual_input": residual_input, "average": average,
        "eval_seed": EVAL_SEED,
        "eval_J2": J2.tolist(), "prior_eval_J2": prior,
        "eval_J2_best_response_follower": {"prior": attacked["prior"], "last": attacked["last"]},
        "training_episode_J2": [float(r["J2"]) for r in rows],
        "weight_norms_W1c_W1a_W2c_W2a": norms.tolist(), "value_error": errors,
        "last10_eval_J2_spread": float(np.ptp(J2[last]) / np.mean(J2[last])),
        "last10_weight_norm_change": float(np.max(np.ptp(norms[last], axis=0) / np.mean(norms[last], axis=0))),
        "last_eval_J2_not_above_first": bool(J2[-1] <= J2[0]),
    }  # fmt: skip
    print(f"train {scenario} (residual input {residual_input}, average {average}): eval J2 (seed {EVAL_SEED}) "
          f"prior {prior:.1f}, "
          f"after episode 1 {J2[0]:.1f}, last {J2[-1]:.1f}; last-10 spread {out['last10_eval_J2_spread']:.4f}, "
          f"weight change {out['last10_weight_norm_change']:.4f}; value error {errors[0]:.3f} (1 episode) -> "
          f"{errors[-1]:.3f} (min {min(errors):.3f})", flush=True)  # fmt: skip
    return out


SECTIONS = {
    "lq_modes": lambda a: lq_modes(a.seed),
    "vessel_modes": lambda a: vessel_modes(a.seed),
    "ablation": lambda a: ablation(a.seed),
    "fixed_gains": lambda a: fixed_gains(a.seed),
    "training": lambda a: {sc: training(sc, a.episodes, a.probing, a.seed) for sc in ("paper", "calm", "waves")},
    "training_without_residual_input": lambda a: {sc: training(sc, a.episodes, a.probing, a.seed, False)
                                                  for sc in ("paper", "calm")},
    "training_averaged": lambda a: {sc: training(sc, a.episodes, a.probing, a.seed, average=True)
                                    for sc in ("paper", "calm", "waves")},
}  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="results/bench_irl_vessel.json")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=30)
    p.add_argument("--probing", type=float, default=1.0, help="exploration amplitude (N) of the training episodes")
    p.add_argument("--sections", default=",".join(SECTIONS),
                   help="comma list of " + ", ".join(SECTIONS) + " (default: all); the others already in --out "
                   "are kept")  # fmt: skip
    args = p.parse_args()
    chosen = [x for x in args.sections.split(",") if x]
    unknown = set(chosen) - set(SECTIONS)
    if unknown:
        p.error(f"--sections: unknown {sorted(unknown)}; expected some of {list(SECTIONS)}")
    t0 = time.perf_counter()
    out = Path(args.out)
    result = json.loads(out.read_text()) if out.is_file() and set(chosen) != set(SECTIONS) else {}
    result.update({"machine": machine(), "seed": args.seed})
    for name in chosen:
        result[name] = SECTIONS[name](args)
    result["wall_time_s"] = time.perf_counter() - t0
    atomic_write_text(out, json.dumps(result, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
