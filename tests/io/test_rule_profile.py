"""saropt.io.rule_profile: numba compile seconds per kernel, and the profile line of a rule."""

from __future__ import annotations

import json

import numpy as np
from numba import njit

from saropt.io.rule_profile import PROFILE_ENV, compile_times, profiled


def _kernels():
    @njit(cache=False)
    def inner(x):
        return x * 2.0

    @njit(cache=False)
    def outer(a):
        s = 0.0
        for v in a:
            s += inner(v)
        return s

    return inner, outer


def test_compile_times_are_exclusive_per_kernel():
    inner, outer = _kernels()
    with compile_times() as t:
        assert outer(np.ones(3)) == 6.0
    names = {k.rsplit(".", 1)[-1]: v for k, v in t.kernels.items()}
    assert names["outer"][0] == 1 and names["inner"][0] == 1
    # the outer compile includes the inner one; exclusive seconds add up to the total
    assert sum(v[1] for v in t.kernels.values()) <= t.cpu_s + 0.01
    assert t.wall_s > 0.0 and t.cpu_s > 0.0


def test_profiled_writes_one_line_with_the_kernels(tmp_path, monkeypatch):
    path = tmp_path / "profile.jsonl"
    monkeypatch.setenv(PROFILE_ENV, str(path))
    _, outer = _kernels()
    with profiled("some_rule", {"area": "tiny"}):
        outer(np.ones(2))
    (record,) = [json.loads(line) for line in path.read_text().splitlines()]
    assert record["rule"] == "some_rule" and record["wildcards"] == {"area": "tiny"}
    assert record["compile_cpu_s"] > 0.0
    assert any(k.endswith("outer") for k in record["kernels"])


def test_profiled_without_the_variable_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.delenv(PROFILE_ENV, raising=False)
    with profiled("some_rule", {}):
        pass
    assert not list(tmp_path.iterdir())
