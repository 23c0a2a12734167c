"""The leader modes on the vessel's game with a load state (issue 22, part 4): nominal J2 and the worst case.

For each mode (``stackelberg``, ``nash``, ``commitment``) the analytic leader of
:func:`stackelberg_irl.vessel.disturbance_game.disturbance_game` (the disturbance split's game: ``--q-scale``,
``--follower-weight``, discount 0.01/s), and:

- its **nominal J2** on the paper's exact experiment (seed 0; J2* = 3761.7): the law of
  ``scripts/vessel_game_split.py`` (a cancelling start, the load observer, then ``v = K x``), which is the disturbance
  split's law with that leader frozen (``tests/test_disturbance_split.py``), and the position RMSE after 30 s;
- its **worst case in the game**: the leader's discounted value against the follower's best response to its gain
  (:func:`stackelberg_irl.lq.gain_value`; ``trace(S P2 S)`` over the (theta, J'e) block, ``S`` the split's
  ``state_scale``: the expected cost from a state of typical size), against the game's follower and against the
  paper's (its input weight ``G`` unscaled, a follower three times as strong).

The commitment is the leader's best against a best-responding follower by construction (it starts from the other
two gains and keeps the best: ``stackelberg_irl.lq``). The same laws against a trained PPO adversary:
``scripts/vessel_game_adversary.py``.

    python scripts/vessel_game_modes.py --json results/vessel_game_modes.json
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np
from vessel_game_probe import windows, write_report
from vessel_game_split import SplitLaw

from stackelberg_irl.lq import NoStabilizingSolution, gain_value, paper_costs
from stackelberg_irl.vessel.config import DisturbanceConfig
from stackelberg_irl.vessel.disturbance_game import N_STATE, disturbance_game_matrices, follower_state_weight
from stackelberg_irl.vessel.disturbance_game import disturbance_game as game
from usv_envs.scenario import load_scenario

# the law of scripts/vessel_game_split.py as the split runs it: its observer, start and switch (also the adversary's)
LAW = {"omega": 1.0, "bandwidth": 5.0, "kin": True, "perfect": False, "switch": "sat", "hold": 1.0, "stiff": 0.3}


def worst_case(sc, K, q_scale: float, follower_weight: float, discount: float, scale) -> float:
    """``trace(S P2 S)`` of the leader's gain ``K`` (3, 12) against the best response of a follower of weight
    ``follower_weight`` (infinite when that response destabilizes the loop)."""
    A, B, Q = disturbance_game_matrices(sc, q_scale=q_scale)
    follower, leader = paper_costs(Q, sc.R, sc.G, sc.R, m=3, n=N_STATE)
    follower = replace(follower, Q=-follower_state_weight(sc, Q, q_scale), G=follower_weight * follower.G)
    try:
        P2 = gain_value(A - 0.5 * discount * np.eye(N_STATE), B, K, follower=follower, leader=leader)
    except NoStabilizingSolution:
        return float("inf")
    S = np.diag(scale)
    return float(np.trace(S @ P2[:6, :6] @ S))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    d = DisturbanceConfig()
    p.add_argument("--q-scale", type=float, default=d.q_scale)
    p.add_argument("--follower-weight", type=float, default=d.follower_weight)
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    sc = load_scenario("paper").without_randomization()
    discount = 1e-2
    rows = []
    for mode in ("stackelberg", "nash", "commitment"):
        sol = game(sc, mode, discount=discount, q_scale=args.q_scale, follower_weight=args.follower_weight)
        run = windows(SplitLaw(sc, -sol.K_leader, **LAW), sc)
        row = {"mode": mode, "J2": run["J2"], "rmse_position_after_30s": run["rmse_position_after_30s"]}
        for name, weight in (("game_follower", args.follower_weight), ("paper_follower", 1.0)):
            row[f"worst_case_{name}"] = worst_case(sc, sol.K_leader, args.q_scale, weight, discount, d.state_scale)
        rows.append(row)
        print(json.dumps(row), flush=True)
    return write_report("vessel_game_modes", argv, args, rows)


if __name__ == "__main__":
    raise SystemExit(main())
