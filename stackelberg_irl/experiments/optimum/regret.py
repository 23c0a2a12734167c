"""Every controller's cost beside the optimum's: ``regret = J2 / J2_optimal - 1`` per run.

:func:`add_regret` completes an evaluation result (:func:`stackelberg_irl.experiments.evaluation.evaluate`)
with each run's ``J2_optimal`` (the perfect-knowledge optimum of the same episode, :func:`.oracle.optimum`,
from its cache when solved before) and ``regret``, and their summaries. A run that diverged ended early:
its J2 is over a shorter episode than the optimum's, so its regret is None (its ``J2_optimal`` is kept).
"""

from __future__ import annotations

from collections.abc import Callable

from usv_envs.scenario import load_scenario

from ..evaluation import summarize
from .oracle import optimum

__all__ = ["REGRET_KEYS", "add_regret", "regret"]

REGRET_KEYS = ("J2_optimal", "regret")


def regret(J2: float, J2_optimal: float) -> float:
    """``J2 / J2_optimal - 1`` (a named error for a non-positive optimum)."""
    if not J2_optimal > 0:
        raise ValueError(f"regret: J2_optimal must be positive, got {J2_optimal!r}")
    return float(J2) / float(J2_optimal) - 1.0


def add_regret(result: dict, scenario, *, interval: float = 0.1, on_seed: Callable[[], object] | None = None) -> dict:
    """``result`` (an evaluation's: ``runs`` with ``seed``, ``J2``, ``diverged``; and ``summary``) with
    ``J2_optimal`` and ``regret`` added to every run and to the summary, in place; returns it.
    ``on_seed()`` is called after each seed's optimum (a progress bar)."""
    sc = load_scenario(scenario)
    for run in result["runs"]:
        opt = optimum(sc, run["seed"], interval=interval)
        run["J2_optimal"] = opt.J2_optimal
        run["regret"] = None if run.get("diverged") else regret(run["J2"], opt.J2_optimal)
        if on_seed is not None:
            on_seed()
    result["summary"].update(summarize(result["runs"], keys=REGRET_KEYS))
    result["optimum"] = {"interval": float(interval), "solver": "ipopt", "terminal_cost": None}
    return result
