"""The integral-RL Stackelberg learner for control-affine systems ``x_dot = f(x) + g(x) (u + w)``.

Four linear-in-the-weights networks on the quadratic basis of :mod:`stackelberg_irl.laws`:
the follower's critic ``W1c`` and actor ``W1a`` (cost r1, eq. 6) and the leader's critic
``W2c`` and actor ``W2a`` (cost r2, eq. 7, optionally on top of a known value part,
eq. 31). ``f`` is never used: the learner sees sampled states, the input gain ``g``
and the inputs that were applied. All tensors carry a leading batch axis, so ``B``
independent runs (seeds, scenarios) learn in one process.

Per step the caller asks :meth:`StackelbergIRL.act` for the inputs (the leader acts,
then the follower responds to the leader's input), applies what it likes (with
probing noise, saturation, or without the follower at all), and reports the step
with :meth:`StackelbergIRL.observe`. Every ``interval_steps`` steps an interval
``[t - Delta, t]`` closes and the networks update: first the follower's (leader
fixed), then the leader's (follower fixed).

Interval integrals use the trapezoidal rule on the simulator's steps (inputs held
over each step). Excitation and off-policy data are handled by one correction
(docs/method.md section 4): the Bellman equation of the *target* policies ``pi`` is
evaluated with the regressor ``phi(t) - phi(t - Delta) - int dphi g (tau - pi) dt`` and
the reward ``r(x, pi(x))``, where ``tau`` is what was applied; this removes the bias
of probing noise and also covers saturated inputs and a follower that is not applied.
With ``IRLConfig.discount`` ``gamma`` > 0 each value is ``V(x(t)) = int_t^inf exp(-gamma (s - t)) r ds``
(Modares and Lewis, Automatica 50(7), 2014, eqs. 9 and 23): the regressor becomes
``exp(-gamma Delta) phi(t) - phi(t - Delta) - int exp(-gamma (s - t + Delta)) dphi g (tau - pi) ds`` and
the reward ``int exp(-gamma (s - t + Delta)) r ds`` (each step's trapezoid weighted at its middle); the
policies' stationarity conditions are unchanged.

Critic updates (``IRLConfig.critic``):

- ``"gradient"``: the paper's normalized-gradient laws (eqs. 29, 37) and the actor law
  of :func:`~stackelberg_irl.laws.actor_law`, integrated once per interval (online, as
  in the paper);
- ``"least_squares"``: policy iteration (Vrabie and Lewis 2009): the critics solve the
  interval Bellman equations of ``ls_intervals`` intervals by least squares, then the
  actors take the critics' weights (the ``k_a -> infinity`` limit of the actor law).

Leader modes (``IRLConfig.leader``): ``nash`` (eq. 15) and ``stackelberg`` (feedback
Stackelberg: the leader's actor anticipates the follower's instantaneous reaction) improve
the leader's actor from its critic. ``commitment``: the leader's policy is a direct linear
gain ``u = K x`` (:attr:`StackelbergIRL.K2`, set by :meth:`set_leader_gain`); the leader's
critic only evaluates it (its cost against the follower's learned best response) and the
gain is improved from outside, by descending that learned cost
(:func:`stackelberg_irl.experiments.lq_learning.learn_lq_commitment`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from usv_envs._fast import PARALLEL_RUNS
from usv_envs.validation import choice, matrix, number, positive_int

from ._fast.laws import NONE2, NONE3, features_gradient, gradient_times, learner_kernels
from .laws import actor_law, bellman_error, critic_law, ls_critics, monotone, weights_to_matrix

__all__ = ["IRLConfig", "StackelbergIRL"]

DTYPE = np.float64
LEADER_MODES = ("stackelberg", "nash", "commitment")
CRITIC_MODES = ("gradient", "least_squares")


@dataclass(frozen=True)
class IRLConfig:
    """Learner settings; the gains default to the paper's (section 4)."""

    leader: str = "stackelberg"  # "stackelberg" (anticipates the follower), "nash" (eq. 15) or "commitment"
    critic: str = "gradient"  # "gradient" (eqs. 29, 37) or "least_squares" (policy iteration)
    interval_steps: int = 10  # Delta = interval_steps * dt
    k1c: float = 0.94  # follower critic gain
    k1a: float = 0.53  # follower actor gain
    k2c: float = 0.81  # leader critic gain
    k2a: float = 0.62  # leader actor gain
    actor_leak: float = 0.0  # k_a2 in the actor law
    ls_intervals: int = 40  # intervals per least-squares policy evaluation
    ls_ridge: float = 0.0  # Tikhonov weight toward the previous critic, relative to the data's largest singular value^2
    definite_values: bool = False  # reject a leader critic that is not positive definite, a follower's not negative
    ls_min_excitation: float = 0.0  # skip a window whose regressor's s_min / s_max is below this (not exciting)
    ls_actor_step: float = 1.0  # least squares: actors move this fraction toward the critics (1: policy iteration)
    ls_monotone: bool = False  # least squares: revert a leader policy its own evaluation finds worse (see below)
    pi_coupling: float = 0.0  # lambda of the paper's Pi term in r2, lambda * x' dV1 (0: off, see below)
    discount: float = 0.0  # 1/s: each value is int exp(-discount (s - t)) r ds (see below; 0: the paper's)

    def __post_init__(self) -> None:
        choice("IRLConfig.leader", self.leader, LEADER_MODES)
        choice("IRLConfig.critic", self.critic, CRITIC_MODES)
        positive_int("IRLConfig.interval_steps", self.interval_steps)
        positive_int("IRLConfig.ls_intervals", self.ls_intervals)
        number("IRLConfig.pi_coupling", self.pi_coupling)
        number("IRLConfig.discount", self.discount, nonneg=True)
        for name in ("k1c", "k1a", "k2c", "k2a", "actor_leak", "ls_ridge", "ls_min_excitation"):
            number(f"IRLConfig.{name}", getattr(self, name), nonneg=True)
        if self.ls_min_excitation >= 1.0:
            bad = self.ls_min_excitation
            raise ValueError(f"IRLConfig.ls_min_excitation must be in [0, 1) (a ratio of singular values), got {bad!r}")
        step = number("IRLConfig.ls_actor_step", self.ls_actor_step, positive=True)
        if step > 1.0:
            raise ValueError(f"IRLConfig.ls_actor_step must be in (0, 1], got {self.ls_actor_step!r}")
        for name in ("definite_values", "ls_monotone"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"IRLConfig.{name} must be true or false, got {getattr(self, name)!r}")

    def to_dict(self) -> dict:
        return asdict(self)


