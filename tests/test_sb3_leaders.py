"""PPO and SAC leaders: tiny training runs, safe persistence, the followers, the CLI."""

import json

import numpy as np
import pytest

from baselines.sb3 import (
    SB3Leader,
    VecRescaleAction,
    load_hyperparams,
    train_sb3,
)
from stackelberg_irl.cli import main
from stackelberg_irl.experiments import make_controller
from stackelberg_irl.experiments.model_free import lq_worst_case_follower, train_model_free
from stackelberg_irl.lq import solve_lq_game, velocity_error_linearization
from usv_envs import load_scenario
from usv_envs.rollout import rollout, tracking_metrics
from usv_envs.sb3 import USVStackelbergSB3VecEnv

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::DeprecationWarning")


def tiny(algo):
    hp = load_hyperparams(algo)
    if algo == "ppo":
        hp.update(n_envs=2, n_steps=64, batch_size=64, n_epochs=1)
    else:
        hp.update(learning_starts=50, batch_size=32, buffer_size=1000)
    return hp


@pytest.mark.parametrize(
    "algo, steps, sde",
    [("ppo", 256, False), ("sac", 120, False), ("ppo", 128, True), ("sac", 60, True)],  # sde: gSDE exploration
)
def test_tiny_training_gives_a_loadable_leader_that_acts_the_same(tmp_path, algo, steps, sde):
    hp = {**tiny(algo), "use_sde": True} if sde else tiny(algo)  # a gSDE leader's state dict has other shapes
    if sde and algo == "sac":
        hp["policy_kwargs"] = {**hp.get("policy_kwargs", {}), "clip_mean": 0.0}
    leader = train_sb3(algo, "paper", seed=0, steps=steps, out=tmp_path / algo, hyperparams=hp)
    again = SB3Leader.load(tmp_path / algo / "model")
    obs = np.random.default_rng(0).normal(size=(5, 14))
    np.testing.assert_array_equal(leader.policy(obs), again.policy(obs))
    a = again.act(obs[0], {})
    # one observation = the first row of the batch, to float32 precision (torch's float32 matmul kernels
    # depend on the batch size, so the last bits may differ)
    np.testing.assert_allclose(a, again.policy(obs)[0], rtol=1e-5, atol=1e-6)
    meta = json.loads((tmp_path / algo / "model" / "config.json").read_text())
    assert meta["algo"] == algo and meta["steps"] == steps and "stable_baselines3" in meta["versions"]
    assert meta["hyperparams"] == hp  # as given (SB3 adds keys to policy_kwargs in place)
    traj = rollout(again, "paper", seed=0, max_steps=200)
    m = tracking_metrics(traj)
    assert np.isfinite(m["rmse_position"])
    assert list((tmp_path / algo / "tensorboard").rglob("events.out.tfevents.*"))


def test_a_body_frame_leader_maps_the_raw_observation_itself(tmp_path):
    # env_kwargs obs_frame: body trains on body_frame_observation; the loaded leader (and its rl-zoo3 export)
    # is given the raw observation, as every controller is, and acts as SB3 does on the body-frame one
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from usv_envs.tracking import body_frame_observation

    hp = tiny("ppo")
    hp["env_kwargs"] = {**hp["env_kwargs"], "obs_frame": "body"}
    train_sb3("ppo", "calm", seed=0, steps=256, out=tmp_path / "run", hyperparams=hp)
    leader = SB3Leader.load(tmp_path / "run" / "model")
    assert leader.policy.obs_frame == "body"
    run = tmp_path / "run" / "zoo" / "ppo" / "USVStackelberg-v0_1"
    model = PPO.load(run / "USVStackelberg-v0.zip", device="cpu")
    import yaml

    exported = yaml.safe_load((run / "USVStackelberg-v0" / "args.yml").read_text())["env_kwargs"]
    assert exported["obs_frame"] == "body"  # what rl_zoo3.enjoy builds its env with
    venv = DummyVecEnv([lambda: gym.make("USVStackelberg-v0", **exported)])
    stats = VecNormalize.load(str(run / "USVStackelberg-v0" / "vecnormalize.pkl"), venv)
    body = venv.reset()
    raw = venv.envs[0].unwrapped.sim.observation(venv.envs[0].unwrapped.sim_state)
    np.testing.assert_array_equal(body[0], body_frame_observation(raw))
    ours = leader.act(raw) / np.array([20.0, 20.0, 10.0])
    theirs = model.predict(stats.normalize_obs(body), deterministic=True)[0][0]
    np.testing.assert_allclose(ours, np.clip(theirs, -1, 1), atol=1e-5)
    # fed the body-frame observation instead, it would act differently: the map is not a no-op here
    assert not np.allclose(leader.act(body_frame_observation(raw)), leader.act(raw))


