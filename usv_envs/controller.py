"""The controller interface every leader implements (IRL, DOB-SMC, PPO, SAC, your own).

A :class:`Controller` is what the evaluation path, the benchmark and the environments'
"other player" slot accept. It is a ``typing.Protocol``: any class with these members
is one, no base class needed (safe-control-gym's ``BaseController``, without the
inheritance).

Batches: ``act`` takes the observation and info of one vessel (``obs`` of shape
``(14,)``, the info of :class:`usv_envs.gym_env.USVStackelbergEnv`) and returns a force of
shape ``(3,)``, or those of ``N`` vessels (``obs`` ``(N, 14)``, the info of the vector env
with a leading batch axis) and returns ``(N, 3)``. ``reset()`` starts new episodes; the
first ``act`` after it fixes the batch size until the next ``reset``. A controller may
keep state between calls (an observer, an online learner): the calls of one episode
must come in step order.

Optional: ``reset_runs(indices)`` restarts some runs of the current batch at the next ``act`` (what a
vector env's autoreset needs when runs end at different steps, e.g. one diverges). DOB-SMC has it; a
controller without it can play in a vector env only while its runs' episodes end together (the
env says so when they do not).

Optional: ``updates``, an int counting the control updates the ``act`` calls have made (the steps at which a
controller that does its heavy work every ``m`` steps did it: the IRL learner's weight updates, a
model-predictive controller's solves); :mod:`usv_envs.compute_time` takes its median time per update over
the steps at which it grew. Without it every ``act`` is an update.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Controller"]


@runtime_checkable
class Controller(Protocol):
    """``reset``, ``act``, ``save`` and ``load``; ``name`` is the controller's registry name."""

    name: str

    def reset(self) -> None:
        """Start new episodes (the next ``act`` fixes the batch size)."""

    def act(self, obs: np.ndarray, info: dict) -> np.ndarray:
        """The commanded force ``[X, Y, N]`` (N, N, N m): (3,) for one vessel, (N, 3) for a batch."""

    def save(self, path: str | Path) -> None:
        """Write what :meth:`load` needs, atomically."""

    @classmethod
    def load(cls, path: str | Path, scenario: Any = None) -> Controller:
        """Read a file written by :meth:`save`; ``scenario`` runs it on another scenario."""
