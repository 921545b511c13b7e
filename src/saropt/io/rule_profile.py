"""Where a rule process spends its time: start-up, numba compilation, the rest (issue 19).

With the environment variable :data:`PROFILE_ENV` naming a file, every rule script run
through :func:`saropt.io.logs.run_rule` appends one JSON line to it: the rule, its
wildcards, the seconds from the process start to ``main`` (interpreter and Snakemake's
script preamble), when ``main`` started (``start_epoch``, Unix seconds: the jobs'
timeline), the seconds in ``main`` (wall, and CPU of all the process's threads as
``main_cpu_s``), and of those the seconds numba spent compiling
(numba's own ``numba:compile`` event, which does not fire for kernels loaded from the
cache), as wall seconds (``compile_s``) and as CPU seconds of the compiling thread
(``compile_cpu_s``: what other processes on a loaded machine do not inflate), and per
kernel (``kernels``: ``module.name`` -> [specialisations compiled, exclusive CPU seconds],
a kernel's own compile without the kernels it calls and compiles first).
``tools/benchmarks/cold_start.py`` sets it and prints the table. Without the variable
nothing is imported or written.
"""

from __future__ import annotations

import json
import os
import time
from contextlib import contextmanager
from typing import Any, Iterator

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


class KernelCompileTimes:
    """numba ``numba:compile`` listener: wall and thread-CPU seconds of the outermost
    compilations, and each kernel's exclusive thread-CPU seconds (nested compilations of
    the kernels it calls subtracted)."""

    def __init__(self) -> None:
        self.wall_s = 0.0
        self.cpu_s = 0.0
        self.kernels: dict[str, list[Any]] = {}
        self._stack: list[list[Any]] = []  # [name, wall0, cpu0, child cpu]

    def on_start(self, event: Any) -> None:
        d = event.data["dispatcher"]
        name = f"{getattr(d.py_func, '__module__', '?')}.{d.py_func.__qualname__}"
        self._stack.append([name, time.perf_counter(), time.thread_time(), 0.0])

    def on_end(self, event: Any) -> None:
        if self._stack:
            name, w0, c0, child = self._stack.pop()
            cpu = time.thread_time() - c0
            acc = self.kernels.setdefault(name, [0, 0.0])
            acc[0] += 1
            acc[1] = round(acc[1] + cpu - child, 3)
            if self._stack:
                self._stack[-1][3] += cpu
            else:
                self.wall_s += time.perf_counter() - w0
                self.cpu_s += cpu


@contextmanager
def compile_times() -> Iterator[KernelCompileTimes]:
    """Collect :class:`KernelCompileTimes` of the compilations inside the block."""
    from numba.core import event

    class _Listener(event.Listener):  # numba checks the base class; numba is imported here only
        def on_start(self, ev: Any) -> None:
            times.on_start(ev)

        def on_end(self, ev: Any) -> None:
            times.on_end(ev)

    times = KernelCompileTimes()
    with event.install_listener("numba:compile", _Listener()):
        yield times


@contextmanager
def profiled(rule: str, wildcards: dict) -> Iterator[None]:
    """Time the block and append its profile line when :data:`PROFILE_ENV` is set."""
    path = os.environ.get(PROFILE_ENV)
    if not path:
        yield
        return
    startup = _process_age_s()
    start_epoch = time.time()
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    try:
        with compile_times() as times:
            yield
    finally:
        record = {"rule": rule, "wildcards": {k: str(v) for k, v in wildcards.items()},
                  "startup_s": round(startup, 3),
                  "start_epoch": round(start_epoch, 3),
                  "main_s": round(time.perf_counter() - t0, 3),
                  "main_cpu_s": round(time.process_time() - cpu0, 3),
                  "compile_s": round(times.wall_s, 3),
                  "compile_cpu_s": round(times.cpu_s, 3),
                  "kernels": dict(sorted(times.kernels.items(), key=lambda kv: -kv[1][1]))}
        with open(path, "a") as f:  # one line per process: appends do not interleave
            f.write(json.dumps(record) + "\n")
