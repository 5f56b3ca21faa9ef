"""Worker processes for ``compare`` and ``sweep`` that die with the command that started them.

:func:`worker_pool` is a ``concurrent.futures.ProcessPoolExecutor`` whose workers ask Linux to kill
them when their parent dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)``, through ctypes, in the pool's
initializer), so a parent killed with ``kill -9`` leaves no worker flying on and writing runs. They
ignore Ctrl-C (SIGINT reaches the whole process group; the parent handles it), and when the parent
leaves the pool on an exception (Ctrl-C included) the workers are killed instead of waited for.
Elsewhere than on Linux the workers end with the pool as before.
"""

from __future__ import annotations

import ctypes
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Iterator

PR_SET_PDEATHSIG = 1  # linux/prctl.h
MAX_JOBS = 64


def check_jobs(jobs) -> int:
    """``--jobs N``: a whole number in [1, MAX_JOBS]."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= MAX_JOBS:
        raise ValueError(f"--jobs = {jobs!r} is out of range: a whole number of worker processes in [1, {MAX_JOBS}]")
    return jobs


def _die_with_parent(parent_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # no prctl: not Linux
        return
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)


@contextmanager
def worker_pool(jobs: int) -> Iterator[ProcessPoolExecutor]:
    """``with worker_pool(n) as pool: pool.submit(...)``; see the module docstring."""
    pool = ProcessPoolExecutor(max_workers=check_jobs(jobs), initializer=_die_with_parent,
                               initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        for proc in list((getattr(pool, "_processes", None) or {}).values()):
            proc.kill()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
