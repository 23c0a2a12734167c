"""The YAML reader shared by scenario and hyperparameter files (usv_envs.yamlfile): a bounded read that
trusts no reported size, one document, aliases, nodes and depth bounded, and every refusal one line
``FILE:LINE:COL: what``."""

import os
import re
from pathlib import Path

import pytest
import yaml

from baselines.sb3 import load_hyperparams
from stackelberg_irl.cli import main
from usv_envs import load_scenario, yamlfile
from usv_envs.yamlfile import read_text, safe_yaml

PARSERS = [pytest.param(yaml.SafeLoader, id="python-parser")]
if getattr(yaml, "CSafeLoader", None) is not None:
    PARSERS.append(pytest.param(yaml.CSafeLoader, id="libyaml-parser"))


@pytest.fixture(params=PARSERS)
def parser(request, monkeypatch):
    """Each case under both of PyYAML's parsers (the reader takes libyaml's when it is there)."""
    monkeypatch.setattr(yamlfile, "_LOADER", request.param)
    return request.param


def one_line(err: pytest.ExceptionInfo) -> str:
    message = str(err.value)
    assert "\n" not in message and message
    return message


# (the file's bytes, the line and column of the refusal, what the message says)
BROKEN = [
    (b"name: x\nhorizon: 5\x00\n", 2, 11, "a NUL byte"),
    (b"name: a\n---\nname: b\n", 2, 1, "a second YAML document"),
    (b"name: a\nhorizon: !!python/object:os.system {}\n", 2, 10, "python/object"),
    (b"name: a\n  horizon: [1, 2\n", 2, 10, "not valid YAML"),
    (b"name: a\x01\n", 1, 8, "the character U+0001"),
]


@pytest.mark.parametrize("content, line, col, what", BROKEN, ids=["nul", "documents", "python-tag", "invalid", "ctrl"])
def test_broken_files_are_one_line_with_file_line_and_column(tmp_path, parser, content, line, col, what):
    path = tmp_path / "s.yaml"
    path.write_bytes(content)
    with pytest.raises(ValueError) as err:
        load_scenario(path)
    message = one_line(err)
    assert what in message
    at = re.search(rf"^scenario file {re.escape(str(path))}:(\d+):(\d+): ", message)
    assert at, message
    if what != "not valid YAML":  # where the parser itself stops differs between the two parsers
        assert (int(at[1]), int(at[2])) == (line, col)
    else:
        assert int(at[1]) == line
    hp = tmp_path / "hp.yml"
    hp.write_bytes(b"USVStackelberg-v0: {n_envs: 1}\n" + content)
    with pytest.raises(ValueError) as err:
        load_hyperparams("ppo", hp)
    assert re.match(rf"{re.escape(str(hp))}:\d+:\d+: ", one_line(err)) and what in str(err.value)


