"""A new controller in one file: a proportional damper on the velocity-tracking error, ``tau = -k theta``
(``theta``, observation components 3-5, m/s and rad/s; ``k`` in N s/m), within the actuator limits.

It implements :class:`usv_envs.controller.Controller` (``name``, ``reset``, ``act``, ``save``, ``load``);
``tests/test_new_controller.py`` adds its one registry entry and runs it through the normal paths.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from usv_envs.scenario import load_scenario


class Damper:
    """``tau = clip(-gain theta)`` for one vessel (obs (14,)) or a batch (obs (n, 14))."""

    name = "damper"

    def __init__(self, scenario="paper", gain: float = 20.0) -> None:
        self.scenario = load_scenario(scenario)
        self.gain = float(gain)
        self.limits = np.asarray(self.scenario.actuator_limits, dtype=float)

    def reset(self) -> None:
        """Nothing to restart: the law keeps no state."""

    def act(self, obs: np.ndarray, info: dict | None = None) -> np.ndarray:
        theta = np.asarray(obs, dtype=float)[..., 3:6]
        return np.clip(-self.gain * theta, -self.limits, self.limits)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps({"controller": self.name, "gain": self.gain}))

    @classmethod
    def load(cls, path: str | Path, scenario=None) -> Damper:
        data = json.loads(Path(path).read_text())
        return cls("paper" if scenario is None else scenario, gain=data["gain"])
