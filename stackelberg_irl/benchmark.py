"""The robustness benchmark: every controller x scenario x seed (x model mismatch), one cell a run.

A cell is independent and deterministic (the controller is built fresh, the env is
seeded), so the cells can run anywhere: in a local process pool (``executor="local"``,
the default, no Ray needed) or as Ray tasks (``executor="ray"``, on a running cluster
given by ``address`` or a local one) with the same numbers either way.

Model mismatch (``mismatch=True``) scales the *plant's* mass and damping by +-20 %
while the controllers keep the scenario's nominal model.

Adversarial robustness (``adversary_steps > 0``): for each controller and scenario a
PPO follower within the follower's limits is trained against the leader and the
leader's cost with and without it is compared (:mod:`stackelberg_irl.adversarial`).

Outputs of :func:`write_benchmark`: ``results.json`` (every run's metrics),
``report.md`` (a table per scenario and variant: mean, std and worst case over seeds
of each metric, the best mean in bold) and plots (distributions of the position
error after 10 s, and the trajectories of the first seed).
"""

from __future__ import annotations

import copy
import json
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from usv_envs._files import atomic_write_text
from usv_envs.rollout import rollout
from usv_envs.scenario import load_scenario

from .evaluation import CONTROLLERS, late_rmse, make_controller, run_metrics

__all__ = [
    "Cell", "VARIANTS", "adversarial_markdown", "make_cells", "run_benchmark", "run_cell", "sample_efficiency",
    "steps_to_target", "write_benchmark",
]  # fmt: skip

VARIANTS = {
    "nominal": (1.0, 1.0),
    "mass+20%": (1.2, 1.0),
    "mass-20%": (0.8, 1.0),
    "damping+20%": (1.0, 1.2),
    "damping-20%": (1.0, 0.8),
}
LOWER_IS_BETTER = (
    "rmse_position", "rmse_position_after_10s", "rmse_heading", "iae", "max_position_error", "control_energy",
    "saturation_fraction",
)  # fmt: skip
EXECUTORS = ("local", "ray")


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


