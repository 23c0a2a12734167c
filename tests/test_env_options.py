"""The env options (horizon, frame skip, normalized actions, float32, body frame, reset options) in every API."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from envs_common import RANDOM, SHORT, actions, episode_length

from usv_envs import USVStackelbergEnv, USVStackelbergVectorEnv, load_scenario, parallel_env
from usv_envs.sb3 import USVStackelbergSB3VecEnv

pytestmark = pytest.mark.filterwarnings("ignore:.*(symmetric and normalized|infinity).*")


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

    assert episode_length(single) == (200 // per, pytest.approx(20.0))
    vec = gym.make_vec("USVStackelberg-v0", num_envs=2, vectorization_mode="vector_entry_point", scenario=SHORT, **kw)
    vec.reset(seed=0)

    def vector():
        _, _, te, tr, info = vec.step(np.zeros((2, 3)))
        assert not te.any() and tr.all() == tr.any()
        return info["t"][0], bool(tr.all())

    assert episode_length(vector) == (200 // per, pytest.approx(20.0))
    sb3 = USVStackelbergSB3VecEnv(2, SHORT, **kw)
    sb3.reset()

    def sb3_step():
        _, _, done, infos = sb3.step(np.zeros((2, 3)))
        return sb3.last_info["t"][0], bool(done.all() and infos[0]["TimeLimit.truncated"])

    k, _ = episode_length(sb3_step)
    assert k == 200 // per
    par = parallel_env(SHORT)
    par.reset(seed=0)

    def pz():
        _, _, te, tr, infos = par.step({a: np.zeros(3) for a in par.agents})
        return infos["leader"]["t"], tr["leader"]

    assert episode_length(pz) == (200, pytest.approx(20.0))
    # an explicit shorter time limit is the caller's: gym.make's TimeLimit ends the episode
    env = gym.make("USVStackelberg-v0", scenario=SHORT, max_episode_steps=100 // per, **kw)
    env.reset(seed=0)
    assert episode_length(single) == (100 // per, pytest.approx(10.0))
    vec = gym.make_vec(
        "USVStackelberg-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        scenario=SHORT,
        max_episode_steps=300 // per,
        **kw,
    )
    vec.reset(seed=0)
    assert episode_length(vector) == (300 // per, pytest.approx(30.0))  # the vector env's own limit, in agent steps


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
