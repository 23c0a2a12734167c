"""The schema of a hyperparameter entry (:mod:`baselines.sb3.hyperparams`): every key ``train ppo|sac``
passes on, checked before anything is built (no env, no tensor, no network), each refusal one line
naming the file and the field.

The keys are those SB3's ``PPO`` / ``SAC`` take (less what training sets itself, :data:`SET_BY_TRAIN`)
and this project's own (:data:`baselines.sb3.hyperparams.OWN_KEYS`); any other key is an error here,
not after the envs are built. Counts are integers (YAML ``true`` is not 1; rl-zoo3's ``!!float 1e6``
is read as the integer it is); numbers are finite; the limits below bound what a file can make a run
allocate or how long one step can take.
"""

from __future__ import annotations

import math
from typing import Any

from usv_envs.gym_env import OBS_DTYPES
from usv_envs.scenario import MAX_STEPS
from usv_envs.tracking import OBS_FRAMES

from .architecture import architecture_shapes

__all__ = [
    "MAX_CONTROL_PERIOD",
    "MAX_LAYERS",
    "MAX_LAYER_WIDTH",
    "MAX_N_ENVS",
    "MAX_POLICY_PARAMETERS",
    "MAX_TIMESTEPS",
    "check_entry",
]

# -- limits (each bounds memory or the time of one step; far above anything that trains well here) --
MAX_N_ENVS = 256  # training envs: 32 times the shipped PPO's 8 (n_envs 1e6 ran out of memory building them)
MAX_TIMESTEPS = 1_000_000_000  # env steps of a run (n_timesteps, learning_starts): PPO at 2,000 steps/s, ~6 days
MAX_LAYER_WIDTH = 4096  # units of a hidden layer (net_arch [1e9] asked torch for 56 GB)
MAX_LAYERS = 16  # hidden layers of one network
MAX_NET_WEIGHTS = 4096 * 4096  # weights between the hidden layers of one network: 64 MB of float32
# parameters of a whole policy (actor, critics, SAC's target critics): 128 MiB of float32, so that its saved
# policy.pt and optimizers.pt (Adam's two moments: 256 MiB) fit within usv_envs.reading.MAX_MODEL_BYTES
MAX_POLICY_PARAMETERS = 2**25
MAX_N_STEPS = 65_536  # PPO's rollout per env (SAC's n_steps: its n-step return, at most MAX_N_STEP_RETURN)
MAX_ROLLOUT = 1_048_576  # PPO's n_steps * n_envs: its rollout buffer, ~100 bytes an entry here (100 MB)
MAX_N_STEP_RETURN = 1000  # SAC's n_steps: the n-step return sums that many rewards for every sample
MAX_BATCH_SIZE = 65_536  # a minibatch: its activations are batch x width floats at every layer
MAX_BUFFER_SIZE = 10_000_000  # SAC's replay buffer: ~140 bytes an entry here (two 14-float observations), 1.4 GB
MAX_UPDATES = 1000  # PPO's n_epochs (per rollout), SAC's gradient_steps (per env step): the work of one update
MAX_INTERVAL = 1_000_000  # steps between events (train_freq, target_update_interval, sde_sample_freq, stats window)
MAX_CONTROL_PERIOD = 10.0  # s, env_kwargs.control_period: an agent step is period / dt simulator steps (1,000 at
# the built-ins' dt of 0.01 s, ~0.4 s a step of 8 envs on 2 cores; control_period 100 made one PPO rollout take
# half an hour). That it is a multiple of the scenario's dt and divides its horizon is checked when the env is built.
MAX_ROUNDS = 1000  # adversarial_rounds: each round trains both players at least one step
MAX_LOG_STD = 20.0  # |policy_kwargs.log_std_init|: exp(20) = 5e8, a std far past any action in [-1, 1]
MAX_N_CRITICS = 10  # SAC's policy_kwargs.n_critics
MAX_SHOWN = 80  # characters of a refused value the error shows

SET_BY_TRAIN = {  # SB3 arguments training sets itself: a file giving them would clash ("multiple values")
    "env": "the batched USVStackelberg-v0 envs",
    "seed": "--seed",
    "device": "cpu",
    "tensorboard_log": "OUT/tensorboard",
    "verbose": "0",
    "_init_setup_model": "true",
}
ACTIVATION_NAMES = ("nn.ReLU", "nn.Tanh", "ReLU", "Tanh")  # what Float64Actor evaluates (sb3_kwargs builds)
POLICIES = ("MlpPolicy",)  # the observation is a vector (14,): SB3's Cnn/MultiInput policies do not apply


