"""One controller for one episode: ``metrics.json``, ``trajectory.csv`` and ``trajectory.png``."""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from usv_envs.files import atomic_write_text
from usv_envs.rollout import rollout, run_metrics
from usv_envs.scenario import load_scenario

from .controllers import REGISTRY, make_controller
from .plots import trajectory_plot

__all__ = ["SIMULATE_CONTROLLERS", "simulate", "simulate_controllers", "trajectory_csv"]


def simulate_controllers() -> tuple[str, ...]:
    """What :func:`simulate` runs: every registered controller, and ``zero`` (no leader force)."""
    return (*REGISTRY, "zero")


SIMULATE_CONTROLLERS = simulate_controllers()  # the built-ins' (a controller registered later is in the above)
_CSV_COLUMNS = ("eta", "eta_ref", "nu", "e", "theta", "tau", "tau_env")


def zero_force(obs, info=None) -> np.ndarray:
    """The 'zero' controller: no leader force (what the disturbances alone do)."""
    return np.zeros(np.shape(obs)[:-1] + (3,))


def trajectory_csv(traj: dict) -> str:
    """The trajectory as CSV text: ``t`` and three columns of each recorded vector."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["t"] + [f"{c}_{i}" for c in _CSV_COLUMNS for i in range(3)])
    for k in range(len(traj["t"])):
        w.writerow([f"{traj['t'][k]:.4f}"] + [f"{traj[c][k, i]:.6g}" for c in _CSV_COLUMNS for i in range(3)])
    return buf.getvalue()


def simulate(
    controller: str,
    scenario="paper",
    *,
    seed: int = 0,
    model=None,
    out="results/simulate",
    on_step: Callable[[], object] | None = None,
) -> dict:
    """Run ``controller`` (a registry name, a ``module:factory`` reference, a plugin's name, or ``zero``) once
    and write the outputs; returns the metrics."""
    sc = load_scenario(scenario)
    ctrl = zero_force if controller == "zero" else make_controller(controller, sc, model)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    traj = rollout(ctrl, sc, seed=seed, on_step=on_step)
    summary = {"controller": controller, "scenario": sc.name, "seed": seed, **run_metrics(traj)}
    atomic_write_text(out / "metrics.json", json.dumps(summary, indent=2) + "\n")
    atomic_write_text(out / "trajectory.csv", trajectory_csv(traj))
    trajectory_plot(traj, sc, controller, out / "trajectory.png")
    return summary
