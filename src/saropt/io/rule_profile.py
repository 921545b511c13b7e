"""Where a rule process spends its time: start-up, numba compilation, the rest (issue 19).

With the environment variable :data:`PROFILE_ENV` naming a file, every rule script run
through :func:`saropt.io.logs.run_rule` appends one JSON line to it: the rule, its
wildcards, the seconds from the process start to ``main`` (interpreter and Snakemake's
script preamble), the seconds in ``main``, and of those the seconds numba spent compiling
(numba's own ``numba:compile`` event, which does not fire for kernels loaded from the
cache). ``tools/benchmarks/cold_start.py`` sets it and prints the table. Without the
variable nothing is imported or written.
"""

from __future__ import annotations

import json
import os
import time
from contextlib import contextmanager
from typing import Iterator

#: environment variable naming the JSON-lines file the profile goes to
PROFILE_ENV = "SAROPT_RULE_PROFILE"


def _process_age_s() -> float:
    """Seconds since this process started (Linux /proc; NaN elsewhere)."""
    try:
        ticks = int(open("/proc/self/stat").read().rsplit(")", 1)[1].split()[19])
        boot = float(open("/proc/uptime").read().split()[0])
        return boot - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return float("nan")


@contextmanager
def profiled(rule: str, wildcards: dict) -> Iterator[None]:
    """Time the block and append its profile line when :data:`PROFILE_ENV` is set."""
    path = os.environ.get(PROFILE_ENV)
    if not path:
        yield
        return
    startup = _process_age_s()
    from numba.core import event

    compile_timer = event.TimingListener()
    t0 = time.perf_counter()
    try:
        with event.install_listener("numba:compile", compile_timer):
            yield
    finally:
        record = {"rule": rule, "wildcards": {k: str(v) for k, v in wildcards.items()},
                  "startup_s": round(startup, 3),
                  "main_s": round(time.perf_counter() - t0, 3),
                  "compile_s": round(compile_timer.duration if compile_timer.done else 0.0, 3)}
        with open(path, "a") as f:  # one short line per process: appends do not interleave
            f.write(json.dumps(record) + "\n")
