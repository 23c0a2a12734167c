"""The ground truth of the learned-feedback split: the analytic game of the canceled vessel system."""

from __future__ import annotations

import numpy as np

from usv_envs.scenario import load_scenario

from ..laws import weights_to_matrix
from ..lq import NoStabilizingSolution, gain_value, leader_cost, paper_costs, solve_lq_game

__all__ = ["canceled_gain_value", "canceled_game", "value_error"]


def canceled_game(scenario, leader: str = "stackelberg"):
    """The analytic game of the learned-feedback split (docs/method.md section 4): after the cancellation
    the velocity-error system is ``theta_dot ~ g (v + w)``, ``A = 0``, ``B = g = M^-1`` of the
    scenario's nominal model, with the scenario's weights (cross weight ``R``). Returns the
    :class:`~stackelberg_irl.lq.LQGameSolution` of that leader mode: the ground truth of what the
    online learner reaches on the vessel."""
    sc = load_scenario(scenario)
    M = sc.nominal.mass_matrix
    key = (M.tobytes(), sc.Q.tobytes(), sc.R.tobytes(), sc.G.tobytes(), leader)
    if key not in _CANCELED:  # the commitment's search takes about a second: once per model and weights
        _CANCELED[key] = solve_lq_game(
            np.zeros((3, 3)), np.linalg.inv(M), Q=sc.Q, R=sc.R, G=sc.G, cross=sc.R, leader=leader
        )
    return _CANCELED[key]


_CANCELED: dict = {}


def canceled_gain_value(scenario, K) -> np.ndarray:
    """``P2`` of the leader's gain ``v = K theta`` in the canceled game against the follower's best response,
    or, for a gain the follower's best response could destabilize (no stabilizing Riccati solution), against
    no follower (``w = 0``)."""
    sc = load_scenario(scenario)
    g = np.linalg.inv(sc.nominal.mass_matrix)
    follower, leader = paper_costs(sc.Q, sc.R, sc.G, sc.R, m=3, n=3)
    A = np.zeros((3, 3))
    try:
        return gain_value(A, g, K, follower=follower, leader=leader)
    except NoStabilizingSolution:
        return leader_cost(A, g, K, Kw=np.zeros((3, 3)), leader=leader)


def value_error(ctrl) -> np.ndarray:
    """Per run, the relative Frobenius error of the leader's learned value ``P2`` (``W2c`` through
    docs/method.md's ``W -> P`` convention) against its analytic value in :func:`canceled_game`: the game's
    ``P_leader`` of the leader mode, or for the commitment leader the value of the gain it applies
    against the follower's best response; for the disturbance split, against the analytic (theta, J'e) block
    of its game (:meth:`~stackelberg_irl.vessel.disturbance_split.DisturbanceSplit.exact_value`)."""
    if ctrl.split == "disturbance":  # the (theta, J'e) block of its game (disturbance_split)
        exact = ctrl.disturbance.exact_value()
        P2 = ctrl.disturbance.learned_value(ctrl.learner.W2c)
        return np.linalg.norm(P2 - exact, axis=(1, 2)) / np.linalg.norm(exact)
    if ctrl.split != "learned-feedback":
        raise ValueError(
            "value_error: the backstepping split learns a residual on top of its known part, not the value of the "
            "canceled game; use value_split='learned-feedback'"
        )
    P2 = weights_to_matrix(ctrl.learner.W2c, 3)
    if ctrl.learner.commitment:
        exact = np.stack([canceled_gain_value(ctrl.scenario, K) for K in ctrl.learner.K2])
    else:
        exact = canceled_game(ctrl.scenario, ctrl.config.learner.leader).P_leader[None]
    return np.linalg.norm(P2 - exact, axis=(1, 2)) / np.linalg.norm(exact, axis=(1, 2))
