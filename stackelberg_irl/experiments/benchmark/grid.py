"""The benchmark's grid: one :class:`Cell` a run, the model-mismatch variants, and :class:`BenchmarkSpec`,
what one ``usv-stackelberg benchmark`` is."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from usv_envs.scenario import Scenario, load_scenario
from usv_envs.validation import choice

from ..adversarial import ADVERSARY_OBJECTIVES
from ..controllers import resolve

__all__ = ["VARIANTS", "BenchmarkSpec", "Cell", "make_cells", "variant_scenario"]

# the plant's (mass, damping) scale factors of each model-mismatch variant
VARIANTS = {
    "nominal": (1.0, 1.0),
    "mass+20%": (1.2, 1.0),
    "mass-20%": (0.8, 1.0),
    "damping+20%": (1.0, 1.2),
    "damping-20%": (1.0, 0.8),
}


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
    compute_time: bool = False  # also time the controller on this cell's seed (usv_envs.compute_time)
    regret: bool = False  # also the optimum of this cell's episode, J2_optimal and regret (experiments.optimum)


def variant_scenario(name: str, variant: str) -> Scenario:
    """The scenario ``name`` with its plant's mass and damping scaled by :data:`VARIANTS` ``[variant]``;
    the controllers keep the nominal model (pinned in the config's ``nominal`` section)."""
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


def _models(controllers, scenarios, models: Mapping[str, str]) -> dict[tuple[str, str], str | None]:
    """``(controller, scenario) -> model``: the one given, else for a controller that needs one the model
    shipped for the scenario (trained on the nominal scenario, also used for its variants)."""
    chosen: dict[tuple[str, str], str | None] = {}
    for s in scenarios:
        sc = load_scenario(s)  # fail early on a bad name or file
        for c in controllers:
            chosen[c, s] = models.get(c)
            if resolve(c).needs_model and chosen[c, s] is None:
                path = resolve(c).shipped_model(sc)
                if path is None:
                    raise ValueError(
                        f"--controllers {c} needs a trained model for scenario {sc.name!r}: --model {c}=PATH "
                        "(no pre-trained one ships for it)"
                    )
                chosen[c, s] = str(path)
    return chosen


def make_cells(
    controllers,
    scenarios,
    seeds,
    *,
    models: Mapping[str, str] | None = None,
    mismatch: bool = False,
    adversary_steps: int = 0,
    adversary_objective: str = "leader-cost",
    compute_time: bool = False,
    regret: bool = False,
) -> list[Cell]:
    """The grid in a fixed order (controller, scenario, variant, seed), then with ``adversary_steps``
    one adversarial-robustness cell per controller and scenario (first seed). ``compute_time``: the first
    seed's cell of each controller, scenario and variant also times the controller (one seed per table
    cell: the timing pass is one more episode of one vessel, step by step). ``regret``: every tracking cell
    also carries its episode's optimum (``J2_optimal``, ``regret``)."""
    for c in controllers:
        try:
            resolve(c)
        except ValueError as err:
            raise ValueError(f"--controllers: {err}") from None
    chosen = _models(controllers, scenarios, dict(models or {}))
    variants = list(VARIANTS) if mismatch else ["nominal"]
    first = min(seeds)
    cells = [
        Cell(
            c,
            s,
            int(seed),
            variant=v,
            model=chosen[c, s],
            keep_path=(v == "nominal" and seed == first),
            compute_time=bool(compute_time) and seed == first,
            regret=bool(regret),
        )
        for c in controllers
        for s in scenarios
        for v in variants
        for seed in seeds
    ]
    if adversary_steps:
        choice("--adversary-objective", adversary_objective, ADVERSARY_OBJECTIVES)
        cells += [
            Cell(
                c,
                s,
                int(first),
                model=chosen[c, s],
                adversary_steps=int(adversary_steps),
                adversary_objective=adversary_objective,
            )
            for c in controllers
            for s in scenarios
        ]
    return cells


@dataclass(frozen=True)
class BenchmarkSpec:
    """One benchmark: the grid (controllers x scenarios x seeds, with ``mismatch`` the variants, with
    ``adversary_steps`` the adversarial cells), where it runs (``executor``: ``"local"`` pool of
    ``workers`` or ``"ray"`` at ``address``), what else it measures (``sample_efficiency``: the steps to a
    position-RMSE ``target`` in m; ``compute_time``: the controllers' compute time on the first seed of each
    cell; ``regret``: each run's regret to its episode's optimum, :func:`make_cells`) and where it writes
    (``out``; ``resume``: reuse the finished batches of an interrupted run there). ``models``: controller
    name -> model file or folder. ``command``: the command line for the report."""

    controllers: tuple[str, ...]
    scenarios: tuple[str, ...]
    seeds: tuple[int, ...]
    out: str | Path = "results/benchmark"
    models: Mapping[str, str] = field(default_factory=dict)
    mismatch: bool = False
    adversary_steps: int = 0
    adversary_objective: str = "leader-cost"
    executor: str = "local"
    workers: int | None = None
    address: str | None = None
    sample_efficiency: bool = False
    target: float = 0.1
    command: str = ""
    resume: bool = False
    compute_time: bool = False
    regret: bool = False

    def __post_init__(self) -> None:
        if self.adversary_steps < 0:
            raise ValueError(f"--adversary-steps must be >= 0, got {self.adversary_steps}")
        if not self.target > 0:
            raise ValueError(f"--target must be > 0, got {self.target}")
        for name in ("controllers", "scenarios", "seeds"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "models", dict(self.models or {}))

    def cells(self) -> list[Cell]:
        """The grid (:func:`make_cells`)."""
        return make_cells(
            self.controllers,
            self.scenarios,
            self.seeds,
            models=self.models,
            mismatch=self.mismatch,
            adversary_steps=self.adversary_steps,
            adversary_objective=self.adversary_objective,
            compute_time=self.compute_time,
            regret=self.regret,
        )
