"""The parameter shapes of SB3's ``MlpPolicy`` for PPO and SAC, computed from ``policy_kwargs`` without
building anything (arithmetic only): what the hyperparameter schema bounds before training and what a
saved leader's tensors are compared with before its network is built (:func:`baselines.sb3.policy.policy_shapes`).
"""

from __future__ import annotations

__all__ = ["N_ACT", "N_OBS", "architecture_shapes"]

N_OBS, N_ACT = 14, 3  # the env's observation and action sizes


def _linear(name: str, n_in: int, n_out: int) -> dict:
    return {f"{name}.weight": (n_out, n_in), f"{name}.bias": (n_out,)}


def _mlp(prefix: str, n_in: int, widths: list, n_out: int | None = None) -> dict:
    """The parameter shapes of SB3's ``create_mlp``: Linear layers at every other index (an activation between)."""
    shapes, sizes = {}, [n_in, *widths] + ([n_out] if n_out is not None else [])
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        shapes.update(_linear(f"{prefix}{2 * i}", a, b))
    return shapes


def architecture_shapes(algo: str, kwargs: dict, sde: bool) -> dict:
    """``{name: shape}`` of the state dict of SB3's ``MlpPolicy`` for ``algo`` (``ppo`` or ``sac``) built with
    ``kwargs`` (``policy_kwargs``, already checked) and ``use_sde`` = ``sde`` (gSDE's exploration matrix)."""
    other = "vf" if algo == "ppo" else "qf"
    arch = kwargs.get("net_arch", [64, 64] if algo == "ppo" else [256, 256])
    pi, vf = (arch.get("pi", []), arch.get(other, [])) if isinstance(arch, dict) else (arch, arch)
    last = (pi or [N_OBS])[-1]
    std = (last, N_ACT if kwargs.get("full_std", True) else 1)  # gSDE's exploration matrix
    if algo == "ppo":
        shapes = {"log_std": std if sde else (N_ACT,), **_mlp("mlp_extractor.policy_net.", N_OBS, pi)}
        shapes.update(_mlp("mlp_extractor.value_net.", N_OBS, vf))
        shapes.update({**_linear("action_net", last, N_ACT), **_linear("value_net", (vf or [N_OBS])[-1], 1)})
        return shapes
    shapes = {**_mlp("actor.latent_pi.", N_OBS, pi), **_linear("actor.mu", last, N_ACT)}
    shapes.update({"actor.log_std": std} if sde else _linear("actor.log_std", last, N_ACT))
    for net in ("critic", "critic_target"):
        for i in range(kwargs.get("n_critics", 2)):
            shapes.update(_mlp(f"{net}.qf{i}.", N_OBS + N_ACT, vf, 1))
    return shapes
