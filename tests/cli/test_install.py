"""The installed package, outside the repository (issue 17 item 7): a built wheel holds the
EGM96 grid with its notes and the config schema, and from a virtual environment with that
wheel installed, run in another folder, ``saropt --help`` and a subcommand work and the
geoid reads the packaged grid."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from saropt.geoid import egm96_undulation
from tests.cli.conftest import SMALL_FIT, write_small_annotation
from tests.conftest import REPO_ROOT

#: files the wheel must carry besides the modules
PACKAGE_DATA = ("saropt/data/geoid/egm96_15_cm.npz", "saropt/data/geoid/README.md",
                "saropt/data/schemas/config.schema.yaml")
#: a place to read the geoid at: Munich (lon, lat) [deg]
MUNICH = (11.57, 48.14)
#: pip, the wheel build and the venv under a loaded machine [s]
STEP_TIMEOUT_S = 900


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=STEP_TIMEOUT_S, **kw)
    assert res.returncode == 0, f"{cmd}: {res.stdout[-2000:]}{res.stderr[-2000:]}"
    return res


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(REPO_ROOT), "-w", str(out)])
    (path,) = out.glob("saropt-*.whl")
    return path


@pytest.mark.slow
def test_the_wheel_holds_the_package_data(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        for name in PACKAGE_DATA:
            assert name in names
        # the schema is workflow/schemas/'s (a link in the source tree), byte for byte
        assert (z.read("saropt/data/schemas/config.schema.yaml")
                == (REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml").read_bytes())
        entry = z.read(next(n for n in names if n.endswith(".dist-info/entry_points.txt")))
    assert "saropt = saropt.cli:main" in entry.decode()


@pytest.mark.slow
def test_the_installed_command_line_runs_outside_the_repository(wheel, tmp_path):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)])
    py, exe = venv / "bin" / "python", venv / "bin" / "saropt"
    _run([str(py), "-m", "pip", "install", "--no-deps", "--ignore-installed", "-q",
          str(wheel)])
    # no PYTHONPATH: the venv's saropt, not the checkout's (nor an editable install's)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run([str(py), "-c", "import saropt, saropt.geoid as g; print(saropt.__file__); "
                  f"print(repr(float(g.egm96_undulation{MUNICH})))"], cwd=work, env=env)
    module, undulation = where.stdout.split()
    assert Path(module).is_relative_to(venv)
    # the installed grid is the checkout's: the same value to the last bit
    assert float(undulation) == float(egm96_undulation(*MUNICH))
    assert "fit-sar-rpc" in _run([str(exe), "--help"], cwd=work, env=env).stdout
    ann = write_small_annotation(work / "sar.xml")
    res = _run([str(exe), "fit-sar-rpc", "sar.xml", "-o", "rpc", "-q", *SMALL_FIT],
               cwd=work, env=env)
    assert ann.is_file() and (work / "rpc" / "sar.RPB").is_file()
    assert json.loads(res.stdout)["n_vgcp"] == 100
