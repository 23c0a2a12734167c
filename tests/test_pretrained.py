"""The pre-trained leaders shipped with the package: loadable, documented, and still tracking."""

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from baselines.sb3 import SB3Leader, load_hyperparams, pretrained_path
from stackelberg_irl.experiments import make_controller
from usv_envs import load_scenario
from usv_envs.rollout import rollout, run_metrics

pytestmark = [pytest.mark.slow, pytest.mark.filterwarnings("ignore::UserWarning")]

SHIPPED = sorted(p.name for p in Path(str(resources.files("baselines").joinpath("pretrained"))).iterdir() if p.is_dir())


# the study folders are not in the package (nor the wheel): read from the repository root (issue 20)
STUDIES_DIR = Path(__file__).resolve().parents[1] / "studies"
INDEX = json.loads(resources.files("baselines").joinpath("pretrained", "index.json").read_text())
KEYS = ("rmse_position", "rmse_position_after_10s", "rmse_heading", "control_energy", "saturation_fraction")


def test_every_builtin_scenario_has_shipped_ppo_and_sac_leaders():
    from usv_envs.scenario import BUILTIN_SCENARIOS

    assert SHIPPED == sorted(f"{a}_{s}" for a in ("ppo", "sac") for s in BUILTIN_SCENARIOS)
    assert sorted(INDEX) == SHIPPED  # scripts/models.py index wrote an entry for each


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_leader_is_documented_and_loads(name):
    algo, scenario = name.split("_", 1)
    path = pretrained_path(algo, scenario)
    assert path is not None and path.name == name
    meta = json.loads((path / "config.json").read_text())
    assert meta["algo"] == algo and meta["seed"] == 0 and meta["follower"] == "none"
    # trained on the built-in itself (compared resolved: every field, defaults filled in); those made before
    # the built-ins randomized their seeds (0.3) on the same task, vessel and disturbances without the draws
    trained = load_scenario(meta["scenario"]).config
    assert trained in (load_scenario(scenario).config, load_scenario(scenario).without_randomization().config)
    hp = dict(meta["hyperparams"])
    if "control_period" in hp:  # before 0.4 the frame skip was an own key; it is rl-zoo3's env_kwargs now
        hp["env_kwargs"] = {"control_period": hp.pop("control_period"), "normalize_actions": True}
    assert hp == load_hyperparams(algo)  # the shipped file, as it is now
    assert "stable_baselines3" in meta["versions"]
    assert f"usv-stackelberg train {algo} --scenario {scenario} --seed 0" in INDEX[name]["command"]
    leader = SB3Leader.load(path)
    assert leader.act(np.zeros(14)).shape == (3,)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_leader_reproduces_its_indexed_metrics(name):
    # the numbers scripts/models.py index measured when the model was shipped: a difference
    # means the env, the loading or the normalization changed what the policy sees or does
    algo, scenario = name.split("_", 1)
    leader = make_controller(algo, scenario)  # no --model: the shipped one
    saved = load_scenario(json.loads((pretrained_path(algo, scenario) / "config.json").read_text())["scenario"])
    m = run_metrics(rollout(leader, saved, seed=0))  # as indexed: on the scenario it was trained for
    assert not m["diverged"] and m["rmse_position_after_10s"] < 2.0  # tracks (with no force: 22 m on paper)
    for k in KEYS:
        assert m[k] == pytest.approx(INDEX[name][k], rel=1e-6, abs=1e-9), k


def test_a_file_reusing_a_builtin_name_gets_no_shipped_model(tmp_path):
    import yaml

    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"] = 5.0
    assert pretrained_path("ppo", load_scenario(cfg)) is None
    assert pretrained_path("ppo", "stormy") is None


# (folder, algorithm, the version that trained it): body_frame was trained in the 0.6 work before the version
# string moved on; sac_reward_scale holds SAC only
STUDIES = [(f, a, "0.5.0") for f in ("seeds_paper", "tuned_paper", "body_frame") for a in ("ppo", "sac")]
STUDIES += [("sac_reward_scale", "sac", "0.6.0")]


@pytest.mark.parametrize("folder, algo, version", STUDIES)
def test_the_training_seed_study_folders_record_their_seeds(folder, algo, version):
    # studies/seeds_paper: three training seeds of each leader with the 0.5 hyperparameters;
    # tuned_paper: the J2 sweeps' best configurations under 0.5; body_frame: obs_frame body; sac_reward_scale:
    # reward_scale 0.001 (0.6); each with its evaluation on seeds 0-9
    root = STUDIES_DIR / folder
    study = json.loads((root / f"{algo}.json").read_text())
    assert [m["training_seed"] for m in study["models"]] == [0, 1, 2] and study["seeds"] == list(range(10))
    for s in range(3):
        meta = json.loads((root / f"{algo}_seed{s}" / "config.json").read_text())
        assert meta["seed"] == s and meta["algo"] == algo and meta["versions"]["usv_stackelberg"] == version
        assert SB3Leader.load(root / f"{algo}_seed{s}").act(np.zeros(14)).shape == (3,)
        kw = meta["hyperparams"].get("env_kwargs", {})
        assert (kw.get("obs_frame") == "body") == (folder == "body_frame")
        assert meta["hyperparams"].get("reward_scale") == (0.001 if folder == "sac_reward_scale" else None)
    spread = study["across_training_seeds"]["J2"]
    assert spread["models_with_a_value"] == 3 and spread["std"] > 0  # the seeds differ


def test_a_tuned_leader_reproduces_its_recorded_evaluation():
    from stackelberg_irl.experiments.evaluation import evaluate

    root = STUDIES_DIR / "tuned_paper"
    study = json.loads((root / "ppo.json").read_text())
    runs = evaluate(make_controller("ppo", "paper", str(root / "ppo_seed0")), "paper", list(range(10)))["runs"]
    assert np.mean([r["J2"] for r in runs]) == pytest.approx(study["models"][0]["mean"]["J2"], rel=1e-9)