def test_same_seed_same_policy(tmp_path):
    a = train_sb3("ppo", "paper", seed=3, steps=128, out=tmp_path / "a", hyperparams=tiny("ppo"))
    b = train_sb3("ppo", "paper", seed=3, steps=128, out=tmp_path / "b", hyperparams=tiny("ppo"))
    obs = np.random.default_rng(1).normal(size=(4, 14))
    np.testing.assert_array_equal(a.policy(obs), b.policy(obs))


@pytest.mark.parametrize("follower", ["fixed", "adversarial"])
def test_training_followers_run(tmp_path, follower):
    hp = dict(tiny("ppo"), adversarial_rounds=2)
    leader = train_model_free("ppo", "paper", seed=0, steps=256, out=tmp_path, follower=follower, hyperparams=hp)
    assert json.loads((tmp_path / "model" / "config.json").read_text())["follower"] == follower
    assert leader.act(np.zeros(14)).shape == (3,)


def test_rescale_wrapper_maps_the_unit_box_to_physical_limits():
    venv = VecRescaleAction(USVStackelbergSB3VecEnv(2, "paper"))
    venv.seed(0)
    venv.reset()
    venv.step(np.array([[-1.0, 1.0, 0.0], [1.0, -1.0, 0.5]]))
    np.testing.assert_allclose(venv.venv.sim_state.tau[:, 0], [-20.0, 20.0])
    np.testing.assert_allclose(venv.venv.sim_state.tau[:, 2], [0.0, 5.0])
    assert venv.action_space.low.tolist() == [-1.0] * 3


def test_fixed_follower_is_the_lq_worst_case_within_its_limits():
    sc = load_scenario("paper")
    A, B = velocity_error_linearization(sc.nominal)
    Kw = solve_lq_game(A, B, sc.Q, sc.R, sc.G).K_follower
    f = lq_worst_case_follower(sc)
    obs = np.zeros(14)
    obs[3:6] = [0.01, -0.02, 0.005]
    np.testing.assert_allclose(f(obs), Kw @ obs[3:6])
    obs[3:6] = [10.0, 10.0, 10.0]  # far outside: every component saturates with the sign of the linear law
    np.testing.assert_array_equal(f(obs), np.sign(Kw @ obs[3:6]) * np.array(sc.follower_limits))


