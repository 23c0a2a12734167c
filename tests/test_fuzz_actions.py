"""Property-based fuzzing of actions in every API: a named error or a finite, well-typed step."""

import os

import gymnasium as gym
import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import usv_envs  # noqa: F401  (registers the envs)
from usv_envs import USVStackelbergVectorEnv, parallel_env
from usv_envs.rollout import rollouts

FUZZ_EXAMPLES = int(os.environ.get("USV_FUZZ_EXAMPLES", "60"))
FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from([1e308, -1e308, 1e-320, 0.0])
DTYPES = ["float16", "float32", "float64", "longdouble", "int8", "int64", "uint8", "bool", "complex128", "object", "U3"]


@st.composite
def actions(draw):
    """Things a user might pass as one vessel's action (right and wrong)."""
    kind = draw(st.sampled_from(["array", "list", "ragged", "tensor", "scalar", "none", "dict"]))
    if kind == "array":
        shape = draw(st.sampled_from([(3,), (1, 3), (2,), (4,), (3, 1), (0,), ()]))
        dtype = draw(st.sampled_from(DTYPES))
        values = draw(st.lists(FLOATS, min_size=int(np.prod(shape)), max_size=int(np.prod(shape))))
        with np.errstate(all="ignore"):
            try:
                return np.array(values, dtype=np.float64).astype(dtype).reshape(shape)
            except (ValueError, OverflowError):
                return np.array(values, dtype=object).reshape(shape)
    if kind == "list":
        return draw(st.lists(FLOATS | st.integers(-(10**30), 10**30) | st.text(max_size=2), min_size=0, max_size=5))
    if kind == "ragged":
        return [[1.0, 2.0], [3.0]]
    if kind == "tensor":
        t = torch.tensor(draw(st.lists(FLOATS, min_size=3, max_size=3)), dtype=torch.float64)
        return t.requires_grad_(True) if draw(st.booleans()) and torch.isfinite(t).all() else t
    if kind == "scalar":
        return draw(FLOATS)
    if kind == "dict":
        return {"x": 1.0}
    return None


def _finite_step(obs, space, reward, info):
    assert obs.dtype == space.dtype and obs.shape == space.shape
    if not info.get("diverged", False):
        assert np.isfinite(obs).all() and np.isfinite(reward)


def _named(err: ValueError, agent: str) -> None:
    msg = str(err)
    assert agent in msg and "\n" not in msg, msg


@pytest.fixture(scope="module")
def envs():
    return {
        "gym": gym.make("USVStackelberg-v0"),
        "rl": gym.make("USVStackelbergRL-v0"),
        "pz": parallel_env(),
        "vec": USVStackelbergVectorEnv(2),
    }


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(action=actions(), api=st.sampled_from(["gym", "rl", "pz", "vec", "rollout"]))
# found by this test (0.6): a longdouble action whose scaling to newtons (X: 20 N) left float64's range on the cast
@example(action=np.array([1.79769313e307, 0.0, 0.0], dtype=np.longdouble), api="rl")
def test_fuzz_any_action_is_a_named_error_or_a_finite_step(envs, action, api):
    if api == "rollout":
        try:
            runs = rollouts(lambda obs: action, "paper", [0], max_steps=2, record=("tau",))
        except ValueError as err:
            _named(err, "leader")
        else:
            assert np.isfinite(runs[0]["tau"]).all() and runs[0]["tau"].dtype == np.float64
        return
    env = envs[api]
    if api == "vec":
        env.reset(seed=0)
        batch = [action, action]  # the same action for both vessels
        try:
            obs, reward, term, trunc, info = env.step(batch)
        except ValueError as err:
            _named(err, "leader")
        else:
            assert obs.dtype == env.observation_space.dtype and np.isfinite(obs).all()
        return
    if api == "pz":
        env.reset(seed=0)
        try:
            obs, rew, term, trunc, infos = env.step({"leader": action, "follower": np.zeros(3)})
        except ValueError as err:
            _named(err, "leader")
        else:
            _finite_step(obs["leader"], env.observation_space("leader"), rew["leader"], infos["leader"])
        return
    env.reset(seed=0)
    try:
        obs, reward, term, trunc, info = env.step(action)
    except ValueError as err:
        _named(err, "leader")
    else:
        _finite_step(obs, env.observation_space, reward, info)


def test_wide_float_actions_become_python_floats_or_a_named_error():
    from usv_envs.actions import validate_action

    out = validate_action("leader", np.array([1.5, -2.0, 0.25], dtype=np.longdouble), None)
    assert out == (1.5, -2.0, 0.25) and all(type(x) is float for x in out)
    batch = validate_action("leader", np.ones((2, 3), dtype=np.longdouble), 2)
    assert batch.dtype == np.float64
    huge = np.array([0.0, np.longdouble("1e400"), 0.0], dtype=np.longdouble)
    if np.isfinite(huge[1]):  # a platform whose longdouble reaches 1e400 (x86-64 Linux does)
        with pytest.raises(
            ValueError, match=r"leader action component Y \(sway force\) is 1e\+400 \(outside float64's range\)"
        ):
            validate_action("leader", huge, None)
    with pytest.raises(ValueError, match=r"component N \(yaw moment\) is nan \(not finite\)"):
        validate_action("leader", np.array([0.0, 0.0, np.nan]), None)
