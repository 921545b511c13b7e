"""Shared fixtures: the real validation data in ../shared/data, skipped when absent."""

from __future__ import annotations

import copy
import functools
import importlib.util
import os
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
#: numba's compiled kernels, kept between test runs and shared by checkouts (CI's fresh
#: clone included), keyed on each kernel's library code (saropt.numba_cache); set before
#: saropt is first imported, and inherited by the rule processes the tests start. Set
#: SAROPT_NUMBA_CACHE_DIR to move it, or to "" for numba's own cache in the checkout.
NUMBA_CACHE_DIR = os.environ.setdefault(
    "SAROPT_NUMBA_CACHE_DIR",
    str(Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "saropt" / "numba"))


def pytest_sessionstart(session):
    """Old code versions' kernels go from the shared cache (once, not in xdist workers)."""
    if NUMBA_CACHE_DIR and not hasattr(session.config, "workerinput"):
        from saropt.numba_cache import prune

        prune(NUMBA_CACHE_DIR)
#: real public validation data beside the checkout; override with SAROPT_SHARED_DATA
SHARED_DATA = Path(os.environ.get("SAROPT_SHARED_DATA", REPO_ROOT.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path to ../shared/data; skips the test cleanly when the folder is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real validation data not found at {SHARED_DATA}")
    return SHARED_DATA


def shared_file(*parts: str) -> Path:
    """A file under ../shared/data, or skip the calling test when it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real validation file not found: {path}")
    return path


# ----------------------------------------------------------------------------- config
#: the workflow's config schema; its defaults are the shipped config/config.yaml values
CONFIG_SCHEMA = REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"


@functools.lru_cache(maxsize=1)
def _schema_config() -> dict:
    from saropt.config import validate_config

    return validate_config({"areas": ["x"]}, CONFIG_SCHEMA)


def config_section(section: str, **overrides) -> dict:
    """A config section as the workflow passes it to the library: validated, every key present
    (the schema's defaults, i.e. the shipped run's values), with ``overrides`` on top."""
    return {**copy.deepcopy(_schema_config()[section]), **overrides}


#: SGM parameters the matching tests on small synthetic images were written for (8 paths, one
#: level, a 5 x 5 census window, their penalties and seed: the library's defaults before
#: those became the shipped run's, issue 14); pass them to keep a test's expected values
SMALL_SGM = dict(paths=8, levels=1, census_window=(5, 5), p1=0.35, p2=1.4, seed=0, cost_filter_px=0)


# ----------------------------------------------------------------------------- rule scripts
#: the workflow's rule scripts
SCRIPTS = REPO_ROOT / "workflow" / "scripts"


def load_script(path):
    """Import a rule script (its `main(snakemake)` is not run on import): ``.main(sm)`` runs
    it as Snakemake does (:func:`saropt.io.logs.run_rule`), ``.module`` is the module."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(f"saropt_rule_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if not hasattr(module, "main"):
        raise AssertionError(f"rule script {path} has no main(snakemake)")
    return SimpleNamespace(module=module, main=functools.partial(_run_rule, module.main))


def _run_rule(main, snakemake):
    """``main(snakemake)`` as Snakemake runs the script: through saropt.io.logs.run_rule
    (the rule's log set up, an exception written to it)."""
    from saropt.io.logs import run_rule

    run_rule(main, snakemake)


class NamedList(list):
    """A list whose items also have names (attribute and key access), like Snakemake's."""

    def __init__(self, named: dict):
        super().__init__(named.values())
        self._names = list(named)
        for k, v in named.items():
            setattr(self, k, v)

    def keys(self):
        return list(self._names)

    def items(self):
        return [(k, getattr(self, k)) for k in self._names]

    def get(self, key, default=None):
        return getattr(self, key) if key in self._names else default

    def __getitem__(self, key):
        return getattr(self, key) if isinstance(key, str) else super().__getitem__(key)

    def __contains__(self, key):
        return key in self._names if isinstance(key, str) else super().__contains__(key)


def snakemake_like(*, input: dict, output: dict, params: dict, log: list, wildcards: dict,
                   threads: int, resources=None, rule: str = ""):
    """An object with the attributes a rule script reads from `snakemake`."""

    def nl(d):
        return NamedList({k: (str(v) if isinstance(v, os.PathLike) else
                              [str(x) for x in v] if isinstance(v, (list, tuple)) else v)
                          for k, v in d.items()})

    return SimpleNamespace(input=nl(input), output=nl(output), params=nl(params), log=[str(p) for p in log],
                           wildcards=nl(wildcards), threads=threads, resources=resources or nl({}),
                           rule=rule, config={})




# ----------------------------------------------------------------------------- analytic RPCs
# closed-form SAR-like and optical-like RPCs whose epipolar curves are known (tests/test_epipolar.py,
# tests/adjustment/test_estimate.py); normalised ground box and image size shared by both
ANALYTIC_BOX = {"LAT_OFF": 48.14, "LONG_OFF": 11.57, "LAT_SCALE": 0.006, "LONG_SCALE": 0.01,
                "HEIGHT_OFF": 570.0, "HEIGHT_SCALE": 700.0, "LINE_OFF": 500.0, "SAMP_OFF": 750.0,
                "LINE_SCALE": 500.0, "SAMP_SCALE": 750.0}
#: SAR-like: col moves against height (layover) by K per normalised height, row bends Q H^2
ANALYTIC_K, ANALYTIC_Q = 0.6, 0.004
#: optical-like: col moves with height by D per normalised height
ANALYTIC_D = 0.1
ANALYTIC_TERMS = ["1", "L", "P", "H", "LP", "LH", "PH", "LL", "PP", "HH"] + ["x"] * 10


def analytic_rpc(line: dict, samp: dict):
    """An RPC on :data:`ANALYTIC_BOX` whose numerators are the given terms and whose
    denominators are 1."""
    from saropt.sensors.rpc import RPCModel

    def coeffs(d):
        return [d.get(t, 0.0) for t in ANALYTIC_TERMS[:10]] + [0.0] * 10
    den = [1.0] + [0.0] * 19
    return RPCModel.from_gdal({**ANALYTIC_BOX, "LINE_NUM_COEFF": coeffs(line), "LINE_DEN_COEFF": den,
                               "SAMP_NUM_COEFF": coeffs(samp), "SAMP_DEN_COEFF": den})


def analytic_sar():
    """row_n = -P + Q H^2, col_n = L - K H."""
    return analytic_rpc({"P": -1.0, "HH": ANALYTIC_Q}, {"L": 1.0, "H": -ANALYTIC_K})


def analytic_optical():
    """row_n = -P, col_n = L + D H."""
    return analytic_rpc({"P": -1.0}, {"L": 1.0, "H": ANALYTIC_D})


# ----------------------------------------------------------------------------- HTML

class HtmlCells(HTMLParser):
    """The text of every th / td of a page, row by row."""

    def __init__(self):
        super().__init__()
        self.rows, self._cell = [], None

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self.rows.append([])
        elif tag in ("th", "td"):
            self._cell = ""

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data

    def handle_endtag(self, tag):
        if tag in ("th", "td") and self._cell is not None:
            self.rows[-1].append(self._cell)
            self._cell = None
