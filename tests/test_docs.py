"""The documentation: its generated pages match the code and the committed data, it builds
in strict mode (a broken link, page or API reference fails), and the project cites only
what a clone has."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    spec = importlib.util.spec_from_file_location("docs_generate", ROOT / "docs" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_generated_page_and_table_is_what_its_source_renders():
    gen = _generator()
    stale = [str(p.relative_to(ROOT)) for p, text in gen.render().items()
             if not p.is_file() or p.read_text(encoding="utf-8") != text]
    assert not stale, f"run `python docs/generate.py`: {stale} differ from their sources"


def test_the_drift_check_sees_a_typed_number(tmp_path, monkeypatch):
    """A table edited by hand is caught: --check exits 1 and names the page."""
    gen = _generator()
    page = ROOT / "docs" / "results" / "maps.md"
    text = page.read_text(encoding="utf-8")
    block = re.search(r"<!-- generated: map_walk_forward -->\n(.*?)<!-- /generated -->", text,
                      re.S).group(1)
    number = re.search(r"\d+\.\d", block).group(0)
    edited = text.replace(number, str(float(number) + 1.0), 1)
    copy = tmp_path / "maps.md"
    copy.write_text(edited, encoding="utf-8")
    monkeypatch.setattr(gen, "PAGES", [copy])
    monkeypatch.setattr(gen, "GENERATED_PAGES", {})
    assert gen.main(["--check"]) == 1
    assert copy.read_text(encoding="utf-8") == edited  # --check writes nothing


def test_every_bounded_scenario_field_says_why():
    text = (ROOT / "docs" / "reference" / "scenario.md").read_text(encoding="utf-8")
    missing = []
    for line in text.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        if len(cells) == 6 and cells[0].startswith("`") and cells[3] and not cells[5]:
            missing.append(cells[0])
    assert not missing, f"bounded fields without a reason: {missing}"


def test_the_site_builds_in_strict_mode(tmp_path):
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d",
                          str(tmp_path / "site")], cwd=ROOT, env=env, capture_output=True,
                         text=True, check=False)
    assert res.returncode == 0, res.stdout + res.stderr
    assert (tmp_path / "site" / "reference" / "api" / "index.html").is_file()
    api = (tmp_path / "site" / "reference" / "api" / "index.html").read_text()
    assert "pushsim.sim.api.run" in api and "MomentumFeed" in api


def test_the_readme_is_short_and_the_project_cites_only_what_a_clone_has():
    assert len((ROOT / "README.md").read_text(encoding="utf-8").splitlines()) <= 250
    # the design notes and the tracker a clone does not have (spelt so as not to match)
    pattern = re.compile("|".join([r"DESIGN\.md", r"\.\./shared", "iss" + r"ue #", r"\(#\d+\)",
                                   r"\biss" + r"ue \d+\b"]))
    allowed = {ROOT / "CHANGELOG.md", ROOT / "docs" / "notebook.md"}
    found = []
    for path in ROOT.rglob("*"):
        if path.suffix not in (".py", ".md", ".toml") or path in allowed:
            continue
        if any(part in (".venv", "build", "site", ".git", "runs") or part.startswith(".")
               for part in path.relative_to(ROOT).parts):
            continue
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line):
                found.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:80]}")
    assert not found, "\n".join(found)


@pytest.mark.parametrize("name", ["CHANGELOG.md", "CITATION.cff", "LICENSE"])
def test_the_project_files_exist(name):
    assert (ROOT / name).is_file()