def show(value: Any) -> str:
    """``repr(value)`` on one line, cut to :data:`MAX_SHOWN` characters."""
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


def _hint(value: Any) -> str:
    """For a string that is a number: YAML 1.1 reads ``1e-3`` (no dot) as a string."""
    if not isinstance(value, str):
        return ""
    try:
        float(value)
    except ValueError:
        return ""
    return " (YAML reads a number without a dot, like 1e-3, as a string: write 1.0e-3 or !!float 1e-3)"


def _count(lo: int, hi: int, *, also: tuple = ()):
    """An integer in ``[lo, hi]`` (or one of ``also``); an integral float (``!!float 1e6``) is that integer."""

    def check(field: str, value: Any) -> int:
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int) or not (lo <= value <= hi or value in also):
            extra = "".join(f" or {a}" for a in also)
            raise ValueError(f"{field} must be an integer in [{lo:,}, {hi:,}]{extra}, got {show(value)}{_hint(value)}")
        return value

    return check


def _real(lo: float, hi: float = math.inf, *, closed: bool = False, optional: bool = False):
    """A finite number in ``(lo, hi]`` (``closed``: ``[lo, hi]``), as given; ``optional``: or null."""
    if lo == -math.inf:
        what = "a finite number"
    elif hi == math.inf:
        what = "a positive number" if lo == 0 and not closed else f"a finite number {'>=' if closed else '>'} {lo:g}"
    else:
        what = f"a number in {'[' if closed else '('}{lo:g}, {hi:g}]"
    what = ("null or " + what) if optional else what

    def check(field: str, value: Any):
        if value is None and optional:
            return None
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok:
            try:
                x = float(value)
            except OverflowError:  # an integer past float's range
                x = math.inf
            ok = math.isfinite(x) and (x >= lo if closed else x > lo) and x <= hi
        if not ok:
            raise ValueError(f"{field} must be {what}, got {show(value)}{_hint(value)}")
        return value

    return check


def _schedule(lo: float, hi: float, *, optional: bool = False):
    """A number in ``(lo, hi]`` or rl-zoo3's linear schedule ``lin_X`` with ``X`` the same."""
    number = _real(lo, hi, optional=optional)

    def check(field: str, value: Any):
        if not isinstance(value, str):
            return number(field, value)
        kind, _, start = value.partition("_")
        try:
            x = float(start) if kind == "lin" else math.nan
        except ValueError:
            x = math.nan
        if not (math.isfinite(x) and lo < x <= hi):
            raise ValueError(
                f"{field} {show(value)} must be a number or rl-zoo3's linear schedule 'lin_X' with X in "
                f"({lo:g}, {hi:g}]{_hint(value)}"
            )
        return value

    return check


def _flag(field: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"{field} must be true or false, got {show(value)}")
    return value


def _one_of(options):
    def check(field: str, value: Any):
        if not isinstance(value, str) or value not in options:
            raise ValueError(f"{field} must be one of {list(options)}, got {show(value)}")
        return value

    return check


def _auto_or(number, *, initial: bool):
    """SAC's ``"auto"`` (``initial``: or ``"auto_X"``, X > 0 the start) or ``number``."""

    def check(field: str, value: Any):
        if not isinstance(value, str):
            return number(field, value)
        start = value.removeprefix("auto_") if initial and value.startswith("auto_") else None
        try:
            ok = value == "auto" or (start is not None and math.isfinite(float(start)) and float(start) > 0)
        except ValueError:
            ok = False
        if not ok:
            forms = "'auto', 'auto_X' (X > 0)" if initial else "'auto'"
            raise ValueError(f"{field} must be a number, {forms}, got {show(value)}")
        return value

    return check


def _train_freq(field: str, value: Any):
    """SAC's ``train_freq``: a count of steps, or ``[count, "step" | "episode"]``."""
    steps = _count(1, MAX_INTERVAL)
    if isinstance(value, (list, tuple)) and len(value) == 2 and value[1] in ("step", "episode"):
        return [steps(f"{field}[0]", value[0]), value[1]]
    if isinstance(value, (list, tuple)):
        raise ValueError(f"{field} must be a count or [count, 'step' | 'episode'], got {show(value)}")
    return steps(field, value)


def _false(field: str, value: Any) -> bool:
    if value is not False:
        raise ValueError(
            f"{field} must be false (SB3's replay buffer cannot with its timeout handling), got {show(value)}"
        )
    return value


