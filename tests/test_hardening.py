"""Hostile input (issue 13): every failure mode found by trying the command line as a hostile user
gets one line on stderr naming the file and the key, exit code 2, before anything flies or is
written; runs and reports are written atomically with normal modes; a kill leaves nothing a later
run trips over; worker processes die with their parent; ``compare`` resumes.

Reference: the exit codes of ``flightctl --help`` and the README, the run-name rule and the
initial-condition checks of docs/scenarios.md, the writing rules of flightctl/flight/results.py.
Permission cases run the command line with the capabilities that let root ignore file modes
dropped (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH), so they test what an ordinary user meets.
"""

from __future__ import annotations

import ctypes
import json
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from flightctl.cli import main
from flightctl.flight.results import RunResult, clean_stale_temporaries

ROOT = Path(__file__).resolve().parent.parent
SHORT = ["--set", "sim.t_max_s=1"]
NOMINAL_HEAD = 'base = "nominal"\ndescription = "d"\nverifies = "v"\n'


@pytest.fixture
def no_flying(monkeypatch):
    """Bad input is refused before anything flies: a flight fails the test."""
    from flightctl.flight import loop

    def flew(*a, **k):
        raise AssertionError("a flight was started")

    monkeypatch.setattr(loop, "fly", flew)


def refused(capsys, argv, *fragments) -> str:
    """``flightctl ARGV`` exits 2 with one line on stderr holding every fragment."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("flightctl: error: "), err
    for f in fragments:
        assert f in err, (f, err)
    return err


def _drop_dac() -> None:
    if os.geteuid() == 0:  # root ignores file modes through these two capabilities
        libc = ctypes.CDLL(None, use_errno=True)
        for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
            if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
                raise OSError(ctypes.get_errno(), "PR_CAPBSET_DROP")


def cli(*argv, cwd=None, as_user=False, timeout=300) -> subprocess.CompletedProcess:
    """The real command line in a subprocess (``as_user``: file modes apply even to root)."""
    return subprocess.run([sys.executable, "-m", "flightctl", *map(str, argv)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, preexec_fn=_drop_dac if as_user else None)


def one_line_exit_2(p: subprocess.CompletedProcess, *fragments) -> None:
    assert p.returncode == 2, (p.returncode, p.stderr[-2000:])
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr, p.stderr
    for f in fragments:
        assert f in p.stderr, (f, p.stderr)


# ----------------------------------------------------------------------------- huge numbers, nesting


def test_huge_integers_name_the_file_and_key(tmp_path, capsys, no_flying):
    refused(capsys, ["fly", "nominal", "--set", "initial.mach=1" + "0" * 400],
            "scenarios/nominal.toml --set: initial.mach = an integer of 401 digits is out of range [0.3, 4.0]")
    refused(capsys, ["fly", "nominal", "--set", "initial.mach=1" + "0" * 5000],
            "scenarios/nominal.toml --set: initial.mach", "too long")
    refused(capsys, ["fly", "nominal", "--set", "seed=" + "9" * 5000], "--set: seed", "too long")
    p = tmp_path / "big.toml"
    p.write_text(NOMINAL_HEAD + "[initial]\nmach = 1" + "0" * 5000 + "\n")
    refused(capsys, ["fly", str(p)], f"{p}: ", "too long")
    p.write_text(NOMINAL_HEAD + "[initial]\nh_rwy_ft = -1" + "0" * 400 + "\n")
    refused(capsys, ["fly", str(p)], f"{p}: initial.h_rwy_ft = -an integer of 401 digits is out of range")


@pytest.mark.parametrize("body", ["x = " + "[" * 3000 + "]" * 3000,
                                  "x = " + "{a = " * 3000 + "1" + "}" * 3000,
                                  "[" + ".".join(["t"] * 5000) + "]\nx = 1"])
def test_deep_nesting_is_refused_without_recursion_error(tmp_path, capsys, no_flying, body):
    p = tmp_path / "deep.toml"
    p.write_text(NOMINAL_HEAD + body + "\n")
    refused(capsys, ["fly", str(p)], f"{p}: ", "nest")
    refused(capsys, ["fly", "nominal", "--set", "initial.mach=" + "[" * 3000 + "]" * 3000],
            "--set: initial.mach", "nested too deep")


# ----------------------------------------------------------------------------- paths and files


def test_os_errors_on_the_scenario_path_and_its_base(tmp_path, capsys, no_flying):
    long_name = tmp_path / ("a" * 300 + ".toml")
    refused(capsys, ["fly", str(long_name)], "cannot access", "File name too long")
    loop = tmp_path / "loop.toml"
    loop.symlink_to(loop)
    refused(capsys, ["fly", str(loop)], f"{loop}: cannot read: not a regular file")
    child = tmp_path / "child.toml"
    child.write_text('base = "' + "b" * 300 + '"\ndescription = "d"\nverifies = "v"\n')
    refused(capsys, ["fly", str(child)], f"{child}: base = ", "is not a scenario name: it is 300 bytes long")
    child.write_text('base = "loop"\ndescription = "d"\nverifies = "v"\n')
    refused(capsys, ["fly", str(child)], f"{child}: base = \"loop\": cannot read", "not a regular file")


def test_unsearchable_directory(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    (locked / "case.toml").write_text(NOMINAL_HEAD)
    (tmp_path / "child.toml").write_text('base = "case"\ndescription = "d"\nverifies = "v"\n')
    locked.chmod(0)
    try:
        one_line_exit_2(cli("fly", locked / "case.toml", cwd=tmp_path, as_user=True), "cannot access", "Permission denied")
        os.symlink(locked / "case.toml", tmp_path / "case.toml")  # the base found through the locked directory
        one_line_exit_2(cli("fly", tmp_path / "child.toml", cwd=tmp_path, as_user=True), "base = \"case\"",
                        "Permission denied")
    finally:
        locked.chmod(0o755)


@pytest.mark.parametrize("raw", [b'base = "nominal"\ndescription = "\xff\xfe"\n', "base = 'nominal'\n".encode("utf-16")])
def test_undecodable_file_is_named(tmp_path, capsys, no_flying, raw):
    p = tmp_path / "enc.toml"
    p.write_bytes(raw)
    refused(capsys, ["fly", str(p)], f"{p}: is not UTF-8 text (byte 0x")


def test_set_cannot_smuggle_a_second_assignment(capsys, no_flying):
    refused(capsys, ["fly", "nominal", "--set", "initial.mach=2.0\nseed=5"],
            "scenarios/nominal.toml --set: 'initial.mach=2.0\\nseed=5' contains the control character '\\n'")


# ----------------------------------------------------------------------------- output locations, run names


def test_output_location_is_checked_before_flying(tmp_path, capsys, no_flying):
    f = tmp_path / "file"
    f.write_text("x")
    refused(capsys, ["fly", "nominal", "--out", str(f / "run")], f"--out '{f / 'run'}': cannot be created")
    refused(capsys, ["fly", "nominal", "--out", str(f)], f"--out '{f}': exists and is not a directory")
    refused(capsys, ["compare", "nominal", "--controllers", "pid", "--out", str(f), "--no-progress"],
            f"--out '{f}': exists and is not a directory")
    refused(capsys, ["sweep", "nominal", "--seeds", "1", "--out", str(f), "--no-progress"],
            f"--out '{f}': exists and is not a directory")
    assert f.read_text() == "x"


def test_an_output_that_cannot_be_made_leaves_no_directory_behind(tmp_path, capsys, no_flying, monkeypatch):
    monkeypatch.chdir(tmp_path)
    long = "a/" + "b" * 300
    refused(capsys, ["fly", "nominal", "--out", long], f"--out '{long[:200]}", "File name too long")
    refused(capsys, ["compare", "nominal", "--out", long, "--no-progress"], "File name too long")
    run = tmp_path / "run"
    tiny_run().save(run)
    refused(capsys, ["report", str(run), "--out", long], "File name too long")
    refused(capsys, ["report", str(run), "--out", "x" * 300], "File name too long")
    for cmd in (["fly", "nominal"], ["report", str(run)], ["sweep", "--seeds", "1"]):
        refused(capsys, [*cmd, "--out", ""], "--out '': give a directory")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_an_empty_controller_list_is_refused(capsys, no_flying):
    for cmd in (["sweep", "--seeds", "1"], ["compare"]):
        refused(capsys, [*cmd, "--controllers", "", "--no-progress"], "--controllers = '': give one or more of smc, pid")


def test_an_inheritance_cycle_names_the_files(tmp_path, capsys, no_flying):
    (tmp_path / "a.toml").write_text('base = "b"\ndescription = "d"\nverifies = "v"\n')
    (tmp_path / "b.toml").write_text('base = "a"\ndescription = "d"\nverifies = "v"\n')
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    refused(capsys, ["fly", str(a)], f'{b}: base = "a" makes an inheritance cycle ({a} -> {b} -> {a})')


def test_read_only_output_is_refused_before_flying(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        for argv in (["fly", "nominal", "--out", ro / "run"], ["fly", "nominal", "--out", ro],
                     ["compare", "nominal", "--controllers", "pid", "--out", ro, "--no-progress"],
                     ["sweep", "nominal", "--seeds", "1", "--controllers", "pid", "--out", ro, "--no-progress"]):
            one_line_exit_2(cli(*argv, *SHORT, as_user=True), f"--out '{ro}", "Permission denied")
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


@pytest.mark.parametrize("name, reason", [
    ("/abs/x", "it contains the path separator '/'"),
    ("../../x", "it contains the path separator '/'"),
    ("..", "'..' names a directory that already exists"),
    (".hidden", "it starts with '.'"),
    ("a\\u0000b", "it contains NUL"),
    ("a\\nb", "it contains the control character '\\n'"),
    ("n" * 300, "it is 300 bytes long"),
])
def test_scenario_name_must_be_a_safe_directory_name(tmp_path, capsys, no_flying, monkeypatch, name, reason):
    p = tmp_path / "named.toml"
    p.write_text(NOMINAL_HEAD + f'name = "{name}"\n')
    monkeypatch.chdir(tmp_path)  # --out omitted: runs/<name>-<controller>
    refused(capsys, ["fly", str(p)], f"{p}: name = ", "is not a safe run name: " + reason)
    refused(capsys, ["compare", str(p), "--controllers", "pid", "--out", str(tmp_path / "c"), "--no-progress"], reason)
    assert not (tmp_path / "runs").exists() and not (tmp_path / "c").exists()
    refused(capsys, ["fly", "nominal", "--set", f'name="{name}"'], "scenarios/nominal.toml --set: name = ", reason)


def test_a_file_stem_that_is_no_safe_name_asks_for_a_name(tmp_path, capsys, no_flying):
    p = tmp_path / ".case.toml"
    p.write_text(NOMINAL_HEAD)
    refused(capsys, ["fly", str(p)], "the file name gives the scenario name \".case\"", "set name =")


def test_seed_range_is_checked_before_it_is_built():
    from flightctl.analysis.sweep import parse_seeds

    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=r"--seeds = '0-2147483647': each seed in \[0, 2147483647\], at most 10000"):
            parse_seeds("0-2147483647")
        with pytest.raises(ValueError, match="at most 10000"):
            parse_seeds(",".join(["1-9000"] * 2000))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2_000_000  # bytes: the ranges were never expanded (2^31 ints are tens of GB)


# ----------------------------------------------------------------------------- glide


@pytest.mark.parametrize("argv, fragment", [
    (["--every", "0"], "--every = 0.0 is out of range"),
    (["--every", "-1"], "--every = -1.0 is out of range"),
    (["--seconds", "nan"], "--seconds = nan is out of range (0, 3600]"),
    (["--seconds", "inf"], "--seconds = inf is out of range (0, 3600]"),
    (["--keas", "300", "--mach", "0.5"], "--keas = 300.0 and --mach = 0.5: give one of them, not both"),
    (["--alt", "nan"], "--alt = nan is out of range [1000, 120000]"),
    (["--rate", "1e9"], "--rate = 1000000000.0 is out of range [60, 1000]"),
    (["--jam", "left_lower_body_flap=70"], "--jam left_lower_body_flap = 70.0 is out of range [0, 60]: the flap's travel"),
    (["--jam", "left_upper_body_flap=5"], "--jam left_upper_body_flap = 5.0 is out of range [-60, 0]"),
    (["--jam", "rudder=3"], "--jam 'rudder=3': expected FLAP=DEG with FLAP one of left_upper_body_flap"),
    (["--jam", "left_lower_body_flap"], "--jam 'left_lower_body_flap': expected FLAP=DEG"),
    (["--jam", "left_lower_body_flap=1", "--jam", "left_lower_body_flap=2"], "left_lower_body_flap is given twice"),
    (["--mach", "1.5", "--alt", "40000", "--jam", "left_lower_body_flap=5"], "--jam with --mach 1.5"),
])
def test_glide_arguments(capsys, argv, fragment):
    refused(capsys, ["glide", *argv], fragment)


def test_glide_still_glides(capsys):
    assert main(["glide", "--seconds", "1", "--every", "0.5"]) == 0
    out = capsys.readouterr().out
    assert len(out.splitlines()) == 2 + 3  # the trim, the header, rows at 0, 0.5 and 1 s
    assert "gamma -18.6" in out.splitlines()[0]  # the reference's 300 KEAS / 10,000 ft glide (README)


def test_glide_with_a_jammed_flap_trims_three_axes(capsys):
    """docs/faults.md's table: a lower body flap jammed at +40 deg steepens the 307-KEAS glide to
    -23.9 deg, the wing flaps split and the rudder trims the yaw."""
    assert main(["glide", "--alt", "3000", "--keas", "307", "--jam", "left_lower_body_flap=40", "--seconds", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "gamma -23.9" in lines[0]
    assert lines[1].startswith("three-axis trim with left_lower_body_flap held at +40.0 deg")
    assert "rudder +7.0" in lines[1]


# ----------------------------------------------------------------------------- initial conditions


@pytest.mark.parametrize("sets, fragment", [
    (["initial.keas_kt=450", "initial.h_rwy_ft=120000"],
     "initial.keas_kt = 450.0 at initial.h_rwy_ft = 120000.0 is Mach 10.10, outside NASA's aerodynamic data (Mach 0.3 to 4.0)"),
    (["initial.phi_deg=90", "initial.gamma_deg=10"],
     "initial.phi_deg = 90.0 with initial.gamma_deg = 10.0: JSBSim cannot start from this state (gamma -53.4 deg instead of 10.0"),
    (["initial.mach=4", "initial.h_rwy_ft=1000"], "initial.mach = 4.0 at initial.h_rwy_ft = 1000.0 is 2598 KEAS, outside the speeds a scenario starts at (150 to 450 KEAS)"),
])
def test_impossible_initial_conditions_are_refused_with_their_reason(tmp_path, capsys, no_flying, sets, fragment):
    args = [x for s in sets for x in ("--set", s)]
    refused(capsys, ["fly", "nominal", "--out", str(tmp_path / "run"), *args], "scenarios/nominal.toml --set: " + fragment)
    refused(capsys, ["compare", "nominal", "--out", str(tmp_path / "cmp"), "--no-progress", *args], fragment)
    refused(capsys, ["sweep", "nominal", "--seeds", "1", "--out", str(tmp_path / "sw"), "--no-progress", *args], fragment)
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_every_shipped_scenario_passes_the_initial_condition_checks():
    from flightctl.flight.initial import preflight
    from flightctl.flight.scenario import list_scenarios, load_scenario

    for name, _ in list_scenarios():
        preflight(load_scenario(name))


# ----------------------------------------------------------------------------- damaged run directories


def tiny_run(n: int = 50) -> RunResult:
    """A run with every column a flight records (flightctl.flight.parts.recorder), 0.1 s apart."""
    from flightctl.flight.parts.recorder import STATE_COLUMNS, SURFACE_COLUMNS

    t = np.arange(n) * 0.1
    cols = {c: np.zeros(n) for c in STATE_COLUMNS + SURFACE_COLUMNS}
    cols.update(t_s=t, nz_g=np.ones(n), nz_cmd_g=np.ones(n), h_rwy_ft=5000.0 - t, vtas_fps=np.full(n, 600.0))
    summary = {"status": "timeout", "reason": "", "scenario": "tiny", "controller": "pid", "touchdown": None,
               "events": [{"t_s": 0.0, "kind": "phase", "text": "phase TAEM_ACQUISITION"}], "metadata": {}}
    return RunResult(columns=cols, summary=summary, phase_names=["TAEM_ACQUISITION", "HAC"])


@pytest.mark.parametrize("content, fragment", [
    (b"", "not valid JSON (Expecting value at line 1 column 1)"),
    (b'{"status": "landed", "eve', "not valid JSON"),
    (b'{"status": "\xff"}', "not UTF-8 text (byte 0xff"),
    (b"{}", "phase_names is missing or empty, but timeseries.parquet's phase column holds phase names"),
    (b"[]", "holds a JSON array, not an object"),
    (b'{"phase_names": 5}', "phase_names is not an array of strings"),
    (b'{"phase_names": ["A"], "events": [{"t_s": "x"}]}', "events[0].t_s is not a finite number"),
    (b'{"phase_names": ["A"], "touchdown": {"keas_kt": "fast"}}', "touchdown.keas_kt is not a number or null"),
    (b"[" * 100000, "not valid JSON"),
])
def test_report_on_damaged_run_directories(tmp_path, capsys, content, fragment):
    run = tmp_path / "run"
    tiny_run().save(run)
    (run / "summary.json").write_bytes(content)
    refused(capsys, ["report", str(run), "--out", str(tmp_path / "rep")], f"{run / 'summary.json'}: {fragment}")
    assert not (tmp_path / "rep").exists()


def test_report_on_a_damaged_time_series(tmp_path, capsys):
    run = tmp_path / "run"
    tiny_run(0).save(run)
    refused(capsys, ["replay", str(run), "--save", str(tmp_path / "x.rrd")], "timeseries.parquet: has no rows")
    tiny_run().save(run)
    data = (run / "timeseries.parquet").read_bytes()
    (run / "timeseries.parquet").write_bytes(data[: len(data) // 2])
    refused(capsys, ["report", str(run), "--out", str(tmp_path / "rep")], f"{run / 'timeseries.parquet'}: not a readable Parquet file")
    (run / "summary.json").unlink()
    refused(capsys, ["report", str(run), "--out", str(tmp_path / "rep")], f"{run}: not a complete run directory")


# ----------------------------------------------------------------------------- atomic writes, kills, modes


def test_run_and_report_files_have_normal_modes_and_honour_the_umask(tmp_path):
    from flightctl.analysis.report import write_report

    old = os.umask(0o022)
    try:
        tiny_run().save(tmp_path / "run")
        write_report([RunResult.load(tmp_path / "run")], tmp_path / "rep")
        os.umask(0o077)
        tiny_run().save(tmp_path / "private")
    finally:
        os.umask(old)
    mode = lambda p: stat.S_IMODE(p.stat().st_mode)  # noqa: E731
    assert mode(tmp_path / "run") == 0o755
    assert {f.name: mode(f) for f in (tmp_path / "run").iterdir()} == {"summary.json": 0o644, "timeseries.parquet": 0o644}
    report = [p for p in (tmp_path / "rep").rglob("*")]
    assert report and all(mode(p) == (0o755 if p.is_dir() else 0o644) for p in report), [(p, oct(mode(p))) for p in report]
    assert {f.name: mode(f) for f in (tmp_path / "private").iterdir()} == {"summary.json": 0o600, "timeseries.parquet": 0o600}


def test_save_is_atomic_a_failed_write_leaves_no_half_file(tmp_path, monkeypatch):
    """A new save that fails in the middle of the Parquet write leaves the previous time series
    whole and the directory incomplete (no summary): never a half file under the final name."""
    import pyarrow.parquet as pq

    run = tmp_path / "run"
    first = tiny_run(50)
    first.save(run)
    real = pq.write_table

    def half_then_fail(table, where, **kw):
        real(table, where, **kw)
        with open(where, "r+b") as fh:  # a half-written file
            fh.truncate(os.path.getsize(where) // 2)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pq, "write_table", half_then_fail)
    with pytest.raises(OSError, match="No space left"):
        tiny_run(80).save(run)
    monkeypatch.setattr(pq, "write_table", real)
    assert sorted(p.name for p in run.iterdir()) == ["timeseries.parquet"]
    assert pq.read_table(run / "timeseries.parquet").num_rows == 50  # the previous file, whole
    from flightctl.flight.results import RunDirError

    with pytest.raises(RunDirError, match="not a complete run directory"):
        RunResult.load(run)


KILL_DURING = textwrap.dedent('''
    import os, signal, sys
    import numpy as np
    sys.path.insert(0, {tests!r})
    from test_hardening import tiny_run
    what, target = sys.argv[1], sys.argv[2]
    if what == "parquet":
        import pyarrow.parquet as pq
        real = pq.write_table
        def killed(table, where, **kw):
            real(table, where, **kw)
            os.kill(os.getpid(), signal.SIGKILL)
        pq.write_table = killed
        tiny_run().save(target)
    else:
        from flightctl.analysis import report as R
        from flightctl.flight.results import RunResult
        def killed(case, colors):
            os.kill(os.getpid(), signal.SIGKILL)
        R.fig_profiles = killed
        R.write_report([tiny_run()], target)
''')


@pytest.mark.parametrize("what", ["parquet", "report"])
def test_a_kill_9_leaves_no_debris_that_a_later_run_trips_over(tmp_path, what):
    script = tmp_path / "kill.py"
    script.write_text(KILL_DURING.format(tests=str(ROOT / "tests")))
    target = tmp_path / "out"
    p = subprocess.run([sys.executable, str(script), what, str(target)], capture_output=True, text=True, timeout=120)
    assert p.returncode == -signal.SIGKILL, p.stderr
    debris = [e.name for e in target.iterdir() if e.name.startswith(".")]
    assert len(debris) == 1 and debris[0].endswith(".tmp"), debris  # the killed writer's temporary name
    assert not (target / ("summary.json" if what == "parquet" else "report.html")).exists()
    if what == "parquet":
        tiny_run().save(target)
        assert len(RunResult.load(target)) == 50
    else:
        from flightctl.analysis.report import write_report

        write_report([tiny_run()], target)
        assert (target / "report.html").is_file()
    assert [e.name for e in target.iterdir() if e.name.startswith(".")] == []  # cleaned by the later writer


def test_temporaries_of_running_writers_are_kept(tmp_path):
    mine = tmp_path / f".x.{os.getpid()}.0123abcd.tmp"
    dead = tmp_path / ".x.999999999.0123abcd.tmp"
    other = tmp_path / ".x.tmp"
    for p in (mine, dead, other):
        p.write_text("")
    assert clean_stale_temporaries(tmp_path) == [dead]
    assert mine.exists() and other.exists()


def _children(pid: int) -> set[int]:
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.add(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_workers_die_with_their_parent(tmp_path):
    out = tmp_path / "cmp"
    parent = subprocess.Popen([sys.executable, "-m", "flightctl", "compare", "nominal", "dryden-light", "--controllers",
                               "smc,pid", "--jobs", "2", "--out", str(out), "--no-progress", "--set", "sim.t_max_s=600"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        workers: set[int] = set()
        deadline = time.monotonic() + 120
        while len(workers) < 2 and time.monotonic() < deadline and parent.poll() is None:
            workers = _children(parent.pid)
            time.sleep(0.2)
        assert len(workers) >= 2, "the workers did not start"
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 60
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers)
    runs = out / "runs"
    assert not runs.exists() or [d for d in runs.iterdir() if (d / "summary.json").exists()] == []


# ----------------------------------------------------------------------------- compare resumes


def test_compare_reuses_complete_matching_runs(tmp_path, capsys, monkeypatch):
    from flightctl.flight import loop

    flown = []
    real = loop.fly

    def counting(scenario, autopilot, **kw):
        flown.append((scenario.name, autopilot.name))
        return real(scenario, autopilot, **kw)

    monkeypatch.setattr(loop, "fly", counting)
    out = tmp_path / "cmp"
    args = ["compare", "nominal", "dryden-light", "--controllers", "pid", "--out", str(out), "--no-progress",
            "--jobs", "1", "--seeds", "none", "--no-maneuvers", *SHORT]
    assert main(args) == 0
    assert len(flown) == 2
    capsys.readouterr()
    assert main(args) == 0  # nothing flown again
    text = capsys.readouterr().out
    assert len(flown) == 2 and text.count("(reused: complete, same scenario, controller and version)") == 2
    assert "reused 2 of 2 runs" in text
    (out / "runs" / "dryden-light-pid" / "summary.json").unlink()  # an incomplete run is flown again
    assert main(args) == 0 and flown[2:] == [("dryden-light", "pid")]
    assert main([*args, "--set", "seed=7"]) == 0 and len(flown) == 5  # another scenario content: both again
    assert main([*args, "--set", "seed=7", "--force"]) == 0 and len(flown) == 7
    summary = json.loads((out / "runs" / "nominal-pid" / "summary.json").read_text())
    assert summary["metadata"]["scenario"]["seed"] == 7


# ----------------------------------------------------------------------------- exit codes through the real command line


@pytest.mark.parametrize("command", ["fly", "compare"])
def test_exit_codes_through_the_real_command_line(tmp_path, command):
    """2 for bad input, 0 for a flight that did not land, 3 with --strict (README, flightctl --help):
    through ``python -m flightctl`` and the installed ``flightctl`` script."""
    extra = (["--controllers", "pid", "--no-progress", "--seeds", "none", "--no-maneuvers"] if command == "compare"
             else ["--controller", "pid"])  # --strict judges the matrix's flights only (commands.cmd_compare)
    script = Path(sys.executable).with_name("flightctl")
    runners = [[sys.executable, "-m", "flightctl"]] + ([[str(script)]] if script.is_file() else [])
    for i, runner in enumerate(runners):
        def run(*argv):
            return subprocess.run([*runner, command, "nominal", *extra, "--out", str(tmp_path / f"{i}-{len(argv)}"),
                                   *argv], capture_output=True, text=True, timeout=300)
        bad = run("--set", "initial.mach=9")
        assert bad.returncode == 2 and "initial.mach = 9.0 is out of range [0.3, 4.0]" in bad.stderr
        assert run(*SHORT).returncode == 0  # timed out: a result, not a failure
        assert run(*SHORT, "--strict").returncode == 3


# ----------------------------------------------------------------------------- parallel flights, sweep order


def test_parallel_flights_fly_their_own_scenario(tmp_path):
    """With --jobs 2 each run directory holds the flight of its own pair, bit-identical to the
    same pair flown in one process (the seed and the content are the scenario's)."""
    from flightctl.analysis.compare import run_matrix
    from flightctl.flight.scenario import apply_overrides, load_scenario
    from flightctl.flight.results import _jsonable

    names, ctl = ["nominal", "crosswind-20kt", "dryden-light"], ["pid"]
    par = run_matrix(names, ctl, tmp_path / "par", ["sim.t_max_s=2"], jobs=2, show_progress=False)
    one = run_matrix(names, ctl, tmp_path / "one", ["sim.t_max_s=2"], jobs=1, show_progress=False)
    assert not par.errors and sorted(par.run_dirs) == sorted((n, "pid") for n in names)
    digests = set()
    for n in names:
        a, b = RunResult.load(par.run_dirs[(n, "pid")]), RunResult.load(one.run_dirs[(n, "pid")])
        sc = apply_overrides(load_scenario(n), ["sim.t_max_s=2"])
        assert a.summary["scenario"] == n and a.summary["metadata"]["scenario"] == json.loads(json.dumps(_jsonable(sc.to_dict())))
        assert a.digest() == b.digest()
        digests.add(a.digest())
    assert len(digests) == len(names)  # three different flights


def test_sweep_rows_in_parallel_equal_the_rows_in_one_process():
    from flightctl.analysis.sweep import run_sweep

    short = ["sim.t_max_s=2"]
    par = run_sweep(["nominal", "dryden-light"], ["pid"], [1, 2], None, short, jobs=2, show_progress=False)
    one = run_sweep(["nominal", "dryden-light"], ["pid"], [1, 2], None, short, jobs=1, show_progress=False)
    assert par == one
    assert [(r["scenario"], r["seed"]) for r in par["rows"]] == [("nominal", 1), ("nominal", 2), ("dryden-light", 1),
                                                                 ("dryden-light", 2)]


def test_sweep_rows_are_sorted_whatever_order_the_flights_finish(tmp_path):
    """Rows and sweep.csv in (scenario as given, controller as given, seed ascending) order, with
    two workers finishing 1 s flights in whatever order they do."""
    from flightctl.analysis import sweep

    out = sweep.run_sweep(["nominal", "dryden-light"], ["smc", "pid"], [3, 1, 2], tmp_path, ["sim.t_max_s=1"], jobs=2,
                          show_progress=False)
    want = [(s, c, n) for s in ("nominal", "dryden-light") for c in ("smc", "pid") for n in (1, 2, 3)]
    assert [(r["scenario"], r["controller"], r["seed"]) for r in out["rows"]] == want
    lines = (tmp_path / "sweep.csv").read_text().splitlines()[1:]
    assert [tuple(x.split(",")[:3]) for x in lines] == [(s, c, str(n)) for s, c, n in want]
