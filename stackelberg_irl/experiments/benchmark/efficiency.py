"""Sample efficiency: how many environment steps a controller needs to reach a position-RMSE target,
within one episode for an online learner, from the learning curve of its training for an SB3 leader."""

from __future__ import annotations

import numpy as np

from usv_envs.rollout import rollout
from usv_envs.scenario import load_scenario

from ..controllers import make_controller, resolve

__all__ = ["sample_efficiency", "steps_to_target"]


def steps_to_target(traj: dict, target: float, window: float = 10.0) -> int | None:
    """The first step at which the position RMSE over the trailing ``window`` seconds is at most
    ``target`` (None if never): how long an online learner needs within one episode."""
    t, e = traj["t"], traj["e"]
    dt = float(t[1] - t[0])
    w = max(1, int(round(window / dt)))
    e2 = e[:, 0] ** 2 + e[:, 1] ** 2
    c = np.concatenate([[0.0], np.cumsum(e2)])
    rolling = np.sqrt((c[w:] - c[:-w]) / w)  # rolling[i] covers steps i .. i + w - 1
    hit = np.flatnonzero(rolling <= target)
    return None if hit.size == 0 else int(hit[0] + w - 1)


def _from_learning_curve(leader, row: dict, target: float) -> None:
    """``row`` updated from the learning curve saved by ``train ... --eval-every N``: the training steps
    at the first evaluation at or under ``target``."""
    curve = leader.config.get("eval_curve")
    if not curve:
        row.update(steps=None, note="no learning curve: train with --eval-every N")
        return
    hit = [int(k) for k, r in curve if r <= target]
    budget = int(curve[-1][0])
    note = "training steps" if hit else f"not reached in {budget} training steps"
    row.update(steps=hit[0] if hit else None, budget=budget, best_rmse=min(r for _, r in curve), note=note)


def sample_efficiency(controllers, models, *, target: float = 0.1, seed: int = 0, scenario="paper") -> list[dict]:
    """Environment steps each controller needs to reach a position-RMSE target on ``scenario``.

    Online controllers (irl, and dob-smc as the no-learning reference) are measured within
    one episode (:func:`steps_to_target`); the SB3 leaders (ppo, sac) from the learning curve saved by
    ``train ... --eval-every N`` (training steps at the first evaluation at or under the
    target, the RMSE after 10 s of a deterministic episode).
    """
    rows = []
    sc = load_scenario(scenario)
    for c in controllers:
        row = {"controller": c, "scenario": sc.name, "target_rmse_m": target}
        if resolve(c).sb3_algorithm is not None:
            _from_learning_curve(make_controller(c, sc, models.get(c)), row, target)
        else:
            traj = rollout(make_controller(c, sc, models.get(c)), sc, seed=seed)
            k = steps_to_target(traj, target)
            note = "steps within one online episode" if k is not None else "not reached in the episode"
            row.update(steps=k, note=note)
        rows.append(row)
    return rows
