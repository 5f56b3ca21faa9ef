"""Fuzz the real ``flightctl`` command line and classify every outcome.

    python tools/fuzz_cli.py [--cases 600] [--jobs 2] [--timeout 120] [--seed 13] [--keep DIR]

Each case runs ``python -m flightctl ...`` in a subprocess of its own, in a directory of its own,
with a timeout. The cases are generated from a fixed seed (the same cases every run) in families:
numeric overrides, override syntax, scenario files, scenario paths, output locations, glide
arguments, sweep/compare arguments, damaged run directories, initial conditions and recording
options. Each case says what it expects: ``refuse`` (bad input: exit 2 with one line naming the
file or key), ``fly`` (valid: exit 0 or 3) or ``either`` (extreme but possibly valid: a flight or a
one-line refusal are both answers). Permission cases run with the capabilities that let root
ignore file modes dropped, so they see what an ordinary user sees.

Classes (the table printed at the end, per family and in total):
  traceback         exit 1, a signal, or "Traceback" on stderr
  hang              no answer within the timeout
  accepted nonsense a ``refuse`` case that flew or wrote output (exit 0 or 3)
  unclear error     exit 2 but not one line, or without the file/key the case names
  wrote on refusal  a one-line refusal that still left files behind
  refused valid     a ``fly`` case that was refused
  one-line error    the promised refusal
  valid flight      exit 0 or 3 (a command that did its job)

Exit code 0 when no case falls in the first six classes, 1 otherwise.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import ctypes
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

CLASSES = ("traceback", "hang", "accepted nonsense", "unclear error", "wrote on refusal", "refused valid",
           "one-line error", "valid flight")
BAD = CLASSES[:6]
SHORT = ["--set", "sim.t_max_s=1"]
HEAD = 'base = "nominal"\ndescription = "fuzz"\nverifies = "fuzz"\n'


@dataclass
class Case:
    family: str
    argv: list
    expect: str  # refuse | fly | either
    names: tuple = ()  # one of these must appear in a refusal (the file or the key)
    as_user: bool = False
    setup: object = None  # callable(case_dir) run before the case
    outcome: str = ""
    detail: str = field(default="", repr=False)


def _drop_dac() -> None:
    os.setpgrp()
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        for cap in (1, 2):  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
            libc.prctl(24, cap, 0, 0, 0)  # PR_CAPBSET_DROP


# ----------------------------------------------------------------------------- fixtures


def make_fixtures(fx: Path, python: str) -> None:
    """Shared read-only inputs: scenario files, a valid run directory and damaged copies of it."""
    fx.mkdir(parents=True)
    w = lambda name, data: (fx / name).write_bytes(data if isinstance(data, bytes) else data.encode())  # noqa: E731
    w("ok.toml", HEAD)
    w("ok_bom.toml", b"\xef\xbb\xbf" + HEAD.encode())
    w("deep_arrays.toml", HEAD + "x = " + "[" * 3000 + "]" * 3000 + "\n")
    w("deep_inline.toml", HEAD + "x = " + "{a = " * 4000 + "1" + "}" * 4000 + "\n")
    w("deep_tables.toml", HEAD + "[" + ".".join(["t"] * 5000) + "]\nx = 1\n")
    w("deep_ok_depth.toml", HEAD + "[wind.shear]\nw20_kt = 5.0\nfrom_rwy_deg = 0.0\n")
    w("huge_int.toml", HEAD + "[initial]\nmach = 1" + "0" * 400 + "\n")
    w("huger_int.toml", HEAD + "[initial]\nmach = 1" + "0" * 5000 + "\n")
    w("huge_seed.toml", HEAD + "seed = " + "9" * 4400 + "\n")
    w("bad_utf8.toml", b'base = "nominal"\ndescription = "\xff\xfe\xfd"\nverifies = "v"\n')
    w("utf16.toml", HEAD.encode("utf-16"))
    w("utf16be.toml", HEAD.encode("utf-16-be"))
    w("empty.toml", "")
    w("garbage.toml", bytes(range(256)) * 4)
    w("big.toml", HEAD + "# " + "x" * 2_000_000 + "\n")
    w("syntax.toml", HEAD + "[initial\nmach = 2\n")
    w("dup_key.toml", HEAD + "seed = 1\nseed = 2\n")
    for tag, name in {"slash": "/abs/x", "dotdot": "../../x", "dots": "..", "hidden": ".h", "nul": "a\\u0000b",
                      "newline": "a\\nb", "long": "n" * 300, "backslash": "a\\\\b", "empty": "", "tab": "a\\tb",
                      "del": "a\\u007fb", "long_utf8": "é" * 60}.items():
        w(f"name_{tag}.toml", HEAD + f'name = "{name}"\n')
    for tag, name in {"space": "a b", "unicode": "Überflug", "dash": "x-y_z.1+2"}.items():
        w(f"name_ok_{tag}.toml", HEAD + f'name = "{name}"\n')
    w("unknown_key.toml", HEAD + "[initial]\nmachh = 2.0\n")
    w("unknown_table.toml", HEAD + "[engine]\nthrust = 1\n")
    w("wrong_type.toml", HEAD + '[initial]\nmach = "fast"\n')
    w("bool_num.toml", HEAD + "[sim]\nrate_hz = true\n")
    w("float_seed.toml", HEAD + "seed = 1.5\n")
    w("both_speeds.toml", HEAD + "[initial]\nmach = 2.0\nkeas_kt = 300.0\n")
    w("no_speed.toml", 'description = "d"\nverifies = "v"\n[initial]\nx_rwy_ft = 0.0\ny_rwy_ft = 0.0\n'
      'h_rwy_ft = 5000.0\npsi_rwy_deg = 0.0\ngamma_deg = -5.0\n')
    w("no_description.toml", 'base = "nominal"\nverifies = "v"\n')
    w("events_table.toml", HEAD + "events = 5\n")
    w("event_kind.toml", HEAD + '[[events]]\nkind = "meteor"\n')
    w("event_late.toml", HEAD + '[[events]]\nkind = "alpha_imposed"\nt_start_s = 5000.0\nduration_s = 1.0\nalpha_deg = 5.0\n')
    w("cosine_above.toml", HEAD + '[[events]]\nkind = "cosine"\naxis = "vertical"\namplitude_fps = 10.0\n'
      'gust_length_ft = 100.0\nh_start_ft = 100000.0\n')
    w("base_missing.toml", 'base = "no-such"\ndescription = "d"\nverifies = "v"\n')
    w("base_self.toml", 'base = "base_self"\ndescription = "d"\nverifies = "v"\n')
    w("cyc_a.toml", 'base = "cyc_b"\ndescription = "d"\nverifies = "v"\n')
    w("cyc_b.toml", 'base = "cyc_a"\ndescription = "d"\nverifies = "v"\n')
    w("base_path.toml", 'base = "../etc/x"\ndescription = "d"\nverifies = "v"\n')
    w("base_long.toml", 'base = "' + "b" * 300 + '"\ndescription = "d"\nverifies = "v"\n')
    w("base_nul.toml", 'base = "a\\u0000"\ndescription = "d"\nverifies = "v"\n')
    w("base_int.toml", 'base = 5\ndescription = "d"\nverifies = "v"\n')
    w("base_loop.toml", 'base = "selflink"\ndescription = "d"\nverifies = "v"\n')
    os.symlink("selflink.toml", fx / "selflink.toml")
    os.symlink("/", fx / "dirlink.toml")
    os.mkfifo(fx / "fifo.toml")
    (fx / "adir.toml").mkdir()
    locked = fx / "locked"
    locked.mkdir()
    (locked / "s.toml").write_text(HEAD)
    w("base_locked.toml", 'base = "s"\ndescription = "d"\nverifies = "v"\n')
    os.symlink(locked / "s.toml", fx / "s.toml")
    (fx / "unreadable.toml").write_text(HEAD)
    (fx / "unreadable.toml").chmod(0)
    locked.chmod(0)
    (fx / "afile").write_text("x")
    ro = fx / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    # one valid run directory, flown once, and damaged copies of it
    run = fx / "run"
    subprocess.run([python, "-m", "flightctl", "fly", "nominal", "--controller", "pid", "--out", str(run), *SHORT],
                   check=True, capture_output=True)
    summary = json.loads((run / "summary.json").read_text())
    damaged = {
        "empty": b"", "truncated": (run / "summary.json").read_bytes()[:100], "not_utf8": b'{"status": "\xff"}',
        "object_empty": b"{}", "array": b"[]", "phase_names_5": json.dumps({**summary, "phase_names": 5}).encode(),
        "phase_names_mixed": json.dumps({**summary, "phase_names": ["A", 3]}).encode(),
        "events_obj": json.dumps({**summary, "events": {"a": 1}}).encode(),
        "event_no_t": json.dumps({**summary, "events": [{"kind": "x", "text": "y"}]}).encode(),
        "event_nan_t": json.dumps({**summary, "events": [{"t_s": float("nan"), "kind": "x", "text": "y"}]}).encode(),
        "touchdown_list": json.dumps({**summary, "touchdown": [1, 2]}).encode(),
        "touchdown_text": json.dumps({**summary, "touchdown": {"keas_kt": "fast"}}).encode(),
        "status_int": json.dumps({**summary, "status": 5}).encode(),
        "hac_text": json.dumps({**summary, "hac": {"rf_ft": "x"}}).encode(),
        "metadata_list": json.dumps({**summary, "metadata": []}).encode(),
        "deep": b"[" * 200000, "huge_int": b'{"status": ' + b"1" * 5000 + b"}", "nul": b"\x00" * 10,
    }
    for tag, data in damaged.items():
        d = fx / f"run_{tag}"
        shutil.copytree(run, d)
        (d / "summary.json").write_bytes(data)
    for tag, cut in {"pq_truncated": 0.5, "pq_empty": 0.0}.items():
        d = fx / f"run_{tag}"
        shutil.copytree(run, d)
        data = (d / "timeseries.parquet").read_bytes()
        (d / "timeseries.parquet").write_bytes(data[: int(len(data) * cut)])
    d = fx / "run_pq_garbage"
    shutil.copytree(run, d)
    (d / "timeseries.parquet").write_bytes(os.urandom(5000))
    d = fx / "run_no_summary"
    shutil.copytree(run, d)
    (d / "summary.json").unlink()
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(run / "timeseries.parquet")
    for tag, t in {"pq_no_t": table.drop(["t_s"]), "pq_no_x": table.drop(["x_rwy_ft"]),
                   "pq_text_col": table.set_column(table.column_names.index("nz_g"), "nz_g",
                                                   pa.array(["x"] * table.num_rows)),
                   "pq_nan_t": table.set_column(0, "t_s", pa.array([float("nan")] * table.num_rows)),
                   "pq_backwards_t": table.set_column(0, "t_s", pa.array(list(range(table.num_rows, 0, -1)), pa.float64())),
                   "pq_zero_rows": table.slice(0, 0)}.items():
        d = fx / f"run_{tag}"
        shutil.copytree(run, d)
        pq.write_table(t, d / "timeseries.parquet")


# ----------------------------------------------------------------------------- cases


def cases(rng: random.Random, fx: Path, n_target: int) -> list[Case]:
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from flightctl.flight.scenario import INITIAL_SCHEMA, SIM_SCHEMA, TOP_SCHEMA, WIND_SCHEMA

    out: list[Case] = []
    add = lambda *a, **k: out.append(Case(*a, **k))  # noqa: E731
    fly = ["fly", "nominal", "--controller", "pid", "--out", "run"]

    # -- numeric overrides
    fields = {**{f"initial.{k}": v for k, v in INITIAL_SCHEMA.items() if k not in ("keas_kt",)},
              **{f"sim.{k}": v for k, v in SIM_SCHEMA.items()},
              **{f"wind.{k}": v for k, v in WIND_SCHEMA.items() if k in ("steady_from_deg", "steady_from_rwy_deg")},
              "seed": TOP_SCHEMA["seed"]}
    nasty = ["1" + "0" * 400, "-1" + "0" * 400, "1" + "0" * 5000, "nan", "inf", "-inf", "+nan", "1e309", "-1e309",
             "1e-400", "0x10", "1_000", "true", '"2.0"', "[1]", "{a = 1}", "", " ", "2.0.0", "1e", "--1",
             "9" * 4301, "0b101", "1979-05-27"]
    def schema_expect(key, spec, text):  # the schema decides (docs/scenarios.md): refuse, or fly ("either" for a start)
        import math
        import tomllib

        try:
            v = tomllib.loads(f"v = {text}")["v"]
        except Exception:
            return "refuse"
        num = isinstance(v, (int, float)) and not isinstance(v, bool) and (spec.kind == "float" or isinstance(v, int))
        try:
            ok = num and math.isfinite(float(v))
        except OverflowError:
            ok = False
        ok = ok and (spec.lo is None or (v > spec.lo if spec.lo_open else v >= spec.lo)) \
            and (spec.hi is None or (v < spec.hi if spec.hi_open else v <= spec.hi))
        return ("either" if key.startswith("initial.") else "fly") if ok else "refuse"

    for key, spec in fields.items():
        for v in rng.sample(nasty, 5):
            add("set-number", [*fly, *SHORT, "--set", f"{key}={v}"], schema_expect(key, spec, v), (key,))
        lo = spec.lo if spec.lo is not None else -1e9
        hi = spec.hi if spec.hi is not None else 1e9
        for v in (lo - 1, hi + 1, lo - 1e-9 * max(1, abs(lo)) if not spec.lo_open else lo):
            add("set-number", [*fly, *SHORT, "--set", f"{key}={v!r}"], "refuse", (key,))
        inside = lo + (hi - lo) * rng.random() if spec.kind == "float" else rng.randint(int(lo), int(hi))
        expect = "either" if key.startswith("initial.") else "fly"
        tail = [] if key != "sim.t_max_s" else ["--set", "sim.t_max_s=1"]
        if key == "sim.t_max_s":
            inside = 1.0
        if key == "sim.rate_hz":
            inside = round(inside)
        add("set-number", [*fly, *SHORT, "--set", f"{key}={inside!r}", *tail], expect)

    # -- override syntax
    for item in ["initial.mach", "=2", "initial..mach=2", ".mach=2", "initial.=2", "initial.machh=2", "engine.x=1",
                 "initial.mach.x=1", "events.5.alpha_deg=1", "events.x.alpha_deg=1", "events.0=1", "events.0.kind.x=1",
                 "events[0].nope=1", "base=nominal", "initial=2", "wind.shear=1", "wind.shear.nope=1",
                 "wind.shear.w20_kt=5", "wind.turbulence=custom", "wind.turbulence=hurricane", "wind.turb_severity=3",
                 "runway.id=XYZ", "runway.id=", "name=/abs/x", "name=../../x", 'name=".."', 'name=".hidden"',
                 "name=" + "n" * 300, 'name="a\\u0000b"', 'name="a\\nb"', "description=5", "seed=-1", "seed=4294967296",
                 "seed=1.5", "seed=true", "initial.mach=2.0\nseed=5", "initial.mach=2\rseed=5", "initial.mach=\x1b[31m",
                 "initial.mach=2\x01", "initial.mach=2\x7f", "x" * 10000 + "=1", "initial.mach=" + "[" * 3000,
                 "initial.mach=" + "[" * 3000 + "]" * 3000, "initial.mach=" + "{a=" * 3000 + "1" + "}" * 3000,
                 "initial.mach=" + "9" * 100000, "ïnitial.mach=2", "initial.mach = 2 # comment\nseed=3",
                 "initial.keas_kt=300\n", "events.0.t_start_s=1e9"]:
        add("set-syntax", [*fly, *SHORT, "--set", item], "refuse", ("--set",))
    for item in ["initial.mach = 2.4", "wind.turbulence=moderate", 'wind.turbulence="severe"', "initial.keas_kt=300",
                 "wind.steady_kt=20", "seed=0", "seed=4294967295", "name=a b", "runway.id=KSC15"]:
        extra = ["--set", "wind.steady_from_rwy_deg=90"] if item.startswith("wind.steady_kt") else []
        add("set-syntax", [*fly, *SHORT, "--set", item, *extra], "fly")

    # -- scenario files
    refuse_files = ["deep_arrays", "deep_inline", "deep_tables", "huge_int", "huger_int", "huge_seed", "bad_utf8",
                    "utf16", "utf16be", "empty", "garbage", "big", "syntax", "dup_key", "unknown_key",
                    "unknown_table", "wrong_type", "bool_num", "float_seed", "both_speeds", "no_speed",
                    "no_description", "events_table", "event_kind", "event_late", "cosine_above", "base_missing",
                    "base_self", "cyc_a", "base_path", "base_long", "base_nul", "base_int", "base_loop",
                    *(f"name_{t}" for t in ("slash", "dotdot", "dots", "hidden", "nul", "newline", "long", "backslash",
                                            "empty", "tab", "del", "long_utf8"))]
    for name in refuse_files:
        f = str(fx / f"{name}.toml")
        add("file", ["fly", f, "--controller", "pid", *SHORT], "refuse", (f,))
        add("file", ["compare", f, "--controllers", "pid", "--out", "cmp", "--no-progress", *SHORT], "refuse", (f,))
    for name in ["ok", "ok_bom", "deep_ok_depth", "name_ok_space", "name_ok_unicode", "name_ok_dash"]:
        add("file", ["fly", str(fx / f"{name}.toml"), "--controller", "pid", *SHORT], "fly")
    keys = ["initial", "wind", "sim", "runway", "events", "seed", "name", "base", "description", "verifies", "x"]
    leaves = [0, 1.5, -1e400, "s", True, [], {}, [1, [2]], {"mach": 2}, "nominal", 10**30]
    for i in range(40):
        doc = {k: rng.choice(leaves) for k in rng.sample(keys, rng.randint(1, 6))}
        text = "".join(f"{k} = {json.dumps(v) if not isinstance(v, float) or abs(v) < 1e308 else '-inf'}\n"
                       for k, v in doc.items() if not isinstance(v, (dict, list)) or v == [])
        text += "".join(f"[{k}]\n" + "".join(f"{kk} = {json.dumps(vv)}\n" for kk, vv in v.items())
                        for k, v in doc.items() if isinstance(v, dict))
        text = text.replace("True", "true").replace(": ", " = ")
        name = f"random_{i}.toml"

        def setup(d, text=text, name=name):
            (d / name).write_text(text)
        add("file", ["fly", name, "--controller", "pid", *SHORT], "either", (name,), setup=setup)

    # -- scenario paths
    for p in [fx / "selflink.toml", fx / "dirlink.toml", fx / "fifo.toml", fx / "adir.toml", "/dev/null", "/dev/zero",
              fx / ("a" * 300 + ".toml"), fx / ("a" * 300) / "b.toml", fx / "nope.toml", "no-such-scenario",
              fx / "afile" / "x.toml", "x" * 300]:
        add("path", ["fly", str(p), "--controller", "pid", *SHORT], "refuse", (str(p)[:60],))
    for p in [fx / "locked" / "s.toml", fx / "unreadable.toml", fx / "base_locked.toml"]:
        add("path", ["fly", str(p), "--controller", "pid", *SHORT], "refuse", (str(p)[:60],), as_user=True)
    for d in ["with space", "ünïcode", "deep/" * 20]:
        def setup(c, d=d):
            (c / d).mkdir(parents=True, exist_ok=True)
            (c / d / "s.toml").write_text(HEAD)
        add("path", ["fly", f"{d}/s.toml", "--controller", "pid", *SHORT], "fly", setup=setup)

    # -- output locations
    f = str(fx / "afile")
    for cmd in (["fly", "nominal", "--controller", "pid", *SHORT],
                ["compare", "nominal", "--controllers", "pid", "--no-progress", *SHORT],
                ["sweep", "nominal", "--seeds", "1", "--controllers", "pid", "--no-progress", *SHORT],
                ["report", str(fx / "run")]):
        for o in [f, f + "/x", f + "/x/y", "x" * 300, "a/" + "b" * 300 + "/c", ""]:
            add("out", [*cmd, "--out", o], "refuse", ("--out",))
        add("out", [*cmd, "--out", str(fx / "ro")], "refuse", ("--out",), as_user=True)
        add("out", [*cmd, "--out", str(fx / "ro" / "sub")], "refuse", ("--out",), as_user=True)
        add("out", [*cmd, "--out", "a b/ü/" + "d/" * 30], "fly")
    for name in ["name_slash", "name_dotdot", "name_nul", "name_long"]:
        add("out", ["fly", str(fx / f"{name}.toml"), "--controller", "pid", *SHORT], "refuse", ("name",))
        add("out", ["compare", str(fx / f"{name}.toml"), "--controllers", "pid", "--no-progress", *SHORT], "refuse", ("name",))

    # -- glide
    glide_bad = {"--every": ["0", "-1", "nan", "inf", "1e9", "0.001"], "--seconds": ["0", "-5", "nan", "inf", "1e9"],
                 "--alt": ["nan", "-1", "0", "1e6", "inf"], "--speedbrake": ["-1", "61", "nan"],
                 "--rate": ["0", "nan", "1e9", "59", "inf"], "--keas": ["0", "nan", "1e9", "-300", "149"],
                 "--mach": ["0", "nan", "10", "0.1", "-1"]}
    for opt, vals in glide_bad.items():
        for v in vals:
            add("glide", ["glide", opt, v, "--seconds", "1"] if opt != "--seconds" else ["glide", opt, v], "refuse", (opt,))
    add("glide", ["glide", "--keas", "300", "--mach", "0.5"], "refuse", ("--keas",))
    add("glide", ["glide", "--keas", "450", "--alt", "120000", "--seconds", "1"], "refuse", ("450",))
    for args in (["--seconds", "1"], ["--keas", "200", "--alt", "5000", "--seconds", "2", "--every", "0.5"],
                 ["--mach", "2.0", "--alt", "70000", "--seconds", "1"], ["--gear", "--speedbrake", "60", "--seconds", "1"],
                 ["--rate", "1000", "--seconds", "0.1", "--every", "0.001"], ["--keas", "150", "--alt", "20000", "--seconds", "1"]):
        add("glide", ["glide", *args], "either")

    # -- sweep / compare arguments
    for s in ["0-2147483647", "1-", "-1", "a", "1--3", "3-1", "1-10001", "2147483648", "1-" + "9" * 5000, ",", "",
              "1.5", "1e3", " - ", ",".join(["1-9000"] * 3)]:
        add("sweep", ["sweep", "nominal", "--seeds", s, "--controllers", "pid", "--out", "sw", "--no-progress", *SHORT],
            "refuse", ("--seeds",))
    for j in ["0", "-1", "65", "1000000"]:
        add("sweep", ["sweep", "nominal", "--seeds", "1", "--jobs", j, "--out", "sw", "--no-progress", *SHORT], "refuse", ("--jobs",))
        add("sweep", ["compare", "nominal", "--jobs", j, "--out", "cmp", "--no-progress", *SHORT], "refuse", ("--jobs",))
    for c in ["", ",", "lqr", "smc,smc", " , "]:
        add("sweep", ["compare", "nominal", "--controllers", c, "--out", "cmp", "--no-progress", *SHORT], "refuse", ("--controllers", "lqr"))
        add("sweep", ["sweep", "nominal", "--seeds", "1", "--controllers", c, "--out", "sw", "--no-progress", *SHORT],
            "refuse", ("--controllers", "lqr"))
    add("sweep", ["compare", "nominal", "nominal", "--out", "cmp", "--no-progress", *SHORT], "refuse", ("nominal",))
    add("sweep", ["sweep", "nominal", "--seeds", "1,1,2", "--controllers", "pid", "--jobs", "2", "--out", "sw",
                  "--no-progress", *SHORT], "fly")
    add("sweep", ["compare", "nominal", "dryden-light", "--controllers", "pid", "--jobs", "2", "--out", "cmp",
                  "--no-progress", *SHORT], "fly")

    # -- damaged run directories
    for d in sorted(fx.glob("run_*")):
        add("report", ["report", str(d), "--out", "rep"], "refuse", (str(d),))
        # the replay draws whatever columns a run has: a missing column is no error there
        add("report", ["replay", str(d), "--save", "x.rrd"], "either" if d.name == "run_pq_no_x" else "refuse", (str(d),))
    for d in [fx / "nope", fx / "afile", fx / "locked", "/dev/null"]:
        add("report", ["report", str(d), "--out", "rep"], "refuse", (str(d),), as_user=d == fx / "locked")
    add("report", ["report", str(fx / "run"), str(fx / "run"), "--out", "rep"], "refuse", ("two runs",))
    add("report", ["report", str(fx / "run"), "--out", "rep"], "fly")

    # -- initial conditions
    add("initial", [*fly, *SHORT, "--set", "initial.keas_kt=450", "--set", "initial.h_rwy_ft=120000"], "refuse", ("initial.keas_kt",))
    add("initial", [*fly, *SHORT, "--set", "initial.phi_deg=90", "--set", "initial.gamma_deg=10"], "refuse", ("initial.phi_deg",))
    add("initial", [*fly, *SHORT, "--set", "initial.mach=4", "--set", "initial.h_rwy_ft=1000"], "refuse", ("initial.mach",))
    add("initial", [*fly, *SHORT, "--set", "initial.mach=0.3", "--set", "initial.h_rwy_ft=60000"], "refuse", ("initial.mach",))
    while len(out) < n_target:
        speed = (f"initial.mach={rng.uniform(0.3, 4.0):.3f}" if rng.random() < 0.5
                 else f"initial.keas_kt={rng.uniform(150, 450):.1f}")
        add("initial", [*fly, *SHORT, "--set", speed, "--set", f"initial.h_rwy_ft={rng.uniform(1000, 120000):.0f}",
                        "--set", f"initial.gamma_deg={rng.uniform(-40, 10):.1f}",
                        "--set", f"initial.phi_deg={rng.choice([0.0, rng.uniform(-90, 90)]):.1f}"], "either")
        if rng.random() < 0.2:  # recording and streaming options
            v = rng.choice(["0", "-1", "x", "1.5", "1201", "1" + "0" * 5000, ""])
            add("record", [*fly, *SHORT, "--record-every", v], "refuse", ("--record-every",))
            add("record", [*fly, *SHORT, "--rerun-save", "x.rrd", "--rerun-every", rng.choice(["0", "-5"])], "refuse",
                ("--rerun-every",))
    return out


# ----------------------------------------------------------------------------- running, classifying


def run_case(c: Case, work: Path, python: str, timeout: float) -> Case:
    d = Path(tempfile.mkdtemp(prefix="case-", dir=work))
    if c.setup:
        c.setup(d)
    before = {p for p in d.rglob("*")}
    try:
        p = subprocess.run([python, "-m", "flightctl", *map(str, c.argv)], cwd=d, capture_output=True, text=True,
                           timeout=timeout, preexec_fn=_drop_dac if c.as_user else os.setpgrp,
                           errors="replace")
    except subprocess.TimeoutExpired:
        c.outcome, c.detail = "hang", f"no answer in {timeout:.0f} s"
        return c
    err = p.stderr
    wrote = sorted(str(q.relative_to(d)) for q in set(d.rglob("*")) - before)
    if p.returncode == 1 or p.returncode < 0 or "Traceback" in err:
        c.outcome = "traceback"
    elif p.returncode == 2:
        lines = err.splitlines()
        clear = len(lines) == 1 and lines[0].startswith(("flightctl: error: ", "usage:")) or (
            len(lines) >= 2 and lines[0].startswith("usage:") and lines[-1].startswith("flightctl "))
        named = not c.names or any(n in err for n in c.names) or err.startswith("usage:")
        if c.expect == "fly":
            c.outcome = "refused valid"
        elif not (clear and named):
            c.outcome = "unclear error"
        elif wrote:
            c.outcome = "wrote on refusal"
        else:
            c.outcome = "one-line error"
    elif p.returncode in (0, 3):
        c.outcome = "accepted nonsense" if c.expect == "refuse" else "valid flight"
    else:
        c.outcome = "traceback"
    c.detail = (err.strip().splitlines() or [""])[-1][:300] + (f" [wrote {wrote[:3]}]" if wrote else "")
    shutil.rmtree(d, ignore_errors=True)
    return c


def table(done: list[Case]) -> str:
    fams = list(dict.fromkeys(c.family for c in done))
    short = {"accepted nonsense": "nonsense", "unclear error": "unclear", "wrote on refusal": "wrote",
             "refused valid": "ref.valid", "one-line error": "one-line", "valid flight": "flights"}
    head = ["family", "cases"] + [short.get(k, k) for k in CLASSES]
    rows = [[f, str(sum(c.family == f for c in done))] + [str(sum(c.family == f and c.outcome == k for c in done))
                                                          for k in CLASSES] for f in fams]
    rows.append(["total", str(len(done))] + [str(sum(c.outcome == k for c in done)) for k in CLASSES])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=600)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--keep", default=None, help="work directory to keep (default: a temporary one, removed)")
    args = ap.parse_args(argv)
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="flightctl-fuzz-"))
    work.mkdir(parents=True, exist_ok=True)
    fx = work / "fixtures"
    if fx.exists():
        shutil.rmtree(fx)
    t0 = time.monotonic()
    try:
        make_fixtures(fx, sys.executable)
        todo = cases(random.Random(args.seed), fx, args.cases)
        done: list[Case] = []
        with cf.ThreadPoolExecutor(max_workers=args.jobs) as pool:
            for c in pool.map(lambda c: run_case(c, work, sys.executable, args.timeout), todo):
                done.append(c)
                if len(done) % 50 == 0:
                    print(f"{len(done)}/{len(todo)} cases, {time.monotonic() - t0:.0f} s", file=sys.stderr)
    finally:
        for p in (fx / "locked", fx / "ro"):
            if p.exists():
                p.chmod(0o755)
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    print(table(done))
    bad = [c for c in done if c.outcome in BAD]
    for c in bad[:40]:
        print(f"\n{c.outcome} [{c.family}] expect {c.expect}: {' '.join(map(str, c.argv))[:300]!r}\n    {c.detail}")
    print(f"\n{len(done)} cases in {time.monotonic() - t0:.0f} s; {len(bad)} in {', '.join(BAD)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
