"""A new controller is one file plus one registry entry: ``tests/example_controller.py`` is the file, the
entries below are registered with :func:`stackelberg_irl.experiments.controllers.register`, and the
controller then runs through the normal paths (make_controller, evaluate, the benchmark, the CLI) with no
other code naming it. Its capability fields decide the rest: an entry without a fresh form
(``build=None``) needs a model, and uses the one it ships for a scenario."""

import json

import pytest
from conftest import write_short_scenarios
from example_controller import Damper

from stackelberg_irl.cli import main
from stackelberg_irl.experiments.benchmark import BenchmarkSpec, benchmark, make_cells
from stackelberg_irl.experiments.controllers import REGISTRY, ControllerSpec, make_controller, register
from stackelberg_irl.experiments.evaluation import evaluate

# the one entry: how to build it fresh and how to load a saved one
DAMPER = ControllerSpec(
    name="damper",
    description="a proportional damper on the velocity error (tests/example_controller.py)",
    build=Damper,
    load=lambda path, sc: Damper.load(path, scenario=sc),
)


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    return write_short_scenarios(tmp_path_factory.mktemp("sc"), ("calm",), horizon=2.0)[0]


@pytest.fixture
def registered():
    added = []

    def add(spec):
        added.append(register(spec).name)
        return spec

    yield add
    for name in added:
        del REGISTRY[name]


def test_a_registered_controller_runs_through_evaluate_and_the_benchmark(registered, short, tmp_path):
    registered(DAMPER)
    ctrl = make_controller("damper", short)
    assert isinstance(ctrl, Damper)
    result = evaluate(ctrl, short, [0, 1])
    assert result["controller"] == "damper" and len(result["runs"]) == 2 and result["runs"][0]["J2"] > 0
    paths = benchmark(BenchmarkSpec(["damper", "dob-smc"], [short], [0, 1], out=tmp_path, workers=1))
    res = json.loads((tmp_path / "results.json").read_text())
    rows = [r for r in res["runs"] if r["controller"] == "damper"]
    assert [r["seed"] for r in rows] == [0, 1]
    assert [r["J2"] for r in rows] == [r["J2"] for r in result["runs"]]  # the benchmark's numbers are evaluate's
    assert "damper" in res["summary"]["calm"]["nominal"] and tmp_path / "report.md" in paths


def test_the_cli_offers_a_registered_controller(registered, short, tmp_path, capsys):
    registered(DAMPER)
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--controller", "damper", "--scenario", short, "--seeds", "0", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["controller"] == "damper"
    assert main(["simulate", "--controller", "damper", "--scenario", short, "--out", str(tmp_path / "sim")]) == 0


def test_a_controller_that_needs_a_model_uses_the_one_it_ships(registered, short, tmp_path):
    shipped = tmp_path / "damper.json"
    Damper(short, gain=7.0).save(shipped)
    registered(
        ControllerSpec(
            name="damper-trained",
            description="a damper that has no fresh form: a model ships for the calm scenario only",
            build=None,
            load=lambda path, sc: Damper.load(path, scenario=sc),
            pretrained=lambda sc: shipped if sc.name == "calm" else None,
        )
    )
    assert REGISTRY["damper-trained"].needs_model and not DAMPER.needs_model
    assert make_controller("damper-trained", short).gain == 7.0
    assert [c.model for c in make_cells(["damper-trained"], [short], [0])] == [str(shipped)]
    with pytest.raises(ValueError, match="needs --model"):
        make_controller("damper-trained", "paper")
    with pytest.raises(ValueError, match="needs a trained model"):
        make_cells(["damper-trained"], ["paper"], [0])


def test_a_name_is_registered_once(registered):
    with pytest.raises(ValueError, match="already registered"):
        register(REGISTRY["dob-smc"])
    with pytest.raises(ValueError, match="train must be one of"):
        ControllerSpec(name="x", description="", build=None, load=Damper.load, train="somehow")
