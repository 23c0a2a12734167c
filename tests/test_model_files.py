"""Model files carry a checksum and the library versions; damaged, edited or non-finite files are refused."""

import json
import os
import shutil
import warnings
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baselines.sb3 import SB3Leader
from stackelberg_irl.vessel import IRLController
from usv_envs import load_scenario
from usv_envs.files import INTEGRITY, digest, load_sealed_torch, load_torch, save_sealed_torch, seal

FUZZ_EXAMPLES = int(os.environ.get("USV_FUZZ_EXAMPLES", "40"))
SHIPPED_PPO = Path(str(resources.files("baselines").joinpath("pretrained", "ppo_paper")))


def short():
    cfg = yaml.safe_load(load_scenario("paper").to_yaml())
    cfg["horizon"] = 0.5
    return load_scenario(cfg)


@pytest.fixture(scope="module")
def irl_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("irl") / "model.pt"
    IRLController(short()).save(path, extra={"episode": 3})
    return path


def test_a_saved_irl_file_carries_a_checksum_and_versions_and_loads(irl_file):
    payload = load_torch(irl_file)
    record = payload[INTEGRITY]
    assert record["sha256"] == digest(payload)
    assert record["versions"]["torch"] == torch.__version__
    assert "numpy" in record["versions"] and "python" in record["versions"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a sealed file loads without the unverified-file warning
        IRLController.load(irl_file)


def test_the_checksum_sees_every_value(irl_file):
    payload = load_torch(irl_file)
    edited = {**payload, "weights": {**payload["weights"], "W2a": payload["weights"]["W2a"].clone()}}
    edited["weights"]["W2a"][0, 0] += 1e-12  # one weight, one ulp-scale change
    assert digest(edited) != digest(payload)
    assert digest({**payload, "extra": {"episode": 4}}) != digest(payload)
    assert digest({**payload, "config": {**payload["config"], "probing": 1}}) != digest(payload)
    versions = {**payload[INTEGRITY]["versions"], "torch": "9.9"}  # the record's versions are covered too
    assert digest({**payload, INTEGRITY: {**payload[INTEGRITY], "versions": versions}}) != digest(payload)
    assert digest({**payload, INTEGRITY: {**payload[INTEGRITY], "sha256": "x"}}) == digest(payload)


def test_an_edited_weight_is_refused(irl_file, tmp_path):
    payload = load_torch(irl_file)
    payload["weights"]["W2a"][0, 1] = 1.2e201  # the example of a silently changed weight
    bad = tmp_path / "edited.pt"
    torch.save(payload, bad)
    with pytest.raises(ValueError, match="checksum mismatch"):
        IRLController.load(bad)


def test_nan_weights_are_refused_on_save_and_on_load(irl_file, tmp_path):
    ctrl = IRLController(short())
    state, Wf = ctrl._initial
    state = {**state, "W2c": np.full_like(state["W2c"], np.nan)}
    ctrl._initial = (state, Wf)
    with pytest.raises(ValueError, match="non-finite values in weights.W2c"):
        ctrl.save(tmp_path / "nan.pt")
    assert not (tmp_path / "nan.pt").exists()
    payload = load_torch(irl_file)
    payload["weights"]["W1a"][0, 0] = float("inf")
    payload = {**payload, INTEGRITY: {**payload[INTEGRITY], "sha256": digest(payload)}}  # a consistent checksum
    path = tmp_path / "inf.pt"
    torch.save(payload, path)
    with pytest.raises(ValueError, match="non-finite values in weights.W1a"):
        IRLController.load(path)


def test_a_file_without_its_checksum_is_refused_and_an_older_version_loads_with_a_warning(irl_file, tmp_path):
    payload = load_torch(irl_file)
    stripped = {k: v for k, v in payload.items() if k != INTEGRITY}
    path = tmp_path / "stripped.pt"
    torch.save(stripped, path)
    with pytest.raises(ValueError, match="no checksum record"):
        IRLController.load(path)
    torch.save({**stripped, "version": 3}, path)  # written before files were sealed
    with pytest.warns(UserWarning, match="cannot be verified"):
        IRLController.load(path)
    payload = {**stripped, "version": 3, "weights": {**stripped["weights"], "W2c": stripped["weights"]["W2c"] * np.nan}}
    torch.save(payload, path)
    with pytest.warns(UserWarning), pytest.raises(ValueError, match="non-finite"):
        IRLController.load(path)


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_a_flipped_byte_anywhere_in_an_irl_file_is_refused(irl_file, tmp_path, data):
    raw = irl_file.read_bytes()
    i = data.draw(st.integers(0, len(raw) - 1), label="byte")
    bit = data.draw(st.integers(0, 7), label="bit")
    damaged = bytearray(raw)
    damaged[i] ^= 1 << bit
    path = tmp_path / f"flip_{i}_{bit}.pt"
    path.write_bytes(bytes(damaged))
    with pytest.raises(ValueError) as err:  # in a tensor, a value, a header, a timestamp or the padding
        IRLController.load(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)  # one line naming the file


def test_a_flipped_byte_in_any_tensor_of_an_irl_file_is_refused(irl_file, tmp_path):
    raw = irl_file.read_bytes()
    w = load_torch(irl_file)["weights"]["W2a"].numpy()
    at = raw.find(w.tobytes())  # the tensor's storage inside the zip (stored uncompressed)
    assert at > 0
    damaged = bytearray(raw)
    damaged[at + 3] ^= 0x10
    path = tmp_path / "flip.pt"
    path.write_bytes(bytes(damaged))
    with pytest.raises(ValueError, match="checksum mismatch"):
        IRLController.load(path)


def test_the_shipped_models_are_sealed():
    root = Path(str(resources.files("baselines")))
    studies = Path(__file__).resolve().parents[1] / "studies"  # in the repository, not in the package
    folders = sorted((root / "pretrained").glob("*_*/config.json")) + sorted(
        studies.glob("*/*/config.json")  # seeds_paper, tuned_paper, body_frame, sac_reward_scale
    )
    assert len(folders) >= 35
    for cfg in folders:
        assert INTEGRITY in json.loads(cfg.read_text()), cfg
    assert INTEGRITY in load_torch(studies / "irl_paper_J2" / "best.pt")


@pytest.fixture
def sb3_copy(tmp_path):
    folder = tmp_path / "ppo"
    shutil.copytree(SHIPPED_PPO, folder)
    return folder


@pytest.mark.parametrize("name", ["policy.pt", "normalization.npz", "config.json"])
def test_a_flipped_byte_in_any_file_of_an_sb3_leader_folder_is_refused(sb3_copy, name):
    path = sb3_copy / name
    raw = bytearray(path.read_bytes())
    if name == "config.json":  # an edited value, the JSON still valid
        meta = json.loads(raw)
        meta["hyperparams"]["seed_note"] = "edited"
        path.write_text(json.dumps(meta))
    else:
        raw[len(raw) // 2] ^= 0x01
        path.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="checksum mismatch"):
        SB3Leader.load(sb3_copy)


def test_a_truncated_or_missing_sb3_file_is_one_named_error(sb3_copy):
    (sb3_copy / "normalization.npz").write_bytes((sb3_copy / "normalization.npz").read_bytes()[:40])
    with pytest.raises(ValueError, match="normalization.npz: checksum mismatch"):
        SB3Leader.load(sb3_copy)
    (sb3_copy / "policy.pt").unlink()
    with pytest.raises(ValueError, match="policy.pt is missing"):
        SB3Leader.load(sb3_copy)


def test_an_sb3_leader_saved_again_is_sealed_and_acts_the_same(sb3_copy, tmp_path):
    leader = SB3Leader.load(sb3_copy)
    leader.save(tmp_path / "again")
    again = SB3Leader.load(tmp_path / "again")
    obs = np.random.default_rng(0).normal(size=(5, 14))
    np.testing.assert_array_equal(leader.act(obs), again.act(obs))
    assert INTEGRITY in json.loads((tmp_path / "again" / "config.json").read_text())


def test_sb3_folders_name_their_observation_layout_and_older_ones_upgrade(sb3_copy, tmp_path):
    # format 3 records obs_frame; a format-2 folder (the shipped world-frame leaders) still loads, and
    # scripts/models.py seal upgrades it in place, adding the layout its hyperparameters trained with
    from baselines.sb3 import FORMAT_VERSION

    assert json.loads((sb3_copy / "config.json").read_text())["version"] == 2
    leader = SB3Leader.load(sb3_copy)
    assert leader.policy.obs_frame == "world"
    leader.save(tmp_path / "v3")
    meta = json.loads((tmp_path / "v3" / "config.json").read_text())
    assert FORMAT_VERSION == 3 and meta["version"] == 3 and meta["obs_frame"] == "world"
    assert _seal_script().seal_sb3(sb3_copy) == "sealed (version 2 -> 3)"
    upgraded = json.loads((sb3_copy / "config.json").read_text())
    assert upgraded["version"] == 3 and upgraded["obs_frame"] == "world"
    assert _seal_script().seal_sb3(sb3_copy) == "already sealed"
    obs = np.random.default_rng(2).normal(size=(4, 14))
    np.testing.assert_array_equal(SB3Leader.load(sb3_copy).act(obs), leader.act(obs))
    # a sealed record whose obs_frame is not its hyperparameters' is refused, naming both
    from usv_envs.files import seal_files

    bad = {**meta, "obs_frame": "body"}
    sealed = seal_files(tmp_path / "v3", ("policy.pt", "normalization.npz"), bad)
    (tmp_path / "v3" / "config.json").write_text(json.dumps(sealed))
    with pytest.raises(ValueError, match="obs_frame 'body' is not the one its hyperparameters trained with"):
        SB3Leader.load(tmp_path / "v3")


def test_seal_refuses_a_value_it_cannot_checksum():
    with pytest.raises(ValueError, match="cannot be checksummed"):
        seal({"format": "x", "thing": object()})


def test_a_sealed_torch_file_round_trips_and_its_bytes_are_canonical(tmp_path):
    save_sealed_torch({"format": "x", "w": torch.arange(4.0)}, tmp_path / "p.pt")
    save_sealed_torch({"format": "x", "w": torch.arange(4.0)}, tmp_path / "other name.pt")
    back = load_sealed_torch(tmp_path / "p.pt")
    assert back[INTEGRITY]["sha256"] == digest(back)
    # the bytes depend on the content only, not on the file's name (nor the writer's temporary name)
    assert (tmp_path / "p.pt").read_bytes() == (tmp_path / "other name.pt").read_bytes()


def _seal_script():
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "scripts" / "models.py"  # its seal tool
    spec = importlib.util.spec_from_file_location("models_script", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("version", [1, 2, 3])
def test_sealing_an_old_irl_file_keeps_what_it_means(tmp_path, version):
    from stackelberg_irl.vessel import USVIRLConfig

    ctrl = IRLController(short(), USVIRLConfig(value_split="backstepping" if version < 3 else "learned-feedback"))
    payload = ctrl.state()
    payload["version"] = version
    cfg = payload["config"]
    if version < 3:  # the layout of those versions: no value split, older learner keys
        del cfg["value_split"], cfg["prior_gain"]
        for key in ("critic", "ls_ridge", "definite_values", "ls_actor_step"):
            del cfg["learner"][key]
    if version == 1:  # flat learner settings
        learner = cfg.pop("learner")
        cfg.update({k: learner[k] for k in ("leader", "interval_steps", "k1c", "k1a", "k2c", "k2a", "pi_coupling")})
    path = tmp_path / f"v{version}.pt"
    torch.save(payload, path)
    with pytest.warns(UserWarning, match="cannot be verified"):
        before = IRLController.load(path)
    assert "sealed" in _seal_script().seal_irl(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        after = IRLController.load(path)
    assert after.config == before.config
    for name in ("W1c", "W1a", "W2c", "W2a"):
        np.testing.assert_array_equal(getattr(after.learner, name), getattr(before.learner, name))
