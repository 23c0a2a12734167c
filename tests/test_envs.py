"""Environments: conformance suites, determinism, vector == single, bad input, physics through the env."""

import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

import usv_envs
from usv_envs import USVStackelbergEnv, USVStackelbergVectorEnv, load_scenario, parallel_env
from usv_envs.sb3 import USVStackelbergSB3VecEnv

pytestmark = pytest.mark.filterwarnings("ignore:.*(symmetric and normalized|infinity).*")

# every kind of randomness at once, and a short horizon so episodes end inside the tests
RANDOM = {
    "name": "random",
    "vessel": {"damping": "paper"},
    "nominal": {"damping": "none"},
    "integrator": {"method": "rk4", "dt": 0.05},
    "horizon": 3.0,
    "initial": {
        "eta": [-1.0, -1.0, 0.0],
        "nu": [0.3, 0.0, 0.0],
    },
    "randomize": {"eta": [0.5, 0.5, 0.2], "nu": [0.1, 0.0, 0.0], "time_offset": 2.0, "disturbance_scale": 0.3},
    "reference": {"type": "circle", "radius": 4.0, "speed": 0.3},
    "disturbances": [
        {"type": "sinusoid", "amplitude": [-2.0, 1.0, -0.5], "omega": 1.0},
        {"type": "waves", "hs": 0.03, "tp": 1.2, "direction": 0.5, "components": 20},
        {"type": "gusts", "mean": [0.5, 0.0, 0.0], "intensity": [1.0, 1.0, 0.2], "time_constant": 2.0},
        {"type": "current", "speed": 0.1, "direction": 1.0, "speed_sigma": 0.02, "time_constant": 5.0},
    ],
    "max_position_error": 50.0,
}


def actions(n, seed=0, scale=(8.0, 8.0, 3.0)):
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, 3)) * np.array(scale)


# ---------------------------------------------------------------- conformance
@pytest.mark.parametrize("agent", ["leader", "follower"])
@pytest.mark.parametrize("scenario", [*usv_envs.BUILTIN_SCENARIOS, "RANDOM"])
def test_gymnasium_check_env(scenario, agent):
    sc = RANDOM if scenario == "RANDOM" else scenario
    env = gym.make("USVStackelberg-v0", scenario=sc, agent=agent)
    check_env(env.unwrapped, skip_render_check=True)


def test_every_registered_id_passes_check_env():
    ids = [k for k in gym.registry if k.startswith("USVStackelberg")]
    assert ids == ["USVStackelberg-v0"]
    for env_id in ids:
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)


