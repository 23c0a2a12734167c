"""Which env seeds training uses, so that no training episode is an evaluation episode.

An env seed fixes an episode (the scenario's ``randomize`` draws, the disturbances' phases and noise,
the sensors' noise). Evaluation uses small seeds (the benchmark's 0-9, a sweep's 1000-1002, any seed
a user passes to ``evaluate``); training draws its episodes from seeds at and above
:data:`TRAINING_SEEDS_FROM`: a training run with seed ``s`` uses env seeds
``TRAINING_SEEDS_FROM + s * TRAINING_SEEDS_PER_RUN + offset`` (``offset``: the episode of ``train irl``,
the env index of a vector env, 50,000 up for an adversary's envs). Evaluation seeds below
:data:`TRAINING_SEEDS_FROM` therefore never replay a training episode.
"""

from __future__ import annotations

__all__ = ["TRAINING_SEEDS_FROM", "TRAINING_SEEDS_PER_RUN", "training_seed"]

TRAINING_SEEDS_FROM = 1_000_000
TRAINING_SEEDS_PER_RUN = 100_000


def training_seed(seed: int, offset: int = 0) -> int:
    """The env seed of a training run's ``offset``-th episode (or env) for training seed ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"training seed must be an integer >= 0, got {seed!r}")
    if isinstance(offset, bool) or not isinstance(offset, int) or not 0 <= offset < TRAINING_SEEDS_PER_RUN:
        raise ValueError(
            f"training episode/env offset must be an integer in [0, {TRAINING_SEEDS_PER_RUN}), got {offset!r}"
        )
    return TRAINING_SEEDS_FROM + seed * TRAINING_SEEDS_PER_RUN + offset