class StackelbergIRL:
    """Critics and actors of both players for ``batch`` independent runs.

    Args:
        n, m: state and input dimensions.
        Q, R, G: the paper's weights (scalars mean multiples of I); ``cross`` the
            follower's cross weight (default ``R``); ``Q_follower`` the follower's state weight in
            ``r1 = w' G w + u' C w - x' Q_follower x`` (default ``Q``, the paper's).
        config: :class:`IRLConfig`.
        batch: number of independent runs.
        leader_weights, follower_weights: initial actor (and critic) weights ``(batch, k)``
            or ``(k,)``; a stabilizing initial policy is the caller's responsibility
            (zero is stabilizing when ``f`` is).
        leader_gain: the commitment leader's initial gain ``K`` ((m, n) or (batch, m, n); default 0).
        known_part: the leader's value has a known part (eq. 31): every :meth:`observe` then gives its
            value and gradient at both ends (``known0``, ``known1``) and :meth:`act` its gradient.

    The compiled kernels of the learner's variant (leader mode, known part or not) are chosen here,
    once (:func:`stackelberg_irl._fast.laws.learner_kernels`).
    """

    def __init__(
        self,
        n: int,
        m: int,
        Q,
        R,
        G,
        cross=None,
        config: IRLConfig | None = None,
        *,
        batch: int = 1,
        leader_weights=None,
        follower_weights=None,
        leader_gain=None,
        known_part: bool = False,
        Q_follower=None,
    ) -> None:
        self.n, self.m, self.batch = n, m, batch
        self.k = n * (n + 1) // 2
        self.config = config or IRLConfig()
        if self.config.critic == "least_squares" and self.config.ls_intervals < self.k:
            raise ValueError(
                f"IRLConfig.ls_intervals must be at least the {self.k} weights of a critic on {n} states (a "
                f"least-squares evaluation needs as many interval equations), got {self.config.ls_intervals}"
            )
        self.known_part = bool(known_part)
        self._kernels = kernels = learner_kernels(self.config.leader, self.known_part)
        self._sample_terms = kernels.sample.parallel if batch >= PARALLEL_RUNS else kernels.sample.serial  # built once
        self.Q, self.R, self.G = matrix("Q", Q, n), matrix("R", R, m), matrix("G", G, m)
        self.Q1 = self.Q if Q_follower is None else matrix("Q_follower", Q_follower, n)
        self.C = self.R.copy() if cross is None else matrix("cross", cross, m)
        for name, M in (("R", self.R), ("G", self.G), ("Q", self.Q), ("Q_follower", self.Q1)):
            if np.linalg.eigvalsh(0.5 * (M + M.T)).min() <= 0:
                raise ValueError(f"{name} must be positive definite")
        self.R_inv = np.linalg.inv(self.R)
        self.G_inv = np.linalg.inv(self.G)
        self.T = -0.5 * self.G_inv @ self.C.T  # follower's reaction slope dw/du
        self.anticipation = np.eye(m) + self.T if self.config.leader == "stackelberg" else None
        # the kernels' matrices (Rinv_t, Ginv_t, C, Q, R, G, Q1), the anticipation (a placeholder for nash, commitment)
        self._mats = (self.R_inv.T, self.G_inv.T, self.C, self.Q, self.R, self.G, self.Q1)
        self._A = NONE2 if self.anticipation is None else self.anticipation
        self.commitment = self.config.leader == "commitment"
        if leader_gain is not None and not self.commitment:
            raise ValueError("leader_gain is for the commitment leader mode only")
        self.K2 = self._gain(leader_gain) if self.commitment else None
        self.W1c = self._init(follower_weights)
        self.W1a = self.W1c.copy()
        self.W2c = self._init(leader_weights)
        self.W2a = self.W2c.copy()
        self.intervals = 0  # intervals closed so far
        self.iterations = 0  # least-squares policy evaluations done
        self.rejected = 0  # critic updates rejected by definite_values (summed over runs and players)
        self.unexcited = 0  # least-squares windows skipped by ls_min_excitation (summed over runs)
        self.excluded = 0  # least-squares windows left out by exclude() (summed over runs)
        self.solved = np.zeros(batch, dtype=bool)  # the runs whose critics the last window solved
        self._window_ok = np.ones(batch, dtype=bool)  # the runs whose open window no exclude() has left out
        self._reset_interval()
        self._ls_rows: list[tuple[np.ndarray, ...]] = []
        self.reverted = 0  # leader policies reverted by ls_monotone (summed over runs)
        self._evaluated = None  # ls_monotone: (critic, actor) of the last leader policy that was not found worse

    def _gain(self, K) -> np.ndarray:
        shape = (self.batch, self.m, self.n)
        if K is None:
            return np.zeros(shape)
        t = np.asarray(K, dtype=DTYPE)
        if t.shape == shape[1:]:
            t = np.broadcast_to(t, shape)
        if t.shape != shape or not np.all(np.isfinite(t)):
            raise ValueError(f"leader gain must be finite with shape {shape[1:]} or {shape}, got {tuple(t.shape)}")
        return t.copy()

    def set_leader_gain(self, K) -> None:
        """The commitment leader's new gain ``u = K x`` ((m, n) or (batch, m, n)); the open interval and
        the least-squares data of the old gain are dropped (the follower keeps its weights)."""
        if not self.commitment:
            raise ValueError("set_leader_gain: the leader mode is not commitment")
        self.K2 = self._gain(K)
        self._reset_interval()
        self._ls_rows.clear()
        self._window_ok[:] = True

    def _init(self, W) -> np.ndarray:
        if W is None:
            return np.zeros((self.batch, self.k))
        t = np.asarray(W, dtype=DTYPE)
        if t.shape == (self.k,):
            t = np.broadcast_to(t, (self.batch, self.k))
        if t.shape != (self.batch, self.k):
            raise ValueError(
                f"initial weights must have shape ({self.k},) or ({self.batch}, {self.k}), got {tuple(t.shape)}"
            )
        return t.copy()

    # ------------------------------------------------------------------ policies
    def act(self, x: np.ndarray, g: np.ndarray, known_grad: np.ndarray | None = None):
        """``(u, w)``: the leader acts on its actor, then the follower responds to ``u``.

        ``x`` (B, n), ``g`` (B, n, m) or (n, m), ``known_grad`` the gradient of the leader's
        known value part (B, n), given exactly when the learner was built with ``known_part``.
        """
        return self.act_with_gradient(x, g, known_grad)[:2]

    def act_with_gradient(self, x: np.ndarray, g: np.ndarray, known_grad: np.ndarray | None = None):
        """``(u, w, dphi(x))``."""
        if (known_grad is not None) != self.known_part:
            self._refuse_known()
        gp = features_gradient(np.asarray(x, dtype=DTYPE))
        return (*self._policies(x, gp, g, known_grad), gp)

    def _refuse_known(self):
        need = "needs" if self.known_part else "was built without"
        raise ValueError(f"StackelbergIRL: this learner {need} a known value part (known_part={self.known_part})")

    def last_sample_policies(self):
        """``(u, w, dphi)`` at the state that the last :meth:`observe` ended on (its ``x1``, ``g1`` and
        ``known1``), computed with the current weights; None when that call closed an interval (the
        weights changed since) or nothing was observed. Saves recomputing them to act on that state."""
        last = self._last
        return None if last is None else (last["u"], last["w"], last["gp"])

    def _policies(self, x, gp, g, known_grad):
        g3 = g if g.ndim == 3 else g[None]
        kg = NONE2 if known_grad is None else known_grad
        K, xk = (self.K2, x) if self.commitment else (NONE3, NONE2)
        return self._kernels.policies(gp, g3, self.W1a, self.W2a, kg, self._A, K, xk, self._mats)

    def _sample(self, x, g, known_value, known_grad):
        g3 = g if g.ndim == 3 else g[None]
        kg = NONE2 if known_grad is None else known_grad
        K = self.K2 if self.commitment else NONE3
        phi, gp, u, w, r1, r2, gpg, kgg = self._sample_terms(x, g3, self.W1a, self.W2a, kg, self._A, K, self._mats)
        if self.config.pi_coupling:
            # the paper's Pi(pi_rd), read as the follower's costate along the state: x' dV1.
            # docs/method.md section 3: in the LQ case it adds 2 lambda P1 (negative definite) to the
            # leader's state weight, and no stabilizing solution exists for the paper's weights.
            r2 = r2 + self.config.pi_coupling * (x * gradient_times(gp, self.W1c)).sum(-1)
        pi = u + w
        ends = (gpg, pi, r1, r2, kgg if self.known_part else NONE2)  # what the trapezoid reads
        return dict(x=x.copy(), phi=phi, gp=gp, u=u, w=w, r1=r1, r2=r2, kv=known_value, ends=ends)

    # ------------------------------------------------------------------ data
    def _reset_interval(self) -> None:
        self._corr = np.zeros((self.batch, self.k))
        self._r1 = np.zeros(self.batch)
        self._r2 = np.zeros(self.batch)
        self._kcorr = np.zeros(self.batch)
        self._start = None
        self._last = None
        self._steps = 0

    def observe(self, x0, tau, x1, g0, g1=None, dt: float = 0.01, known0=None, known1=None) -> bool:
        """Record one simulator step ``x0 -> x1`` under the applied input ``tau`` (held over it).

        ``known0``/``known1``: ``(value, grad)`` of the leader's known value part at both
        ends, or None. Returns True when the step closed an interval (the weights updated).
        """
        g1 = g0 if g1 is None else g1
        kv0, kg0 = (None, None) if known0 is None else known0
        kv1, kg1 = (None, None) if known1 is None else known1
        if (known0 is not None) != self.known_part or (known1 is not None) != self.known_part:
            self._refuse_known()
        last = self._last
        x0 = np.asarray(x0)
        # the last sample is reused when it was taken at this state (the same bits: a cheap exact test)
        same = last is not None and last["x"].shape == x0.shape and last["x"].tobytes() == x0.tobytes()
        a = last if same and x0.dtype == last["x"].dtype else None
        if a is None:
            a = self._sample(x0, g0, kv0, kg0)
        b = self._sample(x1, g1, kv1, kg1)
        if self._start is None:
            self._start = a
        tau = np.asarray(tau, dtype=DTYPE)
        h = 0.5 * dt  # with a discount, weighted at the step's middle
        if self.config.discount:
            h *= math.exp(-self.config.discount * (self._steps + 0.5) * dt)
        self._kernels.accumulate(self._corr, self._r1, self._r2, self._kcorr, a["ends"], b["ends"], tau, h)
        self._last = b
        self._steps += 1
        if self._steps < self.config.interval_steps:
            return False
        self._close_interval(dt)
        return True

    def _close_interval(self, dt: float) -> None:
        s, e = self._start, self._last
        delta = dt * self._steps
        decay = np.exp(-self.config.discount * delta)  # exp(-discount Delta) V(x(t)) - V(x(t - Delta))
        reg = decay * e["phi"] - s["phi"] - self._corr
        known = None if s["kv"] is None else (decay * e["kv"] - s["kv"] - self._kcorr)
        r1, r2 = self._r1, self._r2
        self.last_errors = (
            bellman_error(self.W1c, reg, r1),
            bellman_error(self.W2c, reg, r2, known),
        )
        if self.config.critic == "gradient":
            c = self.config
            # follower's networks first, with the leader fixed ...
            self.W1c = self.W1c + delta * critic_law(self.W1c, reg, self.last_errors[0], c.k1c)
            self.W1a = self.W1a + delta * actor_law(self.W1a, self.W1c, c.k1a, c.actor_leak)
            # ... then the leader's, with the follower fixed
            self.W2c = self.W2c + delta * critic_law(self.W2c, reg, self.last_errors[1], c.k2c)
            if not self.commitment:  # a commitment leader's critic only evaluates its gain
                self.W2a = self.W2a + delta * actor_law(self.W2a, self.W2c, c.k2a, c.actor_leak)
        else:
            self._ls_rows.append((reg, r1, r2 if known is None else r2 + known, s["phi"]))
            if len(self._ls_rows) >= self.config.ls_intervals:
                self._least_squares_update()
        self.intervals += 1
        self._reset_interval()  # the actors changed: the next interval re-evaluates its first sample

    def _least_squares_update(self) -> None:
        reg = np.stack([r[0] for r in self._ls_rows], axis=1)  # (B, N, k)
        b1 = -np.stack([r[1] for r in self._ls_rows], axis=1)
        b2 = -np.stack([r[2] for r in self._ls_rows], axis=1)
        W1c, W2c, s = ls_critics(reg, b1, b2, self.W1c, self.W2c, self.config.ls_ridge)
        actors = (self.W1a.copy(), self.W2a.copy())
        held = ~self._window_ok  # runs whose window the caller left out (exclude): both critics as they were
        self.excluded += int(held.sum())
        W1c[held], W2c[held] = self.W1c[held], self.W2c[held]
        self._window_ok[:] = True
        finite = ~np.isnan(s[:, 0]) & ~held  # a run whose data blew up got NaN weights from _solve
        weak = np.zeros(self.batch, dtype=bool)
        if self.config.ls_min_excitation > 0:
            # a window whose data do not excite every direction of the basis (relative to its strongest one)
            # determines the values only in part: such a run keeps both critics and both actors
            weak[finite] = ~(s[finite, -1] >= self.config.ls_min_excitation * s[finite, 0])
            self.unexcited += int(weak.sum())
            W1c[weak], W2c[weak] = self.W1c[weak], self.W2c[weak]
        check = finite & ~weak  # the runs whose critics were solved from this window
        if self.config.definite_values:
            # with Q > 0 the follower's value of any response at least as good as none (w = 0: -int theta'Q theta)
            # is negative definite: a run whose new follower value is not keeps its old one
            bad = np.zeros(self.batch, dtype=bool)
            bad[check] = np.linalg.eigvalsh(weights_to_matrix(W1c[check], self.n)).max(axis=1) >= 0
            self.rejected += int(bad.sum())
            W1c[bad] = self.W1c[bad]
        self.W1c = W1c
        beta = self.config.ls_actor_step  # 1: the actors take the critics (policy iteration); < 1: damped
        self.W1a = self.W1c.copy() if beta == 1.0 else self.W1a + beta * (self.W1c - self.W1a)  # follower first ...
        if self.config.definite_values:  # a run whose new leader value is not positive definite keeps its old one
            bad = np.zeros(self.batch, dtype=bool)
            bad[check] = np.linalg.eigvalsh(weights_to_matrix(W2c[check], self.n)).min(axis=1) <= 0
            self.rejected += int(bad.sum())
            W2c[bad] = self.W2c[bad]
        worse = None
        if self.config.ls_monotone and not self.commitment:  # policy iteration's own evidence (laws.monotone)
            phi = np.stack([r[3] for r in self._ls_rows], axis=1)
            W2c, worse, self._evaluated = monotone(W2c, self.W2a, self._evaluated, phi, check)
            self.reverted += int(worse.sum())
        self.W2c = W2c
        if not self.commitment:  # a commitment leader's critic only evaluates its gain
            # ... then the leader, against the improved follower
            self.W2a = self.W2c.copy() if beta == 1.0 else self.W2a + beta * (self.W2c - self.W2a)
            if worse is not None:  # a reverted run acts on the kept policy again (not on its improvement)
                self.W2a[worse] = self._evaluated[1][worse]
        idle = held | weak  # no data this window: a damped actor does not move toward its unchanged critic either
        self.W1a[idle], self.W2a[idle] = actors[0][idle], actors[1][idle]
        self.solved = check  # the runs whose critics this window solved
        self._ls_rows.clear()
        self.iterations += 1

    def exclude(self, runs) -> None:
        """Leave the runs ``runs`` ((B,) bools) out of the least-squares window now open: at its solve they keep
        their critics and actors, as a window that does not excite them does (data the caller knows lie outside
        the model being learned, such as a saturated transient). The windows' boundaries stay shared by all
        runs, so runs stay independent of each other."""
        if self.config.critic != "least_squares":
            raise ValueError("StackelbergIRL.exclude: only the least-squares critic has windows to leave runs out of")
        runs = np.asarray(runs)
        if runs.shape != (self.batch,) or runs.dtype != bool:
            raise ValueError(f"StackelbergIRL.exclude: runs must be {self.batch} bools, got {runs.dtype} {runs.shape}")
        self._window_ok &= ~runs

    def discard_interval(self) -> None:
        """Drop the open interval (e.g. after a reset of the simulated state)."""
        self._reset_interval()

    # ------------------------------------------------------------------ views
    def value_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(P_leader, P_follower)`` of the critics, (B, n, n)."""
        return weights_to_matrix(self.W2c, self.n), weights_to_matrix(self.W1c, self.n)

    def linear_gains(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For a constant ``g`` (n, m): ``u = Ku x``, ``w = Kw x`` of the actors (B, m, n)."""
        P2a = weights_to_matrix(self.W2a, self.n)
        P1a = weights_to_matrix(self.W1a, self.n)
        gP2 = g.T @ P2a  # (B, m, n)
        if self.anticipation is not None:
            gP2 = self.anticipation.T @ gP2
        Ku = self.K2.copy() if self.commitment else -self.R_inv @ gP2
        Kw = self.T @ Ku - self.G_inv @ (g.T @ P1a)
        return Ku, Kw

    def state_dict(self) -> dict:
        out = {name: getattr(self, name).copy() for name in ("W1c", "W1a", "W2c", "W2a")}
        out.update(intervals=self.intervals, iterations=self.iterations)
        if self.commitment:
            out["K2"] = self.K2.copy()
        return out

    def load_state_dict(self, state: dict) -> None:
        for name in ("W1c", "W1a", "W2c", "W2a"):
            t = state[name]
            if not isinstance(t, np.ndarray) or t.shape != (self.batch, self.k) or t.dtype != DTYPE:
                raise ValueError(f"weights {name}: expected a float64 array of shape ({self.batch}, {self.k})")
            setattr(self, name, t.copy())
        if self.commitment:
            K = state.get("K2")
            if not isinstance(K, np.ndarray) or K.shape != (self.batch, self.m, self.n) or K.dtype != DTYPE:
                shape = (self.batch, self.m, self.n)
                raise ValueError(f"leader gain K2: expected a float64 array of shape {shape}")
            self.K2 = K.copy()
        self.intervals = int(state["intervals"])
        self.iterations = int(state["iterations"])
        self._evaluated = None
        self._reset_interval()
        self._ls_rows.clear()
        self._window_ok[:] = True
