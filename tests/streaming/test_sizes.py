"""Chunk, strip, block and cache sizes live in one place (saropt.streaming.sizes, issue 14):
a module-level size constant anywhere else in the library only names one of them."""

from __future__ import annotations

import ast
import re

from tests.conftest import REPO_ROOT

from saropt.streaming import sizes

#: module constants that are streaming sizes by their name
SIZE_NAME = re.compile(r"(CHUNK|STRIP_ROWS|STRIP_BUDGET|STRIP_MIN_ROWS|CACHE_MB|BLOCK_PX|"
                       r"BLOCK_SIZE_M|WRITE_ROWS)")
#: constants with such names that are not memory sizes (an algorithm's own parameter)
NOT_SIZES = {"EIG_BLOCK_PX",  # cv2.cornerMinEigenVal's neighbourhood
             "_RESTART_CHUNK"}  # RPC localization restarts, private to the solver


def test_every_size_constant_is_defined_in_streaming_sizes():
    literal = []
    for path in sorted((REPO_ROOT / "src" / "saropt").rglob("*.py")):
        if path.name == "sizes.py" and path.parent.name == "streaming":
            continue
        for node in ast.parse(path.read_text()).body:
            if not isinstance(node, ast.Assign) or len(node.targets) != 1:
                continue
            target = node.targets[0]
            if not isinstance(target, ast.Name) or not SIZE_NAME.search(target.id):
                continue
            if target.id in NOT_SIZES:
                continue
            v = node.value
            if not (isinstance(v, ast.Attribute) and isinstance(v.value, ast.Name)
                    and v.value.id == "sizes" and hasattr(sizes, v.attr)):
                literal.append(f"{path.relative_to(REPO_ROOT)}: {target.id}")
    assert not literal, "sizes not taken from saropt.streaming.sizes:\n" + "\n".join(literal)
