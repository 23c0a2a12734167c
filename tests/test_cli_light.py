"""The command line's quick answers (``--help``, ``--version``, usage errors) import none of the libraries
behind the commands, and what its parsers offer (:mod:`stackelberg_irl.cli.choices`) is the library's own.

Each check runs in a fresh interpreter and reads ``sys.modules`` there: a fact, not a time."""

import json
import subprocess
import sys

import pytest

from stackelberg_irl.cli import choices

HEAVY = ("torch", "numba", "gymnasium", "pettingzoo", "stable_baselines3", "casadi", "scipy", "matplotlib", "ray")


def imported_after(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; which of :data:`HEAVY` it imported, and what it printed."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=600)
    *printed, flags = out.stdout.strip().splitlines()
    return {"heavy": [m for m, on in json.loads(flags).items() if on], "out": printed, "err": out.stderr}


def test_every_parser_and_its_help_is_built_without_the_libraries():
    code = """
import argparse, contextlib, io
from stackelberg_irl.cli import build_parser
def helps(p):
    p.format_help()
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for sub in a.choices.values():
                helps(sub)
helps(build_parser())
"""
    assert imported_after(code)["heavy"] == []


@pytest.mark.parametrize(
    "argv, status, says",
    [
        (["--help"], 0, "usage: usv-stackelberg"),
        (["--version"], 0, "usv-stackelberg 0."),
        (["evaluate", "--seeds"], 2, "evaluate: argument --seeds: expected one argument"),
        (["train", "dqn"], 2, "invalid choice: 'dqn'"),
        (["benchmark", "--executor", "slurm"], 2, "invalid choice: 'slurm'"),
    ],
)
def test_quick_answers_import_no_library(argv, status, says):
    code = f"""
import contextlib, io, json
from stackelberg_irl.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
    try:
        code = main({argv!r})
    except SystemExit as stop:
        code = stop.code
print(json.dumps([code, buf.getvalue()]))
"""
    run = imported_after(code)
    code_, text = json.loads(run["out"][-1])
    assert code_ == status and says in text
    assert run["heavy"] == []


def test_the_scenario_list_needs_no_torch():
    run = imported_after("from stackelberg_irl.cli import main\nmain(['scenarios'])")
    assert "torch" not in run["heavy"] and any(line.startswith("paper") for line in run["out"])


def test_the_importable_packages_are_light_until_used():
    # import usv_envs (and stackelberg_irl) costs nothing until a name is used; the names then work
    assert imported_after("import usv_envs, stackelberg_irl")["heavy"] == []
    run = imported_after("import usv_envs\nprint(usv_envs.load_scenario('paper').name)")
    assert run["out"][0] == "paper" and "numba" in run["heavy"] and "torch" not in run["heavy"]
    run = imported_after("import gymnasium as gym\nimport usv_envs\nprint(gym.make('USVStackelberg-v0').spec.id)")
    assert run["out"][0] == "USVStackelberg-v0"


def test_the_choices_are_the_librarys():
    from stackelberg_irl.experiments import adversarial, evaluation, executors, model_free, sweep, training
    from stackelberg_irl.experiments.controllers import CONTROLLERS, sb3_leaders, sweepable, trainable
    from stackelberg_irl.learner import LEADER_MODES
    from stackelberg_irl.vessel import VALUE_SPLITS
    from usv_envs.scenario import BUILTIN_SCENARIOS

    assert choices.CONTROLLERS == CONTROLLERS
    assert choices.SB3_LEADERS == sb3_leaders() and choices.SWEEPABLE == sweepable()
    assert choices.TRAINABLE_EPISODES == trainable("irl-episodes") and choices.TRAINABLE_SB3 == trainable("sb3")
    assert choices.ADVERSARY_OBJECTIVES == adversarial.ADVERSARY_OBJECTIVES
    assert choices.EXECUTORS == executors.EXECUTORS
    assert choices.COMPUTE_MODES == evaluation.COMPUTE_MODES
    assert choices.FOLLOWERS == model_free.FOLLOWERS
    assert choices.HELDOUT_EPISODES == training.HELDOUT_EPISODES
    assert choices.LEADER_MODES == LEADER_MODES and choices.VALUE_SPLITS == VALUE_SPLITS
    assert choices.BUILTIN_SCENARIOS == BUILTIN_SCENARIOS
    assert choices.SCHEDULERS == sweep.SCHEDULERS and choices.SWEEP_OBJECTIVES == tuple(sweep.OBJECTIVES)
