"""One job of a study in a second process, while the caller goes on with the others.

The paper's impulse-optimal policy's maps (an IPOPT solve per grid point) take longer than the
other policies together; :func:`submit` starts such a job in a spawned interpreter (a clean
process: nothing forked from the caller's threads) that loads the bundled models itself, so
that both cores work. The job is the same function on the same files: the numbers are those of
the sequential run, bit for bit. The job returns its progress messages with its result.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import threading
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor

log = logging.getLogger(__name__)


def usable_cores() -> int:
    """The cores this process may run on (``sched_getaffinity``, else ``os.cpu_count()``).

    Returns
    -------
    int
        At least 1.
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _child_init() -> None:
    """In the child: Ctrl-C reaches the whole process group, but only the caller handles it (and
    stops the child through :meth:`Job.cancel`), so the child prints no traceback of its own.

    The child starts with SIGINT blocked (:class:`Job` spawns it so): a Ctrl-C during its
    imports stays pending until here, where it is ignored, instead of killing the child with a
    KeyboardInterrupt (which the caller saw as a broken pool, not as an interruption)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


class Job:
    """``fn(*args)`` running in a spawned process.

    Parameters
    ----------
    fn : callable
        A module-level function (the child imports it by name); its arguments and result must pickle.
    *args
        Its arguments.
    """

    def __init__(self, fn: Callable, *args):
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"), initializer=_child_init)
        # the child (and multiprocessing's resource tracker) are spawned by this submit, from this thread: they
        # inherit its signal mask, so SIGINT blocked here is blocked in them until _child_init ignores it
        blocked = hasattr(signal, "pthread_sigmask")
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if blocked else None
        try:
            self._future: Future = self._pool.submit(fn, *args)
        finally:
            if blocked:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)
        self._next: Future | None = None

    def then(self, fn: Callable, make_args: Callable) -> None:
        """Run ``fn(*make_args(result))`` in the same child as soon as this job's result is in.

        A thread of the caller waits for the result and hands the follow-up to the child at once,
        while the caller goes on (with that result, from :meth:`result`); :meth:`next_result`
        waits for the follow-up.

        Parameters
        ----------
        fn : callable
            A module-level function; its arguments and result must pickle.
        make_args : callable
            Called with this job's result (in the caller), returns the tuple of ``fn``'s arguments.
        """
        nxt: Future = Future()

        def relay():
            try:
                f = self._pool.submit(fn, *make_args(self._future.result()))
                nxt.set_result(f.result())
            except BaseException as e:  # noqa: BLE001  (the first job's error, a cancelled pool: raised by next_result)
                nxt.set_exception(e)

        threading.Thread(target=relay, name="impulsekit-relay", daemon=True).start()
        self._next = nxt

    def result(self):
        """Wait for the child (its first job; the pool stays up for a follow-up given to :meth:`then`).

        Returns
        -------
        object
            What ``fn`` returned (its exception is raised here).
        """
        try:
            return self._future.result()
        finally:
            if self._next is None:
                self._pool.shutdown(wait=True, cancel_futures=True)

    def next_result(self):
        """Wait for the follow-up given to :meth:`then`.

        Returns
        -------
        object
            What the follow-up returned (its exception, or the first job's, is raised here).
        """
        try:
            return self._next.result()
        finally:
            self._pool.shutdown(wait=True, cancel_futures=True)

    def cancel(self) -> None:
        """Stop the child (the caller failed or was interrupted)."""
        procs = list((getattr(self._pool, "_processes", None) or {}).values())  # before shutdown, which forgets them
        self._future.cancel()
        for p in procs:  # a running task is not cancelled by shutdown: end the child itself
            if p.is_alive():
                p.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.join(timeout=5)


def submit(fn: Callable, *args, workers: int) -> Job | None:
    """Start ``fn(*args)`` in a second process, if ``workers`` > 1 and a process can be started.

    Parameters
    ----------
    fn : callable
        A module-level function; its arguments and result must pickle.
    *args
        Its arguments.
    workers : int
        Processes the study may use; 1 keeps everything in the caller.

    Returns
    -------
    Job or None
        The running job, or None (then the caller runs ``fn`` itself).
    """
    if workers < 2:
        return None
    try:
        return Job(fn, *args)
    except OSError as e:  # no process could be started (a sandbox without semaphores, say)
        log.warning("%s runs in this process (%s)", getattr(fn, "__name__", fn), e)
        return None
