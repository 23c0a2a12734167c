"""Issue 23's bounds on what a caller can ask for: reset seeds and env options in every API, the size of a
recorded run and of a batch, and the command line's outputs (one-line errors before any work, stdout that
carries what was asked, a closed pipe that ends quietly)."""

from __future__ import annotations

import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from conftest import write_short_scenarios
from pettingzoo.utils.conversions import parallel_to_aec

import usv_envs.rollout as rollout_module
from stackelberg_irl.cli import main
from usv_envs.parallel import USVStackelbergParallelEnv
from usv_envs.rollout import rollouts
from usv_envs.sb3 import USVStackelbergSB3VecEnv
from usv_envs.scenario import load_scenario
from usv_envs.vector import MAX_NUM_ENVS, USVStackelbergVectorEnv

BAD_SEEDS = [1.5, "abc", -1, True, [1, 2], {"seed": 1}, float("nan")]


def _resetters():
    """``reset(seed)`` of each API's env (AEC through PettingZoo's own conversion)."""
    return {
        "gymnasium": gym.make("USVStackelberg-v0").reset,
        "vector": lambda seed: USVStackelbergVectorEnv(num_envs=2).reset(seed=seed),
        "parallel": lambda seed: USVStackelbergParallelEnv().reset(seed=seed),
        "aec": lambda seed: parallel_to_aec(USVStackelbergParallelEnv()).reset(seed=seed),
        "sb3": lambda seed: USVStackelbergSB3VecEnv(num_envs=2).seed(seed),
    }


@pytest.mark.parametrize("api", list(_resetters()))
@pytest.mark.parametrize("seed", BAD_SEEDS, ids=repr)
def test_a_bad_seed_is_one_named_line_in_every_api(api, seed):
    reset = _resetters()[api]
    if api == "vector" and seed == [1, 2]:
        pytest.skip("a list of one seed per run is the vector env's own form")
    with pytest.raises(ValueError, match=r"seed.* must be None or an integer >= 0") as err:
        reset(seed=seed)
    assert "\n" not in str(err.value)


def test_a_numpy_integer_seed_is_that_seed():
    env = gym.make("USVStackelberg-v0")
    a, _ = env.reset(seed=np.int64(7))
    b, _ = env.reset(seed=7)
    np.testing.assert_array_equal(a, b)
    v = USVStackelbergVectorEnv(num_envs=2)
    np.testing.assert_array_equal(v.reset(seed=[np.int32(7), 8])[0][0], a)


def test_a_list_of_seeds_of_the_vector_env_is_checked_entry_by_entry():
    with pytest.raises(ValueError, match=r"reset: seed\[1\] must be None or an integer >= 0, got 'x'"):
        USVStackelbergVectorEnv(num_envs=2).reset(seed=[0, "x"])
    with pytest.raises(ValueError, match="a list of seeds must hold 2 integers"):
        USVStackelbergVectorEnv(num_envs=2).reset(seed=[0, None])


@pytest.mark.parametrize(
    "make",
    [
        lambda **kw: gym.make("USVStackelberg-v0", **kw),
        lambda **kw: USVStackelbergVectorEnv(num_envs=2, **kw),
        lambda **kw: USVStackelbergSB3VecEnv(num_envs=2, **kw),
    ],
    ids=["gymnasium", "vector", "sb3"],
)
def test_a_control_period_past_the_horizon_is_named_before_any_arithmetic(make):
    for period in (1e308, 100.01):
        with pytest.raises(ValueError, match=r"control_period must be at most the horizon of scenario 'paper'"):
            make(control_period=period)
    assert make(control_period=100.0) is not None  # one decision an episode is allowed


def test_num_envs_is_bounded_before_anything_is_allocated():
    with pytest.raises(ValueError, match=f"num_envs must be at most {MAX_NUM_ENVS:,}"):
        USVStackelbergVectorEnv(num_envs=10**12)
    with pytest.raises(ValueError, match="num_envs must be at most"):
        USVStackelbergSB3VecEnv(num_envs=MAX_NUM_ENVS + 1)


def test_a_pi_term_must_be_callable():
    with pytest.raises(ValueError, match=r"pi_term must be None or a callable pi_term\(theta, pi_rc, pi_rd\)"):
        gym.make("USVStackelberg-v0", pi_term=5)


