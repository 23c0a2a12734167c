"""The settings of the IRL vessel controller (:class:`USVIRLConfig`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from usv_envs.validation import check_keys, choice, number

from ..learner import IRLConfig

__all__ = ["VALUE_SPLITS", "USVIRLConfig"]

VALUE_SPLITS = ("learned-feedback", "backstepping")  # the leader's value decomposition (controller docstring)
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

    def __post_init__(self) -> None:
        if not isinstance(self.learner, IRLConfig):
            raise ValueError(f"USVIRLConfig.learner must be an IRLConfig, got {type(self.learner).__name__}")
        for name in _NONNEGATIVE:
            number(f"USVIRLConfig.{name}", getattr(self, name), nonneg=True)
        for name in ("learning", "residual_input"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"USVIRLConfig.{name} must be true or false, got {getattr(self, name)!r}")
        choice("USVIRLConfig.value_split", self.value_split, VALUE_SPLITS)
        number("USVIRLConfig.prior_gain", self.prior_gain, nonneg=True)
        if self.value_split == "learned-feedback":
            if self.prior_gain <= 0:
                raise ValueError(
                    "USVIRLConfig.prior_gain must be > 0 with value_split 'learned-feedback' (the initial policy "
                    f"v = -prior_gain M theta must stabilize the canceled system), got {self.prior_gain!r}"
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
        return cls(learner=IRLConfig(**learner), **d)
