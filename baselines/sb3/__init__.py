"""Model-free leaders: Stable-Baselines3 PPO and SAC trained on ``USVStackelberg-v0``.

Training runs on the batched core (:class:`usv_envs.sb3.USVStackelbergSB3VecEnv`), with SB3's own
tools for normalization: actions are rescaled from ``[-1, 1]`` to the physical limits by
:class:`VecRescaleAction` (an SB3 ``VecEnvWrapper``; the env itself keeps physical units) and
observations and rewards by ``VecNormalize``. Hyperparameters are YAML files in the rl-zoo3 format
(``baselines/hyperparams/``). No pickle is ever loaded. One module per job:

- :mod:`~baselines.sb3.hyperparams`: reading and checking rl-zoo3 style hyperparameters;
- :mod:`~baselines.sb3.wrappers`: the ``VecEnv`` wrappers training uses (:func:`wrap_env`);
- :mod:`~baselines.sb3.policy`: a trained policy as a float64 map from observations to forces;
- :mod:`~baselines.sb3.leader`: :class:`SB3Leader` (the controller interface) and its folder format;
- :mod:`~baselines.sb3.train`: :func:`train_sb3` (followers ``none``, fixed or adversarial);
- :mod:`~baselines.sb3.resume`: the unpickle-free training state ``train --resume`` reads;
- :mod:`~baselines.sb3.zoo`: the rl-zoo3 export (:func:`export_zoo`).
"""

from .hyperparams import (
    ALGORITHMS,
    ENV_ID,
    OWN_KEYS,
    algorithm,
    env_options,
    load_adversary_hyperparams,
    load_hyperparams,
)
from .leader import FORMAT, FORMAT_VERSION, SB3Leader, pretrained_path
from .policy import Float64Actor, NormalizedPolicy, ObsStats
from .resume import TRAINING_FORMAT, load_training_state, save_training_state
from .train import ADVERSARY_ENVS, FOLLOWERS, build_model, train_sb3
from .wrappers import VecRescaleAction, VecScaleReward, physical_box, training_obs_frame, wrap_env
from .zoo import export_zoo

__all__ = [
    "ADVERSARY_ENVS",
    "ALGORITHMS",
    "ENV_ID",
    "FOLLOWERS",
    "FORMAT",
    "FORMAT_VERSION",
    "OWN_KEYS",
    "TRAINING_FORMAT",
    "Float64Actor",
    "NormalizedPolicy",
    "ObsStats",
    "SB3Leader",
    "VecRescaleAction",
    "VecScaleReward",
    "algorithm",
    "build_model",
    "env_options",
    "export_zoo",
    "load_adversary_hyperparams",
    "load_hyperparams",
    "load_training_state",
    "physical_box",
    "pretrained_path",
    "save_training_state",
    "train_sb3",
    "training_obs_frame",
    "wrap_env",
]
