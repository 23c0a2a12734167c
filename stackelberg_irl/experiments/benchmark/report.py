"""The benchmark's outputs: ``results.json``, ``report.md`` (a table per scenario and variant, the
findings generated from its numbers, the adversarial and sample-efficiency tables) and the plots."""

from __future__ import annotations

import json
from pathlib import Path

from usv_envs.files import atomic_write_text

from ..plots import benchmark_plots
from ..report import fmt, markdown_table
from .stats import LOWER_IS_BETTER, results_summary, significantly_worse

__all__ = [
    "METRIC_LABELS",
    "adversarial_markdown",
    "report_markdown",
    "sample_efficiency_markdown",
    "write_benchmark",
    "write_results",
]

METRIC_LABELS = {
    "J2": "leader's cost J2 = int r2 dt",
    "regret": "regret to the optimum, J2 / J2_optimal - 1",
    "compute_ms_per_step": "controller's compute per step, its act on one vessel (ms)",
    "compute_ms_per_update": "controller's compute per update, median (ms)",
    "compute_ms_per_step_compiled": "controller's compute per step, its compiled kernel (ms)",
    "rmse_position": "position RMSE (m)",
    "rmse_position_after_10s": "position RMSE after 10 s (m)",
    "rmse_position_after_30s": "position RMSE after 30 s (m)",
    "rmse_heading": "heading RMSE (rad)",
    "rmse_heading_after_30s": "heading RMSE after 30 s (rad)",
    "settling_time": "settling time to 0.1 m (s)",
    "iae": "IAE of the position error (m s)",
    "max_position_error": "peak position error (m)",
    "peak_command_X": "peak commanded surge force (N)",
    "peak_command_Y": "peak commanded sway force (N)",
    "peak_command_N": "peak commanded yaw moment (N m)",
    "saturated_time": "time saturated (s)",
    "control_energy": "control energy, int tau' tau dt (N^2 s)",
    "saturation_fraction": "fraction of steps saturated",
    "diverged": "diverged runs",
}
# (metric, what it is, unit) of the "what this shows" sentences
FINDINGS = (
    ("rmse_position_after_30s", "steady-state position RMSE", " m"),
    ("J2", "leader's game cost J2", ""),
    ("settling_time", "settling time", " s"),
)
INTRO = (
    "Each cell: mean [percentile bootstrap 95 % CI of the mean] over seeds (at 3-10 seeds such an "
    "interval covers less than 95 %: read it as a spread). Lower is better; the best mean is **bold**; a "
    "dagger marks a mean that is not significantly worse than the best (one-sided sign-flip permutation "
    "test of the paired differences on the same seeds, p >= 0.05; no mark with fewer than 3 paired seeds, "
    "and with fewer than 5 no difference can be significant; "
    "many metrics are tested, so expect some chance marks). A mean over fewer runs than the table's "
    "(settling time: the runs that settled) says so."
)
COMPUTE_NOTE = (
    "Compute rows (--compute-time): the wall-clock time of the controller's own work, timed on the first seed "
    "of each cell in a separate pass (one vessel, its act called step by step after a warm-up episode, the "
    "simulator excluded; per update: the median over the steps at which it updated; compiled kernel: a "
    "controller with a compiled act, replayed in one compiled loop; usv_envs.compute_time). Measured in the "
    "benchmark's worker while the other workers share the machine: compare them within one report."
)
DOES_NOT_SHOW = (
    "- Anything outside these scenarios, seeds and variants: each seed draws the initial state, the "
    "exogenous signals' time offset and the disturbance scale of its scenario's randomize section.",
    "- A tuned-against-tuned ranking unless every controller was tuned with the same budget. What each one "
    "is, and what its model was trained on:",
)
WORST_CASE = "- Worst-case robustness: see the adversarial table when --adversary-steps is set."


