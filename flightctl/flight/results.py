"""Run results: time-indexed channels plus metadata, saved as Parquet and JSON.

A run directory holds
  timeseries.parquet  one row per recorded physics step (every autopilot step by
                      default; the rate is ``metadata.record_rate_hz`` in the summary);
                      every column float64 except ``phase`` (string, the guidance phase name);
  summary.json        status, touchdown conditions, tracking errors, events
                      and metadata (scenario, controller, seed, versions).

In memory, :class:`RunResult` keeps the columns as numpy arrays of equal length;
``phase`` is an integer code into ``phase_names``.
Reports, plots and the Rerun replay read results; they never drive a simulation.

Writing: every file goes to a temporary name beside it (``.<name>.<pid>.<token>.tmp``) and is
renamed into place, so a reader sees the old file or the new one, never half of one; files get the
normal mode (0666 less the umask: 0644), directories 0777 less the umask (0755). ``summary.json``
is written last and marks a run directory complete: :meth:`RunResult.save` removes an old one
before the new time series goes in, so a process killed between the two writes leaves an
incomplete directory (no summary), never a new time series beside an old summary. Temporary names
whose process no longer runs are removed by the next writer into that directory
(:func:`clean_stale_temporaries`); readers never look at them. (Atomic against a killed process;
the files are not fsynced, so not against a power cut.)

Reading: :meth:`RunResult.load` checks what it reads and refuses a damaged directory with
:class:`RunDirError`, one line naming the file and what is wrong.
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TIMESERIES_FILE = "timeseries.parquet"
SUMMARY_FILE = "summary.json"
MAX_SUMMARY_BYTES = 50_000_000


class RunDirError(ValueError):
    """A run directory is missing, incomplete or damaged; the message is one line naming the file."""


class OutputError(ValueError):
    """An output location cannot be created or written; one line naming the option and the path."""


def platform_fingerprint(n: int = 20000) -> dict[str, str]:
    """What a flight's last bits depend on beyond the code: JSBSim's version, the C library and how its
    libm rounds.

    JSBSim (C++) and Python's math module both call the system libm, and glibc picks each function's
    implementation for the CPU at load time (with or without fused multiply-add): the results agree to
    an ulp or so, not bit for bit, and a closed-loop flight amplifies an ulp into a different
    touchdown step. So a flight digest (:meth:`RunResult.digest`) is bit-reproducible on one platform,
    and the stored digests name theirs: the jsbsim package's version (1.3.0-1.3.1 and 1.3.2-1.3.3 fly
    differently), the C library, the machine and a hash of sin, cos, tan, exp, log, pow, atan, atan2,
    asin, acos, sinh, tanh and log10 at n fixed pseudo-random arguments."""
    import hashlib
    from importlib.metadata import PackageNotFoundError, version
    import math
    import platform
    import random
    import struct

    rnd = random.Random(20261217)
    h = hashlib.sha256()
    pack = struct.Struct("13d").pack
    for _ in range(n):
        x, y = rnd.uniform(-10.0, 10.0), rnd.uniform(0.01, 50.0)
        h.update(pack(math.sin(x), math.cos(x), math.tan(x), math.exp(x), math.log(y), math.pow(y, x / 7.0),
                      math.atan(x), math.atan2(x, y - 25.0), math.asin(x / 10.0), math.acos(x / 10.0),
                      math.sinh(x / 3.0), math.tanh(x / 3.0), math.log10(y)))
    lib, ver = platform.libc_ver()
    try:
        jsb = version("jsbsim")
    except PackageNotFoundError:
        jsb = "not installed"
    return {"jsbsim": jsb, "libc": f"{lib} {ver}".strip(), "machine": platform.machine(), "libm": h.hexdigest()[:16]}


@dataclass
class RunResult:
    columns: dict[str, np.ndarray]
    summary: dict = field(default_factory=dict)
    phase_names: list[str] = field(default_factory=list)
    source: str = field(default="", compare=False)
    """The run directory it was loaded from ('' for a run in memory), for messages."""

    def __len__(self) -> int:
        return len(self.columns["t_s"]) if "t_s" in self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def status(self) -> str:
        return self.summary.get("status", "unknown")

    @property
    def events(self) -> list[dict]:
        return self.summary.get("events", [])

    def digest(self) -> str:
        """SHA-256 of what a flight produced: every column's float64 bytes (by name), the
        touchdown record and the event log. Two flights with the same digest are bit-identical;
        wall time and versions are not part of it."""
        import hashlib

        h = hashlib.sha256()
        for name in sorted(self.columns):
            h.update(name.encode())
            h.update(np.ascontiguousarray(self.columns[name], dtype=np.float64).tobytes())
        h.update(json.dumps(self.summary.get("touchdown"), sort_keys=True).encode())
        h.update(json.dumps([(e["t_s"], e["kind"], e["text"]) for e in self.events]).encode())
        return h.hexdigest()

    def phase_labels(self) -> list[str]:
        codes = self.columns["phase"].astype(int)
        return [self.phase_names[c] if 0 <= c < len(self.phase_names) else str(c) for c in codes]

    def save(self, out_dir: str | os.PathLike) -> Path:
        """Write the run directory atomically (files appear complete or not at all)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        clean_stale_temporaries(out)
        arrays, names = [], []
        for name, values in self.columns.items():
            if name == "phase" and self.phase_names:
                arrays.append(pa.array(self.phase_labels()).dictionary_encode())
            else:
                arrays.append(pa.array(np.asarray(values, dtype=np.float64)))
            names.append(name)
        table = pa.Table.from_arrays(arrays, names=names)
        summary = dict(self.summary)
        summary["phase_names"] = list(self.phase_names)
        (out / SUMMARY_FILE).unlink(missing_ok=True)  # incomplete until the new summary is in
        _atomic_write(out / TIMESERIES_FILE, lambda p: pq.write_table(table, p))
        _atomic_write(
            out / SUMMARY_FILE,
            lambda p: Path(p).write_text(json.dumps(_jsonable(summary), indent=2, allow_nan=True) + "\n"),
        )
        return out

    @classmethod
    def load(cls, run_dir: str | os.PathLike) -> "RunResult":
        """Read a run directory; :class:`RunDirError` (one line naming the file) if it is not a
        complete, readable run directory."""
        run = Path(run_dir)
        summary = _read_summary(run)
        phase_names = summary.get("phase_names", [])
        table = _read_table(run)
        if table.num_rows == 0:
            raise RunDirError(f"{run / TIMESERIES_FILE}: has no rows (a flight records at least its first state)")
        columns: dict[str, np.ndarray] = {}
        for name in table.column_names:
            columns[name] = _column(run, table, name, phase_names)
        if "t_s" not in columns:
            raise RunDirError(f"{run / TIMESERIES_FILE}: has no t_s column (columns: {', '.join(table.column_names)[:200]})")
        t = columns["t_s"]
        if len(t) and (not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0.0)):
            raise RunDirError(f"{run / TIMESERIES_FILE}: t_s is not a finite, non-decreasing time")
        return cls(columns=columns, summary=summary, phase_names=list(phase_names), source=str(run))


