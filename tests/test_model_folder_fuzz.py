"""An SB3 leader folder is read within stated bounds: whatever its content, loading gives a leader or one
one-line ``ValueError`` naming the folder, and never allocates more than the bounds allow.

Regression tests for what a fuzz run found (a 200,000-deep config.json, a re-sealed 40 GB ``net_arch``, a
scenario field holding a path, symbolic links and FIFOs in a folder, files read whole whatever their size,
an ``.npz`` header that declares a huge array, compressed records), then a Hypothesis property over the
folder's contents (JSON depth, sizes, shapes, entries, wrong types in fields)."""

import io
import json
import os
import re
import shutil
import tempfile
import tracemalloc
import zipfile
from importlib import resources
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baselines.sb3 import SB3Leader, leader
from baselines.sb3.hyperparams_schema import MAX_LAYER_WIDTH, MAX_N_CRITICS, MAX_NET_WEIGHTS, MAX_POLICY_PARAMETERS
from baselines.sb3.policy import policy_shapes
from usv_envs import load_scenario
from usv_envs.files import seal_files
from usv_envs.reading import MAX_ARRAYS_BYTES, MAX_JSON_BYTES, MAX_JSON_DEPTH

FUZZ_EXAMPLES = int(os.environ.get("USV_FUZZ_EXAMPLES", "40"))
SHIPPED_PPO = Path(str(resources.files("baselines").joinpath("pretrained", "ppo_paper")))
FILES = ("policy.pt", "normalization.npz")
PYTHON_PEAK = 32 * 2**20  # what loading a folder may allocate in Python and numpy (tracemalloc's view)
TORCH_NUMEL = 2**20  # the largest tensor torch.empty may be asked for (the leader's layers: 64 x 64)


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    """A current (version 3) folder of the shipped PPO leader: a small trained leader."""
    folder = tmp_path_factory.mktemp("template") / "ppo"
    SB3Leader.load(SHIPPED_PPO).save(folder)
    return folder


@pytest.fixture
def folder(template, tmp_path):
    shutil.copytree(template, tmp_path / "ppo")
    return tmp_path / "ppo"


def meta_of(folder: Path) -> dict:
    return json.loads((folder / "config.json").read_text())


def reseal(folder: Path, meta: dict) -> None:
    """``meta`` as the folder's config.json with a consistent checksum: what anyone can write."""
    (folder / "config.json").write_text(json.dumps(seal_files(folder, FILES, meta)))


def refused(folder: Path, match: str) -> str:
    with pytest.raises(ValueError, match=match) as err:
        SB3Leader.load(folder)
    text = str(err.value)
    assert "\n" not in text and text.startswith(str(folder)), text  # one line naming the folder (or its file)
    return text


class Allocations:
    """The peak of Python's and numpy's allocations (tracemalloc) and the largest tensor asked of torch.empty."""

    def __enter__(self):
        self.numel, real = 0, torch.empty

        def empty(*size, **kw):
            t = real(*size, **kw)
            self.numel = max(self.numel, t.numel())
            return t

        self._patch = mock.patch("torch.empty", empty)
        self._patch.start()
        tracemalloc.start()
        return self

    def __exit__(self, *exc):
        self.peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        self._patch.stop()
        return False


def test_a_config_nested_200000_deep_is_one_named_error(folder):
    (folder / "config.json").write_text("[" * 200_000 + "]" * 200_000)
    refused(folder, r"config.json: not a usv-stackelberg/sb3-leader file \(nested 200000 levels deep; at most 64\)")
    text = json.dumps(meta_of(SHIPPED_PPO))[:-1] + ', "x": ' + "{" * 200_000 + "}" * 200_000 + "}"
    (folder / "config.json").write_text(text)  # deep inside a field of a valid record
    refused(folder, "nested 200001 levels deep")


def test_a_resealed_huge_net_arch_is_refused_before_any_allocation(folder, monkeypatch):
    built = []
    monkeypatch.setattr(leader, "_build_policy", lambda *a: built.append(a))
    meta = meta_of(folder)
    meta["hyperparams"]["policy_kwargs"]["net_arch"] = [100_000, 100_000]  # 4e10 bytes of weights
    reseal(folder, meta)
    with Allocations() as alloc:
        refused(
            folder,
            rf"config.json: hyperparameter policy_kwargs.net_arch\[0\] must be an integer in \[1, {MAX_LAYER_WIDTH}\]",
        )
    assert alloc.numel == 0 and alloc.peak < PYTHON_PEAK and built == []
    meta["hyperparams"]["policy_kwargs"]["net_arch"] = [MAX_LAYER_WIDTH, 2048]  # within the limits, not the file's
    reseal(folder, meta)
    with Allocations() as alloc:
        refused(folder, r"policy.pt: its tensors do not match .* \(mlp_extractor.policy_net.0.weight: \(64, 14\) saved")
    assert alloc.numel == 0 and built == []  # the saved shapes were compared before anything was built
    for key, value, why in [
        ("activation_fn", "Transformer", "activation_fn must be one of"),  # would build a torch.nn.Transformer
        ("n_critics", 10**6, "'n_critics' is not supported here"),  # not PPO's
        ("features_extractor_kwargs", {"features_dim": 10**9}, "'features_extractor_kwargs' is not supported here"),
        ("optimizer_kwargs", {"eps": 1e-5}, "'optimizer_kwargs' is not supported here"),  # train ppo|sac refuses it
    ]:
        reseal(folder, {**meta, "hyperparams": {**meta["hyperparams"], "policy_kwargs": {key: value}}})
        refused(folder, why)
    assert built == []


