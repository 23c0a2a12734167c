"""The training sections of the ``irl-vessel`` study: episodes of ``train_irl`` on a scenario, each
episode's weights evaluated frozen on one held-out seed, and the settling checks over the last ten."""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from usv_envs.rollout import rollout, run_metrics
from usv_envs.scenario import load_scenario

from ...vessel import IRLController, USVIRLConfig, canceled_game, value_error
from ..controllers import make_controller
from ..training import train_irl

EVAL_SEED = 10_000  # the held-out episode every training stage is evaluated on (training: usv_envs.seeds)

# section name -> (its scenarios, the options of :func:`training`)
TRAINING_SECTIONS = {
    "training": (("paper", "calm", "waves"), {}),
    "training_without_residual_input": (("paper", "calm"), {"residual_input": False}),
    "training_averaged": (("paper", "calm", "waves"), {"average": True}),
}


def metrics(traj) -> dict:
    """J2, the position RMSE after 30 s, whether the run diverged and the saturation fraction."""
    m = run_metrics(traj)
    return {k: m[k] for k in ("J2", "rmse_position_after_30s", "diverged", "saturation_fraction")}


def best_response(Kw, lim):
    """The follower ``w = clip(Kw theta, -lim, lim)`` (the canceled game's best response to a gain)."""

    def follower(obs):  # obs[3:6] is theta (usv_envs.simulator's observation layout)
        return np.clip(np.asarray(obs)[..., 3:6] @ Kw.T, -lim, lim)

    return follower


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


def training(
    scenario: str, episodes: int, probing: float, seed: int, *, residual_input: bool = True, average: bool = False
) -> dict:
    """``episodes`` training episodes (randomized episodes, ``usv_envs.seeds``); after each, the weights the
    next episode starts from are evaluated frozen on the held-out seed :data:`EVAL_SEED`, so J2 compares
    policies, not episodes. ``average``: ``train irl --average`` (the running mean of the episodes' final weights)."""
    evals, errors, last_ctrl = [], [], []

    def after_episode(ctrl):
        last_ctrl[:] = [ctrl]
        frozen = _frozen(ctrl)
        errors.append(float(value_error(frozen)[0]))
        evals.append(metrics(rollout(frozen, scenario, seed=EVAL_SEED))["J2"])

    with tempfile.TemporaryDirectory() as tmp:
        cfg = replace(USVIRLConfig(), probing=probing, residual_input=residual_input)
        train_irl(  # the raw learning (every episode's result kept, no held-out check): what the guard acts on
            scenario,
            episodes=episodes,
            seed=seed,
            out=tmp,
            on_episode=after_episode,
            config=cfg,
            average=average,
            guard=False,
            heldout=0,
        )
        rows = list(np.genfromtxt(Path(tmp) / "progress.csv", delimiter=",", names=True))
    prior = metrics(rollout(make_controller("irl-no-learning", scenario), scenario, seed=EVAL_SEED))["J2"]
    # the last policy and the prior against the follower the game is about: the canceled game's best response
    sc = load_scenario(scenario)
    fol = best_response(canceled_game(sc, "stackelberg").K_follower, np.asarray(sc.follower_limits))
    makers = {"prior": lambda: make_controller("irl-no-learning", sc), "last": lambda: _frozen(last_ctrl[0])}
    attacked = {name: metrics(rollout(make(), sc, seed=EVAL_SEED, follower=fol))["J2"] for name, make in makers.items()}
    J2 = np.array(evals)
    norms = np.array([[r[f"norm_{k}"] for k in ("W1c", "W1a", "W2c", "W2a")] for r in rows])
    last = slice(max(0, episodes - 10), episodes)
    out = {
        "episodes": episodes,
        "probing_N": probing,
        "residual_input": residual_input,
        "average": average,
        "eval_seed": EVAL_SEED,
        "eval_J2": J2.tolist(),
        "prior_eval_J2": prior,
        "eval_J2_best_response_follower": {"prior": attacked["prior"], "last": attacked["last"]},
        "training_episode_J2": [float(r["J2"]) for r in rows],
        "weight_norms_W1c_W1a_W2c_W2a": norms.tolist(),
        "value_error": errors,
        "last10_eval_J2_spread": float(np.ptp(J2[last]) / np.mean(J2[last])),
        "last10_weight_norm_change": float(np.max(np.ptp(norms[last], axis=0) / np.mean(norms[last], axis=0))),
        "last_eval_J2_not_above_first": bool(J2[-1] <= J2[0]),
    }
    print(
        f"train {scenario} (residual input {residual_input}, average {average}): eval J2 (seed {EVAL_SEED}) "
        f"prior {prior:.1f}, after episode 1 {J2[0]:.1f}, last {J2[-1]:.1f}; last-10 spread "
        f"{out['last10_eval_J2_spread']:.4f}, weight change {out['last10_weight_norm_change']:.4f}; value error "
        f"{errors[0]:.3f} (1 episode) -> {errors[-1]:.3f} (min {min(errors):.3f})",
        flush=True,
    )
    return out
