"""The paper reproduction's figures 2-6 (PNG, matplotlib with the Agg backend) and their captions.

Every axis says what it shows and in which unit; the forces are drawn with the actuator limits; the paths
start at a marker; the error panels have an inset of the steady state (t >= 30 s), where the controllers'
errors differ by orders of magnitude from the transient's. :data:`CAPTIONS` is what ``metrics.md`` prints
under each figure's name.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import pyplot

__all__ = ["CAPTIONS", "LABELS", "paper_figures"]

LABELS = {
    "irl": "Stackelberg IRL",
    "dob-smc-paper": "DOB-SMC, the reconstructed comparison gains",
    "dob-smc": "DOB-SMC, gains matched to the IRL loop",
}
STEADY_FROM = 30.0  # s: the insets' window
CAPTIONS = {
    "fig2_trajectories.png": "The paper's experiment in the plane: the desired path (dashed) and each controller's "
    "path, each starting at its circle (the reference's start: the cross).",
    "fig3_errors.png": "Pose errors e = eta - eta_d (top; m, m, rad) and velocity errors theta (bottom; m/s, m/s, "
    "rad/s) over the episode; each inset is the steady state from 30 s, on its own scale.",
    "fig4_weights.png": "The online learner's weights over the episode: the follower's and the leader's value "
    "weights, one line per quadratic term of theta (the actor's drawn dashed where it differs from the critic).",
    "fig5_identifier.png": "The norm of the identifier's weights: its estimate of the unknown dynamics settling.",
    "fig6_inputs.png": "Forces per axis: what each leader applied (solid), the disturbance the plant received "
    "(tau_env, black), and the IRL follower's learned worst case (pi_rd, dotted; learned, never applied); dashed "
    "lines: the leader's actuator limits.",
}
_THETA = ("u", "v", "r")


def _terms(n: int = 3) -> list[str]:
    """The quadratic basis terms' names, in the basis order (``theta_i theta_j``, i <= j, row by row)."""
    i, j = np.triu_indices(n)
    return [f"θ{_THETA[a]}²" if a == b else f"θ{_THETA[a]}·θ{_THETA[b]}" for a, b in zip(i, j)]


def _steady_inset(ax, t, curves) -> None:
    """An inset of ``curves`` [(y, style)] over ``t >= STEADY_FROM``, on its own y scale."""
    late = t >= STEADY_FROM
    if late.sum() < 2:
        return
    inset = ax.inset_axes([0.55, 0.55, 0.42, 0.4])
    for y, style in curves:
        inset.plot(t[late], y[late], **style)
    inset.set_title(f"t >= {STEADY_FROM:g} s", fontsize=7)
    inset.tick_params(labelsize=6)
    inset.grid(alpha=0.3)


def paper_figures(trajs: dict[str, dict], history: dict[str, list], out: Path, *, limits) -> list[Path]:
    """Figures 2-6 from the rollouts (``trajs`` keyed by controller name: ``irl`` and the DOB-SMC
    controllers), the IRL controller's ``history`` and the leader's actuator ``limits`` (N, N, N m)."""
    plt = pyplot()
    out = Path(out)
    paths = []
    colors = dict(zip(trajs, plt.rcParams["axes.prop_cycle"].by_key()["color"]))

    def save(fig, name):
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    ref = next(iter(trajs.values()))["eta_ref"]
    fig, ax = plt.subplots(figsize=(9, 4.8))  # Fig. 2: the paths
    ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.5, label="desired")
    ax.plot(ref[0, 0], ref[0, 1], "kx", ms=8, label="desired, start")
    for name, tr in trajs.items():
        ax.plot(tr["eta"][:, 0], tr["eta"][:, 1], lw=1.2, color=colors[name], label=LABELS.get(name, name))
        ax.plot(tr["eta"][0, 0], tr["eta"][0, 1], "o", color=colors[name], ms=6)
    ax.set_xlabel("x (m, north)")
    ax.set_ylabel("y (m, east)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("Fig. 2 analogue: desired and actual paths (the paper's experiment)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, "fig2_trajectories.png")

    fig, axes = plt.subplots(2, 3, figsize=(14, 6.5), sharex=True)  # Fig. 3: the errors
    names = (("e_x (m)", "e_y (m)", "e_psi (rad)"), ("theta_u (m/s)", "theta_v (m/s)", "theta_r (rad/s)"))
    for row, key in enumerate(("e", "theta")):
        for i in range(3):
            ax = axes[row, i]
            curves = []
            for name, tr in trajs.items():
                style = {"lw": 1.0, "color": colors[name]}
                ax.plot(tr["t"], tr[key][:, i], label=LABELS.get(name, name), **style)
                curves.append((tr[key][:, i], style))
            _steady_inset(ax, np.asarray(next(iter(trajs.values()))["t"]), curves)
            ax.set_ylabel(names[row][i])
            ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Fig. 3 analogue: pose errors e and velocity errors theta (insets: the steady state)")
    save(fig, "fig3_errors.png")

    t = np.asarray(history["t"])
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.6), sharex=True)  # Fig. 4: the weights
    for ax, (who, critic, actor) in zip(axes, (("follower", "W1c", "W1a"), ("leader", "W2c", "W2a"))):
        Wc, Wa = np.asarray(history[critic]), np.asarray(history[actor])
        same = Wc.shape == Wa.shape and np.array_equal(Wc, Wa)
        terms = _terms(int(round((np.sqrt(8 * Wc.shape[1] + 1) - 1) / 2))) if Wc.ndim == 2 else []
        for k in range(Wc.shape[1] if Wc.ndim == 2 else 0):
            line = ax.plot(t, Wc[:, k], lw=1.0, label=terms[k] if k < len(terms) else f"w{k}")[0]
            if not same:
                ax.plot(t, Wa[:, k], lw=0.8, ls="--", color=line.get_color())
        note = "actor = critic (policy iteration)" if same else "critic solid, actor dashed"
        ax.set_title(f"{who}'s value weights ({note})")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("weight of the term in V = W' phi(theta)")
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 4 analogue: the actor and critic weights over the episode")
    save(fig, "fig4_weights.png")

    fig, ax = plt.subplots(figsize=(8, 3.8))  # Fig. 5: the identifier
    ax.plot(t, history["Wf_norm"], lw=1.2, label="||Wf||")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("||Wf|| (Frobenius norm)")
    ax.set_title("Fig. 5 analogue: norm of the identifier weights")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, "fig5_identifier.png")

    fig, axes = plt.subplots(3, 1, figsize=(11, 8.5), sharex=True)  # Fig. 6: the forces
    rd = np.asarray(history["pi_rd"])
    env = trajs["irl"]
    units = ("X (N)", "Y (N)", "N (N m)")
    for i, ax in enumerate(axes):
        for name, tr in trajs.items():
            ax.plot(
                tr["t"][1:], tr["tau"][1:, i], lw=0.9, color=colors[name], label=f"{LABELS.get(name, name)}, applied"
            )
        ax.plot(env["t"][1:], env["tau_env"][1:, i], lw=1.0, color="k", label="disturbance applied, tau_env")
        ax.plot(t, rd[:, i], lw=0.9, ls=":", color="tab:red", label="IRL follower pi_rd (learned worst case)")
        for sign in (-1, 1):
            ax.axhline(sign * limits[i], color="gray", ls="--", lw=0.8, label="actuator limit" if sign > 0 else None)
        ax.set_ylabel(units[i])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2, loc="lower right")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Fig. 6 analogue: the leaders' forces, the disturbance applied and the learned worst case")
    save(fig, "fig6_inputs.png")
    return paths
