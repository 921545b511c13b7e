"""pytest plugin: the numba compile time of each test, in the test process (issue 19 item 4).

    python -m pytest -p tools.benchmarks.compile_profile_plugin -m "not slow" \
        --compile-profile compile.jsonl

Appends one JSON line per test to the file: its node id, wall seconds, the CPU seconds of
numba's outermost compilations in this process (``compile_cpu_s``; compilations in rule
subprocesses the test starts are not seen) and per kernel the specialisations compiled and
their exclusive compile CPU seconds (:class:`saropt.io.rule_profile.KernelCompileTimes`).
Run it with ``SAROPT_NUMBA_CACHE_DIR`` naming an empty folder to see what CI compiles; then

    python tools/benchmarks/compile_profile_plugin.py compile.jsonl [N]

prints the N costliest kernels (specialisations, compile CPU, the tests that compiled them)
and the test files by compile CPU.
"""

from __future__ import annotations

import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest


def pytest_addoption(parser):
    parser.addoption("--compile-profile", default=None, help="JSON-lines file of per-test compile times")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    path = item.config.getoption("--compile-profile")
    if not path:
        yield
        return
    from saropt.io.rule_profile import compile_times

    t0 = time.perf_counter()
    with compile_times() as times:
        yield
    record = {"test": item.nodeid, "wall_s": round(time.perf_counter() - t0, 3),
              "compile_cpu_s": round(times.cpu_s, 3), "kernels": times.kernels}
    with open(path, "a") as f:
        f.write(json.dumps(record) + "\n")


def summary(path: Path, top: int = 30) -> str:
    kernels: dict[str, list] = defaultdict(lambda: [0, 0.0, set()])
    files: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0])
    for line in path.read_text().splitlines():
        r = json.loads(line)
        f = files[r["test"].split("::")[0]]
        f[0] += r["wall_s"]
        f[1] += r["compile_cpu_s"]
        for name, (n, cpu) in r["kernels"].items():
            k = kernels[name]
            k[0] += n
            k[1] += cpu
            k[2].add(r["test"].split("::")[0])
    out = ["| kernel | specialisations | exclusive compile CPU [s] | test files |", "|---|---:|---:|---|"]
    for name, (n, cpu, tests) in sorted(kernels.items(), key=lambda kv: -kv[1][1])[:top]:
        out.append(f"| `{name.removeprefix('saropt.')}` | {n} | {cpu:.1f} | {', '.join(sorted(tests))[:120]} |")
    out += ["", "| test file | wall [s] | compile CPU [s] |", "|---|---:|---:|"]
    for name, (wall, cpu) in sorted(files.items(), key=lambda kv: -kv[1][1])[:top]:
        out.append(f"| {name} | {wall:.1f} | {cpu:.1f} |")
    total = sum(c for _, c in files.values())
    out.append(f"| **all** | {sum(w for w, _ in files.values()):.1f} | {total:.1f} |")
    return "\n".join(out)


if __name__ == "__main__":
    print(summary(Path(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 30))