def test_a_scenario_field_holding_a_path_is_refused_and_a_name_or_mapping_loads(folder, tmp_path):
    yaml_file = tmp_path / "sc.yaml"
    yaml_file.write_text(load_scenario("calm").to_yaml())  # a valid scenario file: read, it would load
    meta = meta_of(folder)
    for value in (str(yaml_file), "paper.yaml", 3, ["paper"]):
        reseal(folder, {**meta, "scenario": value})
        refused(folder, r"config.json: its scenario field must be a built-in scenario name \[.*\] or a mapping")
    reseal(folder, {**meta, "scenario": "calm"})
    assert SB3Leader.load(folder).scenario.name == "calm"
    reseal(folder, meta)
    assert SB3Leader.load(folder).scenario.config == load_scenario(meta["scenario"]).config


@pytest.mark.parametrize("entry", ["policy_link", "extra_link", "folder", "fifo", "regular"])
def test_symbolic_links_and_non_regular_entries_in_a_folder_are_refused(folder, tmp_path, entry):
    if entry == "policy_link":  # the same bytes, through a link: its checksum would match
        shutil.move(folder / "policy.pt", tmp_path / "elsewhere.pt")
        (folder / "policy.pt").symlink_to(tmp_path / "elsewhere.pt")
        refused(folder, "ppo: policy.pt is a symbolic link; a model folder holds regular files only$")
    elif entry == "extra_link":
        (folder / "notes").symlink_to("/etc/passwd")
        refused(folder, "ppo: notes is a symbolic link")
    elif entry == "folder":
        (folder / "sub").mkdir()
        refused(folder, "ppo: sub is not a regular file")
    elif entry == "fifo":
        os.mkfifo(folder / "pipe")  # opening it would block
        refused(folder, "ppo: pipe is not a regular file")
    else:  # another regular file is left alone
        (folder / "README.txt").write_text("notes")
        assert SB3Leader.load(folder).act(np.zeros(14)).shape == (3,)


def test_files_over_their_caps_are_refused_whatever_size_they_report(folder, monkeypatch):
    assert (MAX_JSON_BYTES, MAX_ARRAYS_BYTES, leader._CAPS["policy.pt"]) == (2**20, 2**20, 512 * 2**20)
    text = (folder / "config.json").read_text()
    (folder / "config.json").write_text(text + " " * (MAX_JSON_BYTES + 1 - len(text.encode())))  # valid JSON
    refused(folder, "config.json: larger than 1,048,576 bytes, the most a model record may be")
    (folder / "config.json").write_text(text)
    with open(folder / "normalization.npz", "ab") as f:
        f.write(b"\0" * MAX_ARRAYS_BYTES)
    refused(folder, "normalization.npz: larger than 1,048,576 bytes")
    shutil.copy(SHIPPED_PPO / "normalization.npz", folder / "normalization.npz")
    monkeypatch.setitem(leader._CAPS, "policy.pt", 1000)
    with open(folder / "policy.pt", "r+b") as f:
        f.truncate(512 * 2**20)  # a sparse 512 MB file: at most the cap plus one byte is read
    with Allocations() as alloc:
        refused(folder, "policy.pt: larger than 1,000 bytes")
    assert alloc.peak < PYTHON_PEAK


def _rewrite_zip(path: Path, edit, compression=zipfile.ZIP_STORED) -> None:
    with zipfile.ZipFile(path) as z:
        records = [(i.filename, edit(i.filename, z.read(i))) for i in z.infolist()]
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", compression) as z:
        for name, data in records:
            z.writestr(name, data)
    path.write_bytes(out.getvalue())