def _layers(field: str, value: Any) -> list:
    """One network's hidden layers: at most MAX_LAYERS widths, each an integer in [1, MAX_LAYER_WIDTH]."""
    if not isinstance(value, list) or len(value) > MAX_LAYERS:
        raise ValueError(
            f"{field} must be a list of at most {MAX_LAYERS} layer widths, got "
            f"{show(value) if not isinstance(value, list) else f'{len(value):,} layers'}"
        )
    for i, w in enumerate(value):
        if isinstance(w, bool) or not isinstance(w, int) or not 1 <= w <= MAX_LAYER_WIDTH:
            raise ValueError(f"{field}[{i}] must be an integer in [1, {MAX_LAYER_WIDTH}], got {show(w)}")
    weights = sum(a * b for a, b in zip(value, value[1:]))
    if weights > MAX_NET_WEIGHTS:
        raise ValueError(
            f"{field} {show(value)} has {weights:,} weights between its layers; at most {MAX_NET_WEIGHTS:,}"
        )
    return value


def _net_arch(heads: tuple[str, str]):
    """SB3's ``net_arch``: a list of widths (every network), or ``{pi: [...], vf|qf: [...]}``."""

    def check(field: str, value: Any):
        if isinstance(value, dict):
            if not value or not set(value) <= set(heads):
                raise ValueError(
                    f"{field} must be a list of widths or a mapping with keys among {list(heads)}, got {show(value)}"
                )
            return {k: _layers(f"{field}.{k}", v) for k, v in value.items()}
        return _layers(field, value)

    return check


def _activation(field: str, value: Any) -> str:
    if not isinstance(value, str) or value not in ACTIVATION_NAMES:
        raise ValueError(f"{field} must be one of {list(ACTIVATION_NAMES[:2])}, got {show(value)}")
    return value


_COMMON = {
    "policy": _one_of(POLICIES),
    "learning_rate": _schedule(0.0, 1.0),
    "gamma": _real(0.0, 1.0),
    "use_sde": _flag,
    "sde_sample_freq": _count(1, MAX_INTERVAL, also=(-1,)),
    "stats_window_size": _count(1, MAX_INTERVAL),
    "n_envs": _count(1, MAX_N_ENVS),
    "n_timesteps": _count(1, MAX_TIMESTEPS),
    "max_episode_steps": _count(1, MAX_STEPS),
    "adversarial_rounds": _count(1, MAX_ROUNDS),
    "reward_scale": _real(0.0),
}
KEYS = {  # every key of an entry, by algorithm (policy_kwargs, normalize, env_kwargs: their own checks)
    "ppo": {
        **_COMMON,
        "n_steps": _count(1, MAX_N_STEPS),
        "batch_size": _count(2, MAX_BATCH_SIZE),  # SB3 asserts > 1 (advantage normalization)
        "n_epochs": _count(1, MAX_UPDATES),
        "gae_lambda": _real(0.0, 1.0),
        "clip_range": _schedule(0.0, 1.0),
        "clip_range_vf": _schedule(0.0, math.inf, optional=True),
        "normalize_advantage": _flag,
        "ent_coef": _real(0.0, closed=True),
        "vf_coef": _real(0.0, closed=True),
        "max_grad_norm": _real(0.0),
        "target_kl": _real(0.0, optional=True),
    },
    "sac": {
        **_COMMON,
        "buffer_size": _count(1, MAX_BUFFER_SIZE),
        "learning_starts": _count(0, MAX_TIMESTEPS),
        "batch_size": _count(1, MAX_BATCH_SIZE),
        "tau": _real(0.0, 1.0),
        "train_freq": _train_freq,
        "gradient_steps": _count(1, MAX_UPDATES, also=(-1,)),
        "optimize_memory_usage": _false,
        "n_steps": _count(1, MAX_N_STEP_RETURN),
        "ent_coef": _auto_or(_real(0.0, closed=True), initial=True),
        "target_update_interval": _count(1, MAX_INTERVAL),
        "target_entropy": _auto_or(_real(-math.inf), initial=False),
        "use_sde_at_warmup": _flag,
    },
}
_POLICY_COMMON = {
    "activation_fn": _activation,
    "log_std_init": _real(-MAX_LOG_STD, MAX_LOG_STD, closed=True),
    "use_expln": _flag,
    "share_features_extractor": _flag,
}
POLICY_KEYS = {  # policy_kwargs the saved leader's float64 evaluation honours (baselines.sb3.policy.Float64Actor)
    "ppo": {**_POLICY_COMMON, "net_arch": _net_arch(("pi", "vf")), "ortho_init": _flag, "full_std": _flag},
    "sac": {
        **_POLICY_COMMON,
        "net_arch": _net_arch(("pi", "qf")),
        "n_critics": _count(1, MAX_N_CRITICS),
        "clip_mean": _real(0.0, closed=True),
    },
}
ENV_KEYS = {
    "control_period": _real(0.0, MAX_CONTROL_PERIOD),
    "normalize_actions": _flag,  # env_options: it must be true
    "obs_dtype": _one_of(OBS_DTYPES),
    "obs_frame": _one_of(OBS_FRAMES),
}


