"""Hyperparameter and seed sweeps for the SB3 leaders, and gain sweeps for DOB-SMC, in a local process
pool or on Ray Tune.

A search space is a YAML mapping from a hyperparameter to a distribution (a dotted key
reaches into ``policy_kwargs``)::

    learning_rate: {loguniform: [1.0e-4, 1.0e-3]}
    gamma: {uniform: [0.98, 0.995]}
    n_steps: {choice: [256, 512, 1024]}
    batch_size: {randint: [64, 257]}        # integers in [low, high)
    policy_kwargs.net_arch: {choice: [[64, 64], [128, 128]]}

``samples`` configurations are drawn from it by a NumPy generator seeded with ``seed``
(so every executor tries the same ones); ``samples=0`` runs the base hyperparameters
only (a seed sweep). Each configuration is trained once per training seed, and each
trained leader is scored by the mean position RMSE after 10 s (over the run if the
horizon is shorter) of deterministic episodes on the evaluation seeds, which are kept
apart from the training seeds. A configuration's objective is the mean over its training
seeds; a diverged evaluation makes it ``None`` (ranked last).

``executor="local"`` runs the trials in a process pool (no Ray needed);
``executor="ray"`` runs them as Ray Tune trials (one CPU each) on a running cluster
(``address``) or a local one, and with ``scheduler="asha"`` Tune's asynchronous
successive halving stops poor trials early on the intermediate evaluations
(``eval_every``). With the FIFO scheduler both executors give the same numbers.

``algo="dob-smc"`` and ``algo="irl"`` sweep the controllers that need no offline training with the
same machinery, sampler, evaluation seeds and objective, so "tuned against tuned" is one command per
method. A DOB-SMC configuration is a set of arguments of :meth:`baselines.DOBSMCGains.matched`
(``theta_gain``, ``observer_gain``, ``gamma1``, ``eps_scale``, ``phi``); an IRL configuration sets
fields of :class:`stackelberg_irl.vessel.USVIRLConfig` (``prior_gain``, ``observer_gain``,
``identifier_gain``, ..., and ``learner.NAME`` for its :class:`~stackelberg_irl.learner.IRLConfig`:
``ls_ridge``, ``interval_steps``, ...), and each of its evaluation episodes learns online from the
configuration's start, as the benchmark's ``irl`` row does. Default spaces:
``baselines/hyperparams/{dob-smc,irl}_space.yml``. Nothing is trained offline (one training seed),
and each trial is the evaluation alone.

Outputs of :func:`.report.write_sweep`: ``sweep.json`` (every trial), ``report.md`` (the
configurations ranked) and ``best.yml`` (the best configuration as an rl-zoo3 file for
``usv-stackelberg train ALGO --hyperparams best.yml``), or for DOB-SMC ``best.json`` (the best
gains as a DOB-SMC model file: ``evaluate --controller dob-smc --model best.json``,
``benchmark --model dob-smc=best.json``) and for IRL ``best.pt`` (the configuration with its
starting weights: ``--model irl=best.pt``).

The package, one module a job: :mod:`.space` (the search space and its draws), :mod:`.trials` (one
trial), :mod:`.tune` (Ray Tune and ASHA), :mod:`.plan` (:class:`SweepSpec`, the plan, the local run,
resume, the ranking), :mod:`.report` (the outputs). Which controllers a sweep accepts and how a
configuration builds one is the registry's (:mod:`stackelberg_irl.experiments.controllers`).
"""

from .plan import SCHEDULERS, SweepInterrupted, SweepPlan, SweepSpec, execute_sweep, plan_sweep, run_sweep
from .report import report_markdown, write_sweep
from .space import DISTRIBUTIONS, apply_overrides, load_space, sample_configs, sweep_target, untrained
from .trials import OBJECTIVES, Trial, run_trial

__all__ = [
    "DISTRIBUTIONS",
    "OBJECTIVES",
    "SCHEDULERS",
    "SweepInterrupted",
    "SweepPlan",
    "SweepSpec",
    "Trial",
    "apply_overrides",
    "execute_sweep",
    "load_space",
    "plan_sweep",
    "report_markdown",
    "run_sweep",
    "run_trial",
    "sample_configs",
    "sweep_target",
    "untrained",
    "write_sweep",
]
