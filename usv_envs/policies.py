"""Adapting "the other player" to a function ``(obs, info) -> action``.

Accepted: ``None`` (no force), an object with ``act(obs, info)`` (this project's
controller interface), an object with ``predict(obs, deterministic=True)`` (a
Stable-Baselines3 model), or any callable taking ``(obs)`` or ``(obs, info)``.
An object's ``reset()`` is called at every environment reset, if it has one.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["as_policy"]

Policy = Callable[[np.ndarray, dict], Any]


def _arity(fn: Callable) -> int:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return 1
    params = [p for p in sig.parameters.values() if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    if any(p.kind is p.VAR_POSITIONAL for p in sig.parameters.values()):
        return 2
    return len(params)


class _Call:
    """A picklable policy ``(obs, info) -> action`` around ``obj`` (a lambda would make the env unpicklable)."""

    __slots__ = ("obj", "how")

    def __init__(self, obj: Any, how: str) -> None:
        self.obj, self.how = obj, how

    def __call__(self, obs, info):
        if self.how == "act":
            return self.obj.act(obs, info)
        if self.how == "predict":
            return self.obj.predict(obs, deterministic=True)[0]
        return self.obj(obs, info) if self.how == "obs_info" else self.obj(obs)


def as_policy(obj: Any, role: str) -> tuple[Policy | None, Callable[[], None] | None]:
    """``(policy, reset_hook)`` for ``obj`` playing ``role``; ``policy`` is None for "no force"."""
    if obj is None:
        return None, None
    reset = getattr(obj, "reset", None)
    reset = reset if callable(reset) and not isinstance(obj, type) else None
    if hasattr(obj, "act") and callable(obj.act):
        return _Call(obj, "act"), reset
    if hasattr(obj, "predict") and callable(obj.predict):
        return _Call(obj, "predict"), reset
    if callable(obj):
        n = _arity(obj)
        if n >= 2:
            return _Call(obj, "obs_info"), reset
        if n == 1:
            return _Call(obj, "obs"), reset
    raise ValueError(
        f"{role} must be None, a callable f(obs) or f(obs, info), an object with act(obs, info) "
        f"or an SB3-style predict(obs); got {type(obj).__name__}"
    )