def _model_text(scenario: str, m: dict) -> str:
    where = "the leader shipped for it" if m["shipped"] else f"the model {m['path']} (given)"
    t = m.get("training")
    if t is None:
        return f"on {scenario}: {where}"
    spread = "randomized" if t["randomized"] else "unrandomized"
    steps = "?" if t["steps"] is None else fmt(int(t["steps"]))
    return (
        f"on {scenario}: {where}, trained on {t['scenario']} ({spread}) with training seed {t['seed']} for "
        f"{steps} env steps, follower {t['follower']}"
    )


def controllers_markdown(facts: dict) -> list[str]:
    """One sub-bullet per controller: its registry description, then the model of each scenario (the facts of
    :func:`~stackelberg_irl.experiments.benchmark.run.controller_facts`)."""
    lines = []
    for name, f in facts.items():
        models = "; ".join(_model_text(sc, m) for sc, m in f["models"].items())
        lines.append(f"  - {name}: {f['description']}" + (f"; {models}" if models else ""))
    return lines


def _cell_text(stats: dict, key: str, runs: int) -> str:
    if key == "diverged":
        return f"{int(round(stats['mean'] * runs))} of {runs}"
    if key.startswith("compute_") and stats["n"] == 1:  # timed on one seed per cell: no interval
        return f"{fmt(stats['mean'])} (seed {stats['seeds'][0]})"
    lo, hi = stats["ci95"]
    counted = "" if stats["n"] == runs else f", over the {stats['n']} of {runs} runs with a value"
    return f"{fmt(stats['mean'])} [{fmt(lo, 3)}, {fmt(hi, 3)}]{counted}"


def _findings(ctrls: dict) -> list[str]:
    """The "what this shows" sentences of one table, generated from its numbers."""
    out = []
    for key, what, unit in FINDINGS:
        # only controllers with a value in every run compete (a run that never settles, or ends before
        # 30 s, must not make a mean look better); the others are listed with their count
        full = {n: c[key]["mean"] for n, c in ctrls.items() if key in c and c[key]["n"] == c["runs"]}
        partial = [
            f"{n} ({c[key]['n'] if key in c else 0} of {c['runs']} runs with a value)"
            for n, c in ctrls.items()
            if n not in full
        ]
        if len(full) < 2:
            continue
        best = min(full, key=full.get)
        ties = [n for n in full if n != best and significantly_worse(ctrls[best][key], ctrls[n][key]) is False]
        tie = f" (not significantly better than {', '.join(ties)})" if ties else ""
        others = ", ".join(f"{n} {fmt(full[n])}" for n in full if n != best)
        rest = f"; not ranked: {', '.join(partial)}" if partial else ""
        out.append(f"lowest {what}: {best}, {fmt(full[best])}{unit}{tie}; {others}{rest}")
    return out


def _table_rows(ctrls: dict) -> list[list[str]]:
    """One row per metric: the label, then each controller's cell (the best mean bold, a dagger on those
    not significantly worse)."""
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
    return rows


def report_markdown(summary: dict, command: str, controllers: dict | None = None) -> str:
    """A table per scenario and variant (units in the row labels): mean and bootstrap 95 % CI over seeds;
    the best mean bold, a dagger on means not significantly worse than it (paired bootstrap over the same
    seeds); then what the numbers show and what they do not."""
    lines = ["# Benchmark report", "", f"Command: `{command}`", "", INTRO, ""]
    timed = any(
        "compute_ms_per_step" in c for variants in summary.values() for v in variants.values() for c in v.values()
    )
    if timed:
        lines += [COMPUTE_NOTE, ""]
    shows = []
    for sc, variants in summary.items():
        for var, ctrls in variants.items():
            lines += [f"## {sc} / {var}", ""]
            optimal = next((c["J2_optimal"] for c in ctrls.values() if "J2_optimal" in c), None)
            if optimal is not None:
                lo, hi = optimal["ci95"]
                lines += [
                    f"The perfect-knowledge optimum of these episodes (usv-stackelberg optimum): J2 "
                    f"{fmt(optimal['mean'])} [{fmt(lo, 3)}, {fmt(hi, 3)}] over {optimal['n']} seeds; "
                    "regret = J2 / J2_optimal - 1.",
                    "",
                ]
            lines += [markdown_table(["metric", *ctrls], _table_rows(ctrls)), ""]
            shows += [f"- {sc} / {var}: {f}" for f in _findings(ctrls)]
    lines += ["## What this shows", "", *shows, "", "## What it does not show", "", *DOES_NOT_SHOW]
    lines += [*controllers_markdown(controllers or {}), WORST_CASE, ""]
    return "\n".join(lines)


