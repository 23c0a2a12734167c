"""The pre-trained leaders shipped with the package: loadable, documented, and still tracking."""

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from baselines.sb3_leaders import SB3Leader, pretrained_path
from stackelberg_irl.evaluation import make_controller, run_metrics
from usv_envs import load_scenario
from usv_envs.rollout import rollout

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

SHIPPED = sorted(p.name for p in Path(str(resources.files("baselines").joinpath("pretrained"))).iterdir() if p.is_dir())


def test_the_paper_scenario_has_a_shipped_ppo_leader():
    assert "ppo_paper" in SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_leader_is_documented_and_loads(name):
    algo, scenario = name.split("_", 1)
    path = pretrained_path(algo, scenario)
    assert path is not None and path.name == name
    meta = json.loads((path / "config.json").read_text())
    assert meta["algo"] == algo and meta["seed"] == 0 and meta["follower"] == "none"
    assert meta["scenario"] == load_scenario(scenario).config  # trained on the built-in itself
    assert meta["hyperparams"]["control_period"] == 0.1 and "stable_baselines3" in meta["versions"]
    leader = SB3Leader.load(path)
    assert leader.act(np.zeros(14)).shape == (3,)


@pytest.mark.parametrize("algo", sorted({n.split("_", 1)[0] for n in SHIPPED if n.endswith("_paper")}))
def test_shipped_paper_leaders_track(algo):
    # measured when they were trained: see the README; a regression here means the env or the
    # loading changed what the policy sees
    leader = make_controller(algo, "paper")  # no --model: the shipped one
    m = run_metrics(rollout(leader, "paper", seed=0))
    assert not m["diverged"] and m["rmse_position_after_10s"] < 1.0


def test_a_file_reusing_a_builtin_name_gets_no_shipped_model(tmp_path):
    import yaml

    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"] = 5.0
    assert pretrained_path("ppo", load_scenario(cfg)) is None
    assert pretrained_path("ppo", "stormy") is None
