"""Subcommand ``sweep``: many optimisations from a sweep file, in parallel and resumable
(:mod:`impulsekit.sweep`), with a progress bar on stderr."""

from __future__ import annotations

import math
import signal
import sys
from pathlib import Path

from impulsekit.cli.common import emit_json
from impulsekit.core.errors import InputError


class _Bar:
    """A progress bar on stderr (a redrawn line on a terminal, a line per 10% otherwise)."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.last = -1

    def __call__(self, done: int, total: int, elapsed: float, note: str = "") -> None:
        if not self.enabled or total == 0:
            return
        frac = done / total
        eta = elapsed / done * (total - done) if done else math.nan
        bar = "#" * int(30 * frac)
        line = f"[{bar:<30}] {done}/{total} cases  {elapsed:6.1f} s  ETA {eta:5.1f} s {note}"
        if self.tty:
            print("\r" + line, end="" if done < total else "\n", file=sys.stderr, flush=True)
        elif int(frac * 10) != self.last or done == total:
            self.last = int(frac * 10)
            print(line, file=sys.stderr, flush=True)


def cmd_sweep(args) -> int:
    from impulsekit.sweep import load_sweep, run_sweep

    sweep = load_sweep(args.sweep, max_cases=args.max_cases)
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: expected at least 1, got {args.workers}")
    # --out DIR: the folder of the results (created); the files keep the sweep's names
    out = Path(args.out) / sweep.output.name if args.out else sweep.output
    if args.out and Path(args.out).exists() and not Path(args.out).is_dir():
        raise InputError(f"--out: expected a folder, got the file {args.out}")
    bar = _Bar(not (args.no_progress or args.json))
    with _terminated_as_exit():
        summary = run_sweep(sweep, out, workers=args.workers, scheduler=args.scheduler, restart=args.restart, progress=bar)
    if args.json:
        emit_json(summary.to_dict())
    else:
        print(f"sweep {sweep.name}: {summary.total} cases, {summary.skipped} already done, {summary.ran} run in {summary.seconds:.1f} s "
              f"({summary.by_status_text()})")
        print(f"  results: {summary.jsonl}  summary table: {summary.csv}")
    return 0


class _terminated_as_exit:
    """SIGTERM (kill, a batch scheduler's time limit) ends the sweep as Ctrl-C does: workers
    stopped, lock released, finished cases kept; exit status 143."""

    def _stop(self, signum, frame):
        print("impulsekit sweep: terminated; run the same command again to resume", file=sys.stderr)
        raise SystemExit(128 + signum)

    def __enter__(self):
        try:
            self.old = signal.signal(signal.SIGTERM, self._stop)
        except ValueError:  # not the main thread: leave signals alone
            self.old = None
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGTERM, self.old)
        return False


def register(sub) -> None:
    """Add the ``sweep`` subcommand.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    w = sub.add_parser(
        "sweep", help="many optimisations from a sweep file (parallel, resumable)",
        description="Run every case of SWEEP.toml (models x regions x directions x materials) in parallel over local processes, "
                    "or on a Dask cluster with --scheduler; results are appended to a JSON-lines file as they finish, so a "
                    "sweep that is interrupted resumes where it stopped. See examples/sweep.toml.",
    )
    w.add_argument("sweep", metavar="SWEEP.toml", help="the sweep file (see examples/sweep.toml and the README)")
    w.add_argument("--out", metavar="DIR", help="output folder, created if missing, for the results NAME.jsonl and the table NAME.csv "
                   "(NAME from the sweep file's output; default: the sweep file's output, or SWEEP.jsonl beside it)")
    w.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: one per core)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster at ADDRESS (e.g. tcp://host:8786)")
    w.add_argument("--max-cases", type=int, metavar="N",
                   help="refuse a sweep of more than N cases (default: the sweep file's max_cases, else 100000)")
    w.add_argument("--restart", action="store_true", help="discard earlier results instead of resuming")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.add_argument("--json", action="store_true", help="print the summary as one JSON object (schema: impulsekit/schemas/sweep.schema.json)")
    w.set_defaults(func=cmd_sweep)