def test_the_record_budget_is_the_exact_size_of_the_record(monkeypatch):
    """8 bytes x (steps + 1) rows x (runs x columns + the time grid's), refused above the budget, run up to it."""
    from usv_envs._fast.step import GRID

    columns = 3 + 1  # e (3) and t
    steps, runs = 20, 2
    need = 8 * (steps + 1) * (runs * columns + GRID.size)
    monkeypatch.setattr(rollout_module, "RECORD_BUDGET_BYTES", need)
    out = rollouts(lambda obs: np.zeros((runs, 3)), "paper", [0, 1], max_steps=steps, record=("e",))
    assert len(out) == 2 and out[0]["e"].shape == (steps + 1, 3)
    with pytest.raises(ValueError, match=r"rollouts: recording 21 steps of 2 run\(s\) of scenario 'paper'"):
        rollouts(lambda obs: np.zeros((runs, 3)), "paper", [0, 1], max_steps=steps + 1, record=("e",))


def test_a_scenario_of_ten_million_steps_is_refused_before_it_runs():
    cfg = load_scenario("paper").config
    cfg = {**cfg, "name": "fine", "integrator": {**cfg["integrator"], "dt": 1e-5}}
    calls = []
    with pytest.raises(ValueError, match=r"recording 10,000,000 steps .* GiB, above usv_envs.rollout"):
        rollouts(lambda obs: calls.append(1) or np.zeros(3), cfg, [0])
    assert not calls  # refused before the controller was asked anything


def test_max_steps_must_be_a_positive_integer():
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="rollouts: max_steps must be a positive integer"):
            rollouts(lambda obs: np.zeros(3), "paper", [0], max_steps=bad)


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    return write_short_scenarios(tmp_path_factory.mktemp("sc"), ("paper",), horizon=1.0)[0]


def test_outputs_under_a_file_or_where_nothing_can_be_written_are_one_line(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    cases = [
        (["evaluate", "--controller", "dob-smc", "--json", str(afile / "x.json")], "is a file, not a folder"),
        (["simulate", "--out", str(afile / "x")], "is a file, not a folder"),
    ]
    if sys.platform.startswith("linux"):  # /proc: every permission bit set, nothing can be created
        cases.append((["simulate", "--out", "/proc/usv-stackelberg-test"], "--out /proc/usv-stackelberg-test: cannot"))
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err


def test_evaluate_prints_a_table_and_leaves_the_json_to_its_file(tmp_path, capsys, short):
    out = tmp_path / "e.json"
    assert main(["evaluate", "--controller", "dob-smc", "--scenario", short, "--seeds", "0-1", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    assert lines[0].split()[:2] == ["seed", "J2"] and [ln.split()[0] for ln in lines[1:4]] == ["0", "1", "mean"]
    assert lines[-1] == f"wrote {out}" and "{" not in text
    import json

    runs = json.loads(out.read_text())["runs"]
    mean = float(lines[3].split()[1])
    assert mean == pytest.approx(np.mean([r["J2"] for r in runs]), rel=1e-4)  # the table's 5 digits


def test_simulate_prints_its_metrics_and_what_it_wrote(tmp_path, capsys, short):
    assert main(["simulate", "--scenario", short, "--out", str(tmp_path / "s")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["seed", "J2"] and len(lines) == 3
    assert lines[-1].startswith("wrote ")
    assert all((tmp_path / "s" / f).is_file() for f in ("trajectory.csv", "metrics.json"))


def test_a_closed_pipe_ends_quietly():
    """stdout closed before the command writes (the read end closed first: no race): no traceback, status 141."""
    read, write = os.pipe()
    os.close(read)
    try:
        cmd = [sys.executable, "-m", "stackelberg_irl.cli", "scenarios", "paper"]
        done = subprocess.run(cmd, stdout=write, stderr=subprocess.PIPE, text=True, timeout=600)
    finally:
        os.close(write)
    assert done.returncode == 141 and done.stderr == ""


def test_a_number_too_large_for_a_float_is_one_short_named_line():
    cfg = {**load_scenario("paper").config, "horizon": 10**400}
    with pytest.raises(ValueError, match=r"scenario.horizon must be a positive number, got 1000.*\(401 characters\)$"):
        load_scenario(cfg)
    cfg["horizon"] = 10**5000  # past Python's limit on int -> str: shown as what it is
    with pytest.raises(ValueError, match=r"scenario.horizon must be a positive number, got an int too large to show$"):
        load_scenario(cfg)