def _read_summary(run: Path) -> dict:
    path = run / SUMMARY_FILE
    try:
        if not run.is_dir():
            raise RunDirError(f"{run}: not a run directory ({'not a directory' if run.exists() else 'does not exist'})")
        if not (run / TIMESERIES_FILE).is_file() or not path.is_file():
            raise RunDirError(f"{run}: not a complete run directory (needs {TIMESERIES_FILE} and {SUMMARY_FILE})")
        with open(path, "rb") as fh:
            raw = fh.read(MAX_SUMMARY_BYTES + 1)
    except OSError as exc:
        raise RunDirError(f"{run}: cannot read it ({exc.strerror or exc})") from None
    except ValueError as exc:
        if isinstance(exc, RunDirError):
            raise
        raise RunDirError(f"{run}: cannot read it ({exc})") from None
    if len(raw) > MAX_SUMMARY_BYTES:
        raise RunDirError(f"{path}: larger than {MAX_SUMMARY_BYTES} bytes; not a summary this project writes")
    try:
        summary = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise RunDirError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise RunDirError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
    except (ValueError, RecursionError) as exc:
        raise RunDirError(f"{path}: not valid JSON ({type(exc).__name__}: {str(exc)[:100]})") from None
    _check_summary(path, summary)
    return summary


def _is_num(v) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool) and
                         (not isinstance(v, int) or abs(v) < 2**63))


def _check_summary(path: Path, s) -> None:
    """The shape every reader of a summary relies on (what :func:`flightctl.flight.loop.fly` writes)."""
    def bad(key: str, want: str):
        raise RunDirError(f"{path}: {key} is not {want}")

    if not isinstance(s, dict):
        raise RunDirError(f"{path}: holds a JSON {type(s).__name__.replace('list', 'array').replace('dict', 'object')}, "
                          "not an object with status, events, touchdown and metadata")
    for key in ("status", "reason", "scenario", "controller"):
        if key in s and not isinstance(s[key], str):
            bad(key, "a string")
    names = s.get("phase_names", [])
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        bad("phase_names", "an array of strings")
    events = s.get("events", [])
    if not isinstance(events, list):
        bad("events", "an array of objects")
    for i, ev in enumerate(events):
        if not isinstance(ev, dict):
            bad(f"events[{i}]", "an object (t_s, kind, text)")
        if not (isinstance(ev.get("t_s"), (int, float)) and not isinstance(ev.get("t_s"), bool)
                and math.isfinite(ev["t_s"])):
            bad(f"events[{i}].t_s", "a finite number")
        for k in ("kind", "text"):
            if not isinstance(ev.get(k), str):
                bad(f"events[{i}].{k}", "a string")
    td = s.get("touchdown")
    if td is not None:
        if not isinstance(td, dict):
            bad("touchdown", "an object or null")
        for k, v in td.items():
            if not _is_num(v):
                bad(f"touchdown.{k}", "a number or null")
    for key in ("metadata", "hac", "metrics", "approach"):
        if key in s and s[key] is not None and not isinstance(s[key], dict):
            bad(key, "an object")
    hac = s.get("hac") or {}
    for k in ("x_exit_ft", "rf_ft", "k_ftpdeg2", "side", "turn_deg"):
        if k in hac and not (_is_num(hac[k]) and hac[k] is not None and math.isfinite(hac[k])):
            bad(f"hac.{k}", "a finite number")


