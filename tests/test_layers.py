"""The layers import one way, and no module imports itself back (parsed from the source, every import
statement counted, including those inside functions).

    usv_envs (+ the Gymnasium plugin)   the simulator and the envs
    baselines                           controllers to compare; imports usv_envs only
    stackelberg_irl (the learner)       imports usv_envs only
    stackelberg_irl.experiments         the only code that imports both baselines and the learner
    stackelberg_irl.cli                 argument parsing and calls; nothing imports it
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("usv_envs", "baselines", "stackelberg_irl")
ALLOWED = {
    "simulator": {"simulator"},
    "baselines": {"simulator", "baselines"},
    "learner": {"simulator", "learner"},
    "experiments": {"simulator", "baselines", "learner", "experiments"},
    "cli": {"simulator", "baselines", "learner", "experiments", "cli"},  # the cli package imports its own modules
}


def layer(module: str) -> str:
    if module == "usv_envs_gym_plugin" or module.split(".")[0] == "usv_envs":
        return "simulator"
    if module.split(".")[0] == "baselines":
        return "baselines"
    if module == "stackelberg_irl.cli" or module.startswith("stackelberg_irl.cli."):
        return "cli"
    if module.startswith("stackelberg_irl.experiments"):
        return "experiments"
    return "learner"


def modules() -> dict[str, Path]:
    found = {"usv_envs_gym_plugin": ROOT / "usv_envs_gym_plugin.py"}
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            found[name] = path
    return found


def imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """The project modules that ``name`` imports (anywhere in the file)."""
    is_pkg = path.name == "__init__.py"
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module
            targets = [prefix] + [f"{prefix}.{a.name}" for a in node.names]
        for t in targets:
            while t and t not in known:  # the deepest project module the import names
                t = t.rpartition(".")[0]
            if t:
                out.add(t)
    out.discard(name)
    return out


GRAPH = {name: imports(name, path, modules()) for name, path in modules().items()}


def test_the_graph_sees_the_whole_project():
    assert {"usv_envs.simulator", "baselines.dob_smc", "stackelberg_irl.learner", "stackelberg_irl.cli"} <= set(GRAPH)
    assert "usv_envs.simulator" in GRAPH["usv_envs.gym_env"]  # a relative import is resolved
    assert "stackelberg_irl.vessel" in GRAPH["stackelberg_irl.experiments.controllers"]  # so is '..vessel'
    assert "stackelberg_irl.experiments.benchmark" in GRAPH["stackelberg_irl.cli.benchmark"]  # packages' modules too


@pytest.mark.parametrize("name", sorted(GRAPH))
def test_imports_point_down_the_layers(name):
    bad = sorted(m for m in GRAPH[name] if layer(m) not in ALLOWED[layer(name)])
    assert not bad, f"{name} ({layer(name)}) imports {bad}"


def test_nothing_imports_the_cli():
    # the cli package's own modules import each other; nothing outside it imports any of them
    assert not [n for n, deps in GRAPH.items() if layer(n) != "cli" and any(layer(d) == "cli" for d in deps)]
    assert layer("stackelberg_irl.cli.benchmark") == "cli" and layer("stackelberg_irl.client") == "learner"


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` (depth-first), or None."""
    state: dict[str, int] = {}  # 1: on the stack, 2: done

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                return path[path.index(dep) :] + [dep]
            if dep not in state and (found := visit(dep, path + [dep])):
                return found
        state[node] = 2
        return None

    for n in sorted(graph):
        if n not in state and (found := visit(n, [n])):
            return found
    return None


def test_no_import_cycle():
    cycle = find_cycle(GRAPH)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_checks_can_fail():
    # an upward import is outside the allowed layers, and a cycle (direct or through a third module) is found
    assert layer("stackelberg_irl.experiments.benchmark") not in ALLOWED[layer("baselines.dob_smc")]
    assert layer("baselines") not in ALLOWED[layer("stackelberg_irl.vessel")]
    assert layer("stackelberg_irl.learner") not in ALLOWED[layer("usv_envs.gym_env")]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None
    # a cycle that a function-level import could hide (the learner importing the controller that imports it)
    # would be found
    graph = {k: set(v) for k, v in GRAPH.items()}
    graph["stackelberg_irl.learner"].add("stackelberg_irl.vessel.controller")
    assert find_cycle(graph) is not None
