"""Each extra installs what its commands import: the distributions behind every module a command's entry
module loads lie in the dependency closure of the project's requirements plus that extra, read from the
installed metadata (not from this environment, which has every extra)."""

import subprocess
import sys
from importlib.metadata import PackageNotFoundError, distribution

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name


def closure(extra: str) -> set[str]:
    """The distributions that ``pip install 'usv-stackelberg[EXTRA]'`` installs (by their metadata)."""
    wanted = []
    for text in distribution("usv-stackelberg").requires or []:
        req = Requirement(text)
        if req.marker is None or req.marker.evaluate({"extra": extra}):
            wanted.append(req)
    seen: set[str] = set()
    while wanted:
        req = wanted.pop()
        name = canonicalize_name(req.name)
        if name in seen:
            continue
        seen.add(name)
        try:
            dist = distribution(req.name)
        except PackageNotFoundError:
            continue  # a requirement whose marker excludes this platform
        for text in dist.requires or []:
            sub = Requirement(text)
            extras = [""] + sorted(req.extras)
            if sub.marker is None or any(sub.marker.evaluate({"extra": e}) for e in extras):
                wanted.append(sub)
    return seen


BLOCKER = """
import sys
import re
from importlib.metadata import packages_distributions
allowed = set(sys.argv[1].split(","))
owners = packages_distributions()

class Uninstalled:  # a module of a distribution the extra does not install cannot be imported
    def find_spec(self, name, path=None, target=None):
        dists = {re.sub(r"[-_.]+", "-", d).lower() for d in owners.get(name.split(".")[0], [])}  # PEP 503 names
        if dists and not dists & allowed:
            raise ModuleNotFoundError(f"No module named {name!r} (its distribution is not installed)", name=name)
        return None

sys.meta_path.insert(0, Uninstalled())
import importlib
importlib.import_module(sys.argv[2])
"""


def imports_with_only(module: str, allowed: set[str]) -> subprocess.CompletedProcess:
    """``import MODULE`` in a fresh interpreter where only the distributions ``allowed`` can be imported
    (what a fresh install of them would have; optional imports then take their fallback)."""
    argv = [sys.executable, "-c", BLOCKER, ",".join(sorted(allowed)), module]
    return subprocess.run(argv, capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize(
    "extra, module",
    [("zoo", "rl_zoo3.enjoy"), ("zoo", "rl_zoo3.train"), ("", "stackelberg_irl.cli"), ("", "usv_envs.vector")],
)
def test_an_extra_installs_what_its_commands_import(extra, module):
    run = imports_with_only(module, closure(extra) | {"usv-stackelberg"})
    last = (run.stderr.strip().splitlines() or [""])[-1]
    assert run.returncode == 0, f"import {module} with only '.[{extra}]' installed: {last}"


def test_the_check_finds_a_missing_requirement():
    # rl_zoo3.enjoy without requests (what the zoo extra installed before it named requests)
    run = imports_with_only("rl_zoo3.enjoy", closure("zoo") - {"requests"} | {"usv-stackelberg"})
    assert run.returncode != 0 and "No module named 'requests'" in run.stderr