def _read_table(run: Path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = run / TIMESERIES_FILE
    try:
        return pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as exc:
        text = (str(exc).splitlines() or [type(exc).__name__])[0][:200]
        raise RunDirError(f"{path}: not a readable Parquet file ({text})") from None


def _column(run: Path, table, name: str, phase_names: list[str]) -> np.ndarray:
    import pyarrow as pa

    col = table.column(name)
    typ = col.type.value_type if pa.types.is_dictionary(col.type) else col.type
    if name == "phase" and (pa.types.is_string(typ) or pa.types.is_large_string(typ)):
        if not phase_names:
            raise RunDirError(f"{run / SUMMARY_FILE}: phase_names is missing or empty, but "
                              f"{TIMESERIES_FILE}'s phase column holds phase names")
        index = {n: i for i, n in enumerate(phase_names)}
        return np.array([index.get(s, -1) for s in col.to_pylist()], dtype=np.float64)
    if not (pa.types.is_floating(typ) or pa.types.is_integer(typ) or pa.types.is_boolean(typ)):
        raise RunDirError(f"{run / TIMESERIES_FILE}: column {name!r} has type {col.type}; expected numbers")
    return col.to_numpy(zero_copy_only=False).astype(np.float64)


_TMP_RE = re.compile(r"^\.(?P<name>.+)\.(?P<pid>[0-9]{1,10})\.[0-9a-f]{8}\.tmp$")


def temporary_path(path: Path) -> Path:
    """A fresh temporary name beside ``path``: hidden, with this process's id (see
    :func:`clean_stale_temporaries`)."""
    return path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"


def _running(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return pid < 2**31  # a process of another user runs under that id
    return True


def clean_stale_temporaries(directory: str | os.PathLike) -> list[Path]:
    """Remove the temporary files and directories (:func:`temporary_path`) in ``directory``
    whose writing process no longer runs (killed mid-write); returns what was removed."""
    removed = []
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return removed
    for e in entries:
        m = _TMP_RE.match(e.name)
        if m is None or _running(int(m["pid"])):
            continue
        try:
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path)
            else:
                os.unlink(e.path)
            removed.append(Path(e.path))
        except OSError:
            pass
    return removed


def make_temporary_dir(path: Path) -> Path:
    """A new empty temporary directory beside ``path`` (mode 0777 less the umask)."""
    tmp = temporary_path(path)
    os.mkdir(tmp)
    return tmp


def prepare_output_dir(path: str | os.PathLike, option: str = "--out", created: list | None = None) -> Path:
    """Create ``path`` (and its parents) if needed and probe that files can be written into it,
    before anything is flown: :class:`OutputError`, one line naming the option and the path, if
    not, and then no directory it made is left behind. A probe file is created and removed again.
    ``created``: a list to which the directories made are appended (outermost first)."""
    if str(path) == "":
        raise OutputError(f"{option} '': give a directory")
    out = Path(path)
    where = f"{option} {str(out)[:200]!r}"
    made: list[Path] = []
    try:
        if out.exists() and not out.is_dir():
            raise OutputError(f"{where}: exists and is not a directory")
        for d in reversed([out, *out.parents]):
            if not d.is_dir():
                try:
                    d.mkdir()
                    made.append(d)
                except FileExistsError:
                    if not d.is_dir():  # not made meanwhile by another process
                        raise
        probe = temporary_path(out / "probe")
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        os.close(fd)
        os.unlink(probe)
    except (OSError, ValueError) as exc:
        for d in reversed(made):
            try:
                d.rmdir()
            except OSError:
                pass
        raise _output_error(where, exc) from None
    if created is not None:
        created.extend(made)
    return out


def _output_error(where: str, exc: Exception) -> OutputError:
    if isinstance(exc, OutputError):
        return exc
    if isinstance(exc, (FileExistsError, NotADirectoryError)):
        return OutputError(f"{where}: cannot be created: a part of the path is a file, not a directory")
    if isinstance(exc, OSError):
        return OutputError(f"{where}: cannot be written ({exc.strerror or exc})")
    return OutputError(f"{where}: is not a usable path ({exc})")  # an embedded NUL


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write a text file atomically (complete or not at all)."""
    path = Path(path)
    _atomic_write(path, lambda p: Path(p).write_text(text))


def _atomic_write(path: Path, writer) -> None:
    """``writer(tmp)`` writes the content under a temporary name, then it replaces ``path``.
    The temporary file is created with mode 0666 so that the umask decides the final mode."""
    tmp = temporary_path(path)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    os.close(fd)
    try:
        writer(str(tmp))
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return obj
