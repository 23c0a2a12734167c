"""The disturbance game's leader with its feedback block learned online by IRL and its load feedforward from the game.

A probe for issue 22, part 1, the successor of ``scripts/vessel_game_learned.py`` (which learns the whole
12-state value and cannot: the three axes' loads share one frequency, so the load states of a window lie on a
two-dimensional subspace and the regressor's load features are degenerate). Here the learner's state is only
``s = [theta, J'e]`` (6) and its input is the whole matched force beyond the base, ``v_applied + h_hat`` (the
estimated harmonic load enters ``theta_dot`` through ``M^-1`` as the leader's input does): its game is the
(theta, J'e) block of :func:`stackelberg_irl.vessel.disturbance_game.disturbance_game` (the load states are
uncontrollable, so that block is the 6-state game's value), and the load, a large known input, is what
excites the data. The command is

    v = K_fb s + K_ff [h, h_dot]     (K_fb the learner's leader gain; K_ff the game's load columns, analytic)

plus probing noise while it learns. The learner takes data only from ``--settle`` s after the switch to the
game's law (the saturated transient is far from the linear game: the analytic evaluation of the prior's
policy leaves 31 % of a window's Bellman equations unexplained there, 4-5 % later). Each episode trains on the
randomized ``paper`` (training seeds ``usv_envs.seeds.training_seed``), from where the last one ended; then,
unless ``--no-guard``, the result is kept only if it costs no more J2 on a held-out randomized episode
(``usv_envs.seeds.heldout_seeds``) than the weights kept so far, as ``train irl`` does. The frozen law is
scored on the paper's exact experiment (seed 0; J2* = 3761.7): J2, the position RMSE after 30 s, and the
leader's value error against the game's analytic (theta, J'e) block (relative Frobenius).

Measured with the defaults (game ``--q-scale 2 --follower-weight 3``, whose analytic leader with the same
feedforward costs 4031.7: ``scripts/vessel_game_split.py --gain stackelberg --follower-weight 3``; the start
is the analytic leader for a Q 20 times stiffer, J2 4415.0, RMSE after 30 s 0.031 m, value error 0.48):

- training seed 0, 20 episodes: J2 4166.7 after one, 4050.3 after three, 4025.7 after 13 (11 of the 20
  episodes' results kept); value error 0.48 -> 0.20; RMSE after 30 s 0.081 m. Learning lowers the vessel's
  J2 by 8.8 % and reaches the game's own optimum on it; the issue's target (4137) is met from episode 2;
- training seed 1, 10 episodes: 4191.9, 4142.3, 4058.4 after three, 4052.6 after eight; value error 0.29;
- the value error stays above 0.10: the learner evaluates the vessel's closed loop, which the linear game
  only approximates (on this episode the game's ``d/dt J'e = theta - G1 J'e`` leaves 9 % of the surge and 33 %
  of the sway position error's one-step change unexplained, 1 % of theta's; it leaves out the frame's rotation,
  ``-r S J'e``, for one), and the held-out check refuses about half the updates;
- without the guard the learning diverges after a few episodes (``--no-guard``: 4166.7, 4088.6, 4050.3, then
  J2 293,241 at episode 4; with ``--actor-step 1`` 4140.8 then 102,405 at episode 2; adding ``--monotone``
  4155.1, then 108,009 at episode 4); with ``--definite`` every update is refused (the game's value has an
  eigenvalue near 0 along a J'e direction, which the estimate's noise takes below 0).

Where it does not learn: from a weak start (``--prior-q-scale 0.1``, J2 on the exact experiment 5221, value error
0.19) the excitation gate refuses every window (5 episodes: 15 windows, 0 updates); on ``realistic`` (``--scenario
realistic``) the law never switches to the game (with sensor noise the cancelling law never stays inside the
actuator limits for ``--hold`` s), so the learner takes no data and the law is the cancelling one throughout
(J2 10,384 on its exact experiment).

What this probe does not settle: the feedforward ``K_ff`` is the analytic game's, not learned or adapted to the
learned feedback; the game's follower weight (3) is a choice (``vessel_game_split.py`` measures the
trade-off). The controller's value split ``disturbance`` (:mod:`stackelberg_irl.vessel.disturbance_split`) grew
out of it.

    python scripts/vessel_game_feedback.py --episodes 20 --json F
    python scripts/vessel_game_feedback.py --seed 1 --json F
    python scripts/vessel_game_feedback.py --episodes 5 --no-guard --json F
    python scripts/vessel_game_feedback.py --episodes 5 --prior-q-scale 0.1 --json F     # and --scenario realistic
"""

