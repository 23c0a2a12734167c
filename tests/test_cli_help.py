"""What the command line says of itself: help without reStructuredText markup, what reproduce-paper
writes, the defaults it uses, and where each command's outputs went."""

import re

import pytest

from stackelberg_irl.cli import build_parser, main


def helps():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    yield "usv-stackelberg", parser.format_help()
    for name, p in sub.choices.items():
        yield name, p.format_help()


def test_no_help_shows_restructuredtext_markup():
    for name, text in helps():
        assert not re.search(r":(mod|func|class|meth|data|attr):`|``", text), name


def test_reproduce_paper_says_what_it_writes():
    text = dict(helps())["reproduce-paper"]
    for output in ("fig2_trajectories.png", "fig6_inputs.png", "metrics.json", "metrics.md"):
        assert output in text


@pytest.mark.parametrize(
    "command, option, default",
    [("benchmark", "--scenarios", "paper,waves,current,gusts"), ("benchmark", "--controllers", "irl,dob-smc,ppo,sac")],
)
def test_a_default_is_in_the_help(command, option, default):
    text = "".join(dict(helps())[command].split())  # argparse wraps at spaces and hyphens
    assert option in text and f"(default:{default}" in text


def test_simulate_says_what_it_wrote(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["simulate", "--controller", "zero", "--scenario", "calm", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    for name in ("trajectory.csv", "metrics.json", "trajectory.png"):
        assert str(out / name) in said and (out / name).is_file()
