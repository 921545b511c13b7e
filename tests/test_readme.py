"""The README stays a page for users (issue 28): short, with the two commands of a fresh
machine, and every relative link in it and in the docs it points to resolves."""

from __future__ import annotations

import re

from tests.conftest import REPO_ROOT

#: users read about 150 lines; studies, recipes and dated measurements go in docs/
MAX_README_LINES = 160
INSTALL_RUN = 'python3 -m pip install -e . && snakemake --cores 2'
INSTALL_TEST = 'python3 -m pip install -e ".[test]" && python3 -m pytest -q -m "not slow" -n 2 --dist loadgroup'


def test_readme_is_short_and_gives_the_two_commands():
    text = (REPO_ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= MAX_README_LINES
    assert INSTALL_RUN in text and INSTALL_TEST in text


def test_relative_links_resolve():
    files = [REPO_ROOT / "README.md", *sorted((REPO_ROOT / "docs").rglob("*.md"))]
    broken = []
    for f in files:
        for target in re.findall(r"\]\(([^)\s]+)\)", f.read_text()):
            if re.match(r"^(https?:|#|mailto:)", target):
                continue
            if not (f.parent / target.split("#")[0]).exists():
                broken.append(f"{f.relative_to(REPO_ROOT)}: {target}")
    assert not broken, broken