def test_reward_scale_multiplies_the_training_reward_and_is_checked(tmp_path):
    # the hyperparameter reward_scale: the agent learns from scale * (-r2 dt); VecMonitor's episode return
    # below it stays the physical one; anything but a positive number is refused before training
    from baselines.sb3 import VecScaleReward, wrap_env

    def run(hp):
        venv = USVStackelbergSB3VecEnv(2, "paper", max_episode_steps=5)
        venv.seed(3)
        env = wrap_env(venv, hp)
        env.reset()
        total, infos = np.zeros(2), []
        for _ in range(5):
            _, reward, _, infos = env.step(np.full((2, 3), 0.3, dtype=np.float32))
            total += reward
        return env, total, [i["episode"]["r"] for i in infos]

    plain, r1, ep1 = run({"normalize": False})
    scaled, r2, ep2 = run({"normalize": False, "reward_scale": 0.01})
    assert isinstance(scaled, VecScaleReward) and not isinstance(plain, VecScaleReward)
    np.testing.assert_allclose(r2, 0.01 * r1, rtol=1e-6)
    np.testing.assert_allclose(ep2, ep1, rtol=1e-6)  # the logged return is physical
    assert np.all(r1 < 0)
    for bad in (0, -1.0, True, "x", float("nan")):
        with pytest.raises(ValueError, match="hyperparameter reward_scale must be"):
            train_sb3("sac", "paper", steps=8, out=tmp_path / "x", hyperparams=dict(tiny("sac"), reward_scale=bad))
    with pytest.raises(ValueError, match="reward_scale has no effect with normalize's norm_reward"):
        wrap_env(USVStackelbergSB3VecEnv(1, "paper"), {"reward_scale": 0.1})  # normalize defaults to true
    # a scale of 1 adds no wrapper (so it may stand beside norm_reward): VecNormalize sits on VecMonitor itself
    assert type(wrap_env(USVStackelbergSB3VecEnv(1, "paper"), {"reward_scale": 1.0}).venv).__name__ == "VecMonitor"
    f = tmp_path / "hp.yml"
    f.write_text("USVStackelberg-v0: {n_envs: 1, reward_scale: -2}\n")
    with pytest.raises(ValueError, match="hp.yml: hyperparameter reward_scale must be a positive number, got -2"):
        load_hyperparams("sac", f)


