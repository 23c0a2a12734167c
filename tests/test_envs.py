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


SHORT = {**RANDOM, "horizon": 20.0, "integrator": {"method": "rk4", "dt": 0.1, "substeps": 10}}  # 200 steps


def _episode_length(step):
    """Steps until an env of one of the APIs ends an episode, and the time it ends at."""
    for k in range(1, 100_000):
        t, done = step()
        if done:
            return k, t
    raise AssertionError("the episode did not end")


@pytest.mark.parametrize("control_period", [None, 0.5])
def test_every_api_truncates_at_the_scenarios_horizon(control_period):
    # a 20 s custom scenario with dt 0.1 and 10 substeps ends at t = 20 s through gym.make, the vector
    # env, the SB3 VecEnv and PettingZoo, with or without a frame skip (before 0.4, gym.make's fixed
    # 10,000-step TimeLimit ran it to t = 1000 s)
    kw = {} if control_period is None else {"control_period": control_period}
    per = 1 if control_period is None else 5
    env = gym.make("USVStackelberg-v0", scenario=SHORT, **kw)
    env.reset(seed=0)

    def single():
        _, _, te, tr, info = env.step(np.zeros(3))
        assert not te
        return info["t"], tr

    assert _episode_length(single) == (200 // per, pytest.approx(20.0))
    vec = gym.make_vec("USVStackelberg-v0", num_envs=2, vectorization_mode="vector_entry_point", scenario=SHORT, **kw)
    vec.reset(seed=0)

    def vector():
        _, _, te, tr, info = vec.step(np.zeros((2, 3)))
        assert not te.any() and tr.all() == tr.any()
        return info["t"][0], bool(tr.all())

    assert _episode_length(vector) == (200 // per, pytest.approx(20.0))
    sb3 = USVStackelbergSB3VecEnv(2, SHORT, **kw)
    sb3.reset()

    def sb3_step():
        _, _, done, infos = sb3.step(np.zeros((2, 3)))
        return sb3.last_info["t"][0], bool(done.all() and infos[0]["TimeLimit.truncated"])

    k, _ = _episode_length(sb3_step)
    assert k == 200 // per
    par = parallel_env(SHORT)
    par.reset(seed=0)

    def pz():
        _, _, te, tr, infos = par.step({a: np.zeros(3) for a in par.agents})
        return infos["leader"]["t"], tr["leader"]

    assert _episode_length(pz) == (200, pytest.approx(20.0))
    # an explicit shorter time limit is the caller's: gym.make's TimeLimit ends the episode
    env = gym.make("USVStackelberg-v0", scenario=SHORT, max_episode_steps=100 // per, **kw)
    env.reset(seed=0)
    assert _episode_length(single) == (100 // per, pytest.approx(10.0))
    vec = gym.make_vec(
        "USVStackelberg-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        scenario=SHORT,
        max_episode_steps=300 // per,
        **kw,
    )
    vec.reset(seed=0)
    assert _episode_length(vector) == (300 // per, pytest.approx(30.0))  # the vector env's own limit, in agent steps


def test_the_frame_skip_holds_the_action_over_the_simulator_steps():
    # one step at control_period 0.25 s is five steps of 0.05 s under the same action, the other player
    # answering every 0.05 s; the reward is their sum, in every API
    follower = lambda obs: np.array([1.0, -0.5, 0.2]) * obs[0]  # noqa: E731  (a state feedback)
    coarse = USVStackelbergEnv(RANDOM, follower=follower, control_period=0.25)
    fine = USVStackelbergEnv(RANDOM, follower=follower)
    coarse.reset(seed=3)
    fine.reset(seed=3)
    a = np.array([3.0, -1.0, 0.5])
    for _ in range(3):
        oc, rc, _, _, ic = coarse.step(a)
        total = 0.0
        for _ in range(5):
            of, rf, _, _, fi = fine.step(a)
            total += rf
        np.testing.assert_array_equal(oc, of)
        np.testing.assert_array_equal(ic["eta"], fi["eta"])
        assert rc == pytest.approx(total, rel=1e-14)
    vec = USVStackelbergVectorEnv(
        2, RANDOM, follower=lambda obs: obs[:, 0:1] * np.array([1.0, -0.5, 0.2]), control_period=0.25
    )
    vec.reset(seed=3)
    coarse.reset(seed=3)
    for _ in range(3):
        ov, rv, *_ = vec.step(np.tile(a, (2, 1)))
        oc, rc, *_ = coarse.step(a)
        np.testing.assert_array_equal(ov[0], oc)
        assert rv[0] == rc
    for bad, match in ((0.07, "multiple of the scenario's dt"), (0.0, "control_period"), (0.4, "must divide")):
        with pytest.raises(ValueError, match=match):
            USVStackelbergEnv(RANDOM, control_period=bad)


def test_normalized_actions_and_float32_observations():
    env = USVStackelbergEnv("paper", normalize_actions=True, obs_dtype="float32")
    raw = USVStackelbergEnv("paper")
    o, _ = env.reset(seed=1)
    r, _ = raw.reset(seed=1)
    assert o.dtype == np.float32 and np.array_equal(o, r.astype(np.float32))
    a = np.array([0.5, -0.25, 1.5], dtype=np.float32)  # a fraction of the limits (20, 20, 10); 1.5 saturates
    o, rew, _, _, info = env.step(a)
    r, rew_raw, _, _, info_raw = raw.step(a.astype(np.float64) * np.array([20.0, 20.0, 10.0]))
    np.testing.assert_array_equal(info["tau"], [10.0, -5.0, 10.0])
    assert info["leader_saturated"].tolist() == [False, False, True] and rew == rew_raw
    for kw, match in (({"obs_dtype": "float16"}, "obs_dtype"), ({"normalize_actions": 1}, "normalize_actions")):
        with pytest.raises(ValueError, match=match):
            USVStackelbergEnv("paper", **kw)


def test_body_frame_observation_known_answer_and_pose_invariance():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from usv_envs.tracking import body_frame_observation

    # heading pi/2 (the bow along world y): a world-frame error (1, 2) m is 2 m along surge and -1 m along sway
    obs = np.zeros(14)
    obs[0], obs[1], obs[2], obs[12], obs[13] = 1.0, 2.0, 0.3, 0.0, 1.0
    obs[3:12] = np.arange(9)
    body = body_frame_observation(obs)
    np.testing.assert_allclose(body[:2], [2.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(body[12:], [math.cos(0.3), math.sin(0.3)])
    np.testing.assert_array_equal(body[2:12], obs[2:12])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 14\)"):
        body_frame_observation(np.zeros(13))

    finite = st.floats(-50, 50, allow_nan=False)

    @settings(max_examples=200, deadline=None)
    @given(st.lists(finite, min_size=14, max_size=14), st.floats(-math.pi, math.pi), st.floats(-4, 4))
    def invariant(row, psi, turn):
        # the same relative situation seen at another absolute heading (the error and the heading both
        # turned by ``turn``) has the same body-frame observation; lengths are kept
        world = np.array(row)
        world[12], world[13] = math.cos(psi), math.sin(psi)
        turned = world.copy()
        c, s = math.cos(turn), math.sin(turn)
        turned[0], turned[1] = c * world[0] - s * world[1], s * world[0] + c * world[1]
        turned[12], turned[13] = math.cos(psi + turn), math.sin(psi + turn)
        a, b = body_frame_observation(world), body_frame_observation(turned)
        np.testing.assert_allclose(a, b, atol=1e-9)
        assert math.isclose(math.hypot(a[0], a[1]), math.hypot(world[0], world[1]), rel_tol=1e-12, abs_tol=1e-12)

    invariant()


def test_the_body_frame_option_in_every_api():
    # obs_frame="body" is body_frame_observation of the raw observation, step for step, in the single env, the
    # vector env and the SB3 VecEnv (terminal observations included); the other player still sees the raw one
    from usv_envs.tracking import body_frame_observation

    seen = {"world": [], "body": []}

    def follower(which):
        def act(obs, info=None):
            seen[which].append(np.array(obs, dtype=float))
            return np.zeros(3)

        return act

    world = USVStackelbergEnv(RANDOM, follower=follower("world"))
    body = USVStackelbergEnv(RANDOM, follower=follower("body"), obs_frame="body", obs_dtype="float32")
    vec = USVStackelbergVectorEnv(2, RANDOM, obs_frame="body")
    sb3 = USVStackelbergSB3VecEnv(2, RANDOM, obs_frame="body")
    sb3.seed(4)
    o_w, _ = world.reset(seed=4)
    o_b, _ = body.reset(seed=4)
    o_v, _ = vec.reset(seed=[4, 5])
    o_s = sb3.reset()
    assert o_b.dtype == np.float32
    for a in actions(61, seed=2):
        np.testing.assert_array_equal(o_b, body_frame_observation(o_w).astype(np.float32))
        np.testing.assert_array_equal(o_v[0], body_frame_observation(o_w))
        np.testing.assert_array_equal(o_s[0], body_frame_observation(o_w))
        o_w, *_ = world.step(a)
        o_b, *_ = body.step(a)
        o_v, *_ = vec.step(np.stack([a, a]))
        sb3.step_async(np.stack([a, a]))
        o_s, _, done, infos = sb3.step_wait()
        if done[0]:  # the horizon (3 s at 0.05 s): 60 steps
            np.testing.assert_array_equal(infos[0]["terminal_observation"], body_frame_observation(o_w))
            break
    else:
        raise AssertionError("the episode did not end at its horizon")
    # the body env's other player saw the raw (world) observation, as in the world env
    assert len(seen["body"]) == 60 and all(np.array_equal(a, b) for a, b in zip(seen["world"], seen["body"]))
    for cls, args in ((USVStackelbergEnv, ("paper",)), (USVStackelbergVectorEnv, (1, "paper"))):
        with pytest.raises(ValueError, match="obs_frame must be one of"):
            cls(*args, obs_frame="earth")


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
    v.reset(seed=[0, 1])
    frames = v.render()  # one frame per run, as Gymnasium's vector envs return them
    assert len(frames) == 2 and all(f.shape == f0.shape for f in frames) and not np.array_equal(*frames)


def test_a_blitted_frame_equals_a_full_redraw():
    # the renderer draws the static background only when the view re-centres; a frame must be the one a
    # full redraw of the same state gives
    env = USVStackelbergEnv("waves", render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    for _ in range(150):
        env.step(np.array([20.0, 5.0, 0.0]))
        blitted = env.render()
    trail = env._renderer.trail.copy()
    fresh = usv_envs.render.Renderer(env.scenario, "rgb_array")
    fresh.reset(env.sim.time_offset(0))
    fresh._xy[: len(trail)], fresh._n = trail, len(trail)
    fresh._center = env._renderer._center  # the same view
    fresh.ax.set_xlim(*env._renderer.ax.get_xlim())
    fresh.ax.set_ylim(*env._renderer.ax.get_ylim())
    for a in fresh._dynamic:
        a.set_animated(False)
    fresh._blit = False
    full = fresh.render(env.sim_state)
    assert np.mean(blitted != full) < 0.002  # anti-aliasing of a few edge pixels at most


def test_record_video_plays_in_simulated_time(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    short = {**RANDOM, "horizon": 2.0}
    env = RecordVideo(
        gym.make("USVStackelbergRL-v0", scenario=short, render_mode="rgb_array"),
        str(tmp_path),
        episode_trigger=lambda e: True,
        disable_logger=True,
    )
    assert env.metadata["render_fps"] == 10  # one frame per 0.1 s control period
    env.reset(seed=0)
    done = False
    while not done:
        _, _, te, tr, _ = env.step(np.zeros(3, dtype=np.float32))
        done = te or tr
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    from moviepy import VideoFileClip

    with VideoFileClip(str(video)) as clip:
        assert clip.duration == pytest.approx(2.1, abs=0.15)  # 2 s of simulation (+ the reset frame)
    assert gym.make("USVStackelberg-v0").metadata["render_fps"] == 100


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


def test_vector_env_takes_a_seed_per_run():
    vec = USVStackelbergVectorEnv(2, RANDOM)
    obs, _ = vec.reset(seed=[5, 9])
    for i, s in enumerate((5, 9)):
        np.testing.assert_array_equal(obs[i], USVStackelbergEnv(RANDOM).reset(seed=s)[0])
    for bad in ([5], [5, -1], [5, 1.5], "5"):
        with pytest.raises(ValueError, match="seed must be an int >= 0 or a list of 2 such ints"):
            vec.reset(seed=bad)


def test_vector_env_takes_a_controller_object_as_the_other_player():
    # DOB-SMC leading a batch (the follower's view, no follower force) is the DOB-SMC rollout of each seed
    from baselines import DOBSMC
    from usv_envs.rollout import rollout

    vec = gym.make_vec(
        "USVStackelberg-v0",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        agent="follower",
        leader=DOBSMC("paper"),
    )
    vec.reset(seed=[0, 1, 2])
    for _ in range(200):
        *_, info = vec.step(np.zeros((3, 3)))
    for i in range(3):
        alone = rollout(DOBSMC("paper"), "paper", seed=i, max_steps=200)
        np.testing.assert_array_equal(info["eta"][i], alone["eta"][-1])


def test_dob_smc_restarts_single_runs_and_a_controller_without_reset_runs_is_refused():
    from baselines import DOBSMC
    from usv_envs.vector import _Batch

    # run 1 restarted halfway is a fresh run: its commands are those of a new controller on its own
    sim, ctrl, fresh = usv_envs.Simulator(load_scenario("paper"), 2), DOBSMC("paper"), DOBSMC("paper")
    rngs = [np.random.default_rng(s) for s in (0, 1)]
    s = sim.reset(rngs)
    for _ in range(50):
        s = sim.step(s, ctrl.act(None, sim.info(s)), None)
    s = sim.reset([None, np.random.default_rng(7)], [1], s)
    ctrl.reset_runs([1])
    alone = usv_envs.Simulator(load_scenario("paper"), 1)
    t = alone.reset([np.random.default_rng(7)])
    for _ in range(30):
        u = ctrl.act(None, sim.info(s))
        v = fresh.act(None, alone.info(t))
        np.testing.assert_array_equal(u[1], v[0])
        s, t = sim.step(s, u, None), alone.step(t, v, None)

    class NoRuns:
        def reset(self):
            pass

        def act(self, obs, info):
            return np.zeros((len(obs), 3))

    b = _Batch(2, "paper", agent="follower", leader=NoRuns())
    b.reset_runs([0, 1])
    with pytest.raises(ValueError, match=r"cannot restart single runs \(it has no reset_runs"):
        b.reset_runs([0])


def test_reset_options_set_the_initial_state_the_same_way_in_every_api():
    opts = {"eta": [1.0, -2.0, 0.3], "nu": [0.2, 0.0, 0.05]}
    _, info = USVStackelbergEnv(RANDOM).reset(seed=2, options=opts)
    _, vinfo = USVStackelbergVectorEnv(2, RANDOM).reset(seed=2, options=opts)
    _, pinfo = parallel_env(RANDOM).reset(seed=2, options=opts)
    for i in (info, {k: v[0] for k, v in vinfo.items()}, pinfo["leader"]):
        np.testing.assert_array_equal(i["eta"], opts["eta"])
        np.testing.assert_array_equal(i["nu"], opts["nu"])
    np.testing.assert_array_equal(vinfo["e"][0], info["e"])  # errors recomputed for the given state
    with pytest.warns(UserWarning, match=r"reset options \['colour'\] are not options of this env"):
        USVStackelbergEnv(RANDOM).reset(seed=2, options={"colour": 1})
    with pytest.raises(ValueError, match="reset option eta must be 3 finite numbers"):
        USVStackelbergEnv(RANDOM).reset(seed=2, options={"eta": [0.0, float("nan"), 0.0]})


def test_envs_pickle_with_a_controller_attached_and_specs_round_trip_through_json():
    import pickle

    from baselines import DOBSMC

    env = gym.make("USVStackelberg-v0", agent="follower", leader=DOBSMC("calm"))
    env.reset(seed=0)
    env.step(np.zeros(3))
    twin = pickle.loads(pickle.dumps(env))  # mid-episode: the copy goes on with the same numbers
    for _ in range(5):
        np.testing.assert_array_equal(twin.step(np.full(3, 0.5))[0], env.step(np.full(3, 0.5))[0])
    vec = USVStackelbergVectorEnv(2, "calm", agent="follower", leader=DOBSMC("calm"))
    vec.reset(seed=0)
    pickle.loads(pickle.dumps(vec)).step(np.zeros((2, 3)))
    # a Scenario object in the kwargs is kept as its config: the spec writes to JSON and rebuilds the env
    made = gym.make("USVStackelberg-v0", scenario=load_scenario(RANDOM), control_period=0.1)
    again = gym.make(gym.envs.registration.EnvSpec.from_json(made.spec.to_json()))
    np.testing.assert_array_equal(made.reset(seed=3)[0], again.reset(seed=3)[0])
    with pytest.raises(TypeError, match="Object of type DOBSMC is not JSON serializable"):
        env.spec.to_json()  # a controller object cannot be written as JSON: the error names it


def test_a_run_that_diverges_inside_a_frame_ends_there_in_every_api():
    # the frame stops at the step that diverged: terminal observation and info of that step, its reward the
    # last counted; the vector env keeps that run's row (the other runs finish their frame)
    from baselines import DOBSMC

    cfg = {**RANDOM, "horizon": 30.0, "max_position_error": 6.0, "randomize": {}, "disturbances": []}
    push = np.array([-20.0, 20.0, 0.0])  # the error grows past 6 m between t = 1.5 and 3 s
    single = USVStackelbergEnv(cfg, control_period=1.5)  # 30 steps of 0.05 s a frame
    single.reset(seed=0)
    for _ in range(10):
        obs, rew, term, _, info = single.step(push)
        if term:
            break
    assert term and info["diverged"] and info["diverged_reason"] == 2
    assert info["t"] % 1.5 != 0.0  # it ended inside the frame
    vec = USVStackelbergVectorEnv(2, cfg, control_period=1.5, agent="leader", follower=DOBSMC(cfg))
    vec.reset(seed=0)
    for _ in range(10):
        vobs, vrew, vterm, _, vinfo = vec.step(np.tile(push, (2, 1)))
        if vterm.any():
            break
    alone = USVStackelbergEnv(cfg, control_period=1.5, follower=DOBSMC(cfg))
    alone.reset(seed=0)
    for _ in range(10):
        obs, rew, term, _, info = alone.step(push)
        if term:
            break
    assert vterm[0] and vinfo["diverged"][0] and vinfo["t"][0] == info["t"] and info["t"] % 1.5 != 0.0
    np.testing.assert_array_equal(vobs[0], obs)
    assert vrew[0] == rew


def test_sb3_vecenv_applies_reset_options_and_feeds_the_other_player_the_current_state():
    from baselines import DOBSMC

    env = USVStackelbergSB3VecEnv(2, RANDOM)
    env.set_options({"eta": [1.0, -2.0, 0.3]})
    env.reset()
    np.testing.assert_array_equal(env.last_info["eta"], [[1.0, -2.0, 0.3]] * 2)
    # across an autoreset a controller that reads the info acts on the new episode, as in the vector env
    sb3 = USVStackelbergSB3VecEnv(2, RANDOM, agent="follower", leader=DOBSMC(RANDOM))
    vec = USVStackelbergVectorEnv(2, RANDOM, agent="follower", leader=DOBSMC(RANDOM))
    sb3.seed(7)
    sb3.reset()
    vec.reset(seed=7)
    restarted = False
    for _ in range(70):  # the 60-step horizon ends and both restart
        o1, *_ = sb3.step(np.zeros((2, 3)))  # same-step autoreset: the new episode's first observation
        o2, _, te, tr, _ = vec.step(np.zeros((2, 3)))
        if (te | tr).any():  # next-step autoreset: the vector env restarts on the next call
            o2, *_ = vec.step(np.zeros((2, 3)))
            restarted = True
        np.testing.assert_array_equal(o1, o2)
    assert restarted


@pytest.mark.parametrize("make", ["single", "vector", "pettingzoo"])
def test_unreadable_actions_are_one_named_error(make):
    import torch

    n = 2 if make == "vector" else None
    shape = (3,) if n is None else (n, 3)
    bad = {
        "ragged": [1.0, [2.0, 3.0], 4.0] if n is None else [[1.0, 2.0, 3.0], [1.0, 2.0]],
        "requires grad": torch.ones(shape, requires_grad=True),
    }

    def step(action):
        if make == "single":
            env = USVStackelbergEnv("calm")
        elif make == "vector":
            env = USVStackelbergVectorEnv(2, "calm")
        else:
            env = parallel_env("calm")
            env.reset(seed=0)
            return env.step({"leader": action, "follower": np.zeros(3)})
        env.reset(seed=0)
        return env.step(action)

    for name, action in bad.items():
        with pytest.raises(ValueError, match=r"^leader action must be 3 real numbers") as err:
            step(action)
        assert ("detach it first" in str(err.value)) == (name == "requires grad")
    env = USVStackelbergEnv("calm")  # a long-double action is taken as float64: the state stays float64
    env.reset(seed=0)
    obs, *_ = env.step(np.ones(3, dtype=np.longdouble))
    assert obs.dtype == np.float64 and env.sim_state.data.dtype == np.float64
