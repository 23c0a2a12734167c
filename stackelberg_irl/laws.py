"""Basis functions and update laws as pure tensor functions (float64, batch axis first).

Notation: ``B`` independent runs, ``n`` states, ``m`` inputs, ``k = n (n + 1) / 2``
quadratic features. Every function takes and returns tensors and has no state, so
each law can be tested on hand-built inputs.

The critic basis is the quadratic monomials ``phi(x) = [x_i x_j, i <= j]`` (the
paper's 6 terms for ``x`` in R^3), so ``V = W' phi(x) = x' P x`` with
``W = [P11, 2 P12, ..., P22, ...]`` (:func:`weights_to_matrix`).
"""

from __future__ import annotations

import torch

__all__ = [
    "actor_law",
    "bellman_error",
    "critic_law",
    "follower_policy",
    "identifier_law",
    "leader_policy",
    "matrix_to_weights",
    "quadratic_features",
    "quadratic_features_gradient",
    "weights_to_matrix",
]


def _pairs(n: int, device=None):
    return torch.triu_indices(n, n, device=device)


def quadratic_features(x: torch.Tensor) -> torch.Tensor:
    """``phi(x)``: (B, n) -> (B, k), the monomials ``x_i x_j`` for ``i <= j`` row by row."""
    i, j = _pairs(x.shape[-1], x.device)
    return x[..., i] * x[..., j]


def quadratic_features_gradient(x: torch.Tensor) -> torch.Tensor:
    """``d phi / d x``: (B, n) -> (B, k, n)."""
    n = x.shape[-1]
    i, j = _pairs(n, x.device)
    eye = torch.eye(n, dtype=x.dtype, device=x.device)
    # d(x_i x_j)/dx = x_j e_i + x_i e_j
    return x[..., j, None] * eye[i] + x[..., i, None] * eye[j]


def weights_to_matrix(W: torch.Tensor, n: int) -> torch.Tensor:
    """(..., k) -> (..., n, n) symmetric ``P`` with ``W' phi(x) = x' P x``."""
    i, j = _pairs(n, W.device)
    P = torch.zeros(*W.shape[:-1], n, n, dtype=W.dtype, device=W.device)
    half = torch.where(i == j, 1.0, 0.5).to(W.dtype)
    P[..., i, j] = W * half
    P[..., j, i] = W * half
    return P


def matrix_to_weights(P: torch.Tensor) -> torch.Tensor:
    """(..., n, n) -> (..., k): the inverse of :func:`weights_to_matrix` on symmetric ``P``."""
    n = P.shape[-1]
    i, j = _pairs(n, P.device)
    scale = torch.where(i == j, 1.0, 2.0).to(P.dtype)
    return P[..., i, j] * scale


def bellman_error(W: torch.Tensor, regressor: torch.Tensor, cost_integral: torch.Tensor, known=None) -> torch.Tensor:
    """Interval Bellman error (the paper's eqs. 26 and 34, integral form over ``[t - Delta, t]``).

    ``e = W' (phi(t) - phi(t - Delta) - int dphi g (tau - pi)) + int r (+ known)``, where the
    regressor already holds the off-policy correction ``- int dphi g (tau - pi) dt`` (zero when
    the applied input is the target policy). ``known`` is the change of a known part of the value
    over the interval (the leader's decomposition, eq. 31), corrected the same way. No drift
    ``f`` appears: that is what makes the method integral RL. Shapes (B, k), (B, k), (B,).
    """
    e = (W * regressor).sum(-1) + cost_integral
    return e if known is None else e + known


def critic_law(W: torch.Tensor, regressor: torch.Tensor, error: torch.Tensor, gain) -> torch.Tensor:
    """Normalized-gradient critic law, the paper's eqs. 29 and 37:
    ``W_dot = -k_c * dPhi / (1 + dPhi' dPhi)^2 * e``. Returns ``W_dot`` (B, k)."""
    norm = 1.0 + (regressor * regressor).sum(-1, keepdim=True)
    return -gain * regressor / (norm * norm) * error[..., None]


def actor_law(Wa: torch.Tensor, Wc: torch.Tensor, gain, leak=0.0) -> torch.Tensor:
    """Actor law ``Wa_dot = -k_a (Wa - Wc) - k_a2 Wa``.

    The paper's eq. 38 is partly illegible; this is the standard actor-follows-critic
    form (Vamvoudakis and Lewis 2010) without the stabilizing D-term, with an optional
    leakage ``k_a2`` (default 0). Returns ``Wa_dot``.
    """
    return -gain * (Wa - Wc) - leak * Wa


def follower_policy(grad_phi, g, Wa, G_inv, cross, u, known_grad=None) -> torch.Tensor:
    """The follower's response, the paper's eq. 11: ``w = -1/2 G^-1 (g' dV1 + C' u)``.

    ``grad_phi`` (B, k, n), ``g`` (B, n, m) or (n, m), ``Wa`` (B, k), ``G_inv`` and ``cross``
    (m, m), ``u`` (B, m) the leader's input, ``dV1 = dphi' Wa (+ known_grad)``.
    """
    dV = torch.einsum("bkn,bk->bn", grad_phi, Wa)
    if known_grad is not None:
        dV = dV + known_grad
    gdV = torch.einsum("...nm,bn->bm", g, dV)
    return -0.5 * (gdV + u @ cross) @ G_inv.T


def leader_policy(grad_phi, g, Wa, R_inv, anticipation=None, known_grad=None) -> torch.Tensor:
    """The leader's input from ``dV2 = dphi' Wa (+ known_grad)``.

    ``nash`` (``anticipation=None``): the paper's eq. 15, ``u = -1/2 R^-1 g' dV2``.
    ``stackelberg``: ``u = -1/2 R^-1 (I + T)' g' dV2`` with the follower's reaction slope
    ``T = -1/2 G^-1 C'`` (method.md section 3: eq. 15 omits ``(I + T)'``).
    """
    dV = torch.einsum("bkn,bk->bn", grad_phi, Wa)
    if known_grad is not None:
        dV = dV + known_grad
    gdV = torch.einsum("...nm,bn->bm", g, dV)
    if anticipation is not None:
        gdV = gdV @ anticipation  # row form of (I + T)' g' dV
    return -0.5 * gdV @ R_inv.T


def identifier_law(sigma, residual, Wf, gain, leak) -> torch.Tensor:
    """Identifier weights ``Wf_dot = Gamma_f [sigma (theta - theta_hat)' / (1 + sigma' sigma) - kappa Wf]``.

    The paper plots this network's weight norm (Fig. 5) but its law is illegible; this
    is the standard sigma-modification law (Ioannou and Sun 1996) with the normalized
    gradient (as in the critic laws), which keeps the adaptation rate bounded when the
    features are large (the paper's initial velocity error is about 8 m/s).
    ``sigma`` (B, p), residual (B, n), ``Wf`` (B, p, n).
    """
    norm = 1.0 + (sigma * sigma).sum(-1)[..., None, None]
    return gain * (sigma[..., :, None] * residual[..., None, :] / norm - leak * Wf)
