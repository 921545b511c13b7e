"""The saropt command line (saropt.cli): --help of every subcommand, a stage run through it,
and the workflow's errors as one line and exit status 2 (a traceback only with --debug)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from saropt.cli import EXIT_ERROR, SUBCOMMANDS, main
from saropt.errors import InputError
from tests.cli.conftest import SMALL_FIT, write_small_annotation
from tests.conftest import REPO_ROOT

#: the stage's options every subcommand's --help lists
COMMON_OPTIONS = ("--out-dir", "--config", "--set", "--quiet", "--debug")


@pytest.mark.parametrize("name", [m.NAME for m in SUBCOMMANDS])
def test_every_subcommand_has_help(name, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([name, "--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: saropt {name}")
    for option in COMMON_OPTIONS:
        assert option in text


def test_top_level_help_lists_the_stages_in_order(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    positions = [text.index(m.NAME) for m in SUBCOMMANDS]
    assert positions == sorted(positions)


def test_fit_sar_rpc_writes_the_rules_outputs(tmp_path, capsys):
    ann = write_small_annotation(tmp_path / "sar.xml")
    out = tmp_path / "out"
    assert main(["fit-sar-rpc", str(ann), "-o", str(out), *SMALL_FIT]) == 0
    assert {p.name for p in out.iterdir()} == {"sar.rpc.json", "sar.RPB", "table2_rpc_fit.csv",
                                              "summary.json"}
    printed = json.loads(capsys.readouterr().out)
    written = json.loads((out / "summary.json").read_text())["sar_rpc"]
    assert printed == pytest.approx(written)
    # the cube spans the annotation's scene average height (520 m) + the schema's
    # defaults [-200, 1300] m, as in the workflow
    assert (printed["height_min_m"], printed["height_max_m"]) == (320.0, 1820.0)
    assert printed["n_vgcp"] == 5 * 5 * 4
    # a fit of the rigorous model's smooth geometry: far below a pixel
    assert printed["check_max_px"] < 1e-3


def test_fit_sar_rpc_takes_the_mean_height_and_a_config_file(tmp_path, capsys):
    ann = write_small_annotation(tmp_path / "sar.xml")
    cfg = tmp_path / "config.yaml"
    cfg.write_text("areas: [x]\nsar_rpc: {height_min_m: -100, height_max_m: 400}\n")
    assert main(["fit-sar-rpc", str(ann), "-o", str(tmp_path / "o"), "--config", str(cfg),
                 "--mean-height-m", "600", "-q", *SMALL_FIT]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert (printed["height_min_m"], printed["height_max_m"]) == (500.0, 1000.0)


@pytest.mark.parametrize("args, names", [
    (["fit-sar-rpc", "{tmp}/absent.xml"], ["absent.xml", "field 'annotation'", "file not found"]),
    (["match", "--sar", "{tmp}/a.tif", "--optical", "{tmp}/b.tif", "--sar-rpc", "{tmp}/r",
      "--optical-rpc", "{tmp}/s"], ["a.tif", "field '--sar'", "file not found"]),
    (["fit-sar-rpc", "{ann}", "--set", "grid_size=abc"],
     ["the command line (--set)", "'sar_rpc.grid_size'", "integer"]),
    (["fit-sar-rpc", "{ann}", "--set", "grid_sze=9"],
     ["the command line (--set)", "unknown key ['grid_sze']", "'grid_size'"]),
    (["fit-sar-rpc", "{ann}", "--set", "grid_size"], ["expected KEY=VALUE"]),
    (["fit-sar-rpc", "{readme}"], ["README.md", "expected a TerraSAR-X annotation XML",
                                   "a SICD"]),
])
def test_saropt_errors_print_one_line_and_exit_2(args, names, tmp_path, capsys):
    ann = write_small_annotation(tmp_path / "sar.xml")
    fill = {"tmp": str(tmp_path), "ann": str(ann), "readme": str(REPO_ROOT / "README.md")}
    argv = [a.format(**fill) for a in args] + ["-o", str(tmp_path / "out")]
    assert main(argv) == EXIT_ERROR
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if "error:" in x]
    assert len(line) == 1 and line[0].startswith(f"saropt {args[0]}: error: ")
    assert "Traceback" not in err
    for name in names:
        assert name in line[0]


@pytest.mark.parametrize("out, words", [("a_file", "is a file; expected an output folder"),
                                        ("a_file/sub", "cannot create the output folder")])
def test_an_unusable_output_folder_is_one_line_and_exit_2(out, words, tmp_path, capsys):
    (tmp_path / "a_file").write_text("x")
    ann = write_small_annotation(tmp_path / "sar.xml")
    assert main(["fit-sar-rpc", str(ann), "-o", str(tmp_path / out)]) == EXIT_ERROR
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if "error:" in x]
    assert "Traceback" not in err and len(line) == 1
    assert words in line[0] and out in line[0]


def test_match_refuses_an_optical_image_given_as_the_sar(tmp_path, capsys):
    import numpy as np

    from saropt.io.raster import write_raster

    write_raster(tmp_path / "optical.tif", np.ones((8, 8), np.float32),
                 tags={"RPC_ROLE": "vendor"})
    write_raster(tmp_path / "sar.tif", np.ones((8, 8), np.float32))
    (tmp_path / "r.json").write_text("{}")
    argv = ["match", "--sar", str(tmp_path / "optical.tif"), "--optical", str(tmp_path / "sar.tif"),
            "--sar-rpc", str(tmp_path / "r.json"), "--optical-rpc", str(tmp_path / "r.json"),
            "-o", str(tmp_path / "out")]
    assert main(argv) == EXIT_ERROR
    line = [x for x in capsys.readouterr().err.splitlines() if "error:" in x]
    assert len(line) == 1 and "field '--sar'" in line[0] and "swapped" in line[0]
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_fit_sar_rpc_reads_a_sicd(tmp_path, capsys):
    """The SICD the workflow accepts is read by the command line too (issue 30)."""
    import json

    import numpy as np

    pytest.importorskip("sarpy")
    from saropt.sensors.sar_synthetic import synthetic_model
    from tools.sicd_writer import write_sicd

    model = synthetic_model(11.57, 48.14, 520.0, off_nadir_deg=30.0, rows=40, cols=30,
                            line_interval=1.5e-4, range_pixel_spacing_m=0.6,
                            wavelength_m=0.031, ascending=False)
    write_sicd(tmp_path / "s.xml", model, np.ones(model.shape, np.float32),
               scp_height_m=520.0, xml=True)
    assert main(["fit-sar-rpc", str(tmp_path / "s.xml"), "-o", str(tmp_path / "out")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert (tmp_path / "out" / "sar.rpc.json").is_file() and summary["check_max_px"] < 0.01


def test_debug_raises_the_error_with_its_traceback(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        main(["fit-sar-rpc", str(tmp_path / "absent.xml"), "-o", str(tmp_path), "--debug"])


def test_python_dash_m_saropt(tmp_path):
    """``python -m saropt`` is the same command line, exit statuses included."""
    ok = subprocess.run([sys.executable, "-m", "saropt", "--help"], capture_output=True,
                        text=True, cwd=tmp_path)
    assert ok.returncode == 0 and "fit-sar-rpc" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "saropt", "reconstruct", "--height", "h.tif",
                          "--valid", "v.tif", "--sar-rpc", "s", "--optical-rpc", "o", "-o", "x"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == EXIT_ERROR
    assert bad.stderr.strip() == "saropt reconstruct: error: h.tif: field '--height': file not found"