def test_gym_make_works_in_a_fresh_interpreter_without_imports():
    code = (
        "import gymnasium as gym, numpy as np\n"
        "env = gym.make('USVStackelberg-v0', scenario='calm', follower=lambda obs: np.zeros(3))\n"
        "obs, _ = env.reset(seed=0)\n"
        "assert env.spec.max_episode_steps == 10000 and obs.shape == (14,)\n"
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


# ---------------------------------------------------------------- determinism
def _gym_rollout(scenario, seed, n=60, agent="leader"):
    env = gym.make("USVStackelberg-v0", scenario=scenario, agent=agent)
    obs, info = env.reset(seed=seed)
    obs_list, rewards, envs = [obs], [], []
    for a in actions(n, seed=7):
        obs, r, term, trunc, info = env.step(a)
        obs_list.append(obs)
        rewards.append(r)
        envs.append(info["tau_env"])
        if term or trunc:
            break
    return np.array(obs_list), np.array(rewards), np.array(envs)


def test_seeded_rollouts_are_bit_identical_and_seeds_matter():
    a = _gym_rollout(RANDOM, 3)
    b = _gym_rollout(RANDOM, 3)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    c = _gym_rollout(RANDOM, 4)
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


# ---------------------------------------------------------------- physics through the env
def test_rewards_are_the_negated_costs_times_dt():
    sc = load_scenario("paper")
    env = parallel_env(sc)
    obs, _ = env.reset(seed=0)
    a_l, a_f = np.array([3.0, -2.0, 1.0]), np.array([1.0, 0.5, -0.5])
    theta = obs["leader"][3:6]
    _, rew, _, _, info = env.step({"leader": a_l, "follower": a_f})
    r1 = a_f @ sc.G @ a_f + a_l @ sc.R @ a_f - theta @ sc.Q @ theta
    r2 = theta @ sc.Q @ theta + a_l @ sc.R @ a_l
    assert rew["follower"] == pytest.approx(-r1 * sc.dt, rel=1e-12)
    assert rew["leader"] == pytest.approx(-r2 * sc.dt, rel=1e-12)
    assert info["leader"]["r1"] == pytest.approx(r1) and info["leader"]["r2"] == pytest.approx(r2)


def test_pi_term_is_added_to_the_leaders_cost_only():
    env = parallel_env("calm", pi_term=lambda theta, u, w: 2.5)
    env0 = parallel_env("calm")
    a = {"leader": np.ones(3), "follower": np.ones(3)}
    env.reset(seed=0), env0.reset(seed=0)
    r, r0 = env.step(a)[1], env0.step(a)[1]
    assert r["leader"] == pytest.approx(r0["leader"] - 2.5 * 0.01)
    assert r["follower"] == r0["follower"]


def test_follower_enters_through_the_same_input_gain_as_the_leader():
    f = np.array([2.0, -1.0, 0.5])
    e1, e2 = parallel_env("paper"), parallel_env("paper")
    e1.reset(seed=0), e2.reset(seed=0)
    for _ in range(50):
        o1 = e1.step({"leader": f, "follower": np.zeros(3)})[0]
        o2 = e2.step({"leader": np.zeros(3), "follower": f})[0]
    np.testing.assert_allclose(o1["leader"], o2["leader"], rtol=0, atol=1e-12)


def test_info_disturbance_is_what_entered_the_dynamics():
    # replay: a plant without scenario disturbances, driven by leader + the reported tau_env,
    # follows the same trajectory
    sc = dict(RANDOM, disturbances=[d for d in RANDOM["disturbances"] if d["type"] != "current"])
    quiet = dict(sc, disturbances=[])
    e1, e2 = parallel_env(sc), parallel_env(quiet)
    e1.reset(seed=1)
    e2.reset(seed=1)
    s1 = e1.sim_state
    e2.sim_state = e2.sim.with_vessel(e2.sim_state, eta=s1.eta, nu=s1.nu)  # same (spread) initial state
    for a in actions(50):
        _, _, _, _, info = e1.step({"leader": a, "follower": np.zeros(3)})
        tau_env = info["leader"]["tau_env"]
        assert np.any(tau_env != 0)
        e2.step({"leader": a, "follower": tau_env})  # follower limits are wide enough here
        assert not e2.sim_state.follower_saturated.any()
        x1, x2 = (np.concatenate([e.sim_state.eta, e.sim_state.nu], axis=1) for e in (e1, e2))
        np.testing.assert_allclose(x1, x2, rtol=0, atol=1e-12)


def test_tracking_error_dynamics_hold_along_a_trajectory():
    # e_dot = -Gamma1 e + J(psi) theta (method.md section 2), central differences of the env's e
    sc = load_scenario("paper")
    env = USVStackelbergEnv(sc)
    obs, info = env.reset(seed=0)
    es, rhs = [info["e"]], []
    G = sc.gamma1
    for a in actions(300, scale=(5, 5, 2)):
        psi = info["eta"][2]
        J = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
        rhs.append(-G @ info["e"] + J @ info["theta"])
        obs, _, _, _, info = env.step(a * 0 + np.array([3.0, 1.0, 0.2]))
        es.append(info["e"])
    es = np.array(es)
    fd = (es[2:] - es[:-2]) / (2 * sc.dt)
    np.testing.assert_allclose(fd, np.array(rhs[1:]), atol=2e-3)


def test_virtual_control_derivative_matches_finite_differences():
    sc = load_scenario("paper")
    env = USVStackelbergEnv(sc)
    obs, info = env.reset(seed=0)
    nud, nud_dot = [], []
    for _ in range(200):
        ref = (*info["eta_ref"], *info["eta_ref_dot"], *info["eta_ref_ddot"])
        nud.append(info["nu"] - info["theta"])
        nud_dot.append(usv_envs.virtual_control_derivative(info["eta"], info["nu"], ref, sc.gamma1))
        obs, _, _, _, info = env.step(np.array([3.0, 1.0, 0.2]))
    nud = np.array(nud)
    fd = (nud[2:] - nud[:-2]) / (2 * sc.dt)
    np.testing.assert_allclose(fd, np.array(nud_dot[1:-1]), atol=5e-3)


def test_leader_saturation_is_physical_and_reported():
    env = USVStackelbergEnv("paper")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([100.0, -5.0, -30.0]))
    assert info["leader_saturated"].tolist() == [True, False, True]
    np.testing.assert_array_equal(info["tau"], [20.0, -5.0, -10.0])
    env = USVStackelbergEnv("paper", agent="follower")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 11.0, 0.0]))
    assert info["follower_saturated"].tolist() == [False, True, False]


def test_divergence_terminates_with_a_flag():
    env = gym.make("USVStackelberg-v0", scenario=dict(RANDOM, max_position_error=1.0))
    env.reset(seed=0)
    for _ in range(500):
        _, _, term, trunc, info = env.step(np.array([20.0, 20.0, 0.0]))
        if term or trunc:
            break
    assert term and info["diverged"] and np.hypot(*info["e"][:2]) > 1.0
    env = USVStackelbergEnv("calm")
    env.reset(seed=0)
    nu = env.sim_state.nu.copy()
    nu[0, 0] = np.nan
    env.sim_state = env.sim.with_vessel(env.sim_state, nu=nu)
    _, _, term, _, info = env.step(np.zeros(3))
    assert term and info["diverged"]


