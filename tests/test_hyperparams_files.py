"""Hyperparameter files (train ppo|sac --hyperparams): every entry checked against the schema
(baselines.sb3.hyperparams_schema) before anything is built; each refusal one line naming the field."""

import math

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baselines.sb3 import hyperparams_schema as schema
from baselines.sb3 import load_hyperparams
from baselines.sb3.hyperparams import sb3_kwargs
from stackelberg_irl.cli import main


def write(tmp_path, body: str, name: str = "hp.yml"):
    path = tmp_path / name
    path.write_text("USVStackelberg-v0:\n" + "".join(f"  {line}\n" for line in body.splitlines()))
    return path


def refusal(algo: str, path) -> str:
    with pytest.raises(ValueError) as err:
        load_hyperparams(algo, path)
    message = str(err.value)
    assert "\n" not in message and message.removeprefix("--hyperparams ").startswith(str(path)), message
    return message


# the fuzz run's findings (tracebacks, hangs, out of memory, tensor dumps) and their neighbours:
# (algo, the entry's YAML, what the one-line error says)
FUZZ = [
    ("ppo", "policy_kwargs: {net_arch: [1000000000]}", "policy_kwargs.net_arch[0] must be an integer in [1, 4096]"),
    ("ppo", "policy_kwargs: {net_arch: [-5]}", "policy_kwargs.net_arch[0] must be an integer in [1, 4096], got -5"),
    ("ppo", "policy_kwargs: {net_arch: [64.0]}", "policy_kwargs.net_arch[0] must be an integer in [1, 4096]"),
    ("sac", "policy_kwargs: {net_arch: {pi: [64], qf: [true]}}", "policy_kwargs.net_arch.qf[0] must be an integer"),
    ("ppo", "policy_kwargs: {net_arch: {pi: [64], qf: [64]}}", "keys among ['pi', 'vf']"),
    ("ppo", "policy_kwargs: {net_arch: [" + ", ".join(["8"] * 17) + "]}", "net_arch must be a list of at most 16"),
    ("ppo", "policy_kwargs: {net_arch: [4096, 4096, 4096]}", "has 33,554,432 weights between its layers"),
    ("ppo", 'policy_kwargs: "dict(net_arch=[' + ",".join(["1"] * 100_000) + '])"', "policy_kwargs is a string of"),
    ("ppo", "policy_kwargs: {net_arch: [" + ", ".join(["1"] * 30_000) + "]}", "more than 20,000 YAML nodes"),
    ("ppo", "policy_kwargs: {activation_fn: {os: system}}", "activation_fn must be one of ['nn.ReLU', 'nn.Tanh']"),
    ("ppo", "policy_kwargs: {activation_fn: Module}", "must be one of ['nn.ReLU', 'nn.Tanh'], got 'Module'"),
    ("ppo", "policy_kwargs: {activation_fn: nn.Softplus}", "activation_fn must be one of"),
    ("ppo", 'policy_kwargs: "dict(activation_fn=os.system)"', "is not a literal or nn.{ReLU,Tanh}"),
    ("ppo", "policy_kwargs: {squash_output: true}", "policy_kwargs: 'squash_output' is not supported here"),
    ("ppo", "n_steps: 0", "hyperparameter n_steps must be an integer in [1, 65,536], got 0"),
    ("ppo", "n_steps: true", "hyperparameter n_steps must be an integer in [1, 65,536], got True"),
    ("ppo", "n_steps: 512.5", "hyperparameter n_steps must be an integer"),
    ("ppo", "batch_size: 1", "hyperparameter batch_size must be an integer in [2, 65,536]"),
    ("ppo", "n_envs: 1000000", "hyperparameter n_envs must be an integer in [1, 256], got 1000000"),
    ("ppo", "n_envs: 256\nn_steps: 8192", "n_steps * n_envs must be in [2, 1,048,576], got 2,097,152"),
    ("ppo", "n_timesteps: !!float 1e10", "hyperparameter n_timesteps must be an integer in [1, 1,000,000,000]"),
    ("ppo", "n_timesteps: .inf", "hyperparameter n_timesteps must be an integer"),
    ("ppo", "env_kwargs: {control_period: !!float 1e308}", "env_kwargs.control_period must be a number in (0, 10]"),
    ("ppo", "env_kwargs: {control_period: 1e308}", "(YAML reads a number without a dot"),
    ("ppo", "env_kwargs: {control_period: 100}", "env_kwargs.control_period must be a number in (0, 10], got 100"),
    ("ppo", "env_kwargs: {control_period: -0.1}", "env_kwargs.control_period must be a number in (0, 10]"),
    ("ppo", "env_kwargs: {obs_dtype: float16}", "env_kwargs.obs_dtype must be one of ['float64', 'float32']"),
    ("ppo", "learning_rate: .inf", "hyperparameter learning_rate must be a number in (0, 1], got inf"),
    ("ppo", "learning_rate: lin_inf", "learning_rate 'lin_inf' must be a number or rl-zoo3's linear schedule"),
    ("ppo", "learning_rate: 1e-3", "write 1.0e-3 or !!float 1e-3"),
    ("ppo", "gamma: .nan", "hyperparameter gamma must be a number in (0, 1], got nan"),
    ("ppo", "gamma: 0", "hyperparameter gamma must be a number in (0, 1], got 0"),
    ("ppo", "gae_lambda: 1.5", "hyperparameter gae_lambda must be a number in (0, 1], got 1.5"),
    ("ppo", "gamma: " + "9" * 400, "hyperparameter gamma must be a number in (0, 1], got 9999"),
    ("ppo", "clip_range: lin_2", "with X in (0, 1]"),
    ("ppo", "max_grad_norm: .inf", "hyperparameter max_grad_norm must be a positive number, got inf"),
    ("ppo", "reward_scale: true", "hyperparameter reward_scale must be a positive number, got True"),
    ("ppo", "learnig_rate: 0.001", "'learnig_rate' is not a hyperparameter of ppo"),
    ("ppo", "buffer_size: 1000", "'buffer_size' is not a hyperparameter of ppo"),
    ("ppo", "seed: 3", "hyperparameter seed is set by train ppo|sac (--seed)"),
    ("ppo", "policy: CnnPolicy", "hyperparameter policy must be one of ['MlpPolicy']"),
    ("ppo", "rollout_buffer_class: RolloutBuffer", "rollout_buffer_class is not supported by train ppo|sac"),
    ("sac", "buffer_size: 100000000", "hyperparameter buffer_size must be an integer in [1, 10,000,000]"),
    ("sac", "learning_starts: -1", "hyperparameter learning_starts must be an integer in [0, 1,000,000,000]"),
    ("sac", "train_freq: [1, week]", "train_freq must be a count or [count, 'step' | 'episode']"),
    ("sac", "gradient_steps: -2", "gradient_steps must be an integer in [1, 1,000] or -1, got -2"),
    ("sac", "ent_coef: auto_0", "ent_coef must be a number, 'auto', 'auto_X' (X > 0), got 'auto_0'"),
    ("sac", "optimize_memory_usage: true", "optimize_memory_usage must be false"),
    ("sac", "n_envs: 2\ntrain_freq: [1, episode]", "train_freq [N, episode] needs n_envs: 1"),
    ("sac", "use_sde: true", "use_sde with SAC needs policy_kwargs.clip_mean: 0"),
    ("sac", "n_epochs: 3", "'n_epochs' is not a hyperparameter of sac"),
]


