"""Running the benchmark: the cells of one controller, scenario, variant and model as one batch of their
seeds, batches in a local pool or on Ray, each finished batch kept on disk (resume), interrupts that keep
what finished, and :func:`benchmark`, the whole command."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from usv_envs.compute_time import COMPUTE_KEYS, compute_time
from usv_envs.files import file_digest
from usv_envs.rollout import METRIC_KEYS, rollouts, run_metrics
from usv_envs.scenario import load_scenario

from ..adversarial import adversarial_robustness
from ..controllers import make_controller, resolve
from ..executors import EXECUTORS, Interrupted, imap_local, imap_ray, job_key, run_resumable
from ..optimum import optimum, regret
from .efficiency import sample_efficiency
from .grid import BenchmarkSpec, Cell, variant_scenario
from .report import write_benchmark, write_results

__all__ = [
    "BatchesInterrupted",
    "BenchmarkInterrupted",
    "batch_key",
    "batches",
    "benchmark",
    "run_benchmark",
    "run_cell",
    "run_cells",
]


def _adversarial_rows(cells: tuple[Cell, ...], outs: list[dict], sc) -> list[dict]:
    """The adversarial-robustness result of each cell (:func:`adversarial_robustness`) in its row."""
    first = cells[0]
    make = lambda: make_controller(first.controller, sc, first.model)  # noqa: E731
    for cell, out in zip(cells, outs):
        out["adversarial"] = adversarial_robustness(
            make, sc, seed=cell.seed, steps=cell.adversary_steps, objective=cell.adversary_objective
        )
    return outs


_NOT_IN_ROWS = (
    "keep_path",
    "adversary_steps",
    "adversary_objective",
    "compute_time",
    "regret",
)  # cell fields a row omits


def run_cells(cells: tuple[Cell, ...]) -> list[dict]:
    """Run cells that share controller, scenario, variant and model as one batch (one run per seed);
    returns each cell's fields and its run's metrics, the numbers of running each cell alone. A cell with
    ``compute_time`` also carries the controller's compute time on its seed (:data:`COMPUTE_KEYS`, a
    separate timing pass before the batch, :func:`usv_envs.compute_time.compute_time`; measured in this
    worker, with the pool's other workers sharing the machine); the batch's other cells carry None. A cell
    with ``regret`` carries its episode's ``J2_optimal`` (:func:`stackelberg_irl.experiments.optimum.optimum`,
    solved in this worker or read from its cache) and ``regret = J2 / J2_optimal - 1`` (None if diverged)."""
    torch.set_num_threads(1)  # one core per job: the pool provides the parallelism
    first = cells[0]
    if any(_group(c) != _group(first) for c in cells):
        raise ValueError("run_cells: the cells of one batch must share controller, scenario, variant and model")
    sc = variant_scenario(first.scenario, first.variant)
    outs = []
    for cell in cells:
        out = {k: v for k, v in asdict(cell).items() if k not in _NOT_IN_ROWS}
        out["scenario_name"] = load_scenario(cell.scenario).name
        outs.append(out)
    if first.adversary_steps:
        return _adversarial_rows(cells, outs, sc)
    keep = (*METRIC_KEYS, "eta", "eta_ref") if any(c.keep_path for c in cells) else METRIC_KEYS
    controller = make_controller(first.controller, sc, first.model)
    timed = {i: compute_time(controller, sc, c.seed) for i, c in enumerate(cells) if c.compute_time}
    trajs = rollouts(controller, sc, [c.seed for c in cells], record=keep)
    for i, (cell, out, traj) in enumerate(zip(cells, outs, trajs)):
        out.update(run_metrics(traj))
        if timed:
            out.update(timed.get(i, dict.fromkeys(COMPUTE_KEYS)))
        if cell.regret:  # the optimum of the same episode (the variant's true plant), from the cache when solved
            J2_optimal = optimum(sc, cell.seed).J2_optimal
            out["J2_optimal"] = J2_optimal
            out["regret"] = None if out["diverged"] else regret(out["J2"], J2_optimal)
        if cell.keep_path:
            step = max(1, len(traj["t"]) // 500)
            out["path"] = {"xy": traj["eta"][::step, :2].tolist(), "ref": traj["eta_ref"][::step, :2].tolist()}
            early = traj["t"] <= 30.0  # the transient, every step
            out["transient"] = {
                "t": traj["t"][early].tolist(),
                "error": np.hypot(traj["e"][early, 0], traj["e"][early, 1]).tolist(),
            }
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


class BenchmarkInterrupted(Exception):
    """A benchmark stopped by an interrupt; its finished cells are written (``results.json``)."""

    def __init__(self, finished: int, total: int, path: Path | None) -> None:
        self.finished, self.total, self.path = finished, total, path
        where = f", written to {path}" if path else ""
        super().__init__(
            f"benchmark interrupted: {finished} of {total} runs finished{where}; run the same command "
            f"with --resume to complete it"
        )


class BatchesInterrupted(Exception):
    """An interrupt during :func:`run_benchmark`: ``rows`` are the finished cells' results, in order."""

    def __init__(self, rows: list[dict]) -> None:
        self.rows = rows


