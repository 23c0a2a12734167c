"""Every example runs (a short budget each, in a fresh interpreter, as a user runs it) and says what it
promises; the README's tour and the getting-started page's code run verbatim."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(args, cwd, timeout=900):
    out = subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_your_own_scenario(tmp_path):
    out = run([str(ROOT / "examples/my_scenario.py"), "--seeds", "0-1", "--horizon", "3"], tmp_path)
    assert "scenario harbour-circle: 3 s at dt = 0.01 s, 2 disturbances" in out
    assert re.search(r"dob-smc +J2 +\d", out) and re.search(r"irl-no-learning +J2 +\d", out)


def test_your_own_controller_in_the_benchmark(tmp_path):
    argv = [str(ROOT / "examples/my_controller.py"), "--scenarios", "calm", "--seeds", "0-1", "--horizon", "3"]
    run([*argv, "--out", str(tmp_path / "mine")], tmp_path)
    report = (tmp_path / "mine" / "report.md").read_text()
    assert "| metric | my_controller:ComputedTorque | irl | dob-smc |" in report
    assert (tmp_path / "mine" / "error_distributions.png").stat().st_size > 0


def test_training_the_irl_leader_on_your_scenario(tmp_path):
    argv = [str(ROOT / "examples/train_irl_on_my_scenario.py"), "--episodes", "1", "--horizon", "3"]
    out = run([*argv, "--seeds", "0", "--out", str(tmp_path / "irl")], tmp_path)
    assert "trained 1 episodes on harbour-circle" in out and (tmp_path / "irl" / "model.pt").is_file()
    assert re.search(r"untrained +J2", out) and re.search(r"trained +J2", out)


@pytest.mark.slow
def test_an_sb3_leader_through_rl_zoo3(tmp_path):
    out = run(
        [str(ROOT / "examples/sb3_leader_rl_zoo3.py"), "--steps", "256", "--out", str(tmp_path / "ppo")], tmp_path
    )
    assert "rl_zoo3.enjoy" in out and (tmp_path / "ppo" / "zoo" / "ppo" / "USVStackelberg-v0_1").is_dir()
    assert "RMSE after 30 s" in out  # the project's evaluate of the same leader


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


@pytest.mark.parametrize("page", ["README.md", "docs/getting-started.md"])
def test_the_tour_runs_verbatim(page, tmp_path):
    blocks = python_blocks(ROOT / page)
    assert blocks, f"{page} has no python block"
    for code in blocks:
        script = tmp_path / "tour.py"
        script.write_text(code)
        run([str(script)], tmp_path)


def test_the_scenario_guide_names_every_type_and_field():
    import dataclasses
    import inspect

    import usv_envs.disturbances as disturbances
    import usv_envs.references as references

    guide = (ROOT / "docs/guides/scenarios.md").read_text()
    refs, dists = guide.split("### Reference types")[1].split("### Disturbance types")

    def row(section: str, kind: str) -> str:
        rows = [line for line in section.splitlines() if line.startswith(f"| `{kind}` |")]
        assert rows, f"no row for {kind}"
        return rows[0]

    for kind in (*references.REFERENCES, "paper", "piecewise"):
        row(refs, kind)
    for kind, cls in references.REFERENCES.items():
        for field in (f.name for f in dataclasses.fields(cls) if not f.name.startswith("_")):
            assert f"`{field}`" in row(refs, kind), (kind, field)
    assert "`segments`" in row(refs, "piecewise")
    for cls in vars(disturbances).values():
        kind = getattr(cls, "type_name", None)
        if inspect.isclass(cls) and kind not in (None, "base"):
            skip = {"self", "batch", "dt", "vessel"}
            for field in (p for p in inspect.signature(cls).parameters if p not in skip):
                assert f"`{field}`" in row(dists, kind), (kind, field)