@pytest.mark.parametrize("algo, body, what", FUZZ, ids=[f"{i}-{a}" for i, (a, _, _) in enumerate(FUZZ)])
def test_each_finding_is_a_one_line_error_naming_the_field(tmp_path, algo, body, what):
    assert what in refusal(algo, write(tmp_path, body))


def test_a_huge_file_and_an_alias_bomb_are_refused_before_parsing_them(tmp_path):
    big = write(tmp_path, "policy_kwargs: {net_arch: [" + ", ".join(["1"] * 1_000_000) + "]}")  # 3 MB
    assert refusal("ppo", big) == f"--hyperparams {big} is more than 1,000,000 bytes; at most 1,000,000 are read"
    bomb = tmp_path / "bomb.yml"  # the fuzz run's: "'<=' not supported between 'float' and 'list'"
    lines = ["a: &a [0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]"]
    lines += [f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]" for p, c in zip("abcdefgh", "bcdefghi")]
    bomb.write_text("\n".join(lines) + "\nUSVStackelberg-v0: {learning_rate: *i}\n")
    assert "uses 73 YAML aliases; at most 50 are allowed (alias 51 at 7:28)" in refusal("ppo", bomb)


def test_what_is_within_the_limits_loads_as_given(tmp_path):
    body = """n_envs: 256
n_timesteps: !!float 1e6
n_steps: 4096
batch_size: 65536
learning_rate: lin_1
gamma: 1
clip_range_vf: null
env_kwargs: {control_period: 10.0, obs_frame: body}
policy_kwargs: {net_arch: {pi: [4096, 4096], vf: [16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16, 16]}}"""
    hp = load_hyperparams("ppo", write(tmp_path, body))
    assert hp["n_timesteps"] == 1_000_000 and type(hp["n_timesteps"]) is int  # rl-zoo3's !!float 1e6
    assert hp["policy_kwargs"]["net_arch"]["pi"] == [4096, 4096] and hp["gamma"] == 1
    assert hp["env_kwargs"] == {"control_period": 10.0, "obs_frame": "body"}
    sac = """buffer_size: !!float 1e7
learning_starts: 0
train_freq: [1, episode]
gradient_steps: -1
ent_coef: auto_0.1
target_entropy: auto
use_sde: true
policy_kwargs: {clip_mean: 0, n_critics: 2, activation_fn: nn.Tanh}"""
    hp = load_hyperparams("sac", write(tmp_path, sac))
    assert hp["buffer_size"] == 10_000_000 and hp["train_freq"] == [1, "episode"] and hp["ent_coef"] == "auto_0.1"
    import torch

    from baselines.sb3 import build_model, wrap_env
    from usv_envs.sb3 import USVStackelbergSB3VecEnv

    kwargs = sb3_kwargs(hp)
    assert kwargs["policy_kwargs"]["activation_fn"] is torch.nn.Tanh and kwargs["train_freq"] == (1, "episode")
    env = wrap_env(USVStackelbergSB3VecEnv(1, "calm", control_period=0.5), {"normalize": False})
    model = build_model("sac", env, dict(hp, buffer_size=1000), seed=0)  # built (not trained): SB3 takes each value
    model._convert_train_freq()  # what SB3's learn() does first: YAML's list [1, episode] arrives as a tuple
    assert (model.train_freq.frequency, model.train_freq.unit.value) == (1, "episode") and model.ent_coef == "auto_0.1"
    only = r"^policy_kwargs.activation_fn must be one of \['ReLU', 'Tanh'\], got 'Module'$"
    with pytest.raises(ValueError, match=only):
        sb3_kwargs({"policy_kwargs": {"activation_fn": "nn.Module"}})  # a saved leader's config is checked too