def batch_key(job: tuple[Cell, ...]) -> str:
    """A batch's identity: its cells, the resolved configuration of its scenario, the content of its model
    file (if any) and the package version."""
    model = job[0].model
    return job_key(
        {
            # an untimed cell's identity is what it was before cells could be timed (its finished batches stay valid)
            "cells": [{k: v for k, v in asdict(c).items() if k not in ("compute_time", "regret") or v} for c in job],
            "scenario": load_scenario(job[0].scenario).config,
            "model": None if model is None else _content_digest(Path(model)),
        }
    )


def _content_digest(path: Path) -> str:
    """The SHA-256 of a model file, or of a model folder's files (names and bytes): a model retrained in
    place is another batch."""
    if path.is_file():
        return file_digest(path)
    return json.dumps({str(f.relative_to(path)): file_digest(f) for f in sorted(path.rglob("*")) if f.is_file()})


def run_benchmark(
    cells: list[Cell],
    executor: str = "local",
    *,
    workers: int | None = None,
    address: str | None = None,
    on_result: Callable[[], None] | None = None,
    cells_dir: str | Path | None = None,
    resume: bool = False,
) -> list[dict]:
    """Run the cells, the seeds of each controller, scenario and variant as one batch (:func:`batches`);
    results come back in the order of ``cells`` whatever the executor. ``on_result()`` after each cell.
    ``cells_dir``: write each finished batch there as it completes (``resume``: reuse the batches found
    there). An interrupt raises :class:`BatchesInterrupted` with the rows of the finished cells, in order."""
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
        per_job = run_resumable(
            run_cells,
            jobs,
            [batch_key(j) for j in jobs],
            folder=cells_dir,
            resume=resume,
            imap=imap,
            on_result=count if on_result else None,
        )
    except Interrupted as stop:
        done = {id(c): r for job, rows in zip(jobs, stop.results) if rows is not None for c, r in zip(job, rows)}
        raise BatchesInterrupted([done[id(c)] for c in cells if id(c) in done]) from None
    by_cell = {id(c): r for job, rows in zip(jobs, per_job) for c, r in zip(job, rows)}
    return [by_cell[id(c)] for c in cells]


def controller_facts(cells) -> dict:
    """What the report says of each controller of ``cells``: its registry description, and per scenario the
    model it ran (the path, whether it is the one shipped for the scenario; for an SB3 leader what it was
    trained on, read from the model's own record)."""
    facts: dict = {}
    for c in cells:
        spec = resolve(c.controller)
        entry = facts.setdefault(c.controller, {"description": spec.description, "models": {}})
        sc = load_scenario(c.scenario)
        if c.model is None or sc.name in entry["models"]:
            continue
        shipped = spec.shipped_model(sc)
        model = {"path": str(c.model), "shipped": shipped is not None and Path(shipped) == Path(c.model)}
        if spec.sb3_algorithm is not None:
            cfg = make_controller(c.controller, sc, c.model).config
            trained = cfg.get("training_scenario") or {}
            spread = trained.get("randomize") or {}
            model["training"] = {
                "scenario": trained.get("name"),
                "randomized": any(np.any(np.asarray(v, float) != 0) for v in spread.values() if v is not None),
                "seed": cfg.get("seed"),
                "steps": cfg.get("steps"),
                "follower": cfg.get("follower"),
            }
        entry["models"][sc.name] = model
    return facts


def benchmark(spec: BenchmarkSpec, *, on_cells: Callable[[int], Callable[[], None]] | None = None) -> list[Path]:
    """Build the grid of ``spec``, run it, optionally measure sample efficiency (steps to a position-RMSE
    ``spec.target`` in m), write everything into ``spec.out`` (each finished batch at once, in
    ``out/cells``; ``spec.resume``: reuse those of an interrupted run of the same grid; see the package
    docstring). ``on_cells(n)`` may return a per-result callback (a progress bar over the ``n`` cells)."""
    cells = spec.cells()
    out = Path(spec.out)
    t0 = time.perf_counter()
    settings = {"executor": spec.executor, "workers": spec.workers, "cells": len(cells)}
    try:
        results = run_benchmark(
            cells,
            spec.executor,
            workers=spec.workers,
            address=spec.address,
            on_result=on_cells(len(cells)) if on_cells else None,
            cells_dir=out / "cells",
            resume=spec.resume,
        )
    except BatchesInterrupted as stop:
        settings.update(complete=False, finished_cells=len(stop.rows), wall_time_s=time.perf_counter() - t0)
        path = write_results(out, spec.command, settings, stop.rows)
        raise BenchmarkInterrupted(len(stop.rows), len(cells), path) from None
    settings.update(complete=True, wall_time_s=time.perf_counter() - t0, controllers=controller_facts(cells))
    efficiency = None
    if spec.sample_efficiency:
        efficiency = sample_efficiency(spec.controllers, spec.models, target=spec.target, seed=min(spec.seeds))
    return write_benchmark(results, out, command=spec.command, settings=settings, efficiency=efficiency)
