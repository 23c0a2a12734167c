"""Run a controller for one episode and summarize the tracking.

:func:`rollout` drives :class:`usv_envs.env.USVStackelbergEnv` (leader's view) with
any controller exposing ``act(obs, info)`` (or a plain callable) and records the
trajectory; :func:`tracking_metrics` and :func:`run_metrics` reduce it to the usual
numbers, :func:`leader_cost` to the leader's game cost ``J2``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .env import USVStackelbergEnv
from .policies import as_policy
from .scenario import Scenario, load_scenario

__all__ = ["late_rmse", "leader_cost", "rollout", "run_metrics", "tracking_metrics"]

_RECORDED = ("eta", "nu", "eta_ref", "e", "theta", "tau", "tau_follower", "tau_env")


def rollout(
    controller: Any,
    scenario: str | Scenario | dict = "paper",
    seed: int = 0,
    follower: Any = None,
    max_steps: int | None = None,
    on_step=None,
) -> dict[str, np.ndarray]:
    """One episode; returns arrays ``t`` (T+1,), ``eta``, ``nu``, ... (T+1, 3), ``r1``, ``r2``,
    ``leader_saturated`` (T+1, 3) and the scalar flag ``diverged``. Row 0 is the initial state.
    ``on_step()`` is called after every step (a progress bar)."""
    sc = load_scenario(scenario)
    env = USVStackelbergEnv(sc, follower=follower)
    policy, reset = as_policy(controller, "controller")
    if policy is None:
        raise ValueError("controller must not be None")
    obs, info = env.reset(seed=seed)
    if reset is not None:
        reset()
    rec: dict[str, list] = {k: [info[k]] for k in (*_RECORDED, "t", "r1", "r2", "leader_saturated")}
    steps = sc.horizon_steps if max_steps is None else int(max_steps)
    diverged = False
    for _ in range(steps):
        obs, _, terminated, _, info = env.step(policy(obs, info))
        for k in rec:
            rec[k].append(info[k])
        if on_step is not None:
            on_step()
        if terminated:
            diverged = bool(info["diverged"])
            break
    out = {k: np.asarray(v) for k, v in rec.items()}
    out["diverged"] = np.asarray(diverged)
    return out


def tracking_metrics(traj: dict[str, np.ndarray], after: float = 0.0) -> dict[str, float]:
    """Position RMSE (m), heading RMSE (rad), IAE (integral of |e_xy|, m s), maximum position
    error (m), control energy (integral of |tau|^2, N^2 s), saturation fraction, divergence,
    over samples with ``t >= after`` (integrals by the left rectangle rule on the step grid)."""
    t = traj["t"]
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    sel = t >= after
    if not sel.any():
        raise ValueError(f"tracking_metrics: no samples at or after t = {after} s (the run ends at {t[-1]:.2f} s)")
    pos = np.hypot(traj["e"][sel, 0], traj["e"][sel, 1])
    head = traj["e"][sel, 2]
    tau = traj["tau"][1:][sel[1:]]  # the force applied over each step, reported after it
    sat = traj["leader_saturated"][1:][sel[1:]]
    return {
        "rmse_position": float(np.sqrt(np.mean(pos**2))),
        "rmse_heading": float(np.sqrt(np.mean(head**2))),
        "iae": float(np.sum(pos[:-1]) * dt) if len(pos) > 1 else 0.0,
        "max_position_error": float(np.max(pos)),
        "control_energy": float(np.sum(tau**2) * dt),
        "saturation_fraction": float(np.mean(np.any(sat, axis=1))) if len(sat) else 0.0,
        "diverged": bool(traj["diverged"]),
    }


def run_metrics(traj: dict) -> dict[str, Any]:
    """The evaluation metrics of one run (:func:`tracking_metrics` over the whole run), plus
    ``rmse_position_after_10s`` (None for a run that ends before 10 s)."""
    m = tracking_metrics(traj)
    late = traj["t"][-1] >= 10.0
    m["rmse_position_after_10s"] = tracking_metrics(traj, after=10.0)["rmse_position"] if late else None
    return m


def late_rmse(metrics: dict) -> float:
    """Position RMSE after 10 s of a :func:`run_metrics` result, or over the whole run when it is shorter."""
    late = metrics["rmse_position_after_10s"]
    return float(metrics["rmse_position"] if late is None else late)


def leader_cost(traj: dict) -> float:
    """``J2 = int r2 dt`` of a rollout (the rewards are evaluated at each step's start)."""
    t = traj["t"]
    dt = float(t[1] - t[0])
    return float(np.sum(traj["r2"][1:]) * dt)
