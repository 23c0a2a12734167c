"""``usv-stackelberg upgrade-model`` for IRL controller files: :func:`upgrade_checkpoint` rewrites a file of a
format version before checksums (1-3) in the current one, checking everything it can first."""

from __future__ import annotations

from pathlib import Path

from usv_envs.files import atomic_write, check_finite, check_sealed_bytes, sealed_torch_bytes
from usv_envs.reading import format_version, load_torch_bytes, named_errors, read_model_bytes, scenario_field

from .checkpoint import FORMAT, FORMAT_VERSION, migrated
from .controller import IRLController

__all__ = ["upgrade_checkpoint"]


def upgrade_checkpoint(path: str | Path) -> str:
    """Rewrite an IRL controller file of version 1-3 in the current version (sealed, atomically), and say
    what could not be verified: those versions carry no checksum, so whether the weights are the ones that
    were written cannot be checked; what can be is, before anything is written (a bounded ``weights_only``
    load, the settings converted as the format's history says, finite weights, a controller built from it,
    the sealed bytes read back as loading reads them, with the same settings)."""
    raw = read_model_bytes(path)
    payload = load_torch_bytes(raw, path)
    version = format_version(payload, FORMAT)
    if version not in (1, 2, 3):
        IRLController.load(path)  # the current version, verified; anything else, its error
        return f"already version {FORMAT_VERSION} (checksum verified); left as it is"
    with named_errors(path, "IRL controller file"):  # malformed content of any kind: one line naming the file
        converted = migrated(payload)
        check_finite(converted, path)
        scenario_field(converted.get("scenario"), path)
        before = IRLController._from_payload(converted, path)
        data = sealed_torch_bytes(converted)  # checked as loading checks it before anything is written
        again = load_torch_bytes(data, path)
        check_sealed_bytes(again, data, path)
        if IRLController._from_payload(again, path).config != before.config:  # never change what the file means
            raise ValueError(f"{path}: upgrading would change the controller's settings; the file is left as it is")
    atomic_write(path, lambda tmp: tmp.write_bytes(data))
    return (
        f"upgraded version {version} -> {FORMAT_VERSION}; NOT verified: version {version} carries no checksum, so "
        f"whether its weights are the ones that were written cannot be checked (they load, build and are finite)"
    )
