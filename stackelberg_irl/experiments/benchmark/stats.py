"""The benchmark's statistics: per scenario, variant and controller the mean, spread and worst case of
each metric over seeds, percentile-bootstrap confidence intervals, and the paired sign-flip test that
says whether a controller is worse than the best one beyond chance."""

from __future__ import annotations

import numpy as np
from scipy import stats

from ..evaluation import flat_metrics, summarize

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "LOWER_IS_BETTER",
    "bootstrap_ci",
    "paired_p_value",
    "results_summary",
    "significantly_worse",
]

LOWER_IS_BETTER = (
    "J2",
    "regret",  # present only in a benchmark with --regret: J2 / J2_optimal - 1 (experiments.optimum)
    "compute_ms_per_step",  # present only in a benchmark with --compute-time (one seed per cell)
    "compute_ms_per_update",
    "compute_ms_per_step_compiled",
    "rmse_position",
    "rmse_position_after_10s",
    "rmse_position_after_30s",
    "rmse_heading",
    "rmse_heading_after_30s",
    "settling_time",
    "iae",
    "max_position_error",
    "peak_command_X",
    "peak_command_Y",
    "peak_command_N",
    "saturated_time",
    "control_energy",
    "saturation_fraction",
)
BOOTSTRAP_RESAMPLES = 2000


def bootstrap_ci(values, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> tuple[float, float]:
    """The percentile bootstrap 95 % confidence interval of the mean of ``values``
    (``scipy.stats.bootstrap``, a fixed seed: the same numbers every run); ``(mean, mean)`` for one value or
    identical values."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2 or np.ptp(v) == 0:
        return float(v.mean()), float(v.mean())
    ci = stats.bootstrap((v,), np.mean, n_resamples=resamples, method="percentile", random_state=seed)
    return float(ci.confidence_interval.low), float(ci.confidence_interval.high)


def results_summary(results: list[dict]) -> dict:
    """``{scenario: {variant: {controller: cell}}}`` over the tracking runs of ``results`` (adversarial
    rows left out): a cell has ``runs``, ``seeds`` and per metric of :data:`LOWER_IS_BETTER` (and
    ``diverged``) its ``mean``, ``std``, ``worst`` (the max), ``ci95`` (:func:`bootstrap_ci`) and the
    ``values`` with their ``seeds`` and count ``n`` (runs without a value left out)."""
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        if "adversarial" in r:
            continue
        groups.setdefault((r["scenario_name"], r["variant"], r["controller"]), []).append(flat_metrics(r))
    out = {}
    for (sc, var, ctrl), runs in groups.items():
        per_key = summarize(runs, keys=(*LOWER_IS_BETTER, "diverged", "J2_optimal"), skip=())
        cell = {"runs": len(runs), "seeds": [r["seed"] for r in runs]}
        for k, v in per_key.items():
            kept = [r for r in runs if r.get(k) is not None]
            values = [r[k] for r in kept]
            lo, hi = bootstrap_ci(values)
            cell[k] = {
                "mean": v["mean"],
                "std": v["std"],
                "worst": v["max"],
                "ci95": [lo, hi],
                "n": len(values),
                "values": values,
                "seeds": [r["seed"] for r in kept],
            }
        out.setdefault(sc, {}).setdefault(var, {})[ctrl] = cell
    return out


def paired_p_value(d, resamples: int = 20_000, seed: int = 0) -> float:
    """One-sided p-value that the mean of the paired differences ``d`` is > 0 by chance: the sign-flip
    permutation test (``scipy.stats.permutation_test`` on one sample: exact over all ``2^n`` sign patterns
    while they number at most ``resamples``, a fixed-seed sample beyond). Exact at any number of seeds,
    unlike a bootstrap interval, which covers too little at 3-10 seeds."""
    d = np.asarray(d, dtype=float)
    test = stats.permutation_test(
        (d,), np.mean, permutation_type="samples", alternative="greater", n_resamples=resamples, random_state=seed
    )
    return float(test.pvalue)


def significantly_worse(best: dict, other: dict, level: float = 0.05) -> bool | None:
    """Whether ``other`` is worse than ``best`` on a metric beyond chance (one-sided, ``level``): the
    sign-flip permutation test of the paired differences on the seeds both have a value for. None when
    fewer than 3 seeds pair up (no test)."""
    a = dict(zip(best["seeds"], best["values"]))
    b = dict(zip(other["seeds"], other["values"]))
    common = sorted(set(a) & set(b))
    if len(common) < 3:
        return None
    d = np.array([b[s] - a[s] for s in common])
    return paired_p_value(d) < level
