"""The ``upgrade-model`` command: rewrite model files of an older format version in the current one.

Loading refuses a model written before model files carried checksums (an IRL controller file of version
1-3, an SB3 leader folder or training state of version 1): it cannot be verified, and loading it silently
would let a file that declares an old version skip verification. This command is the one explicit way to
bring such a file forward: it reads it as loading does (bounded reads, regular files, ``weights_only``),
checks everything it can (the format, the architecture and the tensors' shapes, finite values, that it
builds a controller), rewrites it in the current version atomically, and says what it could not verify.
An SB3 leader folder of version 2 (checksummed, without the observation-layout field) is verified and
upgraded too; a current file is verified and left as it is.

    usv-stackelberg upgrade-model baselines/pretrained/ppo_paper runs/irl/model.pt
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from .common import plain

__all__ = ["add_upgrade_model", "upgrade_model"]


def upgrade_model(path: str | Path) -> str:
    """Upgrade one model (an IRL ``.pt`` file, an SB3 leader folder, an SB3 training state); returns what was
    done and what could not be verified. Errors are one-line ``ValueError`` naming the path."""
    path = Path(path)
    if path.is_dir():  # a folder given through a link is read as loading reads it: its entries must be regular files
        if os.path.lexists(path / "state.json") and not os.path.lexists(path / "config.json"):
            from baselines.sb3.resume import upgrade_training_state

            return upgrade_training_state(path)
        from baselines.sb3.leader import upgrade_leader

        return upgrade_leader(path)
    if path.name == "config.json":
        from baselines.sb3.leader import upgrade_leader

        return upgrade_leader(path)
    from ..vessel.upgrade import upgrade_checkpoint

    return upgrade_checkpoint(path)


def cmd_upgrade_model(args: argparse.Namespace) -> int:
    for path in args.paths:
        print(f"{path}: {upgrade_model(path)}")
    return 0


def add_upgrade_model(sub) -> None:
    s = sub.add_parser(
        "upgrade-model",
        help="rewrite model files of an older format version (before checksums) in the current one",
        description=plain(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument("paths", nargs="+", type=Path, help="IRL .pt files, SB3 leader folders or training states")
    s.set_defaults(func=cmd_upgrade_model)
