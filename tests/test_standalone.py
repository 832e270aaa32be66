"""The repository stands on its own: no shipped file refers to anything outside it.

Every file git tracks (sources, scenario files, docs, README, tests, benchmarks, Makefile,
pyproject) is read; none may cite a document that lives outside the repository (the
project's old ``../shared`` folder and its specification file) or an absolute path of one
machine.  The model, its equations, the thesis cases and the errata are in ``docs/model.md``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: What a shipped file must not contain, with the reason printed on failure.
FORBIDDEN = {
    r"\.\./shared": "a folder outside the repository",
    r"\bSPEC\b": "the old specification file (cite docs/model.md)",
    r"(?<![\w.~])/(?:work|home|root|Users|tmp|mnt)/": "an absolute path of one machine",
}


def tracked_files() -> list[Path]:
    git = shutil.which("git")
    if git is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run([git, "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    return [ROOT / p for p in out.stdout.decode().split("\0") if p]


def test_no_shipped_file_refers_outside_the_repository():
    this = Path(__file__).resolve()
    pattern = re.compile("|".join(f"(?:{p})" for p in FORBIDDEN))
    hits = []
    for path in tracked_files():
        if path.resolve() == this or not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if pattern.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "references outside the repository:\n" + "\n".join(hits)


def test_the_patterns_catch_what_they_are_for():
    pattern = re.compile("|".join(f"(?:{p})" for p in FORBIDDEN))
    for bad in ("see ../shared/x.md", "(SPEC section 3)", "/work/main/src", "at /home/me/a"):
        assert pattern.search(bad), bad
    for fine in ("PlantSpec", "docs/model.md section 3", "~/.cache/armlab", "src/armlab/x.py",
                 "1 N m/s", "tcp://host:8786"):  # fmt: skip
        assert not pattern.search(fine), fine


def test_model_page_has_the_cited_sections():
    text = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    sections = [int(m) for m in re.findall(r"^## (\d+)\. ", text, flags=re.M)]
    errata = [int(m) for m in re.findall(r"^(\d+)\. \*\*", text, flags=re.M)]
    assert sections == list(range(1, len(sections) + 1))
    cited = {"section": set(), "erratum": set()}
    for path in tracked_files():
        if path.suffix not in (".py", ".md", ".toml") or not path.is_file():
            continue
        for kind, nums in re.findall(r"model\.md,? (sections?|errat(?:um|a)) ([\d, and-]+)",
                                     path.read_text(encoding="utf-8")):  # fmt: skip
            key = "section" if kind.startswith("section") else "erratum"
            cited[key] |= {int(x) for x in re.findall(r"\d+", nums)}
    assert cited["section"] and cited["section"] <= set(sections)
    assert cited["erratum"] and cited["erratum"] <= set(errata)
