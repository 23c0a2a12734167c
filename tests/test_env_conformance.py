"""The envs against their ecosystems' conformance suites, and seeded rollouts bit for bit across APIs."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from envs_common import RANDOM, actions, gym_rollout
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

import usv_envs
from usv_envs import USVStackelbergEnv, USVStackelbergVectorEnv, load_scenario, parallel_env
from usv_envs.sb3 import USVStackelbergSB3VecEnv

pytestmark = pytest.mark.filterwarnings("ignore:.*(symmetric and normalized|infinity).*")


# ---------------------------------------------------------------- conformance
@pytest.mark.parametrize("agent", ["leader", "follower"])
@pytest.mark.parametrize("scenario", [*usv_envs.BUILTIN_SCENARIOS, "RANDOM"])
def test_gymnasium_check_env(scenario, agent):
    sc = RANDOM if scenario == "RANDOM" else scenario
    env = gym.make("USVStackelberg-v0", scenario=sc, agent=agent)
    check_env(env.unwrapped, skip_render_check=True)


def test_every_registered_id_passes_check_env():
    ids = sorted(k for k in gym.registry if k.startswith("USVStackelberg"))
    assert ids == ["USVStackelberg-v0", "USVStackelbergRL-v0"]
    for env_id in ids:
        assert gym.spec(env_id).max_episode_steps is None  # the env truncates at its scenario's horizon itself
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
    rl = gym.make("USVStackelbergRL-v0")
    assert rl.observation_space.dtype == np.float32 and rl.action_space == gym.spaces.Box(-1, 1, (3,), np.float32)
    assert rl.unwrapped.frame == 10
    assert gym.make("usv_envs:USVStackelberg-v0").unwrapped.frame == 1  # the module:id form


def test_gym_make_works_in_a_fresh_interpreter_without_imports():
    code = (
        "import gymnasium as gym, numpy as np\n"
        "env = gym.make('USVStackelberg-v0', scenario='calm', follower=lambda obs: np.zeros(3))\n"
        "obs, _ = env.reset(seed=0)\n"
        "assert env.spec.max_episode_steps is None and obs.shape == (14,)\n"
        "v = gym.make_vec('USVStackelberg-v0', num_envs=3, vectorization_mode='vector_entry_point')\n"
        "assert v.reset(seed=0)[0].shape == (3, 14)\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


@pytest.mark.parametrize("scenario", ["paper", "waves", RANDOM])
def test_pettingzoo_parallel_api_and_seed_tests(scenario):
    parallel_api_test(parallel_env(scenario), num_cycles=100)
    parallel_seed_test(lambda: parallel_env(scenario), num_cycles=50)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_stable_baselines3_check_env_and_vecenv():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(USVStackelbergEnv("waves"))
    sb3_check_env(USVStackelbergEnv("gusts", agent="follower"))
    venv = USVStackelbergSB3VecEnv(4, RANDOM)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(128)
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 3)


def test_seeded_rollouts_are_bit_identical_and_seeds_matter():
    a = gym_rollout(RANDOM, 3)
    b = gym_rollout(RANDOM, 3)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    c = gym_rollout(RANDOM, 4)
    assert not np.array_equal(a[0], c[0])


def test_pettingzoo_rollout_is_bit_identical():
    def run():
        env = parallel_env(RANDOM)
        obs, _ = env.reset(seed=11)
        seq = [obs["leader"]]
        for a in actions(40):
            obs, rew, *_ = env.step({"leader": a, "follower": -0.5 * a})
            seq.append(obs["leader"])
            seq.append(np.array([rew["leader"], rew["follower"]]))
        return np.concatenate(seq)

    assert np.array_equal(run(), run())


# ---------------------------------------------------------------- vector env
def test_vector_env_equals_single_envs_bitwise_through_autoreset():
    n, steps = 4, 75  # horizon 3 s / 0.05 s = 60 steps: every run resets once
    vec = gym.make_vec(
        "USVStackelberg-v0", num_envs=n, vectorization_mode="vector_entry_point", scenario=RANDOM, max_episode_steps=60
    )
    assert isinstance(vec.unwrapped, USVStackelbergVectorEnv)
    singles = [gym.make("USVStackelberg-v0", scenario=RANDOM, max_episode_steps=60) for _ in range(n)]
    obs_v, info_v = vec.reset(seed=100)
    obs_s = [e.reset(seed=100 + i)[0] for i, e in enumerate(singles)]
    assert np.array_equal(obs_v, np.array(obs_s))
    acts = actions(steps * n, seed=5).reshape(steps, n, 3)
    done = [False] * n
    for k in range(steps):
        obs_v, rew_v, term_v, trunc_v, info_v = vec.step(acts[k])
        for i, e in enumerate(singles):
            if done[i]:  # next-step autoreset: the vector env resets run i now, ignoring its action
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
                info = None
            else:
                o, r, te, tr, info = e.step(acts[k, i])
            done[i] = te or tr
            assert np.array_equal(obs_v[i], o), (k, i)
            assert rew_v[i] == r and term_v[i] == te and trunc_v[i] == tr
            if info is not None:
                assert np.array_equal(info_v["tau_env"][i], info["tau_env"])
    assert not any(done) and np.all(vec.unwrapped._b.steps == steps - 61)  # every run was reset once


def test_time_grid_beyond_its_cache_gives_the_same_numbers(monkeypatch):
    from usv_envs.timegrid import TimeGrid

    sc = load_scenario("paper")
    full = TimeGrid(sc.reference, [], sc.dt)
    monkeypatch.setattr(TimeGrid, "MAX_CACHED", 100)
    small = TimeGrid(sc.reference, [], sc.dt)
    assert small.columns.shape[1] == 100
    for k in (5, 99, 100, 3000):
        np.testing.assert_array_equal(small.batch(np.array([k])), full.batch(np.array([k])))
    ks = np.array([3, 150, 99, 4000])
    np.testing.assert_array_equal(small.batch(ks), full.batch(ks))


def test_follower_view_of_the_vector_env_without_a_leader():
    vec = USVStackelbergVectorEnv(3, "paper", agent="follower")
    vec.reset(seed=0)
    obs, rew, *_, info = vec.step(np.tile([1.0, 0.0, 0.0], (3, 1)))
    np.testing.assert_array_equal(info["tau"], 0.0)
    np.testing.assert_array_equal(info["tau_follower"][:, 0], 1.0)
    assert np.all(rew != 0)


def test_sb3_adapter_matches_vector_env():
    vec = USVStackelbergVectorEnv(3, RANDOM)
    sb3 = USVStackelbergSB3VecEnv(3, RANDOM)
    sb3.seed(9)
    o1 = sb3.reset()
    o2, _ = vec.reset(seed=9)
    assert np.array_equal(o1, o2)
    acts = actions(59 * 3).reshape(59, 3, 3)
    for a in acts:
        o1, r1, d1, infos = sb3.step(a)
        o2, r2, t2, tr2, _ = vec.step(a)
        assert np.array_equal(o1, o2) and np.allclose(r1, r2.astype(np.float32))
    o1, r1, d1, infos = sb3.step(acts[0])
    assert d1.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert infos[0]["terminal_observation"].shape == (14,)
    assert np.array_equal(o1[0], sb3.sim.observation(sb3.sim_state)[0])


def test_pettingzoo_spaces_are_cached_objects():
    env = parallel_env("paper")
    assert env.action_space("leader") is env.action_space("leader")
    assert env.action_space("follower").high.tolist() == [10.0, 10.0, 5.0]
    with pytest.raises(ValueError, match="agent must be one of"):
        env.observation_space("referee")


def test_pettingzoo_state_is_the_full_state():
    env = parallel_env("paper")
    env.reset(seed=0)
    env.step({"leader": np.ones(3), "follower": np.zeros(3)})
    s = env.state()
    assert s.shape == env.state_space.shape
    assert s[0] == pytest.approx(0.01)
    np.testing.assert_array_equal(s[1:7], [*env.sim_state.eta[0], *env.sim_state.nu[0]])


# ---------------------------------------------------------------- PettingZoo AEC, vector-env gaps, reset options
def test_the_aec_env_passes_pettingzoo_api_test_and_plays_the_parallel_game():
    from pettingzoo.test import api_test

    api_test(usv_envs.env("calm"), num_cycles=30)
    aec, par = usv_envs.env("paper"), parallel_env("paper")
    aec.reset(seed=4)
    obs_p, _ = par.reset(seed=4)
    acts = actions(20, seed=1)
    for a in acts:  # the leader acts, then the follower; the step happens once both have
        for agent in aec.agent_iter(2):
            aec.step(a if agent == "leader" else 0.5 * a)
        obs_p, rew_p, *_ = par.step({"leader": a, "follower": 0.5 * a})
        np.testing.assert_array_equal(aec.observe("leader"), obs_p["leader"])
        assert aec.rewards["leader"] == rew_p["leader"]
