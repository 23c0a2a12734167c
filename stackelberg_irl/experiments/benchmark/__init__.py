"""The robustness benchmark: every controller x scenario x seed (x model mismatch), one cell a run.

A cell is deterministic (the env is seeded, the controller starts fresh for its run), and
the cells of one controller, scenario, variant and model run as one batch of their seeds
(:func:`.run.batches`, :func:`.run.run_cells`), which gives each cell the numbers of running it
alone. The batches can run anywhere: in a local process pool (``executor="local"``, the
default, no Ray needed) or as Ray tasks (``executor="ray"``, on a running cluster given
by ``address`` or a local one) with the same numbers either way.

Model mismatch (``mismatch=True``) scales the *plant's* mass and damping by +-20 %
while the controllers keep the scenario's nominal model.

Adversarial robustness (``adversary_steps > 0``): for each controller and scenario a
PPO follower within the follower's limits is trained against the leader and the
leader's cost with and without it is compared (:mod:`stackelberg_irl.experiments.adversarial`).

Outputs of :func:`.report.write_benchmark`: ``results.json`` (every run's metrics),
``report.md`` (a table per scenario and variant: mean, std and worst case over seeds
of each metric, the best mean in bold) and plots (distributions of the position
error after 10 s, and the trajectories of the first seed).

Long runs: every finished batch is written at once to ``out/cells/KEY.json`` (atomically; ``KEY``
hashes the batch's cells, its scenario's resolved configuration, its model file's content and the
package version). An interrupt (``SIGINT``, or ``SIGTERM`` through the CLI) stops the pool and
writes ``results.json`` with the finished cells (``settings.complete`` false) before
:class:`BenchmarkInterrupted` is raised; ``resume=True`` (``benchmark --resume``) reuses the cell
files of the same grid and runs the rest, which gives the numbers of an uninterrupted run (each batch
is deterministic), and leaves cell files of other grids alone. A fresh run removes the cell files it finds.

The package, one module a job: :mod:`.grid` (the cells and :class:`BenchmarkSpec`), :mod:`.run` (running
batches, resume, interrupts, :func:`benchmark`), :mod:`.stats` (bootstrap intervals, the paired test, the
summary), :mod:`.report` (``results.json``, ``report.md``), :mod:`.efficiency` (sample efficiency).
"""

from .efficiency import sample_efficiency, steps_to_target
from .grid import VARIANTS, BenchmarkSpec, Cell, make_cells, variant_scenario
from .report import METRIC_LABELS, adversarial_markdown, report_markdown, sample_efficiency_markdown, write_benchmark
from .run import (
    BatchesInterrupted,
    BenchmarkInterrupted,
    batch_key,
    batches,
    benchmark,
    run_benchmark,
    run_cell,
    run_cells,
)
from .stats import (
    BOOTSTRAP_RESAMPLES,
    LOWER_IS_BETTER,
    bootstrap_ci,
    paired_p_value,
    results_summary,
    significantly_worse,
)

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "LOWER_IS_BETTER",
    "METRIC_LABELS",
    "VARIANTS",
    "BatchesInterrupted",
    "BenchmarkInterrupted",
    "BenchmarkSpec",
    "Cell",
    "adversarial_markdown",
    "batch_key",
    "batches",
    "benchmark",
    "bootstrap_ci",
    "make_cells",
    "paired_p_value",
    "report_markdown",
    "results_summary",
    "run_benchmark",
    "run_cell",
    "run_cells",
    "sample_efficiency",
    "sample_efficiency_markdown",
    "significantly_worse",
    "steps_to_target",
    "variant_scenario",
    "write_benchmark",
]