def test_an_npz_header_that_declares_a_huge_array_allocates_nothing(folder):
    def huge(name, data):  # the same bytes, a header declaring 1e10 float64s (80 GB), its padding shortened
        if name != "mean.npy":
            return data
        edited = data.replace(b"(14,), }" + b" " * 9, b"(10000000000,), }")
        assert len(edited) == len(data) and edited != data
        return edited

    _rewrite_zip(folder / "normalization.npz", huge)
    reseal(folder, meta_of(folder))
    with Allocations() as alloc:
        refused(folder, r"normalization.npz: not a numpy .npz file \(ValueError: 'mean.npy' declares \(10000000000,\)")
    assert alloc.peak < PYTHON_PEAK
    _rewrite_zip(folder / "normalization.npz", lambda n, d: d, zipfile.ZIP_DEFLATED)  # np.savez_compressed's form
    reseal(folder, meta_of(folder))
    refused(folder, "normalization.npz: not a numpy .npz file .*is compressed")
    _rewrite_zip(folder / "policy.pt", lambda n, d: d, zipfile.ZIP_DEFLATED)  # a zip bomb's form
    reseal(folder, meta_of(folder))
    refused(folder, "policy.pt: not a readable checkpoint .*is compressed")


@pytest.mark.parametrize(
    ("algo", "kwargs", "sde"),
    [
        ("ppo", {"net_arch": [64, 64]}, False),
        ("ppo", {"net_arch": {"pi": [8], "vf": []}, "activation_fn": "nn.ReLU"}, False),
        ("ppo", {"net_arch": {"pi": [8]}}, False),  # SB3's MlpExtractor: a missing network has no layers
        ("ppo", {}, False),
        ("ppo", {}, True),  # gSDE's exploration matrix (64, 3) in place of log_std (3,)
        ("ppo", {"full_std": False, "use_expln": True, "ortho_init": False}, True),
        ("sac", {"net_arch": [16, 16]}, False),
        ("sac", {"net_arch": {"pi": [8], "qf": [4, 5]}, "n_critics": 1}, False),
        ("sac", {"net_arch": [], "n_critics": MAX_N_CRITICS}, False),
        ("sac", {"net_arch": [16], "clip_mean": 0}, True),
    ],
)
def test_the_shapes_compared_before_building_are_the_built_policys(algo, kwargs, sde):
    built = leader._build_policy(algo, "MlpPolicy", dict(kwargs), sde)
    shapes = policy_shapes(algo, {"policy_kwargs": kwargs, "use_sde": sde})
    assert {k: tuple(v.shape) for k, v in built.state_dict().items()} == shapes


def test_the_limits_on_a_saved_architecture_are_trainings():
    """What train ppo|sac accepts loads, and what it refuses is refused the same way (one schema)."""
    widest = policy_shapes("ppo", {"policy_kwargs": {"net_arch": {"pi": [MAX_LAYER_WIDTH] * 2, "vf": [64]}}})
    assert widest["mlp_extractor.policy_net.2.weight"] == (MAX_LAYER_WIDTH, MAX_LAYER_WIDTH)
    wide = {"policy_kwargs": {"net_arch": [MAX_LAYER_WIDTH] * 3}}  # 2 x 4096^2 weights: over MAX_NET_WEIGHTS
    with pytest.raises(ValueError, match=rf"^config.json: .*weights between its layers; at most {MAX_NET_WEIGHTS:,}$"):
        policy_shapes("ppo", wide)
    with pytest.raises(ValueError, match=f"parameters .*; at most {MAX_POLICY_PARAMETERS:,}$"):  # the files' caps
        policy_shapes("ppo", {"policy_kwargs": {"net_arch": [MAX_LAYER_WIDTH] * 2}})  # 2 x 16.8 M
    with pytest.raises(ValueError, match="needs both pi and qf for SAC"):  # SB3's SAC would assert
        policy_shapes("sac", {"policy_kwargs": {"net_arch": {"pi": [8]}}})
    with pytest.raises(ValueError, match="use_sde with SAC needs policy_kwargs.clip_mean: 0"):
        policy_shapes("sac", {"use_sde": True})


FIELDS = [
    "algo",
    "hyperparams",
    "hyperparams.policy",
    "hyperparams.policy_kwargs",
    "hyperparams.policy_kwargs.net_arch",
    "hyperparams.policy_kwargs.activation_fn",
    "hyperparams.env_kwargs",
    "scenario",
    "obs_frame",
    "version",
    "format",
]
JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**6), 10**12) | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=8,
)
TENSORS = ["log_std", "mlp_extractor.policy_net.0.weight", "action_net.bias", "value_net.weight"]
ARRAYS = ["low", "high", "mean", "var", "clip_obs"]
MUTATION = st.one_of(
    st.tuples(st.just("depth"), st.integers(1, 3 * MAX_JSON_DEPTH), st.booleans()),
    st.tuples(st.just("field"), st.sampled_from(FIELDS), JSON),
    st.tuples(st.just("net_arch"), st.lists(st.integers(-1, 5000), max_size=10)),
    st.tuples(st.just("tensor"), st.sampled_from(TENSORS), st.lists(st.integers(0, 70), max_size=3)),
    st.tuples(st.just("array"), st.sampled_from(ARRAYS), st.lists(st.integers(0, 20), max_size=2)),
    st.tuples(st.just("entry"), st.sampled_from(["symlink", "dir", "fifo", "file"])),
    st.tuples(st.just("size"), st.sampled_from(["config.json", *FILES]), st.integers(-64, 64)),
)


