"""Every row of the hostile-input catalogue raises its named error with a message that
names the file or key (tests/reliability/catalogue.py), and docs/reliability.md shows its table."""

from __future__ import annotations

import re

import pytest

from tests.reliability.catalogue import CASES, REPO_ROOT, table


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_input_is_refused_by_name(case, tmp_path):
    with pytest.raises(case.error) as info:
        case.run(tmp_path)
    message = str(info.value).lower()
    missing = [w for w in case.words if w.lower() not in message]
    assert not missing, f"{case.change}: message {str(info.value)!r} lacks {missing}"


def test_case_ids_are_unique():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))


def test_docs_reliability_table_is_the_catalogue():
    doc = (REPO_ROOT / "docs" / "reliability.md").read_text()
    m = re.search(r"<!-- reliability table -->\n(.*?)\n<!-- /reliability table -->", doc, re.S)
    assert m, "docs/reliability.md lacks the reliability table markers"
    assert m.group(1).strip() == table(), (
        "docs/reliability.md's table is not the catalogue's; paste:\n" + table())
