"""The other player, bad actions and bad arguments in every API."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from envs_common import RANDOM

import usv_envs
from usv_envs import USVStackelbergEnv, USVStackelbergVectorEnv, load_scenario, parallel_env
from usv_envs.sb3 import USVStackelbergSB3VecEnv

pytestmark = pytest.mark.filterwarnings("ignore:.*(symmetric and normalized|infinity).*")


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


def test_vector_env_takes_a_seed_per_run():
    vec = USVStackelbergVectorEnv(2, RANDOM)
    obs, _ = vec.reset(seed=[5, 9])
    for i, s in enumerate((5, 9)):
        np.testing.assert_array_equal(obs[i], USVStackelbergEnv(RANDOM).reset(seed=s)[0])
    for bad, why in [
        ([5], r"seed must be an int >= 0 or a list of 2 such ints, got \[5\]"),
        ([5, -1], r"^reset: seed\[1\] must be None or an integer >= 0, got -1 \(int\)$"),
        ([5, 1.5], r"^reset: seed\[1\] must be None or an integer >= 0, got 1.5 \(float\)$"),
        ("5", r"^reset: seed \(or a list of one seed per run\) must be None or an integer >= 0, got '5' \(str\)$"),
    ]:
        with pytest.raises(ValueError, match=why):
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


def test_measured_reads_a_rollout_info_and_an_env_info_alike():
    # usv_envs.info.measured: the rollout's lazy info in one piece, any other mapping key by key, same numbers
    from usv_envs.info import MEASURED, StateInfo, measured
    from usv_envs.simulator import Simulator

    sim = Simulator(load_scenario("realistic"), 2)  # sensors on: the measured values are not the truth
    state = sim.reset([np.random.default_rng(0), np.random.default_rng(1)])
    state = sim.step(state, np.ones((2, 3)), None)
    for info in (StateInfo(state), StateInfo(state, 1)):
        (fast, ref_fast, one_fast), (slow, ref_slow, one_slow) = measured(info), measured(dict(info))
        np.testing.assert_array_equal(fast, slow)
        np.testing.assert_array_equal(ref_fast, ref_slow)
        assert one_fast == one_slow == (info.run is not None)
    meas = measured(StateInfo(state))[0]
    np.testing.assert_array_equal(meas[:, MEASURED.theta : MEASURED.theta_end], state.theta_meas)
    np.testing.assert_array_equal(meas[:, MEASURED.eta : MEASURED.eta_end], state.eta_meas)
    assert not np.array_equal(state.eta_meas, state.eta)