def test_time_limit_follows_the_scenario_with_make():
    assert gym.make("USVStackelberg-v0").spec.max_episode_steps == 10_000
    env = usv_envs.make(RANDOM)
    assert env.spec.max_episode_steps == 60
    env.reset(seed=0)
    for _ in range(60):
        _, _, term, trunc, info = env.step(np.zeros(3))
    assert trunc and not term and info["t"] == pytest.approx(3.0)


def test_other_player_is_pluggable():
    calls = []

    class Follower:
        def reset(self):
            calls.append("reset")

        def act(self, obs, info):
            return np.array([1.0, 0.0, 0.0])

    env = USVStackelbergEnv("paper", follower=Follower())
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(3))
    assert calls == ["reset"] and info["tau_follower"].tolist() == [1.0, 0.0, 0.0]
    env = USVStackelbergEnv("paper", follower=lambda obs: np.array([0.0, 2.0, 0.0]))
    env.reset(seed=0)
    assert env.step(np.zeros(3))[4]["tau_follower"].tolist() == [0.0, 2.0, 0.0]
    env = USVStackelbergEnv("paper", agent="follower", leader=lambda obs, info: np.array([3.0, 0.0, 0.0]))
    env.reset(seed=0)
    assert env.step(np.zeros(3))[4]["tau"].tolist() == [3.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="follower must be"):
        USVStackelbergEnv("paper", follower=42)
    with pytest.raises(ValueError, match="pass only follower"):
        USVStackelbergEnv("paper", leader=lambda o: o)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "action, match",
    [
        (np.zeros(2), r"leader action must have shape \(3,\)"),
        (np.zeros((1, 3)), r"leader action must have shape"),
        (np.array(["a", "b", "c"]), r"leader action must be real numbers"),
        (np.array([0.0, np.nan, 0.0]), r"leader action component Y \(sway force\) is nan"),
        (np.array([0.0, 0.0, np.inf]), r"leader action component N \(yaw moment\) is inf"),
    ],
)
def test_bad_actions_raise_naming_agent_and_component(action, match):
    env = USVStackelbergEnv("paper")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_bad_actions_in_the_other_envs():
    p = parallel_env("paper")
    p.reset(seed=0)
    with pytest.raises(ValueError, match=r"follower action component X \(surge force\) is nan"):
        p.step({"leader": np.zeros(3), "follower": np.array([np.nan, 0, 0])})
    with pytest.raises(ValueError, match="one action per agent"):
        p.step({"leader": np.zeros(3)})
    v = USVStackelbergVectorEnv(2, "paper")
    v.reset(seed=0)
    with pytest.raises(ValueError, match=r"leader action component N \(yaw moment\) \(env 1\) is nan"):
        v.step(np.array([[0.0, 0, 0], [0, 0, np.nan]]))
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        v.step(np.zeros(3))
    e = USVStackelbergEnv("paper", follower=lambda obs: np.array([0.0, np.inf, 0.0]))
    e.reset(seed=0)
    with pytest.raises(ValueError, match="follower action component Y"):
        e.step(np.zeros(3))


def test_invalid_constructor_arguments():
    with pytest.raises(ValueError, match="agent must be"):
        USVStackelbergEnv("paper", agent="referee")
    with pytest.raises(ValueError, match="render_mode"):
        USVStackelbergEnv("paper", render_mode="ascii")
    with pytest.raises(ValueError, match="num_envs"):
        USVStackelbergVectorEnv(0)
    with pytest.raises(ValueError, match="built-in name"):
        parallel_env("nonexistent")


# ---------------------------------------------------------------- rendering and state
def test_rgb_array_rendering_draws_the_vessel():
    env = USVStackelbergEnv("waves", render_mode="rgb_array")
    env.reset(seed=0)
    f0 = env.render()
    for _ in range(20):
        env.step(np.array([5.0, 0.0, 0.0]))
    f1 = env.render()
    assert f0.shape == f1.shape and f0.shape[2] == 3 and f0.dtype == np.uint8
    assert not np.array_equal(f0, f1)
    env.close()
    p = parallel_env("paper", render_mode="rgb_array")
    p.reset(seed=0)
    assert p.render().ndim == 3
    v = USVStackelbergVectorEnv(2, "paper", render_mode="rgb_array")
    v.reset(seed=0)
    assert v.render().ndim == 3


def test_human_rendering_draws_without_a_display():
    env = USVStackelbergEnv("paper", render_mode="human")  # matplotlib's Agg backend in the tests
    env.reset(seed=0)
    env.step(np.zeros(3))
    assert env.render() is None and env._renderer is not None
    env.close()
    assert env._renderer is None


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
