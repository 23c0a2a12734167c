"""Regressions of a fresh-eyes review of the bounded reading (issue 23): each input below gave a traceback, a
multi-line or unnamed error, a silently dropped value, an hour-long check or an unbounded allocation."""

import io
import json
import shutil
import zipfile
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines.sb3 import SB3Leader, load_hyperparams
from baselines.sb3.hyperparams_schema import MAX_POLICY_PARAMETERS, check_entry
from stackelberg_irl.cli import main
from stackelberg_irl.vessel import IRLController
from usv_envs import load_scenario
from usv_envs.files import INTEGRITY, seal_files
from usv_envs.reading import MAX_ZIP_ENTRIES, json_depth
from usv_envs.rollout import rollouts
from usv_envs.yamlfile import safe_yaml

SHIPPED_PPO = Path(str(resources.files("baselines").joinpath("pretrained", "ppo_paper")))
LONG = "a" * 300  # a path component longer than the file system allows (255 bytes)


def depth(value) -> int:
    if isinstance(value, list):
        return 1 + max(map(depth, value), default=0)
    if isinstance(value, dict):
        return 1 + max(map(depth, value.values()), default=0)
    return 0


TRICKY = st.text(alphabet='"\\[]{}aé\n', max_size=8)  # quotes, backslashes and brackets inside strings
JSON = st.recursive(
    st.none() | st.integers() | TRICKY,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(TRICKY, inner, max_size=3),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(JSON, st.booleans())
def test_json_depth_is_the_nesting_of_any_json_text(value, ascii_only):
    text = json.dumps(value, ensure_ascii=ascii_only)
    assert json_depth(text.encode()) == depth(value)


def test_an_unterminated_string_of_escaped_quotes_is_read_in_one_pass():
    # a regular expression over strings rescanned the rest of the text from every quote: an hour at 1 MB
    text = ('"' + '\\"' * 500_000).encode()
    assert json_depth(text) == 0
    assert json_depth(b"[" * 10 + text) == 10


def test_a_zip_declaring_more_records_than_a_model_has_is_refused_before_they_are_read(tmp_path):
    folder = tmp_path / "ppo"
    shutil.copytree(SHIPPED_PPO, folder)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for i in range(MAX_ZIP_ENTRIES + 1):
            z.writestr(f"r{i}", b"")
    (folder / "policy.pt").write_bytes(buf.getvalue())
    (folder / "config.json").write_text(json.dumps(seal_files(folder, ("policy.pt", "normalization.npz"), _meta())))
    with pytest.raises(ValueError, match=r"policy.pt: not a readable checkpoint \(10,001 records in its archive"):
        SB3Leader.load(folder)
    # an end record that declares one record: ZipFile reads the directory by its size, so that is bounded too
    for records, why in [(MAX_ZIP_ENTRIES + 1, "10,001 records in its archive"), (30_000, "a central directory of")]:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
            for i in range(records):
                z.writestr(f"r{i}", b"")
        raw = bytearray(buf.getvalue())
        end = raw.rfind(b"PK\x05\x06")
        raw[end + 8 : end + 12] = (1).to_bytes(2, "little") * 2
        (folder / "policy.pt").write_bytes(bytes(raw))
        sealed = seal_files(folder, ("policy.pt", "normalization.npz"), _meta())
        (folder / "config.json").write_text(json.dumps(sealed))
        with pytest.raises(ValueError, match=rf"policy.pt: not a readable checkpoint \({why}"):
            SB3Leader.load(folder)


def _meta(folder: Path = SHIPPED_PPO) -> dict:
    return {k: v for k, v in json.loads((folder / "config.json").read_text()).items() if k != INTEGRITY}


@pytest.mark.parametrize(
    "algo, arch, refused",
    [
        ("sac", [4096, 4096], True),  # 84 M parameters: a 337 MB policy.pt that loading refused after training
        ("ppo", {"pi": [4096, 4096], "vf": [4096, 4096]}, True),
        ("ppo", {"pi": [4096, 4096], "vf": [64]}, False),
        ("sac", [256, 256], False),
    ],
)
def test_a_policy_the_saved_files_cannot_hold_is_refused_before_training(algo, arch, refused):
    entry = {"policy_kwargs": {"net_arch": arch}}
    if refused:
        with pytest.raises(ValueError, match=rf"^hp: .* parameters .*; at most {MAX_POLICY_PARAMETERS:,}$"):
            check_entry(algo, entry, "hp")
    else:
        check_entry(algo, entry, "hp")


@pytest.mark.parametrize(
    "argv",
    [
        ["evaluate", "--controller", "sac", "--model", f"/tmp/{LONG}", "--scenario", "calm", "--seeds", "0"],
        ["simulate", "--controller", "dob-smc", "--scenario", "calm", "--out", f"/tmp/{LONG}"],
        ["evaluate", "--controller", "dob-smc", "--scenario", "calm", "--seeds", "0", "--json", f"/tmp/{LONG}/x"],
        ["upgrade-model", f"/tmp/{LONG}"],
    ],
)
def test_a_path_the_system_refuses_is_one_line_and_status_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("usv-stackelberg: error: ") and err.count("\n") == 1 and len(err) < 300, err


def _old_irl_file(path: Path, **fields) -> Path:
    payload = {k: v for k, v in IRLController("calm").state().items() if k != INTEGRITY}
    torch.save({**payload, **fields}, path)
    return path


@pytest.mark.parametrize("config", [5, "abc"])
def test_upgrading_an_old_irl_file_with_a_malformed_config_is_one_line_naming_it(tmp_path, config, capsys):
    path = _old_irl_file(tmp_path / "v1.pt", version=1, config=config)
    assert main(["upgrade-model", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usv-stackelberg: error: {path}: ") and err.count("\n") == 1
    assert path.read_bytes() == (tmp_path / "v1.pt").read_bytes()


def test_a_deeply_nested_old_irl_file_is_refused_naming_it(tmp_path):
    deep: list = []
    for _ in range(80):
        deep = [deep]
    path = _old_irl_file(tmp_path / "v3.pt", version=3, extra=deep)
    with pytest.raises(ValueError, match=rf"^{path}: .*nested more than 64 levels deep"):
        main_upgrade(path)


def main_upgrade(path):
    from stackelberg_irl.cli.models import upgrade_model

    return upgrade_model(path)


@pytest.mark.parametrize("version", [True, 3.0])
def test_a_format_version_must_be_an_integer(tmp_path, version):
    folder = tmp_path / "ppo"
    shutil.copytree(SHIPPED_PPO, folder)
    meta = {**_meta(), "version": version}
    (folder / "config.json").write_text(json.dumps(seal_files(folder, ("policy.pt", "normalization.npz"), meta)))
    with pytest.raises(ValueError, match=rf"version {version!r}, this code reads version 3"):
        SB3Leader.load(folder)
    path = _old_irl_file(tmp_path / "v.pt", version=version)
    with pytest.raises(ValueError, match="version"):
        main_upgrade(path)


def test_policy_kwargs_strings_and_yaml_files_drop_nothing(tmp_path):
    for text, why in [
        ("dict(**{'net_arch': [1]})", "'\\*\\*' is not a literal"),
        ("{'net_arch': [99999], 'net_arch': [64]}", "the key 'net_arch' is given twice"),
    ]:
        f = tmp_path / "hp.yml"
        f.write_text(yaml.safe_dump({"USVStackelberg-v0": {"policy_kwargs": text}}))
        with pytest.raises(ValueError, match=why):
            load_hyperparams("ppo", f)
    with pytest.raises(ValueError, match=r"^hp.yml:3:3: the key 'n_envs' is given twice in one mapping$"):
        safe_yaml("USVStackelberg-v0:\n  n_envs: 1\n  n_envs: 300\n", "hp.yml")
    with pytest.raises(ValueError, match="the key 'horizon' is given twice"):
        safe_yaml(load_scenario("calm").to_yaml() + "horizon: 5\n", "sc.yml")
    assert safe_yaml("1: a\n'1': b\nd:\n  <<: {x: 1}\n  x: 2\n", "f") == {1: "a", "1": "b", "d": {"x": 2}}


def _v1_training_state(folder: Path, policy, steps) -> Path:
    from baselines.sb3 import TRAINING_FORMAT

    folder.mkdir()
    torch.save(policy, folder / "policy.pt")
    torch.save({"policy": {"state": {}, "param_groups": []}}, folder / "optimizers.pt")
    np.savez(folder / "normalization.npz", obs_rms_mean=np.zeros(14))
    meta = {"format": TRAINING_FORMAT, "version": 1, "num_timesteps": steps, "eval_curve": [], "algo": "ppo"}
    (folder / "state.json").write_text(json.dumps(meta))
    return folder


@pytest.mark.parametrize(
    "policy, steps, why",
    [({"w": torch.ones(2)}, "x", "num_timesteps must be a count"), ([1.0, 2.0], 64, "not a state dict of tensors")],
)
def test_upgrading_a_training_state_checks_what_resuming_needs(tmp_path, policy, steps, why):
    folder = _v1_training_state(tmp_path / "state", policy, steps)
    with pytest.raises(ValueError, match=why):
        main_upgrade(folder)


def test_a_leader_folder_given_through_a_link_upgrades_as_it_loads(tmp_path):
    folder = tmp_path / "ppo"
    shutil.copytree(SHIPPED_PPO, folder)
    (tmp_path / "link").symlink_to(folder)
    SB3Leader.load(tmp_path / "link")
    assert main_upgrade(tmp_path / "link") == "upgraded version 2 -> 3 (its checksums verified first)"


def test_a_malformed_embedded_scenario_is_refused_even_when_another_runs(tmp_path):
    folder = tmp_path / "ppo"
    shutil.copytree(SHIPPED_PPO, folder)
    meta = {**_meta(), "scenario": {"name": "x", "horizon": "oops"}}
    (folder / "config.json").write_text(json.dumps(seal_files(folder, ("policy.pt", "normalization.npz"), meta)))
    for scenario in (None, "calm"):
        with pytest.raises(ValueError, match=rf"^{folder}: invalid SB3 leader"):
            SB3Leader.load(folder, scenario=scenario)


def test_max_steps_past_an_episodes_bound_is_one_short_line():
    with pytest.raises(ValueError, match=r"^rollouts: max_steps must be at most 10,000,000, got 1000.*characters\)$"):
        rollouts(lambda obs: np.zeros(3), "calm", [0], max_steps=10**400)
