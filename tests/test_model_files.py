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
from stackelberg_irl.cli.models import upgrade_model
from stackelberg_irl.vessel import IRLController
from usv_envs import load_scenario
from usv_envs.files import INTEGRITY, digest, load_sealed_torch, load_torch, save_sealed_torch, seal
from usv_envs.reading import UPGRADE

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


def test_a_file_without_its_checksum_is_refused_and_an_older_version_only_after_its_upgrade(irl_file, tmp_path):
    payload = load_torch(irl_file)
    stripped = {k: v for k, v in payload.items() if k != INTEGRITY}
    path = tmp_path / "stripped.pt"
    torch.save(stripped, path)
    with pytest.raises(ValueError, match="no checksum record"):
        IRLController.load(path)
    torch.save({**stripped, "version": 3}, path)  # declares a version written before files were sealed
    with pytest.raises(ValueError) as err:  # refused (a downgrade would skip the checksum), naming the command
        IRLController.load(path)
    assert str(err.value) == (
        f"{path}: IRL controller file version 3 has no checksum and is not loaded; upgrade it explicitly "
        f"(verifying what can be): usv-stackelberg upgrade-model {path}"
    )
    payload = {**stripped, "version": 3, "weights": {**stripped["weights"], "W2c": stripped["weights"]["W2c"] * np.nan}}
    torch.save(payload, path)
    with pytest.raises(ValueError, match="non-finite values in weights.W2c"):  # the upgrade checks what it can
        upgrade_model(path)
    assert load_torch(path)["version"] == 3  # and leaves a refused file as it was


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
    # format 3 records obs_frame; a format-2 folder (the shipped world-frame leaders: checksummed) still loads,
    # and upgrade-model rewrites it, adding the layout its hyperparameters trained with
    from baselines.sb3 import FORMAT_VERSION

    assert json.loads((sb3_copy / "config.json").read_text())["version"] == 2
    leader = SB3Leader.load(sb3_copy)
    assert leader.policy.obs_frame == "world"
    leader.save(tmp_path / "v3")
    meta = json.loads((tmp_path / "v3" / "config.json").read_text())
    assert FORMAT_VERSION == 3 and meta["version"] == 3 and meta["obs_frame"] == "world"
    assert upgrade_model(sb3_copy) == "upgraded version 2 -> 3 (its checksums verified first)"
    upgraded = json.loads((sb3_copy / "config.json").read_text())
    assert upgraded["version"] == 3 and upgraded["obs_frame"] == "world"
    assert upgrade_model(sb3_copy) == "already version 3 (checksums verified); left as it is"
    obs = np.random.default_rng(2).normal(size=(4, 14))
    np.testing.assert_array_equal(SB3Leader.load(sb3_copy).act(obs), leader.act(obs))
    # a sealed record whose obs_frame is not its hyperparameters' is refused, naming both
    from usv_envs.files import seal_files

    bad = {**meta, "obs_frame": "body"}
    sealed = seal_files(tmp_path / "v3", ("policy.pt", "normalization.npz"), bad)
    (tmp_path / "v3" / "config.json").write_text(json.dumps(sealed))
    with pytest.raises(ValueError, match="obs_frame 'body' is not the one its hyperparameters trained with"):
        SB3Leader.load(tmp_path / "v3")