def _mutate(folder: Path, mutation) -> tuple[str | None, dict]:
    """Apply ``mutation`` to a copy of a leader folder; returns the error it must give (a regex; None: it must
    load; "any": either) and the caps to load it under (``config.json``'s among them)."""
    kind, *arg = mutation
    meta, caps = meta_of(folder), {"config.json": MAX_JSON_BYTES, **leader._CAPS}
    if kind == "depth":  # the whole record nested n deep, or a field of it (re-sealed where it can be)
        n, whole = arg
        nested = "[" * n + "]" * n
        if whole:
            (folder / "config.json").write_text(nested)
            return ("nested" if n > MAX_JSON_DEPTH else "not a usv-stackelberg/sb3-leader"), caps
        if n + 1 > MAX_JSON_DEPTH:
            (folder / "config.json").write_text(json.dumps(meta)[:-1] + ', "x": ' + nested + "}")
            return "nested", caps
        reseal(folder, {**meta, "x": json.loads(nested)})
        return None, caps
    if kind == "field":  # any JSON value in a field, re-sealed
        *parents, last = arg[0].split(".")
        node = meta
        for key in parents:
            node = node[key]
        same = node.get(last) == arg[1]
        node[last] = arg[1]
        reseal(folder, meta)
        return (None if same else "any"), caps
    if kind == "net_arch":
        meta["hyperparams"]["policy_kwargs"]["net_arch"] = arg[0]
        reseal(folder, meta)
        if arg[0] == [64, 64]:
            return None, caps
        widths = arg[0]
        within = all(1 <= w <= MAX_LAYER_WIDTH for w in widths)
        within = within and sum(a * b for a, b in zip(widths, widths[1:])) <= MAX_NET_WEIGHTS
        last = (widths or [14])[-1]  # PPO's two networks, its action and value heads and log_std
        size = 2 * sum((a + 1) * b for a, b in zip([14, *widths], widths)) + (last + 1) * 4 + 3
        within = within and size <= MAX_POLICY_PARAMETERS
        return ("do not match the architecture" if within else "hyperparameters? policy_kwargs"), caps
    if kind == "tensor":  # a tensor of another shape, re-sealed
        name, shape = arg
        weights = torch.load(folder / "policy.pt", weights_only=True)
        same = tuple(weights[name].shape) == tuple(shape)
        torch.save({**weights, name: torch.zeros(shape)}, folder / "policy.pt")
        reseal(folder, meta)
        return (None if same else "do not match the architecture"), caps
    if kind == "array":
        name, shape = arg
        with np.load(folder / "normalization.npz") as z:
            arrays = {k: z[k] for k in z.files}
        same = arrays[name].shape == tuple(shape)
        np.savez(folder / "normalization.npz", **{**arrays, name: np.zeros(shape)})
        reseal(folder, meta)
        return (None if same else "expected float arrays"), caps
    if kind == "entry":  # another entry in the folder
        path = folder / "extra"
        if arg[0] == "symlink":
            path.symlink_to(folder / "policy.pt")
            return "extra is a symbolic link", caps
        if arg[0] == "file":
            path.write_text("{}")
            return None, caps
        path.mkdir() if arg[0] == "dir" else os.mkfifo(path)
        return "extra is not a regular file", caps
    name, delta = arg  # a file's size around its cap: the cap set to its size minus delta
    caps[name] = (folder / name).stat().st_size - delta
    return ("larger than" if delta > 0 else None), caps


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutation=MUTATION)
def test_fuzz_any_folder_content_loads_or_is_one_named_error_within_the_bounds(template, mutation):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "ppo"
        shutil.copytree(template, folder)
        expected, caps = _mutate(folder, mutation)
        json_cap = caps.pop("config.json")
        with mock.patch.dict(leader._CAPS, caps), mock.patch.object(leader, "MAX_JSON_BYTES", json_cap):
            with Allocations() as alloc:
                try:
                    action, error = SB3Leader.load(folder).act(np.zeros(14)), None
                except ValueError as err:
                    action, error = None, str(err)
    assert alloc.peak < PYTHON_PEAK and alloc.numel <= TORCH_NUMEL, mutation
    if error is None:
        assert expected in (None, "any"), (mutation, expected)
        assert action.shape == (3,) and np.isfinite(action).all()
    else:
        assert "\n" not in error and error.startswith(str(folder)), (mutation, error)  # one line naming it
        assert expected is not None, (mutation, error)
        assert expected == "any" or re.search(expected, error), (mutation, expected, error)
