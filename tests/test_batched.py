"""A batch of runs gives each run the numbers of running its seed alone, for every controller."""

import numpy as np
import pytest
import yaml

from baselines import DOBSMC
from baselines.sb3 import pretrained_path
from stackelberg_irl.experiments import make_controller
from usv_envs import load_scenario
from usv_envs.rollout import rollouts
from usv_envs.simulator import Simulator

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def short(name, horizon=3.0):
    cfg = yaml.safe_load(load_scenario(name).to_yaml())
    cfg["horizon"] = horizon
    return load_scenario(cfg)


SEEDS = [4, 0, 7]


@pytest.mark.parametrize("controller", ["irl", "irl-commitment", "dob-smc", "ppo", "sac"])
@pytest.mark.parametrize("scenario", ["gusts", "waves"])  # random disturbances: the seeds matter
def test_a_batch_equals_its_runs_alone(controller, scenario):
    # IRL over 9 s: two least-squares windows (4 s each) close, so the updates and their safeguards run
    sc = short(scenario, 9.0 if controller.startswith("irl") else 3.0)
    kw = {"model": pretrained_path(controller, scenario)} if controller in ("ppo", "sac") else {}
    batch = rollouts(make_controller(controller, sc, **kw), sc, SEEDS)
    for seed, run in zip(SEEDS, batch):
        alone = rollouts(make_controller(controller, sc, **kw), sc, [seed])[0]
        for key in ("eta", "nu", "tau", "r2"):
            np.testing.assert_array_equal(run[key], alone[key], err_msg=f"{controller} {key} seed {seed}")
    assert not np.array_equal(batch[0]["eta"], batch[1]["eta"])  # the seeds differ


def test_a_diverged_run_ends_while_the_others_go_on():
    cfg = yaml.safe_load(load_scenario("gusts").to_yaml())
    cfg["horizon"], cfg["max_position_error"] = 3.0, 2.45  # starts 2.43 m off: some seeds leave the bound
    cfg["randomize"] = {"eta": [0.0, 0.0, 0.0]}  # the fixed start (the disturbance scale and offset still vary)
    sc = load_scenario(cfg)
    runs = rollouts(lambda obs: np.tile([-20.0, -20.0, 0.0], (len(obs), 1)), sc, [0, 1])
    for run in runs:
        assert run["diverged"] and len(run["t"]) < 301
        assert np.hypot(*run["e"][-1, :2]) > 2.45 and np.all(np.hypot(run["e"][:-1, 0], run["e"][:-1, 1]) <= 2.45)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_float64_actor_is_the_sb3_policy(algo):
    # the shipped leaders are evaluated in float64 (batch-invariant); SB3's own float32 predict agrees
    leader = make_controller(algo, "paper")
    obs = (
        leader.policy.normalizer.normalize_obs(np.random.default_rng(0).normal(size=(64, 14)))
        if leader.policy.normalizer is not None
        else np.random.default_rng(0).normal(size=(64, 14))
    )
    ours = leader.policy.actor(obs)
    theirs, _ = leader.policy.policy.predict(obs.astype(np.float32), deterministic=True)
    np.testing.assert_allclose(np.clip(ours, -1, 1), np.clip(theirs, -1, 1), rtol=1e-4, atol=1e-5)


def test_a_run_that_diverged_no_longer_matters_to_the_batch():
    # after a run diverges its controller output is ignored (here NaN): the batch neither fails nor differs
    cfg = yaml.safe_load(load_scenario("gusts").to_yaml())
    cfg["horizon"], cfg["max_position_error"] = 3.0, 2.45
    cfg["randomize"] = {"eta": [0.0, 0.0, 0.0]}  # the fixed start: the bound is left during the run
    sc = load_scenario(cfg)

    def push_then_nan(obs):
        a = np.tile([-20.0, -20.0, 0.0], (len(obs), 1))
        a[np.hypot(obs[:, 0], obs[:, 1]) > 2.45] = np.nan
        return a

    batch = rollouts(push_then_nan, sc, [0, 1])
    for seed, run in zip([0, 1], batch):
        alone = rollouts(push_then_nan, sc, [seed])[0]
        assert run["diverged"] and alone["diverged"]
        np.testing.assert_array_equal(run["eta"], alone["eta"])


def test_the_single_vessel_info_is_the_batched_info_of_one_run():
    from usv_envs.simulator import INFO_GETTERS, SCALARS, Simulator

    sim = Simulator(short("gusts"))
    s = sim.reset(np.random.default_rng(3))
    s = sim.step(s, np.array([30.0, -2.0, 1.0]), np.array([1.0, 0.5, 0.2]))  # the leader saturates
    obs, info = sim.observation_and_info(s)
    np.testing.assert_array_equal(obs, s.obs[0])
    assert set(info) == set(INFO_GETTERS)
    for key, get in INFO_GETTERS.items():
        want = get(s)[0]
        if key in SCALARS:
            assert info[key] == SCALARS[key](want) and type(info[key]) is SCALARS[key], key
        else:
            np.testing.assert_array_equal(info[key], want, err_msg=key)
    assert info["leader_saturated"][0] and not info["follower_saturated"].any()


class _StepByStep(DOBSMC):
    compiled_act = None  # no compiled act: the Python loop of rollouts


@pytest.mark.parametrize("max_error", [None, 2.45])  # 2.45 m: the runs leave the bound at different steps
def test_dob_smcs_compiled_episode_is_the_step_by_step_loop(max_error):
    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"], cfg["max_position_error"] = 4.0, max_error
    cfg["randomize"] = {"eta": [0.3, 0.3, 0.2], "nu": [0.2, 0.1, 0.0], "time_offset": 0.0, "disturbance_scale": 0.0}
    sc = load_scenario(cfg)
    ctrl = DOBSMC(sc)
    assert ctrl.compiled_act() is not None and Simulator(sc, 3).compiled_inputs(5) is not None
    for seeds in ([2], [0, 3, 5]):
        fast, slow = rollouts(DOBSMC(sc), sc, seeds), rollouts(_StepByStep(sc), sc, seeds)
        for a, b in zip(fast, slow):
            assert a.keys() == b.keys() and bool(a["diverged"]) == bool(b["diverged"])
            for key in a:
                np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    if max_error is not None:
        assert any(r["diverged"] for r in fast) and len({len(r["t"]) for r in fast}) > 1


def test_a_state_dependent_disturbance_takes_the_step_by_step_loop():
    sc = short("gusts")
    assert Simulator(sc).compiled_inputs(10) is None
    assert DOBSMC(sc).compiled_act() is not None  # the controller offers it, the simulator declines
