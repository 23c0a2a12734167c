"""The manual builds with no warning (MkDocs in strict mode: every link resolves, every API page renders),
the README stays a front page, and no file of the repository cites a document outside it."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TEXT = (".py", ".md", ".yaml", ".yml", ".toml", ".txt", ".cfg")


def test_the_manual_builds_with_no_warning(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
        env={"NO_MKDOCS_2_WARNING": "1", "PATH": "", "HOME": str(tmp_path)},
    )
    assert out.returncode == 0, out.stderr[-3000:]
    warnings = [line for line in out.stderr.splitlines() if line.startswith(("WARNING", "ERROR"))]
    assert not warnings, warnings
    api = (tmp_path / "site" / "reference" / "usv_envs" / "index.html").read_text()
    assert "load_scenario" in api and "USVStackelbergParallelEnv" in api  # the reference is generated


def test_every_page_is_in_the_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    pages = {p.relative_to(ROOT / "docs").as_posix() for p in (ROOT / "docs").rglob("*.md")}
    assert pages == set(re.findall(r":\s*(\S+\.md)\s*$", nav, flags=re.M))


def test_the_readme_is_a_front_page():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 250
    assert "<!-- test-command" in "\n".join(lines)


def tracked_files():
    out = subprocess.run(["git", "ls-files"], capture_output=True, text=True, cwd=ROOT, check=False)
    if out.returncode != 0:  # not a git checkout (an sdist): every text file under the root
        return [p for p in ROOT.rglob("*") if p.is_file() and ".venv" not in p.parts]
    return [ROOT / line for line in out.stdout.splitlines()]


def test_no_file_cites_a_document_outside_the_repository():
    # the method note is docs/method.md; a bare "method.md" is a relative link only inside docs/ (the site)
    outside = re.compile(r"\.\./shared|shared/(method|paper|STYLE)")
    bare = re.compile(r"(?<![\w/.])method\.md")
    offenders = []
    for path in tracked_files():
        rel = path.relative_to(ROOT).as_posix()
        if path.suffix not in TEXT or not path.is_file() or rel == "tests/test_docs.py":
            continue
        in_site = rel.startswith("docs/") or rel == "mkdocs.yml"
        for k, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if outside.search(line) or (not in_site and bare.search(line)):
                offenders.append(f"{rel}:{k}: {line.strip()[:80]}")
    assert not offenders, offenders