def _mapping(field: str, value: Any, table: dict, what: str) -> dict:
    """``value`` (a mapping with keys among ``table``'s) with each entry checked by ``table``."""
    if not isinstance(value, dict):
        raise ValueError(f"{field} must be a mapping, got {show(value)}")
    unknown = sorted(map(str, set(value) - set(table)))
    if unknown:
        raise ValueError(f"{field}: {show(unknown[0])} is not {what}; expected some of {sorted(table)}")
    return {k: table[k](f"{field}.{k}", v) for k, v in value.items()}


def check_entry(algo: str, hp: dict, source: str) -> dict:
    """``hp`` (a parsed entry: rl-zoo3's strings already read) checked for ``algo`` against the schema;
    counts given as integral floats become ints. ``source`` starts each error."""
    keys = KEYS[algo]
    for key in hp:
        if key in SET_BY_TRAIN:
            raise ValueError(f"{source}: hyperparameter {key} is set by train ppo|sac ({SET_BY_TRAIN[key]})")
        if key not in keys and key not in ("policy_kwargs", "normalize", "env_kwargs"):
            raise ValueError(
                f"{source}: {show(key)} is not a hyperparameter of {algo} (SB3's {algo.upper()} does not take it, "
                f"nor does train ppo|sac)"
            )
    out = {k: keys[k](f"{source}: hyperparameter {k}", v) if k in keys else v for k, v in hp.items()}
    if "policy_kwargs" in out:
        out["policy_kwargs"] = _mapping(
            f"{source}: hyperparameter policy_kwargs", out["policy_kwargs"], POLICY_KEYS[algo], "supported here"
        )
    if out.get("env_kwargs") is not None:
        env_field = f"{source}: hyperparameter env_kwargs"
        out["env_kwargs"] = _mapping(env_field, out["env_kwargs"], ENV_KEYS, "an env option")
    rollout = out.get("n_steps", 2048) * out.get("n_envs", 1)  # SB3's default n_steps: 2048
    if algo == "ppo" and not 2 <= rollout <= MAX_ROLLOUT:
        raise ValueError(f"{source}: hyperparameters n_steps * n_envs must be in [2, {MAX_ROLLOUT:,}], got {rollout:,}")
    freq = out.get("train_freq")
    if algo == "sac" and isinstance(freq, list) and freq[1] == "episode" and out.get("n_envs", 1) != 1:
        raise ValueError(f"{source}: hyperparameter train_freq [N, episode] needs n_envs: 1 (SB3's episodic training)")
    arch = out.get("policy_kwargs", {}).get("net_arch")
    if algo == "sac" and isinstance(arch, dict) and set(arch) != {"pi", "qf"}:  # SB3's SAC asserts both
        raise ValueError(f"{source}: hyperparameter policy_kwargs.net_arch as a mapping needs both pi and qf for SAC")
    shapes = architecture_shapes(algo, out.get("policy_kwargs", {}), bool(out.get("use_sde")))
    size = sum(math.prod(shape) for shape in shapes.values())
    if size > MAX_POLICY_PARAMETERS:
        raise ValueError(
            f"{source}: hyperparameters policy_kwargs give a policy of {size:,} parameters (every network, SAC's "
            f"target critics included); at most {MAX_POLICY_PARAMETERS:,}"
        )
    clip = out.get("policy_kwargs", {}).get("clip_mean", 2.0)  # SB3's default: 2
    if algo == "sac" and out.get("use_sde") and clip != 0:
        raise ValueError(
            f"{source}: hyperparameter use_sde with SAC needs policy_kwargs.clip_mean: 0 (gSDE's clipped mean is "
            f"not what the saved leader's float64 actor evaluates), got clip_mean {show(clip)}"
        )
    return out