def test_the_cli_prints_a_broken_scenario_in_one_line(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_bytes(b"name: a\n---\nname: b\n")
    assert main(["scenarios", str(path)]) == 2
    err = capsys.readouterr().err
    what = "a second YAML document (after ---); a file holds one"
    assert err == f"usv-stackelberg: error: scenario file {path}:2:1: {what}\n"


def test_aliases_nodes_and_depth_are_bounded_before_anything_is_built(tmp_path, parser):
    def refused(text):
        with pytest.raises(ValueError) as err:
            safe_yaml(text, "f.yaml")
        return one_line(err)

    bomb = ['a: &a ["x","x","x","x","x","x","x","x","x"]']  # 9^8 strings, 72 aliases (the 51st is the sixth on line 7)
    bomb += [f"{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]" for p, c in zip("abcdefgh", "bcdefghi")]
    assert refused("\n".join(bomb)) == "f.yaml uses 72 YAML aliases; at most 50 are allowed (alias 51 at 7:23)"
    # 48 aliases (under the limit) that double at each of 24 levels: 2^25 nodes once expanded
    doubling = ["l0: &l0 [x, x]"] + [f"l{i}: &l{i} [*l{i - 1}, *l{i - 1}]" for i in range(1, 25)]
    assert "more than 20,000 YAML nodes once its aliases are expanded" in refused("\n".join(doubling))
    long_list = "[" + ", ".join(["1"] * 30_000) + "]"
    assert refused(long_list) == "f.yaml:1:59999: more than 20,000 YAML nodes; at most 20,000 are read"  # the 20,001st
    assert refused("a: " + "[" * 40 + "]" * 40) == "f.yaml:1:35: nested more than 32 levels deep; at most 32"
    assert refused("a: &a [1, *a]") == "f.yaml:1:11: the alias *a refers to a node it is inside of (a cycle)"
    assert refused("a: *b") == "f.yaml:1:4: the alias *b has no anchor &b before it"
    assert "not valid YAML: Exceeds the limit (4300 digits)" in refused("a: " + "1" * 5000)
    # what stays: 32 levels, 50 aliases, an anchor used beside itself
    deepest = []
    for _ in range(31):
        deepest = [deepest]
    assert safe_yaml("[" * 32 + "]" * 32, "f") == deepest  # the top level counts: 32 levels in all
    assert safe_yaml("a: &a 1\nb: [" + ", ".join(["*a"] * 50) + "]", "f")["b"] == [1] * 50
    assert safe_yaml("a: &a {x: 1}\nb: *a\n", "f") == {"a": {"x": 1}, "b": {"x": 1}}
    assert safe_yaml("", "f") is None


def test_a_file_is_read_with_a_byte_cap_whatever_its_reported_size(tmp_path, monkeypatch):
    # a /proc file reports a size of 0 (it passed the old stat-based 1 MB cap): the cap counts what is read
    status = Path("/proc/self/status")
    if not status.is_file():
        pytest.skip("no /proc/self/status on this system")
    assert os.stat(status).st_size == 0 and len(status.read_bytes()) > 200
    link = tmp_path / "s.yaml"
    link.symlink_to(status)
    monkeypatch.setattr(yamlfile, "MAX_FILE_BYTES", 200)
    with pytest.raises(ValueError) as err:
        load_scenario(link)
    assert one_line(err) == f"scenario file {link} is more than 200 bytes; at most 200 are read"
    with pytest.raises(ValueError, match="is more than 200 bytes"):
        load_hyperparams("ppo", link)
    exact = tmp_path / "exact.yaml"
    exact.write_bytes(b"a: " + b"x" * 197)  # 200 bytes: read
    assert read_text(exact, "f") == "a: " + "x" * 197


def test_a_large_file_pipe_folder_or_bad_bytes_are_named(tmp_path):
    big = tmp_path / "big.yml"
    big.write_bytes(b"USVStackelberg-v0: {n_envs: 1}\n# " + b"x" * 1_000_000)
    with pytest.raises(ValueError) as err:
        load_hyperparams("ppo", big)
    assert one_line(err) == f"--hyperparams {big} is more than 1,000,000 bytes; at most 1,000,000 are read"
    fifo = tmp_path / "fifo.yml"
    os.mkfifo(fifo)  # opened without blocking, then refused: nothing waits for a writer
    with pytest.raises(ValueError, match=r"fifo.yml: is not a regular file \(a pipe or a device is not read\)$"):
        load_hyperparams("ppo", fifo)
    with pytest.raises(ValueError, match=r"is a folder, not a file$"):
        load_hyperparams("ppo", tmp_path)
    with pytest.raises(ValueError, match=r"missing.yml: cannot read it \(No such file or directory\)$"):
        load_hyperparams("ppo", tmp_path / "missing.yml")
    latin = tmp_path / "latin.yml"
    latin.write_bytes(b"USVStackelberg-v0: {policy: caf\xe9}\n")
    with pytest.raises(ValueError, match=r"latin.yml is not UTF-8 text \(byte 31: invalid continuation byte\)$"):
        load_hyperparams("ppo", latin)


def test_a_long_or_multi_line_string_is_neither_a_name_nor_a_path():
    text = load_scenario("paper").to_yaml()  # a scenario's YAML text, ~1,500 characters: not read as a file
    assert len(text) > 1000
    with pytest.raises(ValueError) as err:
        load_scenario(text)
    message = one_line(err)
    assert message.startswith("scenario must be a built-in name ['paper', 'calm', 'waves', 'current', 'gusts',")
    assert f"... ({len(text):,} characters) is neither (YAML text is not read as a scenario" in message
    assert len(message) < 400
    for name in ("x" * 100_000, "x" * 300, "a\x00b"):  # too long for the OS (File name too long), a NUL
        with pytest.raises(ValueError, match="is neither$"):
            load_scenario(name)
    assert load_scenario(Path("paper")).name == "paper"  # a built-in's name, even as a Path