def test_a_version_1_sb3_folder_is_refused_and_loads_after_the_upgrade_command(sb3_copy, capsys):
    from stackelberg_irl.cli import main

    before = SB3Leader.load(sb3_copy)
    meta = json.loads((sb3_copy / "config.json").read_text())
    v1 = {k: v for k, v in meta.items() if k != INTEGRITY} | {"version": 1}  # a current folder, rewritten as 1
    (sb3_copy / "config.json").write_text(json.dumps(v1))
    with pytest.raises(ValueError) as err:
        SB3Leader.load(sb3_copy)
    assert str(err.value).endswith(f"not loaded; upgrade it explicitly (verifying what can be): {UPGRADE} {sb3_copy}")
    assert "\n" not in str(err.value)
    assert main(["upgrade-model", str(sb3_copy)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{sb3_copy}: upgraded version 1 -> 3; NOT verified: version 1 carries no checksums")
    after = SB3Leader.load(sb3_copy)
    assert json.loads((sb3_copy / "config.json").read_text())["version"] == 3
    obs = np.random.default_rng(3).normal(size=(4, 14))
    np.testing.assert_array_equal(after.act(obs), before.act(obs))
    v1["hyperparams"]["policy_kwargs"]["net_arch"] = [64, 32]  # what the upgrade can check, it checks
    (sb3_copy / "config.json").write_text(json.dumps(v1))
    assert main(["upgrade-model", str(sb3_copy)]) == 2
    assert "do not match the architecture" in capsys.readouterr().err
    assert json.loads((sb3_copy / "config.json").read_text())["version"] == 1  # left as it was


def test_a_version_1_training_state_is_refused_until_upgraded(tmp_path):
    from baselines.sb3 import TRAINING_FORMAT, load_training_state
    from baselines.sb3.resume import _read_meta

    folder = tmp_path / "state"
    folder.mkdir()
    torch.save({"w": torch.ones(2)}, folder / "policy.pt")
    torch.save({"policy": {"state": {}, "param_groups": []}}, folder / "optimizers.pt")
    np.savez(folder / "normalization.npz", obs_rms_mean=np.zeros(14))
    meta = {"format": TRAINING_FORMAT, "version": 1, "num_timesteps": 64, "eval_curve": [], "algo": "ppo"}
    (folder / "state.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=f"has no checksum and is not loaded; .*: {UPGRADE} {folder}$"):
        load_training_state(folder, None, None, {"algo": "ppo"})
    assert upgrade_model(folder).startswith("upgraded version 1 -> 2; NOT verified")
    upgraded, _ = _read_meta(folder)  # verified now
    assert upgraded["version"] == 2 and upgraded["num_timesteps"] == 64
    assert upgrade_model(folder) == "already version 2 (checksums verified); left as it is"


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


@pytest.mark.parametrize("version", [1, 2, 3])
def test_an_old_irl_file_is_refused_until_upgraded_and_keeps_what_it_means(tmp_path, version):
    from stackelberg_irl.vessel import USVIRLConfig

    ctrl = IRLController(short(), USVIRLConfig(value_split="backstepping" if version < 3 else "learned-feedback"))
    payload = ctrl.state()  # a current file, rewritten in the layout of that version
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
    with pytest.raises(ValueError, match=f"version {version} has no checksum and is not loaded"):
        IRLController.load(path)
    assert upgrade_model(path).startswith(f"upgraded version {version} -> 4; NOT verified")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        after = IRLController.load(path)
    assert (
        after.config.value_split == ctrl.config.value_split == ("backstepping" if version < 3 else "learned-feedback")
    )
    if version < 3:  # those versions ran the gradient critic without the later safeguards
        assert after.config.learner.critic == "gradient" and after.config.learner.ls_ridge == 0.0
    else:
        assert after.config == ctrl.config
    for name in ("W1c", "W1a", "W2c", "W2a"):
        np.testing.assert_array_equal(getattr(after.learner, name), getattr(ctrl.learner, name))
    assert upgrade_model(path) == "already version 4 (checksum verified); left as it is"


def _deep_pickle_file(template: Path, path: Path, depth: int) -> None:
    """A torch file whose payload nests a list ``depth`` levels deep (hand-written pickle opcodes: pickling
    it with Python would itself hit the recursion limit), with a checksum record that claims to be sealed."""
    import io
    import struct
    import zipfile

    def text(s):
        return b"X" + struct.pack("<I", len(s.encode())) + s.encode()

    pickle = b"\x80\x02}" + text("format") + text("usv-stackelberg/irl-controller") + b"s" + text("version")
    pickle += b"K\x04s" + text(INTEGRITY) + b"}" + text("sha256") + text("0" * 64) + b"ss" + text("extra")
    pickle += b"]" * depth + b"a" * (depth - 1) + b"s."
    out = io.BytesIO()
    with zipfile.ZipFile(template) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as z:
        for info in zin.infolist():
            if "/data/" not in info.filename:  # no tensors
                z.writestr(info.filename, pickle if info.filename.endswith("/data.pkl") else zin.read(info))
    path.write_bytes(out.getvalue())


def test_a_deeply_nested_irl_payload_is_one_named_error_not_a_recursion_error(irl_file, tmp_path):
    path = tmp_path / "deep.pt"
    _deep_pickle_file(irl_file, path, 200_000)
    assert len(load_torch(path)) == 4  # torch itself reads it (its unpickler does not recurse)
    with pytest.raises(ValueError) as err:
        IRLController.load(path)
    assert str(err.value).startswith(f"{path}: payload.extra[0][0]") and "nested more than 64 levels" in str(err.value)
    assert "\n" not in str(err.value)


def test_an_irl_file_reads_no_scenario_file_and_is_no_symbolic_link(irl_file, tmp_path):
    yaml_file = tmp_path / "sc.yaml"
    yaml_file.write_text(short().to_yaml())  # a valid scenario file: read, it would load
    payload = {k: v for k, v in load_torch(irl_file).items() if k != INTEGRITY}
    save_sealed_torch({**payload, "scenario": str(yaml_file)}, tmp_path / "path.pt")  # a re-sealed path field
    with pytest.raises(ValueError, match=r"path.pt: its scenario field must be a built-in scenario name .* got '/"):
        IRLController.load(tmp_path / "path.pt")
    save_sealed_torch({**payload, "scenario": "calm"}, tmp_path / "named.pt")  # a built-in name is fine
    assert IRLController.load(tmp_path / "named.pt").scenario.name == "calm"
    (tmp_path / "link.pt").symlink_to(irl_file)
    with pytest.raises(ValueError, match="link.pt: a symbolic link; a model file is read only as a regular file$"):
        IRLController.load(tmp_path / "link.pt")
    os.mkfifo(tmp_path / "fifo.pt")  # would block a plain open
    with pytest.raises(ValueError, match="fifo.pt: not a regular file"):
        IRLController.load(tmp_path / "fifo.pt")


def test_an_irl_file_over_the_size_cap_is_refused_without_reading_it_whole(irl_file, tmp_path, monkeypatch):
    import tracemalloc

    from usv_envs import reading

    assert reading.MAX_MODEL_BYTES == 512 * 2**20
    big = tmp_path / "big.pt"
    with open(big, "wb") as f:
        f.truncate(64 * 2**20)  # a sparse 64 MB file
    monkeypatch.setattr(reading, "MAX_MODEL_BYTES", 4096)
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match="big.pt: larger than 4,096 bytes, the most a model file may be"):
            IRLController.load(big)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2**20  # at most the cap plus one byte was read