def run_cell(cell: Cell) -> dict:
    """Run one cell; returns the cell's fields and the run's metrics."""
    import torch

    torch.set_num_threads(1)  # one core per cell: the pool provides the parallelism
    sc = _variant_scenario(cell.scenario, cell.variant)
    out = {k: v for k, v in asdict(cell).items() if k not in ("keep_path", "adversary_steps")}
    out["scenario_name"] = load_scenario(cell.scenario).name
    if cell.adversary_steps:
        from .adversarial import adversarial_robustness

        make = lambda: make_controller(cell.controller, sc, cell.model)  # noqa: E731
        out["adversarial"] = adversarial_robustness(make, sc, cell.seed, cell.adversary_steps)
        return out
    controller = make_controller(cell.controller, sc, cell.model)
    traj = rollout(controller, sc, seed=cell.seed)
    out.update(run_metrics(traj))
    if cell.keep_path:
        step = max(1, len(traj["t"]) // 500)
        out["path"] = {"xy": traj["eta"][::step, :2].tolist(), "ref": traj["eta_ref"][::step, :2].tolist()}
    return out


def make_cells(controllers, scenarios, seeds, models=None, mismatch=False, adversary_steps=0) -> list[Cell]:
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
                from baselines.sb3_leaders import pretrained_path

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
        cells += [Cell(c, s, int(first), model=chosen[c, s], adversary_steps=int(adversary_steps))
                  for c in controllers for s in scenarios]  # fmt: skip
    return cells


def _worker_init() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


@contextmanager
def ray_session(workers: int | None = None, address: str | None = None, need: str = "ray"):
    """Ray, connected to the cluster at ``address`` or to a local one with ``workers`` CPUs
    (started here and shut down after, unless Ray was already initialized)."""
    try:
        import ray

        if need == "ray[tune]":
            import ray.tune  # noqa: F401
    except ImportError:
        raise ValueError(f"--executor ray needs {need}: pip install 'usv-stackelberg[ray]'") from None
    started = not ray.is_initialized()
    if started:
        kw = {"address": address} if address else {"num_cpus": workers or os.cpu_count()}
        ray.init(include_dashboard=False, log_to_driver=False, **kw)
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def run_benchmark(
    cells: list[Cell],
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    on_result: Callable[[], None] | None = None,
) -> list[dict]:
    """Run the cells; results come back in the order of ``cells`` whatever the executor."""
    if executor not in EXECUTORS:
        raise ValueError(f"--executor must be one of {list(EXECUTORS)}, got {executor!r}")
    if executor == "ray":
        with ray_session(workers, address) as ray:
            task = ray.remote(num_cpus=1)(run_cell)
            refs = [task.remote(c) for c in cells]
            results = []
            for ref in refs:
                results.append(ray.get(ref))
                if on_result:
                    on_result()
            return results
    if address:
        raise ValueError("--address is for --executor ray")
    return map_local(run_cell, cells, workers, on_result)


def map_local(fn: Callable, items: list, workers: int | None = None, on_result: Callable[[], None] | None = None):
    """``[fn(x) for x in items]`` in a pool of ``workers`` spawned processes (default: the CPUs;
    1: in this process), in order; ``on_result()`` after each result."""
    n = workers or os.cpu_count() or 1
    results = []
    if n == 1:
        for x in items:
            results.append(fn(x))
            if on_result:
                on_result()
        return results
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")  # no forked torch state
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_init) as pool:
        for r in pool.map(fn, items):
            results.append(r)
            if on_result:
                on_result()
    return results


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
    lines = ["## Sample efficiency", "", "Environment steps to reach the position-RMSE target (10 s window).", "",
             "| controller | scenario | target (m) | steps | note |", "|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        steps = "-" if r["steps"] is None else f"{r['steps']:,}"
        lines.append(f"| {r['controller']} | {r['scenario']} | {r['target_rmse_m']} | {steps} | {r['note']} |")
    return "\n".join(lines) + "\n"


def _summary(results: list[dict]) -> dict:
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        if "adversarial" in r:
            continue
        groups.setdefault((r["scenario_name"], r["variant"], r["controller"]), []).append(r)
    out = {}
    for (sc, var, ctrl), runs in groups.items():
        stats = {}
        for key in (*LOWER_IS_BETTER, "diverged"):
            v = np.array([r[key] for r in runs if r[key] is not None], dtype=float)
            if v.size:
                stats[key] = {"mean": float(v.mean()), "std": float(v.std()), "worst": float(v.max())}
        out.setdefault(sc, {}).setdefault(var, {})[ctrl] = {"runs": len(runs), **stats}
    return out


def report_markdown(summary: dict, command: str) -> str:
    """A table per scenario and variant; the best mean of each metric in bold."""
    lines = ["# Benchmark report", "", f"Command: `{command}`", "",
             "Each cell: mean +- std over seeds (worst case). Lower is better; the best mean is bold.", ""]  # fmt: skip
    for sc, variants in summary.items():
        for var, ctrls in variants.items():
            names = list(ctrls)
            lines += [f"## {sc} / {var}", "", "| metric | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
            for key in (*LOWER_IS_BETTER, "diverged"):
                means = {n: ctrls[n][key]["mean"] for n in names if key in ctrls[n]}
                if not means:
                    continue
                best = min(means.values()) if key != "diverged" else None
                cells = []
                for n in names:
                    if key not in ctrls[n]:
                        cells.append("n/a")
                        continue
                    s = ctrls[n][key]
                    text = f"{s['mean']:.4g} +- {s['std']:.2g} ({s['worst']:.4g})"
                    if key == "diverged":
                        text = f"{int(round(s['mean'] * ctrls[n]['runs']))} of {ctrls[n]['runs']}"
                    cells.append(f"**{text}**" if best is not None and s["mean"] == best and len(names) > 1 else text)
                lines.append(f"| {key} | " + " | ".join(cells) + " |")
            lines.append("")
    return "\n".join(lines)


def _plots(results: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    scenarios = list(dict.fromkeys(r["scenario_name"] for r in results))
    controllers = list(dict.fromkeys(r["controller"] for r in results))
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 4), squeeze=False)
    for ax, sc in zip(axes[0], scenarios):
        sel = [r for r in results if r["scenario_name"] == sc and r["variant"] == "nominal"]
        data = [[late_rmse(r) for r in sel if r["controller"] == c] for c in controllers]
        ax.boxplot(data, tick_labels=controllers)
        ax.set_yscale("log")
        ax.set_title(sc)
        ax.set_ylabel("position RMSE after 10 s (m)")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / "error_distributions.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    fig, axes = plt.subplots(len(scenarios), 1, figsize=(9, 3.6 * len(scenarios)), squeeze=False)
    for ax, sc in zip(axes[:, 0], scenarios):
        drawn_ref = False
        for r in results:
            if r["scenario_name"] != sc or "path" not in r:
                continue
            if not drawn_ref:
                ref = np.asarray(r["path"]["ref"])
                ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.2, label="reference")
                drawn_ref = True
            xy = np.asarray(r["path"]["xy"])
            ax.plot(xy[:, 0], xy[:, 1], lw=1.0, label=f"{r['controller']} (seed {r['seed']})")
        ax.set_title(sc)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / "trajectories.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    return paths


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
    return [out / "results.json", out / "report.md", *_plots(tracking, out)]


def adversarial_markdown(rows: list[dict]) -> str:
    """The adversarial-robustness table: the leader's cost with and without a trained worst-case follower."""
    lines = [
        "## Adversarial robustness", "",
        "A PPO follower within the scenario's follower_limits is trained against each leader, which is then "
        "evaluated with and without it (same seed). cost ratio = J2 with the adversary / J2 without.", "",
        "| scenario | controller | adversary steps | J2 | J2 attacked | cost ratio | position RMSE | attacked |",
        "|---|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    for r in rows:
        a = r["adversarial"]
        lines.append(
            f"| {r['scenario_name']} | {r['controller']} | {a['adversary_steps']} | {a['leader_cost']:.4g} | "
            f"{a['leader_cost_adversarial']:.4g} | {a['cost_ratio']:.3g} | {a['rmse_position']:.4g} | "
            f"{a['rmse_position_adversarial']:.4g} |"
        )
    return "\n".join(lines) + "\n"