def test_bad_hyperparameters_and_folders_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="^hyperparams: .learnig_rate. is not a hyperparameter of ppo"):
        train_sb3("ppo", "paper", steps=64, out=tmp_path / "x", hyperparams=dict(tiny("ppo"), learnig_rate=1e-3))
    with pytest.raises(ValueError, match="algorithm must be one of"):
        load_hyperparams("dqn")
    bad = tmp_path / "hp.yml"
    bad.write_text("CartPole-v1: {n_envs: 1}\n")
    with pytest.raises(ValueError, match="USVStackelberg-v0"):
        load_hyperparams("ppo", bad)
    with pytest.raises(ValueError, match="no config.json"):
        SB3Leader.load(tmp_path)
    (tmp_path / "f").mkdir()
    (tmp_path / "f" / "config.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="not a usv-stackelberg/sb3-leader folder"):
        SB3Leader.load(tmp_path / "f")
    with pytest.raises(ValueError, match="hyperparameter normalize must be"):
        train_sb3("ppo", "paper", steps=64, out=tmp_path / "y", hyperparams=dict(tiny("ppo"), normalize="yes"))
    own = dict(load_scenario("paper").config, horizon=5.0)  # not a built-in: nothing ships for it
    with pytest.raises(ValueError, match="needs --model"):
        make_controller("sac", own)


@pytest.mark.parametrize(
    "normalize, saved_stats",
    [
        (False, False),
        ({"norm_obs": True, "norm_reward": False}, True),
        ({"norm_obs": False, "norm_reward": True}, False),
    ],
)
def test_normalize_options_and_episode_logs(tmp_path, normalize, saved_stats):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    short = dict(load_scenario("paper").config, horizon=1.0)  # 10 agent steps an episode at 0.1 s
    train_sb3("ppo", short, steps=64, out=tmp_path, hyperparams=dict(tiny("ppo"), normalize=normalize))
    with np.load(tmp_path / "model" / "normalization.npz") as z:
        assert ("mean" in z.files) == saved_stats  # observation statistics only where observations were scaled
    run = next((tmp_path / "tensorboard").iterdir())
    ea = EventAccumulator(str(run))
    ea.Reload()
    lengths = [e.value for e in ea.Scalars("rollout/ep_len_mean")]  # VecMonitor's episode statistics
    assert lengths and all(v == 10 for v in lengths)


def test_cli_train_and_evaluate_ppo(tmp_path, capsys):
    hp = tmp_path / "ppo.yml"
    import yaml

    hp.write_text(yaml.safe_dump({"USVStackelberg-v0": tiny("ppo")}))
    out = tmp_path / "run"
    assert main(["train", "ppo", "--steps", "128", "--hyperparams", str(hp), "--out", str(out)]) == 0
    res = tmp_path / "eval.json"
    argv = ["evaluate", "--controller", "ppo", "--model", str(out / "model"), "--seeds", "0", "--json", str(res)]
    assert main(argv) == 0
    assert json.loads(res.read_text())["controller"] == "ppo"
    assert main(["evaluate", "--controller", "sac", "--model", str(out / "model")]) == 2
    assert "holds a ppo leader" in capsys.readouterr().err


def test_the_control_period_is_an_env_option_in_env_kwargs():
    # the frame skip lives where rl-zoo3 puts env options (env_kwargs), and reaches the training env
    from baselines.sb3 import env_options
    from usv_envs.sb3 import USVStackelbergSB3VecEnv

    for name in ("ppo", "sac"):
        hp = load_hyperparams(name)
        assert "control_period" not in hp and env_options(hp) == {"control_period": hp["env_kwargs"]["control_period"]}
        env = USVStackelbergSB3VecEnv(1, "calm", **env_options(hp))
        assert env._b.frame == round(hp["env_kwargs"]["control_period"] / 0.01)
    with pytest.raises(ValueError, match="control_period moved to env_kwargs"):
        env_options({"control_period": 0.1})
    with pytest.raises(ValueError, match="env_kwargs must be a mapping with keys among"):
        env_options({"env_kwargs": {"scenario": "calm"}})
    with pytest.raises(ValueError, match="hyperparameter env_kwargs.obs_frame must be one of"):
        env_options({"env_kwargs": {"obs_frame": "earth"}})
    with pytest.raises(ValueError, match="normalize_actions must be true"):
        env_options({"env_kwargs": {"normalize_actions": False}})


@pytest.mark.slow
def test_rl_zoo3_trains_the_shipped_hyperparameters_unmodified(tmp_path):
    # genuine rl-zoo3 interchange: its own trainer reads baselines/hyperparams/ppo.yml as it is (the
    # frame skip and action normalization are env_kwargs) and writes an SB3 zip that PPO.load reads
    import subprocess
    import sys
    from importlib import resources

    from stable_baselines3 import PPO

    conf = str(resources.files("baselines").joinpath("hyperparams", "ppo.yml"))
    zoo_args = ["-conf", conf, "-f", str(tmp_path), "--seed", "0"]
    cmd = [sys.executable, "-m", "rl_zoo3.train", *"--algo ppo --env USVStackelberg-v0 -n 2000".split(), *zoo_args]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "env_kwargs={'control_period': 0.1, 'normalize_actions': True}" in out.stdout
    model = PPO.load(tmp_path / "ppo" / "USVStackelberg-v0_1" / "USVStackelberg-v0.zip", device="cpu")
    assert model.observation_space.shape == (14,) and model.action_space.high.tolist() == [1.0, 1.0, 1.0]


ZOO_ENTRY = """
USVStackelberg-v0:
  n_envs: 2
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: lin_3e-4
  clip_range: lin_0.2
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  env_kwargs: {control_period: 0.1}
  policy_kwargs: "dict(log_std_init=-2, ortho_init=False, activation_fn=nn.ReLU, net_arch=dict(pi=[32], vf=[32]))"
"""


def test_real_rl_zoo3_entries_train(tmp_path):
    # rl-zoo3's forms: schedules, normalize and policy_kwargs as Python-literal strings (parsed, never eval'ed)
    import torch

    from baselines.sb3 import build_model, wrap_env
    from usv_envs.sb3 import USVStackelbergSB3VecEnv

    path = tmp_path / "zoo.yml"
    path.write_text(ZOO_ENTRY)
    hp = load_hyperparams("ppo", path)
    assert hp["normalize"] == {"norm_obs": True, "norm_reward": False}
    pk = hp["policy_kwargs"]
    assert pk["activation_fn"] == "nn.ReLU" and pk["net_arch"] == {"pi": [32], "vf": [32]}
    env = wrap_env(USVStackelbergSB3VecEnv(2, "calm", control_period=0.1), hp)
    model = build_model("ppo", env, hp, seed=0)
    assert model.lr_schedule(1.0) == pytest.approx(3e-4) and model.lr_schedule(0.5) == pytest.approx(1.5e-4)
    assert model.clip_range(0.25) == pytest.approx(0.05)
    assert any(isinstance(m, torch.nn.ReLU) for m in model.policy.mlp_extractor.policy_net)
    out = tmp_path / "run"
    argv = ["train", "ppo", "--scenario", "calm", "--steps", "128", "--hyperparams", str(path), "--out", str(out)]
    assert main(argv) == 0
    leader = make_controller("ppo", "calm", out / "model")  # the saved config rebuilds the ReLU policy
    assert leader.act(np.zeros(14)).shape == (3,)


@pytest.mark.parametrize(
    "line, match",
    [
        ("  policy_kwargs: \"__import__('os').system('true')\"", "never eval'ed"),
        ('  policy_kwargs: "dict(activation_fn=nn.Softplus)"', "is not a literal or nn."),
        ("  learning_rate: cos_3e-4", "linear schedule 'lin_X'"),
        ("  env_wrapper: gymnasium.wrappers.TimeLimit", "env_wrapper is not supported"),
        ("  normalize: \"{'norm_obs': True, 'gamma': 0.9}\"", "hyperparameter normalize must be"),
    ],
)
def test_rl_zoo3_entries_train_sb3_cannot_honour_are_named(tmp_path, line, match, capsys):
    path = tmp_path / "bad.yml"
    path.write_text("USVStackelberg-v0:\n  n_timesteps: 100\n" + line + "\n")
    argv = ["train", "ppo", "--scenario", "calm", "--steps", "64", "--hyperparams", str(path), "--out"]
    assert main([*argv, str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and "\n" not in err


@pytest.mark.slow
def test_training_exports_what_sb3_and_rl_zoo3_tools_read(tmp_path, capsys):
    # beside the unpickle-free model/, train writes rl-zoo3's layout: the zip PPO.load reads (acting like the
    # project's own loader, to float32 precision), VecNormalize statistics, and what rl_zoo3.enjoy plays
    import subprocess
    import sys

    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from baselines.sb3 import SB3Leader

    out = tmp_path / "run"
    assert main(["train", "ppo", "--scenario", "calm", "--steps", "256", "--out", str(out)]) == 0
    said = capsys.readouterr().out  # what it wrote, every part of it
    assert all(str(out / part) in said for part in ("model", "zoo", "tensorboard", "checkpoints/last"))
    run = out / "zoo" / "ppo" / "USVStackelberg-v0_1"
    model = PPO.load(run / "USVStackelberg-v0.zip", device="cpu")
    venv = DummyVecEnv(
        [lambda: gym.make("USVStackelberg-v0", scenario="calm", control_period=0.1, normalize_actions=True)]
    )
    stats = VecNormalize.load(str(run / "USVStackelberg-v0" / "vecnormalize.pkl"), venv)
    obs = venv.reset()
    ours = SB3Leader.load(out / "model").act(obs[0]) / np.array([20.0, 20.0, 10.0])
    theirs = model.predict(stats.normalize_obs(obs), deterministic=True)[0][0]
    np.testing.assert_allclose(ours, np.clip(theirs, -1, 1), atol=1e-5)
    enjoy_args = ["-f", str(out / "zoo"), *"--exp-id 1 -n 20 --no-render".split()]
    cmd = [sys.executable, "-m", "rl_zoo3.enjoy", *"--algo ppo --env USVStackelberg-v0".split(), *enjoy_args]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_training_state_round_trips_and_resume_continues(tmp_path, algo, capsys):
    # what --resume restores is what was saved: policy weights, optimizer states (SAC: entropy coefficient),
    # VecNormalize statistics, the step count; a resumed run goes on to the total; a mismatch is refused
    import torch

    from baselines.sb3 import build_model, load_training_state, save_training_state, wrap_env
    from usv_envs.sb3 import USVStackelbergSB3VecEnv

    hp = load_hyperparams(algo)
    hp.update(n_envs=1, learning_starts=50) if algo == "sac" else hp.update(n_envs=2, n_steps=32, batch_size=64)
    hp["normalize"] = True

    def fresh():
        env = wrap_env(USVStackelbergSB3VecEnv(hp["n_envs"], "calm", control_period=0.5), hp)
        return build_model(algo, env, hp, seed=0), env

    model, env = fresh()
    model.learn(128)
    identity = {"algo": algo, "seed": 0}
    save_training_state(tmp_path / "state", model, env, identity, [(64, 1.5)])
    other, other_env = fresh()
    assert load_training_state(tmp_path / "state", other, other_env, identity) == [[64, 1.5]]
    for (k, a), (_, b) in zip(model.policy.state_dict().items(), other.policy.state_dict().items()):
        assert torch.equal(a, b), k
    opt = model.policy.optimizer if algo == "ppo" else model.critic.optimizer
    opt2 = other.policy.optimizer if algo == "ppo" else other.critic.optimizer
    s1, s2 = opt.state_dict()["state"], opt2.state_dict()["state"]
    assert s1.keys() == s2.keys() and all(torch.equal(s1[i]["exp_avg"], s2[i]["exp_avg"]) for i in s1)
    np.testing.assert_array_equal(env.obs_rms.mean, other_env.obs_rms.mean)
    assert other.num_timesteps == model.num_timesteps
    with pytest.raises(ValueError, match="another seed"):
        load_training_state(tmp_path / "state", other, other_env, {"algo": algo, "seed": 1})
    (tmp_path / "state" / "policy.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="policy.pt: checksum mismatch"):
        load_training_state(tmp_path / "state", other, other_env, identity)
    # end to end through the CLI
    out = tmp_path / "run"
    steps = {"ppo": ("4096", "8192"), "sac": ("300", "600")}[algo]
    assert main(["train", algo, "--scenario", "calm", "--steps", steps[0], "--out", str(out)]) == 0
    last = out / "checkpoints" / "last"
    assert json.loads((last / "state.json").read_text())["num_timesteps"] >= int(steps[0])
    resume = ["--out", str(out), "--resume", str(last)]
    assert main(["train", algo, "--scenario", "calm", "--steps", steps[1], *resume]) == 0
    assert json.loads((last / "state.json").read_text())["num_timesteps"] >= int(steps[1])
    capsys.readouterr()
    assert main(["train", algo, "--scenario", "paper", "--steps", steps[1], *resume]) == 2
    assert "another scenario" in capsys.readouterr().err


@pytest.mark.parametrize("algo, follower", [("ppo", "none"), ("sac", "none"), ("ppo", "adversarial")])
def test_training_envs_start_on_training_seeds_not_evaluation_seeds(tmp_path, monkeypatch, algo, follower):
    # SB3 seeds the env with the model's seed when it builds the model (env i then starts on episode seed + i,
    # an evaluation seed); the training envs must start on usv_envs.seeds.training_seed(seed, i)
    from baselines.sb3 import ADVERSARY_ENVS
    from stackelberg_irl.experiments.model_free import train_model_free
    from usv_envs.seeds import training_seed

    seen = []
    real = USVStackelbergSB3VecEnv.reset

    def spy(self):
        seen.append((self._b.agent, list(self._seeds)))
        return real(self)

    monkeypatch.setattr(USVStackelbergSB3VecEnv, "reset", spy)
    hp = dict(tiny(algo), adversarial_rounds=2) if follower == "adversarial" else tiny(algo)
    steps = {"ppo": 256, "sac": 120}[algo]
    train_model_free(algo, "paper", seed=2, steps=steps, out=tmp_path, follower=follower, hyperparams=hp)
    first = {}
    for agent, seeds in seen:
        first.setdefault(agent, seeds)  # the first reset of each player's training envs
    n = hp.get("n_envs", 1)
    assert first["leader"] == [training_seed(2, i) for i in range(n)]
    if follower == "adversarial":
        assert first["follower"] == [training_seed(2, ADVERSARY_ENVS + i) for i in range(n)]