@pytest.fixture
def no_training(monkeypatch):
    """The CLI's trainer replaced by a recorder: a refused file must never reach it (the command imports the
    trainer when it runs, so the library's is replaced)."""
    import stackelberg_irl.experiments.model_free as model_free

    calls = []
    monkeypatch.setattr(model_free, "train_model_free", lambda *a, **kw: calls.append((a, kw)))
    return calls


@pytest.mark.parametrize(
    "algo, body, what",
    [
        ("ppo", "n_steps: 0", "hyperparameter n_steps must be an integer in [1, 65,536], got 0"),
        ("ppo", "policy_kwargs: {activation_fn: {os: system}}", "hyperparameter policy_kwargs.activation_fn"),
        ("sac", "n_envs: 1000000", "hyperparameter n_envs must be an integer in [1, 256]"),
        ("ppo", "learning_rate: .inf", "hyperparameter learning_rate must be a number in (0, 1], got inf"),
        ("sac", "env_kwargs: {control_period: 100}", "hyperparameter env_kwargs.control_period"),
        ("ppo", "learnig_rate: 0.001", "'learnig_rate' is not a hyperparameter of ppo"),
    ],
)
def test_the_cli_refuses_a_file_in_one_line_before_training(tmp_path, capsys, no_training, algo, body, what):
    path = write(tmp_path, body)
    out = tmp_path / "o"
    assert main(["train", algo, "--hyperparams", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usv-stackelberg: error: {path}: ") and err.count("\n") == 1 and what in err
    assert no_training == [] and not out.exists()
    good = write(tmp_path, "n_envs: 2", name="good.yml")  # the same command with a valid file trains
    assert main(["train", algo, "--hyperparams", str(good), "--out", str(out)]) == 0
    assert len(no_training) == 1 and no_training[0][1]["hyperparams"]["n_envs"] == 2


# -- the property: a generated file loads within every bound, or is one line naming the file ------------

KNOWN = sorted({*schema.KEYS["ppo"], *schema.KEYS["sac"], "policy_kwargs", "normalize", "env_kwargs"})
NUMBERS = st.one_of(
    st.integers(-(2**70), 2**70),
    st.sampled_from([0, 1, 2, -1, 256, 257, 4096, 4097, 10**400, 2**63]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 1.0, 1e308, -0.0, 1e-300, 0.5, 10.0, 10.000001]),
)
STRINGS = st.one_of(
    st.text(max_size=12),
    st.sampled_from(["lin_0.5", "lin_inf", "lin_nan", "lin_2", "auto", "auto_0.1", "nn.ReLU", "nn.Tanh", "Module"]),
    st.sampled_from(["MlpPolicy", "1e-3", "dict(net_arch=[64, 64])", "[[[[1]]]]", "{'norm_obs': True}", "body"]),
)
LEAVES = st.one_of(st.none(), st.booleans(), NUMBERS, STRINGS)
KEYS = st.sampled_from(KNOWN) | st.text(max_size=6)
VALUES = st.recursive(
    LEAVES, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(KEYS, inner, max_size=3), max_leaves=8
)
PLAUSIBLE = st.one_of(  # values that some key takes: most entries then load, and their bounds are checked
    st.integers(1, 300),
    st.floats(0.001, 1.0),
    st.sampled_from(["lin_0.5", "auto", "nn.Tanh", "MlpPolicy", "body", "float32", True, False, None, [1, "step"]]),
)
VALUE = st.one_of(PLAUSIBLE, PLAUSIBLE, PLAUSIBLE, PLAUSIBLE, VALUES)
WIDTHS = st.one_of(st.integers(1, 256), st.integers(-5, 5000), st.sampled_from([True, 64.0, 2**70, "64"]))
ARCH = st.one_of(
    st.lists(st.integers(1, 256), max_size=4),
    st.lists(WIDTHS, max_size=20),
    st.dictionaries(st.sampled_from(["pi", "vf", "qf", "x"]), st.lists(WIDTHS, max_size=18), max_size=3),
    VALUES,
)
POLICY_KEYS = st.sampled_from([*schema.POLICY_KEYS["sac"], "ortho_init", "squash_output"])
ACTIVATION = st.sampled_from(["nn.ReLU", "nn.Tanh", "Tanh"]) | VALUE
PLAIN_POLICY = st.fixed_dictionaries({"net_arch": ARCH}, optional={"activation_fn": ACTIVATION, "log_std_init": VALUE})
POLICY = st.one_of(PLAIN_POLICY, PLAIN_POLICY, PLAIN_POLICY, st.dictionaries(POLICY_KEYS, VALUE, max_size=3), STRINGS)
PLAIN_ENV = st.fixed_dictionaries(
    {}, optional={"control_period": NUMBERS | PLAUSIBLE, "obs_frame": st.sampled_from(["world", "body"]) | VALUE}
)
ENV = st.one_of(PLAIN_ENV, PLAIN_ENV, PLAIN_ENV, VALUES)


def entries(algo: str):
    """The shipped entry for ``algo`` with up to three keys set (mostly its own, each value plausible or anything),
    its policy_kwargs and env_kwargs at times replaced: near-valid files, many of which load."""
    own = st.sampled_from(sorted(schema.KEYS[algo]))
    keys = st.one_of(own, own, own, own, own, own, st.sampled_from(KNOWN), st.text(max_size=6))
    return st.builds(
        lambda changes, pk, env: {
            **SHIPPED[algo],
            **changes,
            **({} if pk is None else {"policy_kwargs": pk}),
            **({} if env is None else {"env_kwargs": env}),
        },
        st.dictionaries(keys, VALUE, max_size=3),
        st.one_of(st.none(), st.none(), POLICY),
        st.one_of(st.none(), st.none(), ENV),
    )


SHIPPED = {algo: load_hyperparams(algo) for algo in ("ppo", "sac")}
CASES = st.sampled_from(["ppo", "sac"]).flatmap(lambda algo: st.tuples(st.just(algo), entries(algo)))


def within(lo, hi, x, *, closed=False) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and (lo <= x if closed else lo < x) and x <= hi


def assert_bounded(algo: str, hp: dict) -> None:
    """Every bounded field of a loaded entry is within its bound (stated here, not read from the schema)."""
    for key in ("n_envs", "n_timesteps", "n_steps", "batch_size", "buffer_size", "learning_starts", "n_epochs"):
        if key in hp:
            assert type(hp[key]) is int and hp[key] >= (0 if key == "learning_starts" else 1), (key, hp[key])
    assert hp.get("n_envs", 1) <= 256 and hp.get("n_timesteps", 1) <= 10**9 and hp.get("batch_size", 1) <= 65_536
    if algo == "ppo":
        assert hp.get("n_steps", 1) * hp.get("n_envs", 1) <= 1_048_576
    assert hp.get("buffer_size", 1) <= 10**7
    for key in ("gamma", "gae_lambda", "tau"):
        assert key not in hp or within(0, 1, hp[key]), (key, hp[key])
    for key in ("learning_rate", "clip_range"):
        value = hp.get(key, 0.5)
        value = float(value.removeprefix("lin_")) if isinstance(value, str) else value
        assert within(0, 1, value), (key, hp[key])
    period = (hp.get("env_kwargs") or {}).get("control_period", 1.0)
    assert within(0, 10, period) and math.isfinite(period)
    pk = hp.get("policy_kwargs", {})
    arch = pk.get("net_arch", [])
    for layers in arch.values() if isinstance(arch, dict) else [arch]:
        assert len(layers) <= 16 and all(type(w) is int and 1 <= w <= 4096 for w in layers), arch
    assert pk.get("activation_fn", "nn.ReLU") in ("nn.ReLU", "nn.Tanh", "ReLU", "Tanh")
    assert set(hp) <= set(KNOWN)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=CASES)
def test_a_generated_file_loads_within_its_bounds_or_is_one_named_line(tmp_path, case):
    algo, entry = case
    path = tmp_path / "hp.yml"
    path.write_text(yaml.safe_dump({"USVStackelberg-v0": entry}))
    try:
        hp = load_hyperparams(algo, path)
    except ValueError as err:
        assert "\n" not in str(err) and str(err).removeprefix("--hyperparams ").startswith(str(path)), str(err)
    else:
        assert_bounded(algo, hp)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(alphabet=st.sampled_from(list("USVStackelberg-v0: {}[],&*!|>-#'\"\n\t x1.e\x00")), max_size=80))
def test_generated_text_is_data_or_one_named_line(tmp_path, text):
    path = tmp_path / "hp.yml"
    path.write_text("USVStackelberg-v0:\n  " + text)
    try:
        assert_bounded("ppo", load_hyperparams("ppo", path))
    except ValueError as err:
        assert "\n" not in str(err) and str(err).removeprefix("--hyperparams ").startswith(str(path)), str(err)
