"""A new controller is one file plus one registry entry: ``tests/example_controller.py`` is the file, the
entries below are registered with :func:`stackelberg_irl.experiments.controllers.register`, and the
controller then runs through the normal paths (make_controller, evaluate, the benchmark, the CLI) with no
other code naming it. Its capability fields decide the rest: an entry without a fresh form
(``build=None``) needs a model, and uses the one it ships for a scenario."""

import json
from importlib.metadata import EntryPoint

import pytest
from conftest import write_short_scenarios
from example_controller import Damper
from markdown_tables import assert_well_formed

from stackelberg_irl.cli import main
from stackelberg_irl.experiments.benchmark import BenchmarkSpec, benchmark, make_cells
from stackelberg_irl.experiments.controllers import (
    REGISTRY,
    ControllerSpec,
    make_controller,
    register,
    register_controller,
    resolve,
)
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


@pytest.fixture
def registered_names():
    """Registers nothing itself: takes a spec already registered and removes it afterwards."""
    added = []

    def keep(spec):
        added.append(spec.name)
        return spec

    yield keep
    for name in added:
        REGISTRY.pop(name, None)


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


# ---------------------------------------------------------------- without any registration: a reference
REFERENCE = "example_controller:Damper"  # tests/ is on sys.path (conftest), so the module imports by name


@pytest.fixture
def figure_texts(monkeypatch):
    """Every text of every figure the plots save (titles, tick labels, legends), by file name."""
    import stackelberg_irl.experiments.plots as plots

    texts: dict[str, list[str]] = {}
    save = plots._save

    def capture(plt, fig, paths, path):
        fig.canvas.draw()  # tick labels get their text when drawn
        texts[path.name] = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]
        save(plt, fig, paths, path)

    monkeypatch.setattr(plots, "_save", capture)
    return texts


def test_a_reference_runs_through_the_python_api(short):
    ctrl = make_controller(REFERENCE, short)
    assert isinstance(ctrl, Damper) and resolve(REFERENCE).build is Damper
    result = evaluate(ctrl, short, [0, 1])
    direct = evaluate(Damper(short), short, [0, 1])
    assert [r["J2"] for r in result["runs"]] == [r["J2"] for r in direct["runs"]] and result["runs"][0]["J2"] > 0
    assert resolve(REFERENCE).description.startswith("``tau = clip(-gain theta)``")  # the factory's docstring
    assert REFERENCE not in REGISTRY  # a reference is resolved, not registered


def test_a_reference_runs_through_every_command_its_numbers_in_the_report_and_the_plots(
    short, tmp_path, capsys, figure_texts
):
    out = tmp_path / "eval.json"
    assert main(["evaluate", "--controller", REFERENCE, "--scenario", short, "--seeds", "0-1", "--json", str(out)]) == 0
    evaluated = json.loads(out.read_text())
    assert evaluated["controller"] == REFERENCE and len(evaluated["runs"]) == 2
    assert main(["simulate", "--controller", REFERENCE, "--scenario", short, "--out", str(tmp_path / "sim")]) == 0
    assert json.loads((tmp_path / "sim" / "metrics.json").read_text())["J2"] == evaluated["runs"][0]["J2"]
    bench = tmp_path / "bench"
    argv = ["benchmark", "--controllers", f"{REFERENCE},dob-smc", "--scenarios", short, "--seeds", "0-1"]
    assert main([*argv, "--workers", "2", "--out", str(bench)]) == 0  # the reference resolves in the workers too
    res = json.loads((bench / "results.json").read_text())
    rows = [r for r in res["runs"] if r["controller"] == REFERENCE]
    assert [r["J2"] for r in rows] == [r["J2"] for r in evaluated["runs"]]  # the benchmark's numbers are evaluate's
    report = (bench / "report.md").read_text()
    assert f"| metric | {REFERENCE} | dob-smc |" in report and assert_well_formed(report) == 1
    assert f"  - {REFERENCE}: ``tau = clip(-gain theta)``" in report  # what it is, from its own docstring
    assert REFERENCE in figure_texts["error_distributions.png"]  # its box
    assert f"{REFERENCE} (seed 0)" in figure_texts["trajectories.png"]  # its path
    assert f"{REFERENCE} (seed 0)" in figure_texts["transients.png"]


def test_register_controller_names_a_factory(registered_names, short, tmp_path):
    spec = registered_names(register_controller("damper-7", lambda sc: Damper(sc, gain=7.0), description="k = 7"))
    assert make_controller("damper-7", short).gain == 7.0 and spec.description == "k = 7"
    saved = tmp_path / "d.json"
    Damper(short, gain=3.0).save(saved)
    with pytest.raises(ValueError, match="^controller damper-7 cannot load --model .*no load"):
        make_controller("damper-7", short, saved)  # a lambda has no load: said, not guessed
    registered_names(register_controller("damper-class", Damper))
    assert make_controller("damper-class", short, saved).gain == 3.0  # Damper.load
    assert REGISTRY["damper-class"].description.startswith("``tau = clip(-gain theta)``")
    with pytest.raises(ValueError, match="already registered"):
        register_controller("damper-class", Damper)
    with pytest.raises(ValueError, match="^register_controller: name must be"):
        register_controller("a name", Damper)
    with pytest.raises(ValueError, match="^register_controller: factory must be callable"):
        register_controller("damper-x", 5)


def test_an_installed_plugin_is_a_name(monkeypatch, short):
    import stackelberg_irl.experiments.controllers as controllers

    plugin = EntryPoint(name="damper-plugin", value=REFERENCE, group=controllers.ENTRY_POINT_GROUP)
    monkeypatch.setattr(controllers, "entry_points", lambda group: [plugin] if group == plugin.group else [])
    monkeypatch.setattr(controllers, "_RESOLVED", {})
    assert isinstance(make_controller("damper-plugin", short), Damper)
    assert resolve("damper-plugin").name == "damper-plugin"


class NotAController:
    """A factory whose product has no act."""

    def __init__(self, scenario) -> None:
        self.scenario = scenario


@pytest.mark.parametrize(
    "name, message",
    [
        ("no_such_module_here:Factory", "cannot import module 'no_such_module_here'"),
        ("example_controller:Nope", "module 'example_controller' has no attribute 'Nope'"),
        ("example_controller:np", "example_controller:np is a module, not a factory or a ControllerSpec"),
        ("example controller:Damper", "is not a reference 'module:factory'"),
        ("test_new_controller:NotAController", "returned a NotAController without act, reset"),
        ("nothing-by-this-name", "controller must be one of .* a reference 'module:factory' or an installed plugin"),
    ],
)
def test_a_bad_controller_is_one_line_naming_what_is_wrong(name, message, short, capsys):
    with pytest.raises(ValueError, match=message):
        make_controller(name, short)
    assert main(["evaluate", "--controller", name, "--scenario", short]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("usv-stackelberg: error: ")
    if "returned" not in message:  # a name that does not resolve stops the grid before any run; a bad
        with pytest.raises(ValueError, match="^--controllers: "):  # product is found where it is built
            make_cells([name], [short], [0])


def test_a_reference_to_a_spec_takes_the_name_it_is_given(short):
    spec = resolve("test_new_controller:DAMPER")
    assert spec.name == "test_new_controller:DAMPER" and spec.build is Damper and DAMPER.name == "damper"
