"""Matplotlib rendering: reference path, the vessel's trail, hull outline, disturbance arrow."""

from __future__ import annotations

import numpy as np

from .frames import rotation

__all__ = ["RenderedEnv", "Renderer"]


class RenderedEnv:
    """``render()`` and ``close()`` for an env with ``render_mode``, ``scenario``, ``sim``, ``sim_state`` and
    ``_renderer`` (the Gymnasium env and the PettingZoo env)."""

    def render(self):
        if self.render_mode is None:
            return None
        if self._renderer is None:
            self._renderer = Renderer(self.scenario, self.render_mode)
            self._renderer.reset(self.sim.time_offset(0))
            self._renderer.record(self.sim_state)
        return self._renderer.render(self.sim_state)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class Renderer:
    """Draws one vessel, or run ``run`` of a batch, from a :class:`usv_envs.simulator.SimState`.

    The artists are made once and only their data change per frame. ``rgb_array`` blits: the axes,
    ticks, legend and reference path are drawn into a background only when the 12 m view re-centres
    (the vessel more than 3 m from its centre), and each frame restores it and draws the vessel, its
    trail, the target and the arrows on top (``scripts/bench.py env`` times a frame). The reference
    path is the episode's: from the run's time offset (``randomize.time_offset``) over the horizon."""

    def __init__(self, scenario, mode: str, trail_length: int = 5000, run: int = 0) -> None:
        self.run = run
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
        from matplotlib.patches import FancyArrowPatch, Polygon

        self.mode = mode
        self.scenario = scenario
        self.ax = ax = self.fig.add_subplot(1, 1, 1)
        p = scenario.vessel
        L, B = p.length, p.beam
        # hull outline in body axes (x forward, y starboard): a pointed bow on a box stern
        self.hull = np.array(
            [[-L / 2, -B / 2], [L / 4, -B / 2], [L / 2, 0.0], [L / 4, B / 2], [-L / 2, B / 2], [-L / 2, -B / 2]]
        )
        self.trail_length = trail_length
        self._xy = np.empty((trail_length, 2))  # the trail: the last trail_length positions, oldest first
        self._n = 0
        (self._ref,) = ax.plot([], [], "k--", lw=1, label="reference")
        (self._trail,) = ax.plot([], [], "b-", lw=1.5, label="vessel")
        self._hull = Polygon(self.hull, closed=True, color="tab:orange", ec="k", zorder=3)
        ax.add_patch(self._hull)
        (self._target,) = ax.plot([], [], "ro", ms=4, label="eta_d")
        style = {"arrowstyle": "->", "lw": 2, "mutation_scale": 15, "zorder": 4}
        self._force = FancyArrowPatch((0, 0), (0, 0), color="tab:red", **style)
        self._current = FancyArrowPatch((0, 0), (0, 0), color="tab:cyan", **style)
        ax.add_patch(self._force)
        ax.add_patch(self._current)
        self._clock = ax.text(0.98, 0.02, "", transform=ax.transAxes, ha="right", va="bottom", fontsize=10)
        self._dynamic = [self._trail, self._hull, self._target, self._force, self._current, self._clock]
        self._blit = mode == "rgb_array"
        if self._blit:
            for a in self._dynamic:
                a.set_animated(True)
        self._center: tuple[float, float] | None = None
        self._background = None
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="upper left", fontsize=8)
        ax.set_title(f"{scenario.name}   red: disturbance force")
        self.reset()

    def reset(self, offset: float = 0.0) -> None:
        """A new episode whose exogenous signals run from ``offset`` s (the reference path drawn from there)."""
        self._n = 0
        t = offset + np.linspace(0.0, self.scenario.horizon, 2000)
        ref = self.scenario.reference(t)
        self._ref.set_data(np.broadcast_to(ref[0], t.shape), np.broadcast_to(ref[1], t.shape))
        self._center = None  # the background is drawn anew

    @property
    def trail(self) -> np.ndarray:
        """The recorded positions (m, m), oldest first."""
        return self._xy[: self._n]

    def record(self, state) -> None:
        if self._n == self.trail_length:
            self._xy[:-1] = self._xy[1:]
            self._n -= 1
        self._xy[self._n] = state.eta[self.run, 0:2]
        self._n += 1

    def render(self, state):
        i = self.run
        x, y, psi = (float(c) for c in state.eta[i])
        self._trail.set_data(self._xy[: self._n, 0], self._xy[: self._n, 1])
        J = rotation(psi)[:2, :2]
        self._hull.set_xy(self.hull @ J.T + np.array([x, y]))
        self._target.set_data([float(state.ref[i, 0])], [float(state.ref[i, 1])])
        # disturbance acting on the vessel (scenario + follower), earth frame, 0.1 m per N; the current, 10 s of it
        dx, dy = state.tau_env[i, :2] + state.tau_follower[i, :2]
        ex, ey = J @ np.array([dx, dy])
        self._force.set_positions((x, y), (x + 0.1 * ex, y + 0.1 * ey))
        self._force.set_visible(bool(ex or ey))
        vcx, vcy = (float(c) for c in state.current[i])
        self._current.set_positions((x, y), (x + 10 * vcx, y + 10 * vcy))
        self._current.set_visible(bool(vcx or vcy))
        self._clock.set_text(f"t = {float(state.t[i]):6.2f} s")
        half = 6.0
        recentre = self._center is None or max(abs(x - self._center[0]), abs(y - self._center[1])) > half / 2
        if recentre:
            self._center = (x, y)
            self.ax.set_xlim(x - half, x + half)
            self.ax.set_ylim(y - half, y + half)
        canvas = self.fig.canvas
        if self._blit:
            if recentre or self._background is None:
                canvas.draw()  # everything that is not animated: axes, ticks, legend, title, reference
                self._background = canvas.copy_from_bbox(self.fig.bbox)
            canvas.restore_region(self._background)
            for a in self._dynamic:
                self.ax.draw_artist(a)
            return np.asarray(canvas.buffer_rgba())[..., :3].copy()
        if self.mode == "rgb_array":  # a full redraw (what a blitted frame equals: tested)
            canvas.draw()
            return np.asarray(canvas.buffer_rgba())[..., :3].copy()
        canvas.draw_idle()
        self._plt.pause(1e-3)
        return None

    def close(self) -> None:
        if self._plt is not None:
            self._plt.close(self.fig)
