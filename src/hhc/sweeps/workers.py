"""Local worker processes that die with their parent.

A sweep's points run in a :class:`~concurrent.futures.ProcessPoolExecutor`. If the parent is
killed (``kill -9``), the standard pool's workers would live on as orphans, computing points
whose rows nobody writes. Each worker here

- asks Linux to send it ``SIGKILL`` when its parent dies (``prctl(PR_SET_PDEATHSIG)``), and
- watches its parent in a daemon thread: when ``os.getppid()`` changes (the worker was
  re-parented because its parent died; this also covers the ``forkserver`` and ``spawn``
  start methods and systems without ``prctl``), it exits at once;
- closes the file descriptors it inherited but must not hold (the sweep's lock), so that
  the lock dies with the parent.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor

__all__ = ["worker_pool", "POLL_S"]

#: How often a worker checks that its parent lives, s.
POLL_S = 0.2

_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent_pid: int, close_fds: tuple[int, ...]) -> None:
    for fd in close_fds:
        try:
            os.close(fd)
        except OSError:
            pass
    ppid = os.getppid()
    if sys.platform.startswith("linux") and ppid == parent_pid:
        try:
            import ctypes
            import signal

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watcher below still ends the worker
    if os.getppid() != ppid:  # the parent died before prctl took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(POLL_S)
            if os.getppid() != ppid:
                os._exit(1)

    threading.Thread(target=watch, name="hhc-parent-watch", daemon=True).start()


def worker_pool(workers: int, close_fds: tuple[int, ...] = ()) -> ProcessPoolExecutor:
    """A process pool of ``workers`` processes that end when this process ends.

    ``close_fds`` are descriptors the workers close at start (e.g. a lock file's).
    """
    return ProcessPoolExecutor(
        max_workers=workers,
        initializer=_die_with_parent,
        initargs=(os.getpid(), tuple(close_fds)),
    )
