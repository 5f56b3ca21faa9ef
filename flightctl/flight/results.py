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
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

TIMESERIES_FILE = "timeseries.parquet"
SUMMARY_FILE = "summary.json"


@dataclass
class RunResult:
    columns: dict[str, np.ndarray]
    summary: dict = field(default_factory=dict)
    phase_names: list[str] = field(default_factory=list)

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
        _atomic_write(out / TIMESERIES_FILE, lambda p: pq.write_table(table, p))
        _atomic_write(
            out / SUMMARY_FILE,
            lambda p: Path(p).write_text(json.dumps(_jsonable(summary), indent=2, allow_nan=True) + "\n"),
        )
        return out

    @classmethod
    def load(cls, run_dir: str | os.PathLike) -> "RunResult":
        import pyarrow.parquet as pq

        run = Path(run_dir)
        if not (run / TIMESERIES_FILE).is_file() or not (run / SUMMARY_FILE).is_file():
            raise FileNotFoundError(f"{run}: not a run directory (needs {TIMESERIES_FILE} and {SUMMARY_FILE})")
        summary = json.loads((run / SUMMARY_FILE).read_text())
        phase_names = list(summary.get("phase_names", []))
        table = pq.read_table(run / TIMESERIES_FILE)
        columns: dict[str, np.ndarray] = {}
        for name in table.column_names:
            col = table.column(name)
            import pyarrow as pa

            is_text = pa.types.is_dictionary(col.type) or pa.types.is_string(col.type)
            if name == "phase" and phase_names and is_text:
                labels = col.to_pylist()
                index = {n: i for i, n in enumerate(phase_names)}
                columns[name] = np.array([index.get(s, -1) for s in labels], dtype=np.float64)
            else:
                columns[name] = col.to_numpy(zero_copy_only=False).astype(np.float64)
        return cls(columns=columns, summary=summary, phase_names=phase_names)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write a text file atomically (complete or not at all)."""
    path = Path(path)
    _atomic_write(path, lambda p: Path(p).write_text(text))


def _atomic_write(path: Path, writer) -> None:
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        writer(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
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
