"""The robustness benchmark: every controller x scenario x seed (x model mismatch), one cell a run.

A cell is deterministic (the env is seeded, the controller starts fresh for its run), and
the cells of one controller, scenario, variant and model run as one batch of their seeds
(:func:`batches`, :func:`run_cells`), which gives each cell the numbers of running it
alone. The batches can run anywhere: in a local process pool (``executor="local"``, the
default, no Ray needed) or as Ray tasks (``executor="ray"``, on a running cluster given
by ``address`` or a local one) with the same numbers either way.

Model mismatch (``mismatch=True``) scales the *plant's* mass and damping by +-20 %
while the controllers keep the scenario's nominal model.

Adversarial robustness (``adversary_steps > 0``): for each controller and scenario a
PPO follower within the follower's limits is trained against the leader and the
leader's cost with and without it is compared (:mod:`stackelberg_irl.experiments.adversarial`).

Outputs of :func:`write_benchmark`: ``results.json`` (every run's metrics),
``report.md`` (a table per scenario and variant: mean, std and worst case over seeds
of each metric, the best mean in bold) and plots (distributions of the position
error after 10 s, and the trajectories of the first seed).

Long runs: every finished batch is written at once to ``out/cells/KEY.json`` (atomically; ``KEY``
hashes the batch's cells, its scenario's resolved configuration, its model file's content and the
package version). An
interrupt (``SIGINT``, or ``SIGTERM`` through the CLI) stops the pool and writes ``results.json``
with the finished cells (``settings.complete`` false) before :class:`BenchmarkInterrupted` is
raised; ``resume=True`` (``benchmark --resume``) reuses the cell files of the same grid and runs
the rest, which gives the numbers of an uninterrupted run (each batch is deterministic), and leaves
cell files of other grids alone. A fresh run removes the cell files it finds.
"""

from __future__ import annotations

import copy
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from scipy import stats

from baselines.sb3 import pretrained_path
from usv_envs.files import atomic_write_text, file_digest
from usv_envs.rollout import METRIC_KEYS, rollout, rollouts, run_metrics
from usv_envs.scenario import load_scenario
from usv_envs.validation import choice

from .adversarial import ADVERSARY_OBJECTIVES, adversarial_robustness
from .controllers import CONTROLLERS, make_controller
from .evaluation import flat_metrics, summarize
from .executors import EXECUTORS, Interrupted, imap_local, imap_ray, job_key, run_resumable
from .plots import benchmark_plots
from .report import markdown_table

__all__ = [
    "BenchmarkInterrupted", "Cell", "VARIANTS", "adversarial_markdown", "make_cells", "run_benchmark", "run_cell",
    "sample_efficiency", "steps_to_target", "write_benchmark",
]  # fmt: skip

VARIANTS = {
    "nominal": (1.0, 1.0),
    "mass+20%": (1.2, 1.0),
    "mass-20%": (0.8, 1.0),
    "damping+20%": (1.0, 1.2),
    "damping-20%": (1.0, 0.8),
}
LOWER_IS_BETTER = (
    "J2", "rmse_position", "rmse_position_after_10s", "rmse_position_after_30s", "rmse_heading",
    "rmse_heading_after_30s", "settling_time", "iae", "max_position_error", "peak_command_X", "peak_command_Y",
    "peak_command_N", "saturated_time", "control_energy", "saturation_fraction",
)  # fmt: skip
METRIC_LABELS = {
    "J2": "leader's cost J2 = int r2 dt", "rmse_position": "position RMSE (m)",
    "rmse_position_after_10s": "position RMSE after 10 s (m)",
    "rmse_position_after_30s": "position RMSE after 30 s (m)",
    "rmse_heading": "heading RMSE (rad)", "rmse_heading_after_30s": "heading RMSE after 30 s (rad)",
    "settling_time": "settling time to 0.1 m (s)", "iae": "IAE of the position error (m s)",
    "max_position_error": "peak position error (m)", "peak_command_X": "peak commanded surge force (N)",
    "peak_command_Y": "peak commanded sway force (N)", "peak_command_N": "peak commanded yaw moment (N m)",
    "saturated_time": "time saturated (s)", "control_energy": "control energy, int |tau|^2 (N^2 s)",
    "saturation_fraction": "fraction of steps saturated", "diverged": "diverged runs",
}  # fmt: skip
BOOTSTRAP_RESAMPLES = 2000


