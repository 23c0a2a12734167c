"""Matplotlib rendering: reference path, the vessel's trail, hull outline, disturbance arrow."""

from __future__ import annotations

import numpy as np

from .frames import rotation

__all__ = ["RenderedEnv", "Renderer"]


class RenderedEnv:
    """``render()`` and ``close()`` for an env with ``render_mode``, ``scenario``, ``sim_state`` and
    ``_renderer`` (the Gymnasium env and the PettingZoo env)."""

    def render(self):
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = Renderer(self.scenario, self.render_mode)
            self._renderer.record(self.sim_state)
        return self._renderer.render(self.sim_state)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class Renderer:
    """Draws one vessel or the first vessel of a batch from a :class:`usv_envs.simulator.SimState`."""

    def __init__(self, scenario, mode: str, trail_length: int = 5000) -> None:
        if mode == "rgb_array":
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(6, 6), dpi=80)
            FigureCanvasAgg(self.fig)
            self._plt = None
        else:
            import matplotlib.pyplot as plt

            plt.ion()
            self.fig = plt.figure(figsize=(6, 6))
            self._plt = plt
        self.mode = mode
        self.scenario = scenario
        self.ax = self.fig.add_subplot(1, 1, 1)
        t = np.linspace(0.0, scenario.horizon, 2000)
        ref = scenario.reference(t)
        self.ref_xy = (np.broadcast_to(ref[0], t.shape), np.broadcast_to(ref[1], t.shape))
        p = scenario.vessel
        L, B = p.length, p.beam
        # hull outline in body axes (x forward, y starboard): a pointed bow on a box stern
        self.hull = np.array(
            [[-L / 2, -B / 2], [L / 4, -B / 2], [L / 2, 0.0], [L / 4, B / 2], [-L / 2, B / 2], [-L / 2, -B / 2]]
        )
        self.trail_length = trail_length
        self.trail: list[tuple[float, float]] = []

    def reset(self) -> None:
        self.trail.clear()

    def record(self, state) -> None:
        self.trail.append((float(state.eta[0, 0]), float(state.eta[0, 1])))
        if len(self.trail) > self.trail_length:
            del self.trail[0]

    def render(self, state):
        x, y, psi = (float(c) for c in state.eta[0])
        ax = self.ax
        ax.clear()
        ax.plot(*self.ref_xy, "k--", lw=1, label="reference")
        if self.trail:
            tr = np.asarray(self.trail)
            ax.plot(tr[:, 0], tr[:, 1], "b-", lw=1.5, label="vessel")
        J = rotation(psi)[:2, :2]
        hull = self.hull @ J.T + np.array([x, y])
        ax.fill(hull[:, 0], hull[:, 1], color="tab:orange", ec="k", zorder=3)
        xr, yr = float(state.ref[0, 0]), float(state.ref[0, 1])
        ax.plot([xr], [yr], "ro", ms=4, label="eta_d")
        # disturbance acting on the vessel (scenario + follower), earth frame
        dx, dy = state.tau_env[0, :2] + state.tau_follower[0, :2]
        ex, ey = J @ np.array([dx, dy])
        scale = 0.1  # m per N
        if ex or ey:
            ax.annotate(
                "", xy=(x + scale * ex, y + scale * ey), xytext=(x, y),
                arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 2}, zorder=4,
            )  # fmt: skip
        vcx, vcy = (float(c) for c in state.current[0])
        if vcx or vcy:
            ax.annotate(
                "", xy=(x + 10 * vcx, y + 10 * vcy), xytext=(x, y),
                arrowprops={"arrowstyle": "->", "color": "tab:cyan", "lw": 2}, zorder=4,
            )  # fmt: skip
        half = 6.0
        ax.set_xlim(x - half, x + half)
        ax.set_ylim(y - half, y + half)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{self.scenario.name}  t = {float(state.t[0]):6.2f} s   red: disturbance force")
        ax.legend(loc="upper left", fontsize=8)
        if self.mode == "rgb_array":
            self.fig.canvas.draw()
            return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()
        self.fig.canvas.draw_idle()
        self._plt.pause(1e-3)
        return None

    def close(self) -> None:
        if self._plt is not None:
            self._plt.close(self.fig)
