"""The command line's contract (flightctl.cli): one version, ``python -m flightctl``, and the exit
codes of ``flightctl --help`` and the README: 0 the command did its job (also when a flight crashes),
1 an internal error, 2 bad input, 3 with --strict when a flight does not land inside every limit."""

import importlib.metadata
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import flightctl
from flightctl.cli import main

ROOT = Path(__file__).resolve().parent.parent
# a flight that crashes 4 s in: 1,000 ft above the runway, 20,000 ft short of it, diving at 30 deg, gear up
CRASH = ["--set", "initial.h_rwy_ft=1000", "--set", "initial.gamma_deg=-30", "--set", "initial.keas_kt=300",
         "--set", "initial.x_rwy_ft=-20000", "--set", "initial.y_rwy_ft=0", "--set", "initial.psi_rwy_deg=0",
         "--set", "sim.t_max_s=20"]
SHORT = ["--set", "sim.t_max_s=2"]  # times out: not landed


def test_one_version_source():
    assert importlib.metadata.version("flightctl") == flightctl.__version__
    out = subprocess.run([sys.executable, "-m", "flightctl", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"flightctl {flightctl.__version__}"
    assert "version" not in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]  # dynamic, from the package


def test_help_documents_the_exit_codes():
    out = subprocess.run([sys.executable, "-m", "flightctl", "--help"], capture_output=True, text=True, check=True).stdout
    for line in ("0  the command did its job", "1  internal error", "2  bad input", "3  --strict", "141  the reader"):
        assert line in out
    readme = (ROOT / "README.md").read_text()
    assert "--strict" in readme and "exit code" in readme.lower()


def test_a_reader_that_goes_away_stops_the_command_quietly():
    """`flightctl glide ... | head -1`: the pipe closes after the first line; the command ends with
    141 (128 + SIGPIPE) and no traceback or internal error on stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "flightctl", "glide", "--seconds", "60", "--every", "0.01"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = proc.stdout.readline()
    proc.stdout.close()  # the reader goes away with some 6,000 lines still to come
    rc = proc.wait(timeout=120)
    err = proc.stderr.read().decode()
    assert first.startswith(b"trimmed glide:")
    assert rc == 141, err
    assert "Traceback" not in err and "internal error" not in err


def test_fly_exit_0_when_the_vehicle_crashes_and_3_with_strict(tmp_path, capsys):
    assert main(["fly", "nominal", "--controller", "pid", "--out", str(tmp_path / "a"), *CRASH]) == 0
    assert "crashed" in capsys.readouterr().out
    assert json.loads((tmp_path / "a" / "summary.json").read_text())["status"] == "crashed"
    assert main(["fly", "nominal", "--controller", "pid", "--out", str(tmp_path / "b"), "--strict", *CRASH]) == 3
    assert (tmp_path / "b" / "summary.json").is_file()  # the data are kept


def test_compare_exit_0_with_a_crash_in_the_matrix_and_3_with_strict(tmp_path):
    args = ["compare", "nominal", "--controllers", "pid", "--no-progress", "--seeds", "none", "--no-maneuvers", *CRASH]
    assert main([*args, "--out", str(tmp_path / "c")]) == 0
    assert (tmp_path / "c" / "report.html").is_file()
    assert main([*args, "--out", str(tmp_path / "d"), "--strict"]) == 3
    assert (tmp_path / "d" / "report.html").is_file()


def test_sweep_exit_0_and_3_with_strict(tmp_path):
    args = ["sweep", "nominal", "--seeds", "1", "--controllers", "pid", "--no-progress", *SHORT]
    assert main([*args, "--out", str(tmp_path / "s")]) == 0
    assert main([*args, "--out", str(tmp_path / "t"), "--strict"]) == 3


def test_strict_passes_a_flight_that_lands_inside_every_limit(tmp_path):
    """The nominal PID flight lands inside every limit (tests/test_landing.py): --strict exits 0."""
    assert main(["fly", "nominal", "--controller", "pid", "--out", str(tmp_path / "n"), "--strict"]) == 0


def test_bad_input_exits_2_on_one_line(tmp_path, capsys):
    assert main(["fly", "no-such-scenario", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no-such-scenario" in err
    assert not (tmp_path / "x").exists()
    with pytest.raises(SystemExit) as e:  # argparse: a malformed command line
        main(["fly", "nominal", "--controller", "lqr"])
    assert e.value.code == 2


def test_internal_error_exits_1(tmp_path, monkeypatch, capsys):
    from flightctl.flight import loop

    def broken(*a, **k):
        raise ZeroDivisionError("planted")

    monkeypatch.setattr(loop, "fly", broken)
    assert main(["fly", "nominal", "--out", str(tmp_path / "x")]) == 1
    assert "internal error: ZeroDivisionError: planted" in capsys.readouterr().err


def test_every_package_directory_is_in_the_wheel():
    """pyproject.toml lists the packages explicitly (aircraft/ and scenarios/ are mapped into the
    package): a new subpackage must be listed, or the wheel would lack it."""
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setup["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "flightctl").rglob("*.py")}
    found |= {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "flightctl").rglob("*.json")}
    assert found <= listed, sorted(found - listed)
    mapped = {"flightctl.aircraft": "aircraft", "flightctl.scenarios": "scenarios", "flightctl.campaigns": "campaigns"}
    assert {k: v for k, v in setup["package-dir"].items() if k != "flightctl"} == mapped
    assert (ROOT / "aircraft" / "hl20" / "hl20.xml").is_file() and list((ROOT / "scenarios").glob("*.toml"))
    assert list((ROOT / "campaigns").glob("*.toml"))
