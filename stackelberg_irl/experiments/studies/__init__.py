"""The research measurements behind the tables of docs/findings.md, one module per study, run by name.

    usv-stackelberg study NAME [options]      (usv-stackelberg study NAME --help for each)

- ``irl-vessel`` (:mod:`.irl_vessel`, its training sections :mod:`.irl_training`): what the learning
  and the leader modes do (LQ modes, vessel modes, ablation, fixed gains, training);
- ``j2-structure`` (:mod:`.j2_structure`): where J2 comes from, and how far a linear law moves it;
- ``model-free-heading`` (:mod:`.model_free_heading`): why a model-free leader does or does not hold
  the heading;
- ``training-seeds`` (:mod:`.training_seeds`): the spread of trained leaders over training seeds.

Each study writes JSON (``--out``); what they share is :mod:`.common`, the subcommand glue
:mod:`.tools` (also used by ``scripts/bench.py`` and ``scripts/models.py``). A new study is one module
with a docstring, ``add_arguments(parser)`` and ``run(args)``, plus one entry in :data:`STUDIES`.
Their results live outside the package, in the repository's ``studies/`` and ``results/`` folders.
"""

from __future__ import annotations

from collections.abc import Sequence

from . import irl_vessel, j2_structure, model_free_heading, training_seeds
from .tools import Tool, run_tool

STUDIES: dict[str, Tool] = {
    "irl-vessel": Tool.of(irl_vessel),
    "j2-structure": Tool.of(j2_structure),
    "model-free-heading": Tool.of(model_free_heading),
    "training-seeds": Tool.of(training_seeds),
}

PROG = "usv-stackelberg study"


def _listing() -> str:
    return "studies:\n" + "\n".join(f"  {name:20s}{tool.summary}" for name, tool in STUDIES.items())


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study ``argv[0]`` with the options ``argv[1:]``; its exit status."""
    return run_tool(PROG, __doc__.split("\n\n")[0] + "\n\n" + _listing(), STUDIES, argv)