def adversarial_markdown(rows: list[dict]) -> str:
    """The adversarial-robustness table: the leader's cost with and without a trained worst-case follower."""
    header = [
        "scenario",
        "controller",
        "adversary objective",
        "adversary steps",
        "J2",
        "J2 attacked",
        "cost ratio",
        "position RMSE (m)",
        "attacked (m)",
    ]
    body = [
        [
            r["scenario_name"],
            r["controller"],
            a["objective"],
            str(a["adversary_steps"]),
            a["leader_cost"],
            a["leader_cost_adversarial"],
            fmt(a["cost_ratio"], 3),
            a["rmse_position"],
            a["rmse_position_adversarial"],
        ]
        for r in rows
        for a in [r["adversarial"]]
    ]
    return (
        "## Adversarial robustness\n\nA PPO follower within the scenario's follower_limits is trained against each "
        "leader, which is then evaluated with and without it (same seed). Objective leader-cost: the follower "
        "maximizes the leader's J2 (the worst case); follower-cost: it minimizes its own r1 (the paper's follower). "
        "cost ratio = J2 with the adversary / J2 without.\n\n" + markdown_table(header, body) + "\n"
    )


def sample_efficiency_markdown(rows: list[dict]) -> str:
    """The sample-efficiency table (:func:`.efficiency.sample_efficiency`)."""
    table = markdown_table(
        ["controller", "scenario", "target (m)", "steps", "note"],
        [
            [
                r["controller"],
                r["scenario"],
                fmt(float(r["target_rmse_m"])),
                "-" if r["steps"] is None else fmt(int(r["steps"])),
                r["note"],
            ]
            for r in rows
        ],
    )
    intro = "## Sample efficiency\n\nEnvironment steps to reach the position-RMSE target (10 s window).\n\n"
    return intro + table + "\n"


def write_results(out: Path, command: str, settings: dict, results: list[dict], **extra) -> Path:
    """Write ``out/results.json`` (atomically): the command, the settings, every run (without its x-y
    ``path``) and ``extra`` (the summary, the sample efficiency)."""
    runs = [{k: v for k, v in r.items() if k != "path"} for r in results]
    payload = {"command": command, "settings": settings, "runs": runs, **extra}
    atomic_write_text(out / "results.json", json.dumps(payload, indent=2) + "\n")
    return out / "results.json"


def write_benchmark(
    results: list[dict], out: str | Path, *, command: str, settings: dict, efficiency: list[dict] | None = None
) -> list[Path]:
    """Write ``results.json``, ``report.md`` and the plots into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = results_summary(results)
    extra = {"summary": summary} if efficiency is None else {"summary": summary, "sample_efficiency": efficiency}
    write_results(out, command, settings, results, **extra)
    adversarial = [r for r in results if "adversarial" in r]
    tracking = [r for r in results if "adversarial" not in r]
    md = report_markdown(summary, command, settings.get("controllers"))
    if adversarial:
        md += "\n" + adversarial_markdown(adversarial)
    if efficiency:
        md += "\n" + sample_efficiency_markdown(efficiency)
    atomic_write_text(out / "report.md", md)
    return [out / "results.json", out / "report.md", *benchmark_plots(tracking, out)]
