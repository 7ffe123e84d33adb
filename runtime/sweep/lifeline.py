"""Local worker processes die with the sweep that started them.

A worker of a local sweep is a spawned interpreter blocked on its task queue; if the sweep's
process is killed (SIGKILL, an OOM kill, a closed terminal) nothing tells the worker, and it
and multiprocessing's resource tracker would stay alive for good. Each worker therefore

* asks Linux to send it SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``), and
* runs a watchdog thread that kills it once its parent is no longer the process that started
  it (``os.getppid()`` changes when the parent dies: the portable fallback, and the cover for
  a parent that died before the ``prctl`` call);

and ignores SIGINT, so that a Ctrl-C reaches the sweep alone, which then stops its workers
(:func:`kill_workers`). The resource tracker exits by itself once the last process holding its
pipe (the sweep and its workers) is gone.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1
WATCH_SECONDS = 0.25


def worker_init(parent_pid: int) -> None:
    """Initializer of a local worker process: die with ``parent_pid`` (the sweep's process).

    Parameters
    ----------
    parent_pid : int
        The process id of the sweep that started the worker.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no libc prctl: the watchdog alone
            pass
    if os.getppid() != parent_pid:  # the parent died before the prctl call
        os._exit(1)
    threading.Thread(target=_watch, args=(parent_pid,), name="impulsekit-sweep-parent-watch", daemon=True).start()


def _watch(parent_pid: int) -> None:
    while True:
        time.sleep(WATCH_SECONDS)
        if os.getppid() != parent_pid:
            os.kill(os.getpid(), signal.SIGKILL)


def kill_workers(executor) -> None:
    """Kill the worker processes of a ``ProcessPoolExecutor`` at once (an interrupted sweep).

    Parameters
    ----------
    executor : concurrent.futures.ProcessPoolExecutor
        The pool whose workers to kill (those already gone are skipped).
    """
    kill = getattr(executor, "kill_workers", None)  # Python >= 3.14
    if kill is not None:
        kill()
        return
    for proc in list((getattr(executor, "_processes", None) or {}).values()):
        try:
            proc.kill()
        except (OSError, ValueError, AttributeError):  # already gone
            pass
