"""The reports' tables render as tables (every row as many cells as its header, a ``|`` in a cell escaped)
and their numbers are written one way (:func:`stackelberg_irl.experiments.report.fmt`)."""

import pytest
from markdown_tables import assert_well_formed, tables

from stackelberg_irl.experiments.benchmark.report import METRIC_LABELS, report_markdown
from stackelberg_irl.experiments.benchmark.stats import LOWER_IS_BETTER, results_summary
from stackelberg_irl.experiments.paper import METRIC_LABELS as PAPER_LABELS
from stackelberg_irl.experiments.paper import metrics_markdown
from stackelberg_irl.experiments.report import fmt, markdown_table


@pytest.mark.parametrize(
    "value, digits, text",
    [
        (56.760000000000005, 4, "56.76"),  # no float noise
        (10190.3, 4, "10,190"),  # no 1.019e+04
        (4673.2, 4, "4,673"),
        (0.1234567, 4, "0.1235"),
        (0.00042126, 4, "0.0004213"),
        (2.345e-5, 4, "2.345e-05"),
        (1.5, 4, "1.5"),
        (2.0, 4, "2"),
        (0.0, 4, "0"),
        (600000, 4, "600,000"),
        (-3.25, 3, "-3.25"),
        (0.1234567, 3, "0.123"),
        (None, 4, "n/a"),
        (True, 4, "true"),
    ],
)
def test_numbers_are_written_one_way(value, digits, text):
    assert fmt(value, digits) == text


def test_a_pipe_in_a_cell_does_not_split_it():
    md = markdown_table(["metric", "a"], [["energy, int |tau|^2 (N^2 s)", 3.0]])
    assert assert_well_formed(md) == 1 and tables(md)[0][1] == ["energy, int \\|tau\\|^2 (N^2 s)", "3"]


def every_metric_runs(n_seeds=3):
    runs = []
    for seed in range(n_seeds):
        for name, scale in (("a", 1.0), ("b", 1.7)):
            row = {"scenario_name": "s", "variant": "nominal", "controller": name, "seed": seed, "diverged": False}
            row.update({k: scale * (seed + 1) * 1234.5678 for k in LOWER_IS_BETTER if not k.startswith("peak_")})
            row["peak_command"] = [scale * 20.0, scale * 20.0, scale * 10.0]
            runs.append(row)
    return runs


def test_the_benchmark_report_tables_are_well_formed_with_every_metric():
    md = report_markdown(results_summary(every_metric_runs()), "cmd")
    assert assert_well_formed(md) == 1
    (table,) = tables(md)
    labels = [row[0] for row in table[1:]]
    assert METRIC_LABELS["control_energy"] in labels and "control energy" in " ".join(labels)
    assert "e+" not in md and "000000000" not in md  # neither mixed formats nor float noise


def test_the_paper_metrics_table_is_well_formed():
    metrics = {
        name: {key: 1234.5678 * k for key, _ in PAPER_LABELS}
        for k, name in enumerate(("irl", "dob-smc-paper", "dob-smc"), 1)
    }
    md = metrics_markdown(metrics, ["a note"])
    assert assert_well_formed(md) == 1
    (table,) = tables(md)
    assert table[0] == ["metric", "irl", "dob-smc-paper", "dob-smc"] and len(table) == 1 + len(PAPER_LABELS)
    assert "e+" not in md
