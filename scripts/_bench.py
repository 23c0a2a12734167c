"""What the speed benchmarks share: the Pendulum-v1 reference rate, a best-of-three timer, the
machine record and the JSON writer.

This machine's speed drifts (about 2x), so every figure is reported beside Gymnasium's
Pendulum-v1 measured in the same process, before and after, and as a ratio to it.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from usv_envs.files import machine, write_json

__all__ = ["gym_rate", "machine", "pendulum_rate", "timed", "write_json"]


def timed(step, n_steps: int, min_time: float) -> float:
    """Best of three timings of ``n_steps`` calls (seconds per call)."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(n_steps):
            step()
        best = min(best, (time.perf_counter() - t0) / n_steps)
        if best * n_steps > min_time:
            break
    return best


def gym_rate(env_id: str, action, n: int, **kwargs) -> float:
    """Steps per second of ``gym.make(env_id)`` with a constant action."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)

    def step():
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()

    step()
    return 1.0 / timed(step, n, 0.5)


def pendulum_rate(n: int = 20000) -> float:
    """Steps per second of Gymnasium's Pendulum-v1 (the reference every figure is scaled by)."""
    return gym_rate("Pendulum-v1", np.array([0.5], dtype=np.float32), n)
