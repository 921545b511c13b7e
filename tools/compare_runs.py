"""Compare two workflow output trees file by file: are they the same run?

    python tools/compare_runs.py REFERENCE_RESULTS NEW_RESULTS

Every file must exist in both and be byte-identical, except JSON files, which are compared
as data with the fields that measure the run rather than its result left out (timings, peak
memory: :data:`RUN_FIELDS`), and LAS / LAZ files, which are compared as point records and
header with the header's creation date left out (the writer stamps the day). Exit status 0 when identical, 1 otherwise, with one line per
difference. Used to show that a refactoring leaves the default, tiny and validation
outputs unchanged (issue 14).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

#: JSON keys that measure the run (time, memory), not its result
RUN_FIELDS = re.compile(r"(seconds|_s$|timings|peak_memory|max_rss|wall|elapsed|cpu_time)")


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if not RUN_FIELDS.search(k)}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def _json_diff(a, b, path=""):
    if type(a) is not type(b):
        return [f"{path}: {a!r} != {b!r}"]
    if isinstance(a, dict):
        out = [f"{path}.{k}: only in one" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            out += _json_diff(a[k], b[k], f"{path}.{k}")
        return out
    if isinstance(a, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _json_diff(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def _las_diff(a: Path, b: Path) -> list[str]:
    """Differences of two LAS / LAZ files but the header's creation date."""
    import laspy
    import numpy as np

    la, lb = laspy.read(a), laspy.read(b)
    out = []
    if la.header.point_format.id != lb.header.point_format.id or la.header.point_count != lb.header.point_count:
        out.append("point format or count differ")
    elif not np.array_equal(np.asarray(la.points.array), np.asarray(lb.points.array)):
        out.append("point records differ")
    for key in ("offsets", "scales", "mins", "maxs"):
        if not np.array_equal(getattr(la.header, key), getattr(lb.header, key)):
            out.append(f"header {key} differ")
    if [bytes(v.record_data_bytes()) if hasattr(v, "record_data_bytes") else repr(v) for v in la.header.vlrs] != \
            [bytes(v.record_data_bytes()) if hasattr(v, "record_data_bytes") else repr(v) for v in lb.header.vlrs]:
        out.append("VLRs differ")
    return out


def compare(ref: Path, new: Path) -> list[str]:
    """Differences between two output trees (relative paths), empty when the same."""
    files_a = {p.relative_to(ref) for p in ref.rglob("*") if p.is_file()}
    files_b = {p.relative_to(new) for p in new.rglob("*") if p.is_file()}
    out = [f"{p}: only in {ref}" for p in sorted(files_a - files_b)]
    out += [f"{p}: only in {new}" for p in sorted(files_b - files_a)]
    for rel in sorted(files_a & files_b):
        a, b = (ref / rel).read_bytes(), (new / rel).read_bytes()
        if a == b:
            continue
        if rel.suffix in (".las", ".laz"):
            out += [f"{rel}: {d}" for d in _las_diff(ref / rel, new / rel)]
        elif rel.suffix == ".json":
            diffs = _json_diff(_strip(json.loads(a)), _strip(json.loads(b)))
            out += [f"{rel}{d}" for d in diffs[:5]]
        else:
            out.append(f"{rel}: bytes differ")
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    diffs = compare(Path(argv[0]), Path(argv[1]))
    for d in diffs:
        print(d)
    n = sum(1 for _ in Path(argv[0]).rglob("*"))
    print(f"{'identical' if not diffs else f'{len(diffs)} differences'} ({n} paths)")
    return 0 if not diffs else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
