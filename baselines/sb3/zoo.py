"""A trained model in rl-zoo3's layout, for SB3's and rl-zoo3's own tools (pickles: never loaded here)."""

from __future__ import annotations

from pathlib import Path

import yaml
from stable_baselines3.common.vec_env import VecNormalize

from usv_envs.files import atomic_write_text
from usv_envs.scenario import Scenario

from .hyperparams import ENV_ID

__all__ = ["export_zoo"]


def export_zoo(model, env, algo: str, hp: dict, scenario: Scenario, options: dict, seed: int, folder: Path) -> Path:
    """The trained model in rl-zoo3's layout, for SB3's and rl-zoo3's own tools: ``FOLDER/ALGO/ENV_1/ENV.zip``
    (``PPO.load``/``SAC.load``), ``ENV_1/ENV/config.yml`` and ``args.yml`` (plain YAML: the hyperparameters
    and the env's kwargs, the scenario and the actions in [-1, 1] included) and ``vecnormalize.pkl``
    (``VecNormalize.load``) where observations are normalized. ``python -m rl_zoo3.enjoy --algo ALGO
    --env USVStackelberg-v0 -f FOLDER --exp-id 1`` plays it. These files hold pickles (SB3's format):
    this project never loads them; its own loader reads ``model/``."""
    run = Path(folder) / algo / f"{ENV_ID}_1"
    stats = run / ENV_ID
    stats.mkdir(parents=True, exist_ok=True)
    model.save(run / f"{ENV_ID}.zip")
    env_kwargs = {"scenario": scenario.config, **options, "normalize_actions": True}
    config = {**{k: v for k, v in hp.items() if k != "env_kwargs"}, "env_kwargs": env_kwargs}
    atomic_write_text(stats / "config.yml", yaml.safe_dump(config, sort_keys=True))
    args = {"algo": algo, "env": ENV_ID, "seed": seed, "env_kwargs": env_kwargs}
    atomic_write_text(stats / "args.yml", yaml.safe_dump(args, sort_keys=True))
    if isinstance(env, VecNormalize):
        env.save(str(stats / "vecnormalize.pkl"))
    return run
