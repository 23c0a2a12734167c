"""``usv-stackelberg scenarios``: the built-ins' table shows what sets each apart, and one scenario prints as
a YAML template whose fields carry their units and which loads back to the same scenario."""

import pytest
import yaml

from usv_envs import BUILTIN_SCENARIOS, load_scenario
from usv_envs.describe import FIELD_NOTES, annotated_yaml, describe_builtins


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_the_template_loads_back_to_the_same_scenario(name):
    text = annotated_yaml(name)
    assert load_scenario(yaml.safe_load(text)).config == load_scenario(name).config
    lines = text.splitlines()
    assert lines[0].startswith(f"# scenario {name}, every field resolved")
    for key in ("horizon", "initial", "actuator_limits", "costs", "gamma1"):  # each top-level field explained
        line = next(ln for ln in lines if ln.startswith(f"{key}:") or ln.startswith(f"  {key}:"))
        assert "#" in line or key in ("initial",), line
    eta = next(ln for ln in lines if ln.startswith("  eta: ["))  # lists of numbers on one line, with units
    assert eta.endswith(f"# {FIELD_NOTES['initial.eta']}")


def test_the_table_shows_what_sets_realistic_apart():
    table = describe_builtins().splitlines()
    assert table[0].split()[:2] == ["name", "horizon"] and len(table) == 1 + len(BUILTIN_SCENARIOS)
    realistic = next(row for row in table if row.startswith("realistic"))
    assert "sensor noise and bias" in realistic and "thruster lag 0.1 s" in realistic
    assert "nominal mass 10 % low" in realistic
    paper = next(row for row in table if row.startswith("paper "))
    assert "paper / none" in paper and "sensor" not in paper
