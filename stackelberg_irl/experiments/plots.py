"""Figures, written as PNG: the benchmark's plots and one episode's trajectory (matplotlib with the Agg
backend); the paper's figures 2-6 are :mod:`.paper_figures`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["benchmark_plots", "pyplot", "trajectory_plot"]


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _steady(run: dict) -> float:
    """Position RMSE after 30 s, or of the whole run when it is shorter."""
    late = run.get("rmse_position_after_30s")
    return float(run["rmse_position"] if late is None else late)


def benchmark_plots(results: list[dict], out: Path) -> list[Path]:
    """Distributions of the position RMSE after 30 s per scenario (and of the regret to the optimum in a
    benchmark with --regret), the first seed's paths and its first 30 s (the position error: the transient a
    steady-state number hides)."""
    plt = pyplot()

    paths = []
    scenarios = list(dict.fromkeys(r["scenario_name"] for r in results))
    controllers = list(dict.fromkeys(r["controller"] for r in results))

    def boxplots(value, ylabel: str, name: str) -> None:  # one panel per scenario, one box per controller
        fig, axes = plt.subplots(1, len(scenarios), figsize=(4.5 * len(scenarios), 4), squeeze=False)
        for ax, sc in zip(axes[0], scenarios):
            sel = [r for r in results if r["scenario_name"] == sc and r["variant"] == "nominal"]
            data = [[v for r in sel if r["controller"] == c and (v := value(r)) is not None] for c in controllers]
            ax.boxplot(data, tick_labels=controllers)
            ax.set_yscale("log")
            ax.set_title(sc)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
        _save(plt, fig, paths, out / name)

    boxplots(_steady, "position RMSE after 30 s (m)", "error_distributions.png")
    if any(r.get("regret") is not None for r in results):
        boxplots(lambda r: r.get("regret"), "regret to the optimum, J2 / J2* - 1", "regret.png")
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
            line = ax.plot(xy[:, 0], xy[:, 1], lw=1.0, label=f"{r['controller']} (seed {r['seed']})")[0]
            ax.plot(xy[0, 0], xy[0, 1], "o", ms=4, color=line.get_color())  # where it starts
        _label(ax, sc, "x (m)", "y (m)")
    _save(plt, fig, paths, out / "trajectories.png")
    fig, axes = plt.subplots(len(scenarios), 1, figsize=(9, 3.2 * len(scenarios)), squeeze=False)
    for ax, sc in zip(axes[:, 0], scenarios):
        for r in results:
            if r["scenario_name"] == sc and "transient" in r and r["variant"] == "nominal":
                tr = r["transient"]
                ax.plot(tr["t"], tr["error"], lw=1.0, label=f"{r['controller']} (seed {r['seed']})")
        ax.set_yscale("log")
        _label(ax, f"{sc}: the first 30 s", "t (s)", "position error (m)")
    _save(plt, fig, paths, out / "transients.png")
    return paths


def _label(ax, title: str, xlabel: str, ylabel: str) -> None:
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)


def _save(plt, fig, paths: list, path: Path) -> None:
    fig.tight_layout()
    paths.append(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def trajectory_plot(traj, sc, label, path: Path) -> None:
    """One episode: the path against the reference, and the pose errors over time."""
    plt = pyplot()

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    ax = axes[0]
    ax.plot(traj["eta_ref"][:, 0], traj["eta_ref"][:, 1], "k--", label="reference")
    ax.plot(traj["eta"][:, 0], traj["eta"][:, 1], label=label)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.legend()
    ax.set_title(f"scenario {sc.name}")
    ax = axes[1]
    for i, name in enumerate(("e_x (m)", "e_y (m)", "e_psi (rad)")):
        ax.plot(traj["t"], traj["e"][:, i], label=name)
    ax.set_xlabel("t (s)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
