"""Training a PPO or SAC leader on the batched ``USVStackelberg-v0`` core (:func:`train_sb3`).

Followers during training (``follower=``):

- ``"none"``: only the scenario's disturbances;
- a fixed policy ``f(obs) -> (n, 3)``, e.g. the worst-case follower of the linear-quadratic
  game (``stackelberg_irl.experiments.model_free.lq_worst_case_follower``, the CLI's
  ``--follower fixed``);
- ``"adversarial"``: a PPO follower trained in alternation with the leader (robust
  adversarial RL, Pinto et al. 2017), so the model-free side plays the game too.

A run writes ``out/model/`` (:class:`baselines.sb3.SB3Leader`), ``out/zoo/`` (rl-zoo3's layout,
:func:`baselines.sb3.export_zoo`), ``out/checkpoints/`` (SB3's zips and ``last/``, the resume state of
:mod:`baselines.sb3.resume`) and ``out/tensorboard/``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback

from usv_envs.rollout import late_rmse, rollout, run_metrics
from usv_envs.sb3 import USVStackelbergSB3VecEnv
from usv_envs.scenario import Scenario, load_scenario
from usv_envs.seeds import training_seed

from .hyperparams import algorithm, env_options, load_adversary_hyperparams, load_hyperparams, sb3_kwargs
from .hyperparams_schema import check_entry
from .leader import SB3Leader
from .policy import NormalizedPolicy
from .resume import load_training_state, save_training_state
from .wrappers import wrap_env
from .zoo import export_zoo

__all__ = ["ADVERSARY_ENVS", "FOLLOWERS", "build_model", "train_sb3"]

FOLLOWERS = ("none", "adversarial")  # or a fixed policy object (see train_sb3)
ADVERSARY_ENVS = 50_000  # a trained adversary's envs: env seeds from training_seed(seed, this)


def build_model(algo: str, env, hp: dict, seed: int, tensorboard_log: str | None = None, env_seed: int | None = None):
    """An SB3 ``algo`` model on ``env`` from rl-zoo3 style hyperparameters (this project's own keys removed).
    SB3 seeds the env with the model's ``seed`` when it builds the model (``set_random_seed`` calls
    ``env.seed(seed)``, so env ``i`` would start on episode ``seed + i``, an evaluation seed); ``env_seed``
    seeds it again afterwards: env ``i`` starts on episode ``env_seed + i`` (the training seeds of
    :func:`usv_envs.seeds.training_seed`)."""
    cls = algorithm(algo)
    kwargs = sb3_kwargs(hp)
    policy = hp.get("policy", "MlpPolicy")
    try:
        model = cls(policy, env, seed=seed, device="cpu", tensorboard_log=tensorboard_log, verbose=0, **kwargs)
    except TypeError as err:
        raise ValueError(f"hyperparameters for {algo}: {err}") from None
    if env_seed is not None:
        model.get_env().seed(env_seed)
    return model


def _eval_rmse(model, env, sc, seed: int) -> float:
    """Position RMSE after 10 s (over the run if shorter) of one deterministic episode of the policy."""
    policy = NormalizedPolicy.from_training(model, env, live=False)
    return late_rmse(run_metrics(rollout(policy, sc, seed=seed)))


class _Slot:
    """A callable whose target can be swapped while an env holds it (alternating training); zero forces
    ``(n, 3)`` while it has none."""

    def __init__(self, fn: Callable | None = None) -> None:
        self.fn = fn

    def __call__(self, obs):
        return np.zeros((len(obs), 3)) if self.fn is None else self.fn(obs)


@dataclass(frozen=True)
class _Hooks:
    """What a run does as it advances (the arguments of :func:`train_sb3` of the same names)."""

    checkpoint_every: int
    eval_every: int
    on_steps: Callable[[int], Any] | None
    on_eval: Callable[[int, float], Any] | None


@dataclass
class _Run:
    """One run's checked settings, its leader's model and training env, and the learning curve so far."""

    algo: str
    seed: int
    scenario: Scenario  # trained on, evaluated on
    hp: dict
    options: dict  # the env's options, env_options(hp)
    n_envs: int
    total: int  # env steps in all
    out: Path
    follower: str | Callable
    follower_name: str
    follower_slot: _Slot
    model: Any = None
    env: Any = None
    curve: list = field(default_factory=list)  # [(steps, rmse)]

    @property
    def identity(self) -> dict:
        """What a resumed run must share with its checkpoint."""
        return {
            "algo": self.algo,
            "seed": self.seed,
            "scenario": self.scenario.config,
            "hyperparams": self.hp,
            "follower": self.follower_name,
        }

    @property
    def last(self) -> Path:
        return self.out / "checkpoints" / "last"

    @property
    def tensorboard(self) -> str:
        return str(self.out / "tensorboard")

    @property
    def run_name(self) -> str:
        return f"{self.scenario.name}__{self.algo}__{self.seed}"

    def save_state(self) -> None:
        """The resume state of the leader now (:func:`save_training_state`, in ``out/checkpoints/last``)."""
        save_training_state(self.last, self.model, self.env, identity=self.identity, curve=self.curve)


def _settings(algo: str, scenario, *, seed: int, steps: int | None, out, follower, hyperparams: dict | None) -> _Run:
    """The checked settings of a run (``out`` created); no model yet."""
    algorithm(algo)
    fixed = follower if callable(follower) else None
    if fixed is None and follower not in FOLLOWERS:
        raise ValueError(f"follower must be one of {list(FOLLOWERS)} or a policy f(obs) -> (n, 3), got {follower!r}")
    follower_name = getattr(fixed, "name", "fixed") if fixed is not None else follower
    target = load_scenario(scenario)
    # a dict (the API, a sweep's sampled configuration) is checked as a file's entry is, before anything is built
    hp = dict(load_hyperparams(algo) if hyperparams is None else check_entry(algo, dict(hyperparams), "hyperparams"))
    options = env_options(hp)
    n_envs = int(hp.get("n_envs", 1))
    total = int(steps if steps is not None else hp.get("n_timesteps", 100_000))
    if total < 1:
        raise ValueError(f"steps must be >= 1, got {total}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return _Run(
        algo=algo,
        seed=seed,
        scenario=target,
        hp=hp,
        options=options,
        n_envs=n_envs,
        total=total,
        out=out,
        follower=follower,
        follower_name=follower_name,
        follower_slot=_Slot(fixed),
    )


def _make_env(run: _Run, agent: str, other: Callable | None, env_hp: dict):
    """The wrapped training envs of ``agent`` (``leader`` or ``follower``) against the player ``other``, on
    the training seeds (the adversary's from ``ADVERSARY_ENVS`` on); ``env_hp`` chooses the wrappers."""
    base = USVStackelbergSB3VecEnv(
        run.n_envs,
        run.scenario,
        agent=agent,
        max_episode_steps=run.hp.get("max_episode_steps"),
        **run.options,
        **({"follower": other} if agent == "leader" else {"leader": other}),
    )
    base.seed(training_seed(run.seed, 0 if agent == "leader" else ADVERSARY_ENVS))  # env i: that + i
    return wrap_env(base, env_hp)


def _start(run: _Run, resume) -> None:
    """Build the leader's envs and model; ``resume``: restore a checkpoint into them (and its curve)."""
    run.env = _make_env(run, "leader", run.follower_slot, run.hp)
    run.model = build_model(
        run.algo, run.env, run.hp, run.seed, tensorboard_log=run.tensorboard, env_seed=training_seed(run.seed, 0)
    )
    if resume is None:
        return
    if run.follower == "adversarial":
        raise ValueError(
            "train --resume: a run with an adversarial follower cannot be resumed (its adversary is not checkpointed)"
        )
    curve_saved = load_training_state(resume, run.model, run.env, run.identity)
    if run.model.num_timesteps >= run.total:
        raise ValueError(
            f"--resume {resume}: the checkpoint is at {run.model.num_timesteps} steps, not below the "
            f"{run.total} asked for"
        )
    run.curve = [tuple(c) for c in curve_saved]


class _Progress(BaseCallback):
    """Each env step of the leader: ``on_steps``, the resume state every ``checkpoint_every`` steps, an
    evaluation every ``eval_every`` steps (appended to the run's curve, logged, given to ``on_eval``)."""

    def __init__(self, run: _Run, hooks: _Hooks) -> None:
        super().__init__()
        self._run, self._hooks = run, hooks
        self._saved = 0  # checkpoints written by this callback

    def _on_step(self) -> bool:
        run, hooks = self._run, self._hooks
        if hooks.on_steps is not None:
            hooks.on_steps(self.training_env.num_envs)
        if self.num_timesteps // max(1, hooks.checkpoint_every) > self._saved:
            self._saved = self.num_timesteps // max(1, hooks.checkpoint_every)
            run.save_state()
        if hooks.eval_every and self.num_timesteps // hooks.eval_every > len(run.curve):
            run.curve.append((int(self.num_timesteps), _eval_rmse(run.model, run.env, run.scenario, run.seed)))
            self.logger.record("eval/position_rmse_after_10s_m", run.curve[-1][1])  # the curve in TensorBoard too
            if hooks.on_eval is not None:
                hooks.on_eval(*run.curve[-1])
        return True


def _learn(run: _Run, hooks: _Hooks, *, resumed: bool) -> None:
    """Train the leader to ``run.total`` steps with every callback, then write the resume state."""
    ckpt = _checkpoints(run, hooks)
    run.model.learn(
        run.total - run.model.num_timesteps,
        callback=CallbackList([ckpt, _Progress(run, hooks)]),
        tb_log_name=run.run_name,
        reset_num_timesteps=not resumed,
    )
    run.save_state()


def _learn_adversarial(run: _Run, hooks: _Hooks) -> None:
    """``adversarial_rounds`` rounds (default 4) of ``total / rounds`` steps each: the leader against the
    adversary of the round before (none in the first), then the adversary against that leader; the leader
    keeps the last adversary as its follower."""
    ckpt = _checkpoints(run, hooks)
    rounds = int(run.hp.get("adversarial_rounds", 4))
    leader_slot = _Slot()
    adversary_hp = load_adversary_hyperparams()
    adv_env = _make_env(run, "follower", leader_slot, adversary_hp)
    adversary = build_model(
        "ppo",
        adv_env,
        adversary_hp,
        run.seed + 1,
        tensorboard_log=run.tensorboard,
        env_seed=training_seed(run.seed, ADVERSARY_ENVS),
    )
    per_round = max(1, run.total // rounds)
    for r in range(rounds):
        run.follower_slot.fn = NormalizedPolicy.from_training(adversary, adv_env) if r else None
        callback = CallbackList([ckpt, _Progress(run, hooks)])
        run.model.learn(per_round, callback=callback, tb_log_name=run.run_name, reset_num_timesteps=False)
        leader_slot.fn = NormalizedPolicy.from_training(run.model, run.env)
        adversary.learn(per_round, tb_log_name=run.run_name + "__adversary", reset_num_timesteps=False)
    run.follower_slot.fn = NormalizedPolicy.from_training(adversary, adv_env)


def _checkpoints(run: _Run, hooks: _Hooks) -> CheckpointCallback:
    """SB3's own checkpoints every ``checkpoint_every`` steps: zips, with the VecNormalize statistics beside them."""
    return CheckpointCallback(
        save_freq=max(1, hooks.checkpoint_every // run.n_envs),
        save_path=str(run.out / "checkpoints"),
        name_prefix=f"{run.algo}_leader",
        save_vecnormalize=True,
    )


def _save(run: _Run, eval_every: int) -> SB3Leader:
    """Write ``out/model`` and ``out/zoo``; returns the leader read back from ``out/model``."""
    policy = NormalizedPolicy.from_training(run.model, run.env, live=False)
    config = {
        "algo": run.algo,
        "scenario": run.scenario.config,
        "training_scenario": run.scenario.config,
        "seed": run.seed,
        "steps": run.total,
        "follower": run.follower_name,
        "hyperparams": run.hp,
        "torch_threads": torch.get_num_threads(),
    }
    if eval_every:
        config["eval_curve"] = run.curve
    SB3Leader(run.algo, policy, config, run.scenario).save(run.out / "model")
    export_zoo(
        run.model,
        run.env,
        algo=run.algo,
        hp=run.hp,
        scenario=run.scenario,
        options=run.options,
        seed=run.seed,
        folder=run.out / "zoo",
    )
    return SB3Leader.load(run.out / "model")


def train_sb3(
    algo: str,
    scenario: str | Scenario | dict = "paper",
    *,
    seed: int = 0,
    steps: int | None = None,
    out: str | Path = "runs/sb3",
    follower: str | Callable = "none",
    hyperparams: dict | None = None,
    checkpoint_every: int = 50_000,
    on_steps: Callable[[int], Any] | None = None,
    eval_every: int = 0,
    on_eval: Callable[[int, float], Any] | None = None,
    resume: str | Path | None = None,
) -> SB3Leader:
    """Train a PPO or SAC leader; writes ``out/model/``, checkpoints and TensorBoard logs.

    ``follower``: ``"none"``, ``"adversarial"`` (a PPO follower trained in alternation, with
    :func:`load_adversary_hyperparams`) or a fixed batched policy ``f(obs) -> (n, 3)`` (its
    ``name`` attribute, default ``"fixed"``, is recorded).

    The training envs run on env seeds ``usv_envs.seeds.training_seed(seed, i)`` (and from
    ``training_seed(seed, 50_000)`` for an adversary's envs; each env's later episodes continue its
    generator), never on an evaluation seed below 1,000,000.

    ``eval_every > 0``: every that many env steps the current policy runs one deterministic
    episode of the training scenario on env seed ``seed`` (held out: no training env uses it); the
    learning curve ``[(steps, position RMSE after 10 s or over the run)]`` is saved in the model's ``config.json`` as
    ``eval_curve`` (the sample-efficiency measure of the benchmark).

    ``on_steps(n)`` is called as training advances by ``n`` env steps (a progress bar), and
    ``on_eval(steps, rmse)`` after each evaluation (a sweep's intermediate report).

    Every ``checkpoint_every`` steps (and at the end) ``out/checkpoints/last/`` is written atomically in an
    unpickle-free form (:func:`save_training_state`): the policy, its optimizers' states, SAC's entropy
    coefficient, the VecNormalize statistics and the step count. ``resume`` (such a folder) continues
    from there to ``steps`` in all: the same weights, optimizer moments and normalization, with fresh
    episodes (the envs restart) and, for SAC, an empty replay buffer that refills for ``learning_starts``
    steps before the updates go on; so a resumed run is a continuation, not bit-identical to an
    uninterrupted one. The settings must be the checkpoint's (seed, scenario, hyperparameters, follower).
    ``env_kwargs: {control_period: s}`` trains with the env's frame skip (the agent acts every
    ``control_period``, the simulator still steps every ``dt``; the adversary's envs alike);
    evaluations run on ``scenario`` itself, the policy acting every ``dt`` (a state feedback).
    """
    run = _settings(algo, scenario, seed=seed, steps=steps, out=out, follower=follower, hyperparams=hyperparams)
    _start(run, resume)
    hooks = _Hooks(checkpoint_every=checkpoint_every, eval_every=eval_every, on_steps=on_steps, on_eval=on_eval)
    if follower != "adversarial":
        _learn(run, hooks, resumed=resume is not None)
    else:
        _learn_adversarial(run, hooks)
    return _save(run, eval_every)