@dataclass(frozen=True)
class Cell:
    """One run of the benchmark grid."""

    controller: str
    scenario: str  # built-in name or YAML path
    seed: int
    variant: str = "nominal"
    model: str | None = None
    keep_path: bool = False  # return the x-y path too (for the plots)
    adversary_steps: int = 0  # > 0: an adversarial-robustness cell (a PPO follower trained this long)
    adversary_objective: str = "leader-cost"  # what that follower maximizes (adversarial.ADVERSARY_OBJECTIVES)


def _variant_scenario(name: str, variant: str):
    sc = load_scenario(name)
    if variant == "nominal":
        return sc
    mass, damping = VARIANTS[variant]
    cfg = copy.deepcopy(sc.config)
    vessel = dict(cfg.get("vessel", {}))
    # the controllers keep the nominal model: pin it before the plant changes
    cfg["nominal"] = {**vessel, **cfg.get("nominal", {})}
    vessel["mass_scale"] = float(vessel.get("mass_scale", 1.0)) * mass
    vessel["damping_scale"] = float(vessel.get("damping_scale", 1.0)) * damping
    cfg["vessel"] = vessel
    cfg["name"] = f"{sc.name} ({variant})"
    return load_scenario(cfg)


def run_cells(cells: tuple[Cell, ...]) -> list[dict]:
    """Run cells that share controller, scenario, variant and model as one batch (one run per seed);
    returns each cell's fields and its run's metrics, the numbers of running each cell alone."""
    torch.set_num_threads(1)  # one core per job: the pool provides the parallelism
    first = cells[0]
    if any(_group(c) != _group(first) for c in cells):
        raise ValueError("run_cells: the cells of one batch must share controller, scenario, variant and model")
    sc = _variant_scenario(first.scenario, first.variant)
    outs = []
    for cell in cells:
        out = {
            k: v for k, v in asdict(cell).items() if k not in ("keep_path", "adversary_steps", "adversary_objective")
        }
        out["scenario_name"] = load_scenario(cell.scenario).name
        outs.append(out)
    if first.adversary_steps:
        make = lambda: make_controller(first.controller, sc, first.model)  # noqa: E731
        for cell, out in zip(cells, outs):
            out["adversarial"] = adversarial_robustness(make, sc, cell.seed, cell.adversary_steps,
                                                        objective=cell.adversary_objective)  # fmt: skip
        return outs
    keep = (*METRIC_KEYS, "eta", "eta_ref") if any(c.keep_path for c in cells) else METRIC_KEYS
    trajs = rollouts(make_controller(first.controller, sc, first.model), sc, [c.seed for c in cells], record=keep)
    for cell, out, traj in zip(cells, outs, trajs):
        out.update(run_metrics(traj))
        if cell.keep_path:
            step = max(1, len(traj["t"]) // 500)
            out["path"] = {"xy": traj["eta"][::step, :2].tolist(), "ref": traj["eta_ref"][::step, :2].tolist()}
            early = traj["t"] <= 30.0  # the transient, every step
            out["transient"] = {"t": traj["t"][early].tolist(),
                                "error": np.hypot(traj["e"][early, 0], traj["e"][early, 1]).tolist()}  # fmt: skip
    return outs


def run_cell(cell: Cell) -> dict:
    """Run one cell (:func:`run_cells` of one)."""
    return run_cells((cell,))[0]


def _group(cell: Cell) -> tuple:
    """Cells with the same key run as one batch (an adversarial cell runs alone)."""
    key = (cell.controller, cell.scenario, cell.variant, cell.model)
    return (*key, cell.seed, "adversarial") if cell.adversary_steps else key


def batches(cells: list[Cell]) -> list[tuple[Cell, ...]]:
    """The cells grouped into batches (:func:`_group`), in the order of their first cell."""
    groups: dict[tuple, list[Cell]] = {}
    for c in cells:
        groups.setdefault(_group(c), []).append(c)
    return [tuple(g) for g in groups.values()]


def make_cells(controllers, scenarios, seeds, models=None, mismatch=False, adversary_steps=0,
               adversary_objective="leader-cost") -> list[Cell]:  # fmt: skip
    """The grid in a fixed order (controller, scenario, variant, seed), then with ``adversary_steps``
    one adversarial-robustness cell per controller and scenario (first seed)."""
    models = dict(models or {})
    for c in controllers:
        if c not in CONTROLLERS:
            raise ValueError(f"--controllers: {c!r} is not one of {list(CONTROLLERS)}")
    chosen: dict[tuple[str, str], str | None] = {}  # (controller, scenario) -> model
    for s in scenarios:
        sc = load_scenario(s)  # fail early on a bad name or file
        for c in controllers:
            chosen[c, s] = models.get(c)
            if c in ("ppo", "sac") and chosen[c, s] is None:
                path = pretrained_path(c, sc)  # trained on the nominal scenario, also for its variants
                if path is None:
                    raise ValueError(
                        f"--controllers {c} needs a trained model for scenario {sc.name!r}: --model {c}=PATH "
                        "(no pre-trained one ships for it)"
                    )
                chosen[c, s] = str(path)
    variants = list(VARIANTS) if mismatch else ["nominal"]
    first = min(seeds)
    cells = [
        Cell(c, s, int(seed), v, chosen[c, s], keep_path=(v == "nominal" and seed == first))
        for c in controllers
        for s in scenarios
        for v in variants
        for seed in seeds
    ]
    if adversary_steps:
        choice("--adversary-objective", adversary_objective, ADVERSARY_OBJECTIVES)
        cells += [Cell(c, s, int(first), model=chosen[c, s], adversary_steps=int(adversary_steps),
                       adversary_objective=adversary_objective) for c in controllers for s in scenarios]  # fmt: skip
    return cells


class BenchmarkInterrupted(Exception):
    """A benchmark stopped by an interrupt; its finished cells are written (``results.json``)."""

    def __init__(self, finished: int, total: int, path: Path | None) -> None:
        self.finished, self.total, self.path = finished, total, path
        where = f", written to {path}" if path else ""
        super().__init__(f"benchmark interrupted: {finished} of {total} runs finished{where}; run the same command "
                         f"with --resume to complete it")  # fmt: skip


class _Interrupted(Exception):
    def __init__(self, rows: list[dict]) -> None:
        self.rows = rows


def _job_key(job: tuple[Cell, ...]) -> str:
    """A batch's identity: its cells, the resolved configuration of its scenario, the content of its model
    file (if any) and the package version."""
    model = job[0].model
    return job_key({"cells": [asdict(c) for c in job], "scenario": load_scenario(job[0].scenario).config,
                    "model": None if model is None else _content_digest(Path(model))})  # fmt: skip


def _content_digest(path: Path) -> str:
    """The SHA-256 of a model file, or of a model folder's files (names and bytes): a model retrained in
    place is another batch."""
    if path.is_file():
        return file_digest(path)
    return json.dumps({str(f.relative_to(path)): file_digest(f) for f in sorted(path.rglob("*")) if f.is_file()})


def run_benchmark(
    cells: list[Cell],
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    on_result: Callable[[], None] | None = None,
    cells_dir: str | Path | None = None,
    resume: bool = False,
) -> list[dict]:
    """Run the cells, the seeds of each controller, scenario and variant as one batch (:func:`batches`);
    results come back in the order of ``cells`` whatever the executor. ``on_result()`` after each cell.
    ``cells_dir``: write each finished batch there as it completes (``resume``: reuse the batches found
    there). An interrupt raises ``_Interrupted`` with the rows of the finished cells, in order."""
    if executor not in EXECUTORS:
        raise ValueError(f"--executor must be one of {list(EXECUTORS)}, got {executor!r}")
    if address and executor != "ray":
        raise ValueError("--address is for --executor ray")
    jobs = batches(cells)
    if executor == "local":
        imap = lambda f, xs: imap_local(f, xs, workers)  # noqa: E731
    else:
        imap = lambda f, xs: imap_ray(f, xs, workers, address)  # noqa: E731

    def count(rows):
        for _ in rows:
            on_result()

    try:
        per_job = run_resumable(run_cells, jobs, [_job_key(j) for j in jobs], cells_dir, resume, imap,
                                count if on_result else None)  # fmt: skip
    except Interrupted as stop:
        done = {id(c): r for job, rows in zip(jobs, stop.results) if rows is not None for c, r in zip(job, rows)}
        raise _Interrupted([done[id(c)] for c in cells if id(c) in done]) from None
    by_cell = {id(c): r for job, rows in zip(jobs, per_job) for c, r in zip(job, rows)}
    return [by_cell[id(c)] for c in cells]


def steps_to_target(traj: dict, target: float, window: float = 10.0) -> int | None:
    """The first step at which the position RMSE over the trailing ``window`` seconds is at most
    ``target`` (None if never): how long an online learner needs within one episode."""
    t, e = traj["t"], traj["e"]
    dt = float(t[1] - t[0])
    w = max(1, int(round(window / dt)))
    e2 = e[:, 0] ** 2 + e[:, 1] ** 2
    c = np.concatenate([[0.0], np.cumsum(e2)])
    rolling = np.sqrt((c[w:] - c[:-w]) / w)  # rolling[i] covers steps i .. i + w - 1
    hit = np.flatnonzero(rolling <= target)
    return None if hit.size == 0 else int(hit[0] + w - 1)


def sample_efficiency(controllers, models, target: float = 0.1, seed: int = 0, scenario="paper") -> list[dict]:
    """Environment steps each controller needs to reach a position-RMSE target on ``scenario``.

    Online controllers (irl, and dob-smc as the no-learning reference) are measured within
    one episode (:func:`steps_to_target`); ppo and sac from the learning curve saved by
    ``train ... --eval-every N`` (training steps at the first evaluation at or under the
    target, the RMSE after 10 s of a deterministic episode).
    """
    rows = []
    sc = load_scenario(scenario)
    for c in controllers:
        row = {"controller": c, "scenario": sc.name, "target_rmse_m": target}
        if c in ("ppo", "sac"):
            leader = make_controller(c, sc, models.get(c))
            curve = leader.config.get("eval_curve")
            if not curve:
                row.update(steps=None, note="no learning curve: train with --eval-every N")
            else:
                hit = [int(k) for k, r in curve if r <= target]
                budget = int(curve[-1][0])
                note = "training steps" if hit else f"not reached in {budget} training steps"
                row.update(steps=hit[0] if hit else None, budget=budget, best_rmse=min(r for _, r in curve), note=note)
        else:
            traj = rollout(make_controller(c, sc, models.get(c)), sc, seed=seed)
            k = steps_to_target(traj, target)
            note = "steps within one online episode" if k is not None else "not reached in the episode"
            row.update(steps=k, note=note)
        rows.append(row)
    return rows


def sample_efficiency_markdown(rows: list[dict]) -> str:
    table = markdown_table(
        ["controller", "scenario", "target (m)", "steps", "note"],
        [[r["controller"], r["scenario"], str(r["target_rmse_m"]), "-" if r["steps"] is None else f"{r['steps']:,}",
          r["note"]] for r in rows],
    )  # fmt: skip
    intro = "## Sample efficiency\n\nEnvironment steps to reach the position-RMSE target (10 s window).\n\n"
    return intro + table + "\n"


def bootstrap_ci(values, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> tuple[float, float]:
    """The percentile bootstrap 95 % confidence interval of the mean of ``values``
    (``scipy.stats.bootstrap``, a fixed seed: the same numbers every run); ``(mean, mean)`` for one value or
    identical values."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2 or np.ptp(v) == 0:
        return float(v.mean()), float(v.mean())
    ci = stats.bootstrap((v,), np.mean, n_resamples=resamples, method="percentile", random_state=seed)
    return float(ci.confidence_interval.low), float(ci.confidence_interval.high)


def _summary(results: list[dict]) -> dict:
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        if "adversarial" in r:
            continue
        groups.setdefault((r["scenario_name"], r["variant"], r["controller"]), []).append(flat_metrics(r))
    out = {}
    for (sc, var, ctrl), runs in groups.items():
        stats = summarize(runs, keys=(*LOWER_IS_BETTER, "diverged"), skip=())
        cell = {"runs": len(runs), "seeds": [r["seed"] for r in runs]}
        for k, v in stats.items():
            kept = [r for r in runs if r.get(k) is not None]
            values = [r[k] for r in kept]
            lo, hi = bootstrap_ci(values)
            cell[k] = {"mean": v["mean"], "std": v["std"], "worst": v["max"], "ci95": [lo, hi], "n": len(values),
                       "values": values, "seeds": [r["seed"] for r in kept]}  # fmt: skip
        out.setdefault(sc, {}).setdefault(var, {})[ctrl] = cell
    return out


def paired_p_value(d, resamples: int = 20_000, seed: int = 0) -> float:
    """One-sided p-value that the mean of the paired differences ``d`` is > 0 by chance: the sign-flip
    permutation test (``scipy.stats.permutation_test`` on one sample: exact over all ``2^n`` sign patterns
    while they number at most ``resamples``, a fixed-seed sample beyond). Exact at any number of seeds,
    unlike a bootstrap interval, which covers too little at 3-10 seeds."""
    d = np.asarray(d, dtype=float)
    test = stats.permutation_test((d,), np.mean, permutation_type="samples", alternative="greater",
                                  n_resamples=resamples, random_state=seed)  # fmt: skip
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


def _cell_text(stats: dict, key: str, runs: int) -> str:
    if key == "diverged":
        return f"{int(round(stats['mean'] * runs))} of {runs}"
    lo, hi = stats["ci95"]
    counted = "" if stats["n"] == runs else f", over the {stats['n']} of {runs} runs with a value"
    return f"{stats['mean']:.4g} [{lo:.3g}, {hi:.3g}]{counted}"


def _findings(ctrls: dict) -> list[str]:
    """The "what this shows" sentences of one table, generated from its numbers."""
    out = []
    for key, what, unit in (("rmse_position_after_30s", "steady-state position RMSE", " m"),
                            ("J2", "leader's game cost J2", ""), ("settling_time", "settling time", " s")):  # fmt: skip
        # only controllers with a value in every run compete (a run that never settles, or ends before
        # 30 s, must not make a mean look better); the others are listed with their count
        full = {n: c[key]["mean"] for n, c in ctrls.items() if key in c and c[key]["n"] == c["runs"]}
        partial = [f"{n} ({c[key]['n'] if key in c else 0} of {c['runs']} runs with a value)" for n, c in ctrls.items()
                   if n not in full]  # fmt: skip
        if len(full) < 2:
            continue
        best = min(full, key=full.get)
        ties = [n for n in full if n != best and significantly_worse(ctrls[best][key], ctrls[n][key]) is False]
        tie = f" (not significantly better than {', '.join(ties)})" if ties else ""
        others = ", ".join(f"{n} {full[n]:.4g}" for n in full if n != best)
        rest = f"; not ranked: {', '.join(partial)}" if partial else ""
        out.append(f"lowest {what}: {best}, {full[best]:.4g}{unit}{tie}; {others}{rest}")
    return out


def report_markdown(summary: dict, command: str) -> str:
    """A table per scenario and variant (units in the row labels): mean and bootstrap 95 % CI over seeds;
    the best mean bold, a dagger on means not significantly worse than it (paired bootstrap over the same
    seeds); then what the numbers show and what they do not."""
    lines = ["# Benchmark report", "", f"Command: `{command}`", "",
             "Each cell: mean [percentile bootstrap 95 % CI of the mean] over seeds (at 3-10 seeds such an "
             "interval covers less than 95 %: read it as a spread). Lower is better; the best mean is **bold**; a "
             "dagger marks a mean that is not significantly worse than the best (one-sided sign-flip permutation "
             "test of the paired differences on the same seeds, p >= 0.05; no mark with fewer than 3 paired seeds, "
             "and with fewer than 5 no difference can be significant; "
             "many metrics are tested, so expect some chance marks). A mean over fewer runs than the table's "
             "(settling time: the runs that settled) says so.", ""]  # fmt: skip
    shows = []
    for sc, variants in summary.items():
        for var, ctrls in variants.items():
            names = list(ctrls)
            rows = []
            for key in (*LOWER_IS_BETTER, "diverged"):
                means = {n: ctrls[n][key]["mean"] for n in names if key in ctrls[n]}
                if not means:
                    continue
                best = min(means, key=means.get) if key != "diverged" and len(names) > 1 else None
                cells = []
                for n in names:
                    if key not in ctrls[n]:
                        cells.append("n/a")
                        continue
                    text = _cell_text(ctrls[n][key], key, ctrls[n]["runs"])
                    if best is not None and n == best:
                        text = f"**{text}**"
                    elif best is not None and significantly_worse(ctrls[best][key], ctrls[n][key]) is False:
                        text += " †"
                    cells.append(text)
                rows.append([METRIC_LABELS.get(key, key), *cells])
            lines += [f"## {sc} / {var}", "", markdown_table(["metric", *names], rows), ""]
            shows += [f"- {sc} / {var}: {f}" for f in _findings(ctrls)]
    lines += ["## What this shows", "", *shows, "", "## What it does not show", "",
              "- Anything outside these scenarios, seeds and variants: each seed draws the initial state, the "
              "exogenous signals' time offset and the disturbance scale of its scenario's randomize section.",
              "- A tuned-against-tuned ranking unless every controller was tuned with the same budget (dob-smc uses "
              "gains matched to the IRL loop, dob-smc-paper method.md's; the shipped PPO and SAC leaders were "
              "trained on the unrandomized built-ins with one seed each).",
              "- Worst-case robustness: see the adversarial table when --adversary-steps is set.", ""]  # fmt: skip
    return "\n".join(lines)


def write_benchmark(
    results: list[dict], out: str | Path, command: str, settings: dict, efficiency: list[dict] | None = None
) -> list[Path]:
    """Write ``results.json``, ``report.md`` and the plots into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = [{k: v for k, v in r.items() if k != "path"} for r in results]
    summary = _summary(results)
    payload = {"command": command, "settings": settings, "runs": runs, "summary": summary}
    if efficiency is not None:
        payload["sample_efficiency"] = efficiency
    atomic_write_text(out / "results.json", json.dumps(payload, indent=2) + "\n")
    adversarial = [r for r in results if "adversarial" in r]
    tracking = [r for r in results if "adversarial" not in r]
    md = report_markdown(summary, command)
    if adversarial:
        md += "\n" + adversarial_markdown(adversarial)
    if efficiency:
        md += "\n" + sample_efficiency_markdown(efficiency)
    atomic_write_text(out / "report.md", md)
    return [out / "results.json", out / "report.md", *benchmark_plots(tracking, out)]


def adversarial_markdown(rows: list[dict]) -> str:
    """The adversarial-robustness table: the leader's cost with and without a trained worst-case follower."""
    table = markdown_table(
        ["scenario", "controller", "adversary objective", "adversary steps", "J2", "J2 attacked", "cost ratio",
         "position RMSE (m)", "attacked (m)"],
        [[r["scenario_name"], r["controller"], a["objective"], str(a["adversary_steps"]), a["leader_cost"],
          a["leader_cost_adversarial"], f"{a['cost_ratio']:.3g}", a["rmse_position"], a["rmse_position_adversarial"]]
         for r in rows for a in [r["adversarial"]]],
    )  # fmt: skip
    return (
        "## Adversarial robustness\n\nA PPO follower within the scenario's follower_limits is trained against each "
        "leader, which is then evaluated with and without it (same seed). Objective leader-cost: the follower "
        "maximizes the leader's J2 (the worst case); follower-cost: it minimizes its own r1 (the paper's follower). "
        "cost ratio = J2 with the adversary / J2 without.\n\n" + table + "\n"
    )


def benchmark(
    controllers: list[str],
    scenarios: list[str],
    seeds: list[int],
    out: str | Path = "results/benchmark",
    models: dict[str, str] | None = None,
    mismatch: bool = False,
    adversary_steps: int = 0,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    measure_sample_efficiency: bool = False,
    target: float = 0.1,
    command: str = "",
    on_cells: Callable[[int], Callable[[], None]] | None = None,
    adversary_objective: str = "leader-cost",
    resume: bool = False,
) -> list[Path]:
    """Build the grid, run it, optionally measure sample efficiency (steps to a position-RMSE
    ``target`` in m), write everything into ``out`` (each finished batch at once, in ``out/cells``;
    ``resume``: reuse those of an interrupted run of the same grid; see the module docstring).
    ``on_cells(n)`` may return a per-result callback (a progress bar over the ``n`` cells)."""
    if adversary_steps < 0:
        raise ValueError(f"--adversary-steps must be >= 0, got {adversary_steps}")
    if not target > 0:
        raise ValueError(f"--target must be > 0, got {target}")
    models = dict(models or {})
    cells = make_cells(controllers, scenarios, seeds, models, mismatch, adversary_steps, adversary_objective)
    out = Path(out)
    t0 = time.perf_counter()
    try:
        results = run_benchmark(cells, executor, workers, address, on_cells(len(cells)) if on_cells else None,
                                cells_dir=out / "cells", resume=resume)  # fmt: skip
    except _Interrupted as stop:
        settings = {"executor": executor, "workers": workers, "cells": len(cells), "complete": False,
                    "finished_cells": len(stop.rows), "wall_time_s": time.perf_counter() - t0}  # fmt: skip
        runs = [{k: v for k, v in r.items() if k != "path"} for r in stop.rows]
        payload = {"command": command, "settings": settings, "runs": runs}
        atomic_write_text(out / "results.json", json.dumps(payload, indent=2) + "\n")
        raise BenchmarkInterrupted(len(stop.rows), len(cells), out / "results.json") from None
    settings = {"executor": executor, "workers": workers, "cells": len(cells), "complete": True,
                "wall_time_s": time.perf_counter() - t0}  # fmt: skip
    efficiency = sample_efficiency(controllers, models, target, seed=min(seeds)) if measure_sample_efficiency else None
    return write_benchmark(results, out, command, settings, efficiency)
