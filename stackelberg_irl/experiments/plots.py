"""Figures, written as PNG: the analogues of the paper's figures 2-6, the benchmark's plots and one
episode's trajectory (matplotlib with the Agg backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["benchmark_plots", "paper_figures", "trajectory_plot"]

LABELS = {"irl": "Stackelberg IRL", "dob-smc": "DOB-SMC (method.md gains)"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def paper_figures(trajs: dict[str, dict], history: dict[str, list], out: Path) -> list[Path]:
    """Figures 2-6 from the rollouts (``trajs`` keyed by controller) and the IRL history."""
    plt = _plt()
    out = Path(out)
    paths = []

    def save(fig, name):
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    ref = next(iter(trajs.values()))["eta_ref"]
    # Fig. 2: trajectories
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.5, label="desired")
    for name, tr in trajs.items():
        ax.plot(tr["eta"][:, 0], tr["eta"][:, 1], lw=1.3, label=LABELS.get(name, name))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Fig. 2 analogue: desired and actual trajectories (paper scenario)")
    ax.legend()
    ax.grid(alpha=0.3)
    save(fig, "fig2_trajectories.png")

    # Fig. 3: pose and velocity errors
    fig, axes = plt.subplots(2, 3, figsize=(13, 6), sharex=True)
    names = (("e_x (m)", "e_y (m)", "e_psi (rad)"), ("theta_u (m/s)", "theta_v (m/s)", "theta_r (rad/s)"))
    for row, key in enumerate(("e", "theta")):
        for i in range(3):
            ax = axes[row, i]
            for name, tr in trajs.items():
                ax.plot(tr["t"], tr[key][:, i], lw=1.0, label=LABELS.get(name, name))
            ax.set_ylabel(names[row][i])
            ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend()
    fig.suptitle("Fig. 3 analogue: pose errors e and velocity errors theta")
    save(fig, "fig3_errors.png")

    # Fig. 4: actor and critic weights
    t = np.asarray(history["t"])
    fig, axes = plt.subplots(2, 2, figsize=(12, 6.5), sharex=True)
    titles = {
        "W1c": "follower critic W1c",
        "W1a": "follower actor W1a",
        "W2c": "leader critic W2c (E: the value, or the backstepping split's residual)",
        "W2a": "leader actor W2a",
    }
    for ax, key in zip(axes.flat, ("W1c", "W1a", "W2c", "W2a")):
        ax.plot(t, np.asarray(history[key]), lw=1.0)
        ax.set_title(titles[key])
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle("Fig. 4 analogue: convergence of the actor and critic weights")
    save(fig, "fig4_weights.png")

    # Fig. 5: identifier weight norm
    fig, ax = plt.subplots(figsize=(8, 3.8))
    ax.plot(t, history["Wf_norm"], lw=1.2)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("||Wf||")
    ax.set_title("Fig. 5 analogue: norm of the identifier weights")
    ax.grid(alpha=0.3)
    save(fig, "fig5_identifier.png")

    # Fig. 6: both players' inputs
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    rc, rd = np.asarray(history["pi_rc"]), np.asarray(history["pi_rd"])
    units = ("X (N)", "Y (N)", "N (N m)")
    for i, ax in enumerate(axes):
        ax.plot(t, rc[:, i], lw=1.0, label="leader pi_rc (applied)")
        ax.plot(t, rd[:, i], lw=1.0, label="follower pi_rd (learned worst case)")
        if "dob-smc" in trajs:
            tr = trajs["dob-smc"]
            ax.plot(tr["t"][1:], tr["tau"][1:, i], lw=0.8, alpha=0.6, label="DOB-SMC tau")
        ax.set_ylabel(units[i])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 6 analogue: control inputs of both players")
    save(fig, "fig6_inputs.png")
    return paths


def _steady(run: dict) -> float:
    """Position RMSE after 30 s, or of the whole run when it is shorter."""
    late = run.get("rmse_position_after_30s")
    return float(run["rmse_position"] if late is None else late)


def benchmark_plots(results: list[dict], out: Path) -> list[Path]:
    """Distributions of the position RMSE after 30 s per scenario (and of the regret to the optimum in a
    benchmark with --regret), the first seed's paths and its first 30 s (the position error: the transient a
    steady-state number hides)."""
    plt = _plt()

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
            ax.plot(xy[:, 0], xy[:, 1], lw=1.0, label=f"{r['controller']} (seed {r['seed']})")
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
    plt = _plt()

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
