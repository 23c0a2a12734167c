"""The split law of ``scripts/vessel_game_split.py`` with its game's leader learned online by IRL on the vessel.

A probe for issue 22, part 1: can the IRL learner (:class:`stackelberg_irl.learner.StackelbergIRL`, discounted,
least squares) learn the disturbance game (:mod:`stackelberg_irl.vessel.disturbance_game`) from the vessel's
own data, and what does the learned leader cost? The law is ``vessel_game_split``'s (the base force, the 1
rad/s load observer, the cancelling law until it desaturates); only its feedback ``v`` on the game's state
``x = [theta, J'e, h, h_dot]`` (12) is the learner's leader policy, plus probing noise while it learns (a sum of
sinusoids of ``--probe`` N per axis, in the game's phase only). The learner sees ``x``, ``g = [M^-1; 0]`` and the
input applied beyond the base (clipped), never the drift; its follower is learned, not applied.

Each episode trains on the randomized ``paper`` (training seeds ``usv_envs.seeds.training_seed``), starting
from the weights the last one ended with; after it the frozen law is scored on the paper's exact experiment
(seed 0, no randomization; J2* = 3761.7): J2 and the position RMSE after 30 s, and the leader's value error
against the game's analytic value ``disturbance_game(...).P_leader`` (relative Frobenius). The start (episode
0) is the game's analytic leader for ``--prior-q-scale`` (a prior too stiff: 20 times the game's Q).

The learner works in scaled coordinates ``z = x / --scale`` (its value ``z' P_z z``), so that every feature is
of one order.

Measured (the learning does not work yet; the ground truth it should reach is tested in
``tests/test_disturbance_game.py``, where on the linear game it does):

- episode 0, the prior: J2 4425.2, position RMSE after 30 s 0.028 m, value error 0.39;
- with the vessel controller's safeguards (ridge 1e-4 toward the last critic, definite values, an excitation
  gate of 2e-4, the defaults here), every least-squares window is skipped as not exciting (4 in episode 1, 9
  after two): the interval regressor's smallest singular value is 6e-8 of its largest (3e-10 without the
  scaling). The cause is structural, not a matter of units: the three axes' loads are harmonics of one
  frequency, so within a window the six load states lie on a two-dimensional subspace and the features that
  pair them (``h_X h_N``, ``J'e h_N``, ...) are degenerate. Scaling each state by its RMS over an episode
  (``--scale 0.136 0.057 0.041 0.063 0.031 0.012 5.4 5.3 2.8 2.7 2.0 2.0``) leaves 2.3e-7, with 22 of the 78
  singular values below 1e-4 of the largest; longer intervals (``--interval-steps 50 --ls-intervals 100``) do
  not change it;
- without the gate (``--min-excitation 0``), every update is refused as not definite; without that check too
  (``--no-definite``), the ridge keeps the unexcited directions at their old values and the updates still
  diverge: after 1-3 episodes J2 33,343-183,965 (ridge 1e-2) and 49,873-88,137 (ridge 1e-4);
- ``--unguarded`` (plain least squares): the first episode's update diverges: value error 20.7, J2 1.1e7,
  position RMSE after 30 s 29 m.

``scripts/vessel_game_feedback.py`` learns only the (theta, J'e) block, where the data do excite.

    python scripts/vessel_game_learned.py --episodes 2 --json F               # the safeguards: nothing learned
    python scripts/vessel_game_learned.py --episodes 2 --unguarded --json F   # plain least squares: divergence
    python scripts/vessel_game_learned.py --episodes 3 --min-excitation 0 --no-definite --ls-ridge 1e-2 --json F
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from vessel_game_probe import windows, write_report
from vessel_game_split import SplitLaw

from stackelberg_irl.laws import matrix_to_weights, weights_to_matrix
from stackelberg_irl.learner import IRLConfig, StackelbergIRL
from stackelberg_irl.vessel.disturbance_game import N_STATE, disturbance_game, disturbance_game_matrices
from usv_envs.rollout import rollout
from usv_envs.scenario import load_scenario
from usv_envs.seeds import training_seed


class LearnedSplit(SplitLaw):
    """:class:`SplitLaw` whose feedback is the learner's leader (and, while learning, probing noise)."""

    name = "vessel-game-learned"

    def __init__(self, sc, learner: StackelbergIRL, probe: float, seed: int, scale: np.ndarray, **law):
        super().__init__(sc, np.zeros((3, N_STATE)), **law)
        self.learner, self.probe_amp, self.learning = learner, probe, True
        self.D = 1.0 / scale  # the learner's state z = D x: every feature of the same order
        self.g = self.D[:, None] * disturbance_game_matrices(sc)[1]
        rng = np.random.default_rng(seed)
        self.freqs, self.phases = rng.uniform(0.2, 5.0, (6, 3)), rng.uniform(0, 2 * np.pi, (6, 3))

    def reset(self) -> None:
        super().reset()
        self.prev, self.k = None, 0
        self.learner.discard_interval()

    def feedback(self, x: np.ndarray) -> np.ndarray:
        v = self.learner.act((self.D * x)[None], self.g)[0][0]
        if self.learning and self.game:
            v = v + self.probe_amp * np.sin(self.freqs * self.k * self.sc.dt + self.phases).sum(0) / 2.0
        self.k += 1
        return v

    def record(self, x: np.ndarray, v_applied: np.ndarray) -> None:
        if self.learning and self.game and self.prev is not None:
            z0, z1 = self.D * self.prev[0], self.D * x
            self.learner.observe(z0[None], self.prev[1][None], z1[None], self.g, dt=self.sc.dt)
        self.prev = (x.copy(), v_applied.copy()) if self.game else None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--leader", choices=("stackelberg", "nash"), default="stackelberg")
    p.add_argument("--q-scale", type=float, default=2.0)
    p.add_argument("--prior-q-scale", type=float, default=40.0)
    p.add_argument("--discount", type=float, default=1e-2)
    p.add_argument("--probe", type=float, default=2.0, help="N: amplitude of each of six sinusoids per axis / 2")
    p.add_argument("--ls-intervals", type=int, default=200)
    p.add_argument("--interval-steps", type=int, default=10)
    p.add_argument("--ls-ridge", type=float, default=1e-4)
    p.add_argument("--min-excitation", type=float, default=2e-4, help="the excitation gate (0: none)")
    p.add_argument("--no-definite", action="store_true", help="accept values that are not definite")
    p.add_argument("--unguarded", action="store_true", help="plain least squares: no ridge, no excitation gate")
    p.add_argument(
        "--scale",
        type=float,
        nargs="+",
        default=[0.05, 0.05, 1.0, 1.0],
        help="typical sizes of theta (m/s, rad/s), J'e (m, rad), h (N), h_dot (N/s): the learner's units "
        "(4 values, or 12: one per state)",
    )
    p.add_argument("--json", required=True)
    args = p.parse_args(argv)
    exact_sc = load_scenario("paper").without_randomization()
    exact = disturbance_game(exact_sc, args.leader, discount=args.discount, q_scale=args.q_scale)
    prior = disturbance_game(exact_sc, args.leader, discount=args.discount, q_scale=args.prior_q_scale)
    _, _, Q = disturbance_game_matrices(exact_sc, q_scale=args.q_scale)
    if len(args.scale) not in (4, N_STATE):
        p.error(f"--scale takes 4 or {N_STATE} values, got {len(args.scale)}")
    scale = np.asarray(args.scale, float)
    if len(scale) == 4:  # theta, J'e per axis; (h, h_dot) per axis
        scale = np.concatenate([np.repeat(scale[:2], 3), np.tile(scale[2:], 3)])
    S = np.diag(scale)  # x = S z: the learner's value z' P_z z = x' (S^-1 P_z S^-1) x, its weight S Q S
    cfg = IRLConfig(
        leader=args.leader,
        critic="least_squares",
        interval_steps=args.interval_steps,
        ls_intervals=args.ls_intervals,
        discount=args.discount,
        ls_ridge=0.0 if args.unguarded else args.ls_ridge,
        definite_values=not (
            args.unguarded or args.no_definite
        ),  # the vessel controller's safeguards (stackelberg_irl.vessel.config)
        ls_min_excitation=0.0 if args.unguarded else args.min_excitation,
    )
    sc0 = exact_sc
    learner = StackelbergIRL(
        N_STATE, 3, S @ Q @ S, sc0.R, sc0.G, sc0.R, cfg,
        leader_weights=matrix_to_weights(S @ prior.P_leader @ S),
        follower_weights=matrix_to_weights(S @ prior.P_follower @ S),
    )  # fmt: skip
    law = {"omega": 1.0, "bandwidth": 5.0, "kin": True, "perfect": False, "switch": "sat", "hold": 1.0, "stiff": 0.3}
    rows = []
    for episode in range(args.episodes + 1):
        if episode:  # train on a randomized episode, from where the last one ended
            ctrl = LearnedSplit(load_scenario("paper"), learner, args.probe, episode, scale, **law)
            rollout(ctrl, ctrl.sc, seed=training_seed(0, episode - 1))
        ctrl = LearnedSplit(exact_sc, learner, args.probe, 0, scale, **law)
        ctrl.learning = False
        Sinv = np.diag(1.0 / scale)
        P2 = Sinv @ weights_to_matrix(learner.W2c, N_STATE)[0] @ Sinv
        err = float(np.linalg.norm(P2 - exact.P_leader) / np.linalg.norm(exact.P_leader))
        row = {"episode": episode, "value_error": err, "iterations": learner.iterations}
        row.update(rejected=learner.rejected, unexcited=learner.unexcited, **windows(ctrl, exact_sc))
        rows.append(row)
        print({k: round(v, 4) if isinstance(v, float) else v for k, v in row.items() if not isinstance(v, list)})
        sys.stdout.flush()
    return write_report("vessel_game_learned", argv, args, rows)


if __name__ == "__main__":
    raise SystemExit(main())
