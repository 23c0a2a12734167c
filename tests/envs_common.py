"""What the env tests share: a scenario with every kind of randomness, fixed actions, episode helpers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

# every kind of randomness at once, and a short horizon so episodes end inside the tests
RANDOM = {
    "name": "random",
    "vessel": {"damping": "paper"},
    "nominal": {"damping": "none"},
    "integrator": {"method": "rk4", "dt": 0.05},
    "horizon": 3.0,
    "initial": {
        "eta": [-1.0, -1.0, 0.0],
        "nu": [0.3, 0.0, 0.0],
    },
    "randomize": {"eta": [0.5, 0.5, 0.2], "nu": [0.1, 0.0, 0.0], "time_offset": 2.0, "disturbance_scale": 0.3},
    "reference": {"type": "circle", "radius": 4.0, "speed": 0.3},
    "disturbances": [
        {"type": "sinusoid", "amplitude": [-2.0, 1.0, -0.5], "omega": 1.0},
        {"type": "waves", "hs": 0.03, "tp": 1.2, "direction": 0.5, "components": 20},
        {"type": "gusts", "mean": [0.5, 0.0, 0.0], "intensity": [1.0, 1.0, 0.2], "time_constant": 2.0},
        {"type": "current", "speed": 0.1, "direction": 1.0, "speed_sigma": 0.02, "time_constant": 5.0},
    ],
    "max_position_error": 50.0,
}


def actions(n, seed=0, scale=(8.0, 8.0, 3.0)):
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, 3)) * np.array(scale)


# ---------------------------------------------------------------- determinism
def gym_rollout(scenario, seed, n=60, agent="leader"):
    env = gym.make("USVStackelberg-v0", scenario=scenario, agent=agent)
    obs, info = env.reset(seed=seed)
    obs_list, rewards, envs = [obs], [], []
    for a in actions(n, seed=7):
        obs, r, term, trunc, info = env.step(a)
        obs_list.append(obs)
        rewards.append(r)
        envs.append(info["tau_env"])
        if term or trunc:
            break
    return np.array(obs_list), np.array(rewards), np.array(envs)


SHORT = {**RANDOM, "horizon": 20.0, "integrator": {"method": "rk4", "dt": 0.1, "substeps": 10}}  # 200 steps


def episode_length(step):
    """Steps until an env of one of the APIs ends an episode, and the time it ends at."""
    for k in range(1, 100_000):
        t, done = step()
        if done:
            return k, t
    raise AssertionError("the episode did not end")
