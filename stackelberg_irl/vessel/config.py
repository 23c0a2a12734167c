"""The settings of the IRL vessel controller: :class:`USVIRLConfig`, and :class:`DisturbanceConfig`."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from usv_envs.validation import check_keys, choice, number, vector

from ..learner import IRLConfig

__all__ = ["DISTURBANCE_ADDED", "DISTURBANCE_LEARNER", "VALUE_SPLITS", "DisturbanceConfig", "USVIRLConfig"]

VALUE_SPLITS = ("learned-feedback", "backstepping", "disturbance")  # the leader's value split (controller docstring)
# the disturbance split's learner (stackelberg_irl.vessel.disturbance_split): discounted policy iteration over
# windows of 200 intervals of 10 steps (20 s at the scenarios' dt of 0.01 s), damped (the actors move 0.3 of the
# way to the critics), no definiteness gate (the game's value has an eigenvalue near 0 along a J'e direction,
# which noise in the estimate takes below 0)
DISTURBANCE_LEARNER = IRLConfig(
    critic="least_squares",
    ls_intervals=200,
    discount=1e-2,
    ls_ridge=1e-4,
    ls_min_excitation=1e-4,
    ls_actor_step=0.3,
)
# the settings of the other splits (the identifier, the known part, the prior), unused by the disturbance split
_OTHER_SPLITS = ("prior_gain", "residual_input", "gamma_theta", "gamma_gamma", "gamma_h", "identifier_gain",
                 "identifier_leak", "observer_gain")  # fmt: skip
_SCALE = (0.14, 0.06, 0.04, 0.06, 0.03, 0.012)  # typical theta (m/s, m/s, rad/s) and J'e (m, m, rad) in steady state
_NONNEGATIVE = (
    "gamma_theta",
    "gamma_gamma",
    "gamma_h",
    "identifier_gain",
    "identifier_leak",
    "observer_gain",
    "probing",
)


@dataclass(frozen=True)
class DisturbanceConfig:
    """Settings of the disturbance split (:mod:`stackelberg_irl.vessel.disturbance_split`; its game is
    :func:`~stackelberg_irl.vessel.disturbance_game.disturbance_game`)."""

    load_frequency: float = 1.0  # rad/s: the internal model's harmonic load (the start, when adaptive_frequency)
    adaptive_frequency: bool = True  # the internal model follows the load's dominant frequency (load_frequency.py)
    frequency_range: tuple = (1.0, 8.0)  # rad/s: the frequencies the estimator can return (its filter bank's)
    frequency_window: float = 10.0  # s: the time constant of its power averages, and how long the model first holds
    frequency_tolerance: float = 0.05  # the model moves when the estimate differs from it by more than this fraction
    observer_bandwidth: float = 5.0  # rad/s: the load observer's poles are -bandwidth (1, 1.1, 1.2, 1.3)
    q_scale: float = 2.0  # the game's weight on theta is this times the scenario's Q (a design weight)
    follower_weight: float = 3.0  # the game's follower input weight is this times the scenario's G
    prior_q_scale: float = 40.0  # the start: the game's analytic equilibrium for Q this times the scenario's
    switch_hold: float = 1.0  # s the cancelling law must stay inside the actuator limits before the game's law acts
    switch_stiffness: float = 0.3  # 1/s: the cancelling law's gain on theta
    settle: float = 10.0  # s after the switch before a run's data enter the learner
    stability_margin: float = 0.1  # 1/s: a learned leader whose nominal (theta, J'e) loop decays slower is refused
    noise_gate: float = 0.001  # a window is left out while the noise's power in a state component passes this fraction
    state_scale: tuple = _SCALE  # the learner's units for (theta, J'e): its state is (theta, J'e) / state_scale

    def __post_init__(self) -> None:
        for name in ("load_frequency", "observer_bandwidth", "q_scale", "follower_weight", "prior_q_scale"):
            object.__setattr__(self, name, number(f"DisturbanceConfig.{name}", getattr(self, name), positive=True))
        for name in ("switch_hold", "switch_stiffness", "settle", "stability_margin"):
            object.__setattr__(self, name, number(f"DisturbanceConfig.{name}", getattr(self, name), nonneg=True))
        scale = vector("DisturbanceConfig.state_scale", self.state_scale, 6, positive=True)
        object.__setattr__(self, "state_scale", scale)
        if not isinstance(self.adaptive_frequency, bool):
            raise ValueError(f"DisturbanceConfig.adaptive_frequency must be a bool, got {self.adaptive_frequency!r}")
        lo, hi = vector("DisturbanceConfig.frequency_range", self.frequency_range, 2, positive=True)
        if lo >= hi:
            raise ValueError(f"DisturbanceConfig.frequency_range must be (lo, hi) with lo < hi, got {(lo, hi)}")
        object.__setattr__(self, "frequency_range", (lo, hi))
        if self.adaptive_frequency and not lo <= self.load_frequency <= hi:
            raise ValueError(
                f"DisturbanceConfig.load_frequency {self.load_frequency} must lie in frequency_range {(lo, hi)} when "
                "adaptive_frequency is on (it is the model's start)"
            )
        for name in ("frequency_window", "frequency_tolerance"):
            object.__setattr__(self, name, number(f"DisturbanceConfig.{name}", getattr(self, name), positive=True))
        object.__setattr__(self, "noise_gate", number("DisturbanceConfig.noise_gate", self.noise_gate, nonneg=True))
        if not self.noise_gate < 1.0:  # a ratio of powers (disturbance_split, step 3); 0: off
            raise ValueError(f"DisturbanceConfig.noise_gate must be in [0, 1), got {self.noise_gate}")
        if not 0.01 <= self.frequency_tolerance <= 1.0:  # below 1 %, a game solved for nearly every estimate
            raise ValueError(
                f"DisturbanceConfig.frequency_tolerance must be in [0.01, 1], got {self.frequency_tolerance}"
            )


# DisturbanceConfig settings added after its first release, at the values that make a file written before them run
# as it was trained (IRLController.load): the load model fixed, no noise gate
DISTURBANCE_ADDED = {"adaptive_frequency": False, "noise_gate": 0.0}


@dataclass(frozen=True)
class USVIRLConfig:
    """Settings of the vessel controller. The learner's own settings (leader mode, critic law, gains,
    interval) are one :class:`~stackelberg_irl.learner.IRLConfig`, defined there once."""

    # least-squares policy iteration, regularized and sign-checked (controller docstring, step 4)
    learner: IRLConfig = IRLConfig(critic="least_squares", ls_ridge=1e-4, definite_values=True, ls_min_excitation=2e-4)
    value_split: str = "learned-feedback"  # or "backstepping" (controller docstring, step 2)
    prior_gain: float = 0.5  # learned-feedback: the initial policy's theta gain, v = -prior_gain M theta (1/s)
    residual_input: bool = True  # learned-feedback: the identifier's observer residual M K (theta - theta_hat) is
    # part of the learner's input (controller docstring, step 2)
    gamma_theta: float = 2.2  # Gamma_theta, the paper's (the backstepping split's theta gain)
    gamma_gamma: float = 1.0  # Gamma_gamma (reconstructed)
    gamma_h: float = 1.0  # Gamma_h (reconstructed)
    identifier_gain: float = 200.0  # Gamma_f (of the normalized law)
    identifier_leak: float = 1e-3  # kappa
    observer_gain: float = 10.0  # K of the identifier's state estimate (1/s)
    probing: float = 0.0  # amplitude (N) of a sum of sinusoids added to the leader's force
    probing_seed: int = 0
    learning: bool = True  # False: actor and critic weights frozen (the identifier keeps adapting)
    disturbance: DisturbanceConfig = DisturbanceConfig()  # the disturbance split's settings

    @classmethod
    def for_split(cls, value_split: str, **settings) -> USVIRLConfig:
        """The defaults of ``value_split`` with ``settings``: the disturbance split's learner is
        :data:`DISTURBANCE_LEARNER` and its probing 0.3 N (at 1 N the learning-on evaluation of a trained model
        cost 6 % more than the same model frozen, at 0.3 N 0.3 %: docs/findings.md), the others the field
        defaults."""
        if value_split == "disturbance":
            settings = {"learner": DISTURBANCE_LEARNER, "probing": 0.3, **settings}
        return cls(value_split=value_split, **settings)

    def __post_init__(self) -> None:
        if not isinstance(self.learner, IRLConfig):
            raise ValueError(f"USVIRLConfig.learner must be an IRLConfig, got {type(self.learner).__name__}")
        if not isinstance(self.disturbance, DisturbanceConfig):
            got = type(self.disturbance).__name__
            raise ValueError(f"USVIRLConfig.disturbance must be a DisturbanceConfig, got {got}")
        for name in _NONNEGATIVE:
            number(f"USVIRLConfig.{name}", getattr(self, name), nonneg=True)
        for name in ("learning", "residual_input"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"USVIRLConfig.{name} must be true or false, got {getattr(self, name)!r}")
        choice("USVIRLConfig.value_split", self.value_split, VALUE_SPLITS)
        number("USVIRLConfig.prior_gain", self.prior_gain, nonneg=True)
        if self.value_split != "disturbance" and self.disturbance != DisturbanceConfig():
            raise ValueError(
                f"USVIRLConfig: disturbance settings are for value_split 'disturbance', not {self.value_split!r}"
            )
        if self.value_split == "learned-feedback":
            if self.prior_gain <= 0:
                raise ValueError(
                    "USVIRLConfig.prior_gain must be > 0 with value_split 'learned-feedback' (the initial policy "
                    f"v = -prior_gain M theta must stabilize the canceled system), got {self.prior_gain!r}"
                )
        elif self.value_split == "disturbance":
            lc, base = self.learner, USVIRLConfig()
            unused = [f for f in _OTHER_SPLITS if getattr(self, f) != getattr(base, f)]
            if unused:
                raise ValueError(
                    f"USVIRLConfig: value_split 'disturbance' does not use {', '.join(unused)} (the other splits' "
                    "settings); leave them at their defaults"
                )
            if lc.ls_monotone:
                raise ValueError("USVIRLConfig: value_split 'disturbance' does not support learner.ls_monotone")
            if lc.critic != "least_squares" or lc.discount <= 0 or lc.leader == "commitment":
                raise ValueError(
                    "USVIRLConfig: value_split 'disturbance' needs learner.critic 'least_squares', learner.discount "
                    "> 0 (its game's harmonic load makes an undiscounted value infinite) and the leader 'stackelberg' "
                    f"or 'nash'; got {lc.critic!r}, {lc.discount!r}, {lc.leader!r} (USVIRLConfig.for_split gives "
                    "its defaults)"
                )
        else:
            if self.learner.leader == "commitment":
                raise ValueError(
                    "USVIRLConfig: the commitment leader needs value_split 'learned-feedback' (its gain acts on "
                    "theta; the backstepping split has no learned feedback to commit to)"
                )

    def to_dict(self) -> dict:
        """Plain values (the learner's settings nested under ``learner``)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> USVIRLConfig:
        """The inverse of :meth:`to_dict`; unknown keys are errors naming them."""
        d = check_keys("USVIRLConfig", data, {f.name for f in fields(cls)})
        learner = check_keys("USVIRLConfig.learner", d.pop("learner", {}), {f.name for f in fields(IRLConfig)})
        names = {f.name for f in fields(DisturbanceConfig)}
        disturbance = check_keys("USVIRLConfig.disturbance", d.pop("disturbance", {}), names)
        return cls(learner=IRLConfig(**learner), disturbance=DisturbanceConfig(**disturbance), **d)
