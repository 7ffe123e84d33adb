"""Running a sweep: the cases not yet in the results file, on local processes or a Dask cluster.

One JSON line is appended per finished case and flushed as it arrives, so an interrupted
sweep resumes where it stopped (a line torn by the interruption is cut first); a CSV table of
all results is written at the end. Local processes are spawned (clean interpreters); a Dask
cluster is reached by its scheduler's address and is not started here.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from impulsekit.core.errors import ImpulsekitError
from impulsekit.core.jsonout import json_safe
from impulsekit.sweep.cases import Sweep, chunks
from impulsekit.sweep.results import read_results, repair_tail, write_table
from impulsekit.sweep.worker import run_chunk

log = logging.getLogger(__name__)


@dataclass
class SweepSummary:
    name: str
    total: int
    skipped: int
    ran: int
    statuses: dict[str, int]
    seconds: float
    jsonl: Path
    csv: Path

    def by_status_text(self) -> str:
        return ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items())) or "nothing run"

    def to_dict(self) -> dict:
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

    ``workers``: local processes (default one per core; 1 runs in this process). ``scheduler``:
    a Dask scheduler address (``tcp://...``); the cases then run on that cluster.
    """
    t0 = time.perf_counter()
    path = Path(out) if out is not None else sweep.output
    path.parent.mkdir(parents=True, exist_ok=True)
    if restart and path.exists():
        path.unlink()
    repair_tail(path)
    done = read_results(path)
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


def _run_processes(work: list[list[dict]], nproc: int, take) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # spawn: a clean interpreter per worker (no state forked from the caller's threads)
    ex = ProcessPoolExecutor(max_workers=nproc, mp_context=multiprocessing.get_context("spawn"))
    try:
        pending = {ex.submit(run_chunk, ch) for ch in work}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                take(f.result())
    except BaseException:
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
