"""Running a sweep: the cases not yet in the results file, on local processes or a Dask cluster.

One JSON line is appended per finished case and flushed as it arrives, so an interrupted
sweep resumes where it stopped (a line torn by the interruption is cut first); a CSV table of
all results is written at the end. One sweep at a time writes a results file (a lock beside
it, :mod:`impulsekit.sweep.lock`). Local processes are spawned (clean interpreters) and die
with the sweep (:mod:`impulsekit.sweep.lifeline`); at most a few chunks per worker are queued
at a time. A Dask cluster is reached by its scheduler's address and is not started here.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from impulsekit.core.destination import check_output, record_outputs
from impulsekit.core.errors import ImpulsekitError, Problem, SweepError
from impulsekit.core.jsonout import json_safe
from impulsekit.sweep.cases import Sweep, chunks
from impulsekit.sweep.lifeline import kill_workers, worker_init
from impulsekit.sweep.lock import results_lock
from impulsekit.sweep.results import read_keys, repair_tail, results_file, write_table
from impulsekit.sweep.worker import run_chunk

log = logging.getLogger(__name__)


@dataclass
class SweepSummary:
    """What a sweep run did.

    Parameters
    ----------
    name : str
        The sweep's name.
    total : int
        Cases in the sweep.
    skipped : int
        Cases already in the results file (resumed), not run again.
    ran : int
        Cases run now.
    statuses : dict of str to int
        The number of cases run now per result status.
    seconds : float
        Wall time of the run, s.
    jsonl : pathlib.Path
        The results file (JSON lines).
    csv : pathlib.Path
        The table written beside it.
    """

    name: str
    total: int
    skipped: int
    ran: int
    statuses: dict[str, int]
    seconds: float
    jsonl: Path
    csv: Path

    def by_status_text(self) -> str:
        """The counts per status as text.

        Returns
        -------
        str
            ``"status count, ..."`` sorted by status, or ``"nothing run"``.
        """
        return ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items())) or "nothing run"

    def to_dict(self) -> dict:
        """The summary as a JSON-able dict.

        Returns
        -------
        dict
            ``name``, ``total``, ``skipped``, ``ran``, ``statuses``, ``seconds``, ``results`` and ``table`` (paths as str).
        """
        return {"name": self.name, "total": self.total, "skipped": self.skipped, "ran": self.ran, "statuses": self.statuses,
                "seconds": self.seconds, "results": str(self.jsonl), "table": str(self.csv)}


def run_sweep(
    sweep: Sweep,
    out: str | os.PathLike | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    restart: bool = False,
    progress: Callable[..., None] | None = None,
) -> SweepSummary:
    """Run the cases of ``sweep`` not yet in the results file ``out`` (default ``sweep.output``).

    Parameters
    ----------
    sweep : Sweep
        The sweep (:func:`~impulsekit.sweep.sweepfile.load_sweep`).
    out : str or os.PathLike, optional
        The results file (JSON lines); default ``sweep.output``.
    workers : int, optional
        Local processes (default one per core; 1 runs in this process).
    scheduler : str, optional
        A Dask scheduler address (``tcp://...``); the cases then run on that cluster.
    restart : bool, default False
        Discard the results file's cases and run every case again.
    progress : callable, optional
        Called as ``progress(done, todo, seconds)`` as cases finish.

    Returns
    -------
    SweepSummary
        What ran, the status counts and the files written.

    Raises
    ------
    SweepError
        If another sweep is writing the same results file, or ``out`` is a directory or its
        folder cannot be made.

    Examples
    --------
    A two-case sweep in this process, then run again: the second run finds both cases done.

    >>> import tempfile
    >>> from pathlib import Path
    >>> from impulsekit.sweep import load_sweep, read_results, run_sweep
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = Path(tmp.name) / "tiny.toml"
    >>> _ = path.write_text('''
    ... name = "tiny"
    ... output = "tiny.jsonl"
    ... materials = ["soft", "hard"]
    ... directions = [[1, 0]]
    ... starts = 4
    ... [[model]]
    ... name = "human_arm"
    ... [[region]]
    ... name = "stroke_centre"
    ... point = [0.5, -0.3]
    ... ''')
    >>> sweep = load_sweep(path)
    >>> first = run_sweep(sweep, workers=1)
    >>> first.ran, first.statuses, first.csv.name
    (2, {'optimal': 2}, 'tiny.csv')
    >>> sorted(round(r["result"]["impulse"], 4) for r in read_results(first.jsonl).values())  # N s, soft and hard
    [0.1942, 0.3611]
    >>> again = run_sweep(sweep, workers=1)
    >>> again.ran, again.skipped
    (0, 2)
    >>> tmp.cleanup()
    """
    path = Path(out) if out is not None else sweep.output
    if path.is_dir():
        raise SweepError([Problem(str(path), "results file", "a JSON-lines file to write", "a directory")])
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError([Problem(str(path), "results file", "a file in a folder that exists or can be made",
                                  f"{exc.filename or path.parent}: {exc.strerror or exc}")]) from None
    what = "--out" if out is not None else f"{sweep.source}: output"
    check_output(path, what, inputs=[sweep.source], ours=results_file)
    check_output(path.with_suffix(".csv"), f"{what} (its table)", inputs=[sweep.source])
    with results_lock(path):
        return _run_locked(sweep, path, workers, scheduler, restart, progress)


def _run_locked(sweep: Sweep, path: Path, workers, scheduler, restart: bool, progress) -> SweepSummary:
    t0 = time.perf_counter()
    if restart and path.exists():
        path.unlink()
    repair_tail(path)
    done = read_keys(path)
    cases = sweep.cases()
    todo = [c for c in cases if c["key"] not in done]
    skipped = len(cases) - len(todo)
    log.info("sweep %s: %d cases, %d done before, %d to run", sweep.name, len(cases), skipped, len(todo))
    statuses: dict[str, int] = {}
    progress = progress or (lambda *a: None)
    n_done = 0
    with open(path, "a") as fh:

        def take(records: list[dict]) -> None:
            nonlocal n_done
            for rec in records:
                fh.write(json.dumps(json_safe(rec)) + "\n")
                st = rec["result"].get("status", "?")
                statuses[st] = statuses.get(st, 0) + 1
            fh.flush()
            n_done += len(records)
            progress(n_done, len(todo), time.perf_counter() - t0)

        progress(0, len(todo), 0.0)
        _dispatch(chunks(todo, sweep.chunk), workers, scheduler, take)
        os.fsync(fh.fileno())
    table = path.with_suffix(".csv")
    write_table(sweep, path, table)
    record_outputs([table])
    return SweepSummary(sweep.name, len(cases), skipped, n_done, statuses, time.perf_counter() - t0, path, table)


def _dispatch(work: list[list[dict]], workers: int | None, scheduler: str | None, take: Callable[[list[dict]], None]) -> None:
    """Solve every chunk, handing each chunk's records to ``take`` as it finishes."""
    if not work:
        return
    if scheduler:
        _run_dask(work, scheduler, take)
        return
    nproc = workers or os.cpu_count() or 1
    if nproc == 1 or len(work) == 1:
        for ch in work:
            take(run_chunk(ch))
    else:
        _run_processes(work, min(nproc, len(work)), take)


def _run_processes(work: Iterable[list[dict]], nproc: int, take) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # spawn: a clean interpreter per worker (no state forked from the caller's threads);
    # worker_init: each worker dies with this process, however it dies
    ex = ProcessPoolExecutor(max_workers=nproc, mp_context=multiprocessing.get_context("spawn"), initializer=worker_init,
                             initargs=(os.getpid(),))
    queued = 2 * nproc  # chunks in flight: every worker busy, the next one ready, the rest not yet pickled
    try:
        todo = iter(work)
        pending = set()
        while True:
            for ch in todo:
                pending.add(ex.submit(run_chunk, ch))
                if len(pending) >= queued:
                    break
            if not pending:
                break
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                take(f.result())
    except BaseException:
        kill_workers(ex)  # interrupted (Ctrl-C, SIGTERM, an error): the running chunks are abandoned, not finished
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown(wait=True)


def _run_dask(work: list[list[dict]], scheduler: str, take) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ImpulsekitError("--scheduler: running on a Dask cluster needs dask.distributed (pip install \"dask[distributed]\")") from None
    try:
        client = Client(scheduler, timeout="20s")
    except OSError as exc:
        raise ImpulsekitError(f"--scheduler: cannot reach a Dask scheduler at {scheduler} ({exc})") from None
    try:
        futures = client.map(run_chunk, work, pure=False)
        try:
            for fut in as_completed(futures):
                take(fut.result())
        except BaseException:
            client.cancel(futures)
            raise
    finally:
        client.close()
