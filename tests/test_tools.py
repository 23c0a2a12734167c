"""The tools with subcommands (issue 20): ``usv-stackelberg study NAME``, ``scripts/bench.py NAME`` and
``scripts/models.py NAME``. Every registered name parses ``--help``, and one study reproduces a result
committed under ``studies/``."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from stackelberg_irl.cli import main as cli
from stackelberg_irl.experiments.studies import STUDIES
from stackelberg_irl.experiments.studies.training_seeds import KEYS

ROOT = Path(__file__).resolve().parents[1]


def script(name: str):
    """``scripts/NAME.py`` as a module (``scripts/`` on the path first, for its helpers, as when it is run)."""
    if str(ROOT / "scripts") not in sys.path:
        sys.path.insert(0, str(ROOT / "scripts"))
    spec = importlib.util.spec_from_file_location(f"scripts_{name}", ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def help_text(main, argv, capsys) -> str:
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 0
    return capsys.readouterr().out


def test_the_study_command_lists_every_study(capsys):
    out = help_text(cli, ["study", "--help"], capsys)
    assert set(STUDIES) == {"irl-vessel", "j2-structure", "model-free-heading", "training-seeds"}
    assert all(name in out for name in STUDIES)


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_every_study_parses_help(name, capsys):
    out = help_text(cli, ["study", name, "--help"], capsys)
    assert out.startswith(f"usage: usv-stackelberg study {name}") and "--out" in out


@pytest.mark.parametrize(
    "tool, registry, names",
    [
        ("bench", "BENCHES", {"benchmark", "cli", "env", "learner", "model-flips", "optimum"}),
        ("models", "TOOLS", {"index", "tb-scalars"}),
    ],
)
def test_every_script_subcommand_parses_help(tool, registry, names, capsys):
    module = script(tool)
    assert set(getattr(module, registry)) == names
    listing = help_text(module.main, ["--help"], capsys)
    for name in names:
        assert name in listing
        assert help_text(module.main, [name, "--help"], capsys).startswith(f"usage: scripts/{tool}.py {name}")


def test_a_study_refuses_an_unknown_section(capsys):
    with pytest.raises(SystemExit) as stop:
        cli(["study", "j2-structure", "--sections", "structure,nope"])
    assert stop.value.code == 2 and "unknown ['nope']" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli(["study", "no-such-study"])


def test_the_training_seed_study_reproduces_its_committed_result(tmp_path):
    # known answer: studies/tuned_paper/ppo.json, written by this study (then scripts/seed_study.py) in 0.5;
    # one of its three models, on the same scenario and evaluation seeds
    out = tmp_path / "ppo.json"
    model = ROOT / "studies" / "tuned_paper" / "ppo_seed0"
    argv = ["study", "training-seeds", "--controller", "ppo", "--models", str(model), "--seeds", "0-9"]
    assert cli([*argv, "--out", str(out)]) == 0
    got, recorded = json.loads(out.read_text()), json.loads((model.parent / "ppo.json").read_text())
    assert got["scenario"] == recorded["scenario"] == "paper" and got["seeds"] == recorded["seeds"]
    new, old = got["models"][0], recorded["models"][0]
    assert (new["training_seed"], new["diverged"], new["settled_runs"]) == (0, old["diverged"], old["settled_runs"])
    for key in KEYS:
        assert new["mean"][key] == (None if old["mean"][key] is None else pytest.approx(old["mean"][key], rel=1e-9))
    spread = got["across_training_seeds"]["J2"]
    assert spread == {"mean": new["mean"]["J2"], "std": 0.0, "models_with_a_value": 1}
