"""What the parsers offer, as plain data, so that building them (``--help``, ``--version``, a usage error)
imports neither torch nor the compiled kernels nor the libraries behind the commands.

Each value is the library's own, copied here; ``tests/test_cli_light.py`` checks every one equal to the
value it copies (the registry's names, the leader modes, the executors, ...), so the copy cannot drift.
The commands themselves import the library when they run.
"""

from __future__ import annotations

__all__ = [
    "ADVERSARY_OBJECTIVES",
    "BUILTIN_SCENARIOS",
    "COMPUTE_MODES",
    "CONTROLLERS",
    "EXECUTORS",
    "FOLLOWERS",
    "HELDOUT_EPISODES",
    "LEADER_MODES",
    "SB3_LEADERS",
    "SCHEDULERS",
    "SWEEPABLE",
    "SWEEP_OBJECTIVES",
    "TRAINABLE_EPISODES",
    "TRAINABLE_SB3",
    "VALUE_SPLITS",
]

# stackelberg_irl.experiments.controllers: CONTROLLERS, sb3_leaders(), sweepable(), trainable(kind)
CONTROLLERS = (
    "irl",
    "irl-nash",
    "irl-disturbance",
    "irl-commitment",
    "irl-no-learning",
    "irl-backstepping",
    "dob-smc",
    "dob-smc-paper",
    "nmpc",
    "nmpc-oracle",
    "ppo",
    "sac",
)
SB3_LEADERS = ("ppo", "sac")
SWEEPABLE = ("ppo", "sac", "dob-smc", "irl", "nmpc")
TRAINABLE_EPISODES = ("irl",)  # trainable("irl-episodes")
TRAINABLE_SB3 = ("ppo", "sac")  # trainable("sb3")
ADVERSARY_OBJECTIVES = ("leader-cost", "follower-cost")  # stackelberg_irl.experiments.adversarial
EXECUTORS = ("local", "ray")  # stackelberg_irl.experiments.executors
COMPUTE_MODES = ("first", "all", "off")  # stackelberg_irl.experiments.evaluation
FOLLOWERS = ("none", "fixed", "adversarial")  # stackelberg_irl.experiments.model_free
HELDOUT_EPISODES = 2  # stackelberg_irl.experiments.training
LEADER_MODES = ("stackelberg", "nash", "commitment")  # stackelberg_irl.learner
VALUE_SPLITS = ("learned-feedback", "backstepping", "disturbance")  # stackelberg_irl.vessel
BUILTIN_SCENARIOS = ("paper", "calm", "waves", "current", "gusts", "realistic")  # usv_envs.scenario
SCHEDULERS = ("fifo", "asha")  # stackelberg_irl.experiments.sweep
SWEEP_OBJECTIVES = ("rmse", "J2")  # tuple(stackelberg_irl.experiments.sweep.OBJECTIVES)
