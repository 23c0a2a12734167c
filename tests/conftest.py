import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def rollout_gym(env, actions, seed):
    """Observations, rewards and infos of a rollout with fixed actions."""
    obs, info = env.reset(seed=seed)
    out = [(obs.copy(), 0.0, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs.copy(), r, info))
        if term or trunc:
            break
    return out
