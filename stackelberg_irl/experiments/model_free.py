"""Training the model-free leaders against the followers the CLI names: none, fixed or adversarial.

``fixed`` is the worst-case follower of the linear-quadratic game (:func:`lq_worst_case_follower`),
the only follower that needs the learner's ground truth (:mod:`stackelberg_irl.lq`); the
others are :func:`baselines.sb3.train_sb3`'s own.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from baselines.sb3 import SB3Leader, train_sb3
from usv_envs.scenario import Scenario, load_scenario

from ..lq import solve_lq_game, velocity_error_linearization

__all__ = ["FOLLOWERS", "lq_worst_case_follower", "train_model_free"]

FOLLOWERS = ("none", "fixed", "adversarial")


def lq_worst_case_follower(scenario: Scenario | str) -> Callable[[np.ndarray], np.ndarray]:
    """``w = clip(Kw theta)``: the follower of the LQ game (:func:`stackelberg_irl.lq.solve_lq_game`,
    Stackelberg leader) on the nominal model's velocity-error linearization, within the
    follower's limits. Works on one observation or a batch."""
    sc = load_scenario(scenario)
    A, B = velocity_error_linearization(sc.nominal)
    Kw = solve_lq_game(A, B, Q=sc.Q, R=sc.R, G=sc.G).K_follower
    lim = np.asarray(sc.follower_limits)

    def follower(obs):
        theta = np.asarray(obs)[..., 3:6]
        return np.clip(theta @ Kw.T, -lim, lim)

    follower.name = "fixed"
    return follower


def train_model_free(algo: str, scenario="paper", follower: str = "none", **kwargs) -> SB3Leader:
    """:func:`baselines.sb3.train_sb3` with ``follower`` one of :data:`FOLLOWERS`."""
    if follower not in FOLLOWERS:
        raise ValueError(f"follower must be one of {list(FOLLOWERS)}, got {follower!r}")
    sc = load_scenario(scenario)
    # the follower sees the nominal model, the weights and the limits: the control period does not matter
    other = lq_worst_case_follower(sc) if follower == "fixed" else follower
    return train_sb3(algo, sc, follower=other, **kwargs)
