"""Adversarial robustness: a bounded worst-case follower trained against a fixed leader.

For a leader (any controller with ``reset``/``act``), a PPO follower is trained on the
follower's view of ``USVStackelberg-v0`` (its forces bounded by the scenario's
``follower_limits``) while the leader plays as it would in deployment (an online learner
keeps learning, from its starting weights each episode). Its reward (``objective``):
``"leader-cost"`` (the default, the true worst case for the leader): ``+r2 dt``, it maximizes
the leader's cost J2; ``"follower-cost"``: ``-r1 dt``, the paper's follower (eq. 6), which
gains from tracking error but pays for its effort, so it is not the leader's worst case. The adversary
trains on its own episodes (env seeds from ``usv_envs.seeds.training_seed(seed, ADVERSARY_ENVS)``, never
an evaluation seed); the leader is then evaluated with and without it on the held-out episode ``seed``
(an episode the adversary never saw); the ratio of its cost ``J2 = int r2 dt`` is the game-theoretic
measure of how exploitable it is.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

from baselines.sb3 import (
    ADVERSARY_ENVS,
    NormalizedPolicy,
    ObsStats,
    build_model,
    load_adversary_hyperparams,
    physical_box,
    wrap_env,
)
from usv_envs.gym_env import USVStackelbergEnv
from usv_envs.rollout import leader_cost, rollout, run_metrics
from usv_envs.scenario import load_scenario
from usv_envs.seeds import training_seed
from usv_envs.validation import choice

__all__ = ["ADVERSARY_OBJECTIVES", "LeaderCostReward", "adversarial_robustness"]

ADVERSARY_OBJECTIVES = ("leader-cost", "follower-cost")


class LeaderCostReward(gym.Wrapper):
    """The follower env's reward replaced by the leader's running cost ``r2 dt``: a follower trained on it
    maximizes the leader's cost J2 (within its force limits)."""

    def __init__(self, env: gym.Env, dt: float) -> None:
        super().__init__(env)
        self.dt = float(dt)

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        return obs, float(info["r2"]) * self.dt, terminated, truncated, info


def adversarial_robustness(
    make_leader: Callable[[], object],
    scenario,
    seed: int = 0,
    steps: int = 20_000,
    on_steps=None,
    objective: str = "leader-cost",
) -> dict:
    """Train a PPO adversary (``baselines/hyperparams/ppo_adversary.yml``) for ``steps`` env steps
    against ``make_leader()`` on ``objective`` (module docstring), on training episodes; compare the
    leader's cost with and without it on the held-out episode ``seed``."""
    sc = load_scenario(scenario)
    if steps < 1:
        raise ValueError(f"adversary steps must be >= 1, got {steps}")
    choice("adversary objective", objective, ADVERSARY_OBJECTIVES)
    leader = make_leader()

    def make_env():
        env = TimeLimit(USVStackelbergEnv(sc, agent="follower", leader=leader), sc.horizon_steps)
        return LeaderCostReward(env, sc.dt) if objective == "leader-cost" else env

    venv = DummyVecEnv([make_env])
    hp = load_adversary_hyperparams()
    env = wrap_env(venv, hp)
    # its training episodes: never the evaluation episode ``seed`` (build_model seeds the env after SB3 does)
    adversary = build_model("ppo", env, hp, seed, env_seed=training_seed(seed, ADVERSARY_ENVS))

    class Progress(BaseCallback):
        def _on_step(self) -> bool:
            if on_steps is not None:
                on_steps(1)
            return True

    adversary.learn(steps, callback=Progress())
    follower = NormalizedPolicy(adversary.policy, *physical_box(env), ObsStats.of(env))
    nominal = rollout(make_leader(), sc, seed=seed)
    attacked = rollout(make_leader(), sc, seed=seed, follower=follower)
    j_nom, j_adv = leader_cost(nominal), leader_cost(attacked)
    m_nom, m_adv = run_metrics(nominal), run_metrics(attacked)
    return {
        "seed": seed,
        "adversary_training_env_seed": training_seed(seed, ADVERSARY_ENVS),
        "adversary_steps": steps,
        "objective": objective,
        "leader_cost": j_nom,
        "leader_cost_adversarial": j_adv,
        "cost_ratio": j_adv / j_nom if j_nom > 0 else float("inf"),
        "rmse_position": m_nom["rmse_position"],
        "rmse_position_adversarial": m_adv["rmse_position"],
        "diverged_adversarial": m_adv["diverged"],
        "follower_energy": float(np.sum(attacked["tau_follower"][1:] ** 2) * float(sc.dt)),
    }