from __future__ import annotations

import argparse
import copy
import sys

import numpy as np
from vessel_game_probe import windows, write_report
from vessel_game_split import SplitLaw

from stackelberg_irl.laws import matrix_to_weights, weights_to_matrix
from stackelberg_irl.learner import IRLConfig, StackelbergIRL
from stackelberg_irl.vessel.disturbance_game import disturbance_game, disturbance_game_matrices
from usv_envs.rollout import rollout
from usv_envs.scenario import load_scenario
from usv_envs.seeds import heldout_seeds, training_seed

NS = 6  # theta, J'e


class FeedbackLearned(SplitLaw):
    """:class:`SplitLaw` whose feedback on ``s`` is the learner's leader and whose load columns are fixed."""

    name = "vessel-game-feedback"

    def __init__(self, sc, learner, K_ff, probe: float, seed: int, scale: np.ndarray, settle: float = 10.0, **law):
        super().__init__(sc, np.zeros((3, 12)), **law)
        self.learner, self.K_ff, self.probe_amp, self.learning = learner, K_ff, probe, True
        self.settle = settle  # s after the switch to the game's law before the learner takes data
        self.D = 1.0 / scale
        self.g = self.D[:, None] * disturbance_game_matrices(sc)[1][:NS]
        rng = np.random.default_rng(seed)
        self.freqs, self.phases = rng.uniform(0.2, 5.0, (6, 3)), rng.uniform(0, 2 * np.pi, (6, 3))

    def reset(self) -> None:
        super().reset()
        self.prev, self.k = None, 0
        self.learner.discard_interval()

    def feedback(self, x: np.ndarray) -> np.ndarray:
        v = self.learner.act((self.D * x[:NS])[None], self.g)[0][0] + self.K_ff @ x[NS:]
        if self.learning and self.game:
            v = v + self.probe_amp * np.sin(self.freqs * self.k * self.sc.dt + self.phases).sum(0) / 2.0
        self.k += 1
        return v

    def record(self, x: np.ndarray, v_applied: np.ndarray) -> None:
        h = x[NS::2]  # the load estimate on each axis (force)
        settled = self.game and self.k * self.sc.dt >= self.t_switch + self.settle
        if self.learning and settled and self.prev is not None:
            z0, z1 = self.D * self.prev[0], self.D * x[:NS]
            self.learner.observe(z0[None], self.prev[1][None], z1[None], self.g, dt=self.sc.dt)
        self.prev = (x[:NS].copy(), v_applied + h) if settled else None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=0, help="the training seed (training and held-out episodes)")
    p.add_argument("--scenario", default="paper", help="trained on it randomized, scored on its exact experiment")
    p.add_argument("--leader", choices=("stackelberg", "nash"), default="stackelberg")
    p.add_argument("--q-scale", type=float, default=2.0, help="the game's Q is this times the scenario's")
    p.add_argument("--follower-weight", type=float, default=3.0, help="the game's G is this times the scenario's")
    p.add_argument("--prior-q-scale", type=float, default=40.0, help="the start: the game's leader for this Q")
    p.add_argument("--discount", type=float, default=1e-2, help="1/s")
    p.add_argument("--probe", type=float, default=2.0, help="N: amplitude of each of six sinusoids per axis / 2")
    p.add_argument("--ls-intervals", type=int, default=200)
    p.add_argument("--interval-steps", type=int, default=10)
    p.add_argument("--ls-ridge", type=float, default=1e-4)
    p.add_argument("--min-excitation", type=float, default=1e-4, help="the excitation gate (0: none)")
    p.add_argument(
        "--scale",
        type=float,
        nargs=NS,
        default=[0.14, 0.06, 0.04, 0.06, 0.03, 0.012],
        help="typical sizes of theta (m/s, rad/s) and J'e (m, rad): the learner's units",
    )
    p.add_argument("--definite", action="store_true", help="refuse values that are not definite")
    p.add_argument("--monotone", action="store_true", help="IRLConfig.ls_monotone")
    p.add_argument("--actor-step", type=float, default=0.3, help="IRLConfig.ls_actor_step (1: policy iteration)")
    p.add_argument("--settle", type=float, default=10.0, help="s after the switch before the learner takes data")
    p.add_argument(
        "--no-guard",
        action="store_true",
        help="keep every episode's result (default: keep the last weights when an episode's result costs more J2 "
        "on a held-out randomized episode)",
    )
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    exact_sc = load_scenario(args.scenario).without_randomization()
    kw = {"discount": args.discount, "follower_weight": args.follower_weight}
    exact = disturbance_game(exact_sc, args.leader, q_scale=args.q_scale, **kw)
    prior = disturbance_game(exact_sc, args.leader, q_scale=args.prior_q_scale, **kw)
    K_ff = exact.K_leader[:, NS:]
    _, _, Q = disturbance_game_matrices(exact_sc, q_scale=args.q_scale)
    scale = np.asarray(args.scale, float)
    S = np.diag(scale)
    cfg = IRLConfig(
        leader=args.leader,
        critic="least_squares",
        interval_steps=args.interval_steps,
        ls_intervals=args.ls_intervals,
        discount=args.discount,
        ls_ridge=args.ls_ridge,
        definite_values=args.definite,
        ls_min_excitation=args.min_excitation,
        ls_monotone=args.monotone,
        ls_actor_step=args.actor_step,
    )
    G = args.follower_weight * np.asarray(exact_sc.G, float)
    learner = StackelbergIRL(
        NS, 3, S @ Q[:NS, :NS] @ S, exact_sc.R, G, exact_sc.R, cfg,
        leader_weights=matrix_to_weights(S @ prior.P_leader[:NS, :NS] @ S),
        follower_weights=matrix_to_weights(S @ prior.P_follower[:NS, :NS] @ S),
    )  # fmt: skip
    law = {"omega": 1.0, "bandwidth": 5.0, "kin": True, "perfect": False, "switch": "sat", "hold": 1.0, "stiff": 0.3}
    Sinv = np.diag(1.0 / scale)
    rows = []
    heldout = heldout_seeds(args.seed, 1)[0]

    def heldout_j2() -> float:
        c = FeedbackLearned(load_scenario(args.scenario), learner, K_ff, args.probe, 0, scale, args.settle, **law)
        c.learning = False
        tr = rollout(c, c.sc, seed=heldout)
        return float(tr["r2"].sum() * c.sc.dt)

    kept = (copy.deepcopy(learner.state_dict()), heldout_j2()) if not args.no_guard else None
    for episode in range(args.episodes + 1):
        reverted = False
        if episode:
            ctrl = FeedbackLearned(
                load_scenario(args.scenario), learner, K_ff, args.probe, episode, scale, args.settle, **law
            )
            rollout(ctrl, ctrl.sc, seed=training_seed(args.seed, episode - 1))
            if kept is not None:
                j = heldout_j2()
                reverted = not j <= kept[1]
                if reverted:
                    learner.load_state_dict(copy.deepcopy(kept[0]))
                else:
                    kept = (copy.deepcopy(learner.state_dict()), j)
        ctrl = FeedbackLearned(exact_sc, learner, K_ff, args.probe, 0, scale, **law)
        ctrl.learning = False
        P2 = Sinv @ weights_to_matrix(learner.W2c, NS)[0] @ Sinv
        P2x = exact.P_leader[:NS, :NS]
        err = float(np.linalg.norm(P2 - P2x) / np.linalg.norm(P2x))
        row = {"episode": episode, "value_error": err, "iterations": learner.iterations, "reverted": reverted}
        if kept is not None:
            row["heldout_J2"] = kept[1]
        row.update(rejected=learner.rejected, unexcited=learner.unexcited, **windows(ctrl, exact_sc))
        rows.append(row)
        print({k: round(v, 4) if isinstance(v, float) else v for k, v in row.items() if not isinstance(v, list)})
        sys.stdout.flush()
    return write_report("vessel_game_feedback", argv, args, rows)


if __name__ == "__main__":
    raise SystemExit(main())
