"""Which env seeds training uses, so that no training episode is an evaluation episode.

An env seed fixes an episode (the scenario's ``randomize`` draws, the disturbances' phases and noise,
the sensors' noise). Evaluation uses small seeds (the benchmark's 0-9, a sweep's 1000-1002, any seed
a user passes to ``evaluate``); training draws its episodes from seeds at and above
:data:`TRAINING_SEEDS_FROM`: a training run with seed ``s`` uses env seeds
``TRAINING_SEEDS_FROM + s * TRAINING_SEEDS_PER_RUN + offset`` (``offset``: the episode of ``train irl``,
the env index of a vector env, 50,000 up for an adversary's envs, 90,000 up for the held-out episodes
that ``train irl`` checks its policy on). Evaluation seeds below
:data:`TRAINING_SEEDS_FROM` therefore never replay a training episode.
"""

from __future__ import annotations

__all__ = ["HELDOUT_OFFSET", "TRAINING_SEEDS_FROM", "TRAINING_SEEDS_PER_RUN", "heldout_seeds", "training_seed"]

TRAINING_SEEDS_FROM = 1_000_000
TRAINING_SEEDS_PER_RUN = 100_000
HELDOUT_OFFSET = 90_000  # a training run's held-out episodes (train irl's check of each episode's result)


def training_seed(seed: int, offset: int = 0) -> int:
    """The env seed of a training run's ``offset``-th episode (or env) for training seed ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"training seed must be an integer >= 0, got {seed!r}")
    if isinstance(offset, bool) or not isinstance(offset, int) or not 0 <= offset < TRAINING_SEEDS_PER_RUN:
        raise ValueError(
            f"training episode/env offset must be an integer in [0, {TRAINING_SEEDS_PER_RUN}), got {offset!r}"
        )
    return TRAINING_SEEDS_FROM + seed * TRAINING_SEEDS_PER_RUN + offset


def heldout_seeds(seed: int, n: int) -> list[int]:
    """The env seeds of training run ``seed``'s ``n`` held-out episodes: training seeds (never an evaluation
    episode) that no training episode uses (offsets :data:`HELDOUT_OFFSET` up)."""
    most = TRAINING_SEEDS_PER_RUN - HELDOUT_OFFSET
    if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= most:
        raise ValueError(f"held-out episodes must be an integer in [0, {most}], got {n!r}")
    return [training_seed(seed, HELDOUT_OFFSET + i) for i in range(n)]
