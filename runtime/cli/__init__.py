"""The ``impulsekit`` command line: ``main`` and the static table of subcommand groups.

Each group is a module ``impulsekit.cli.<group>`` with a ``register(subparsers)`` function;
shared argument helpers are in :mod:`impulsekit.cli.common`. Errors from bad input print
one line per problem on stderr and exit with status 2; no traceback, nothing half-written.
``--json`` prints one JSON object on stdout. The command line draws into files only, so it
selects matplotlib's non-interactive Agg backend; the library never changes the backend.
"""

from __future__ import annotations

import errno
import logging
import os
import re
import signal
import sys
import threading

from impulsekit.cli import analysis, design, experiment, export, model, optimize, studies, sweep, trajectory, view
from impulsekit.cli.common import Parser
from impulsekit.core.errors import ImpulsekitError

# The subcommand groups in the order `impulsekit --help` lists them.
SUBCOMMANDS = (
    model.register,  # derive, impulse, models
    analysis.register,  # map, geometry, profile
    studies.register,  # compare-arms, paper
    optimize.register,  # optimize, stroke
    trajectory.register,  # trajectory
    sweep.register,  # sweep
    export.register,  # export-c
    experiment.register,  # experiment
    view.register,  # view
    design.register,  # sensitivity, design
)


def build_parser() -> Parser:
    """The ``impulsekit`` command line: every subcommand group's parser.

    Returns
    -------
    Parser
        The top-level parser (``-v``/``--verbose`` and the subcommands).
    """
    p = Parser(
        prog="impulsekit",
        description="Derive arm dynamics symbolically (KIC form), generate casadi functions, and evaluate the "
        "external impulse an arm delivers to a workpiece (the effective-mass model of sawing).",
    )
    p.add_argument("-v", "--verbose", action="store_true", help="log what the library does")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for register in SUBCOMMANDS:
        register(sub)
    return p


_NEGATIVE = re.compile(r"^-\.?\d")


def _glue_negative_values(argv: list[str]) -> list[str]:
    """``--q -0.3,1,0`` -> ``--q=-0.3,1,0``: argparse would take a leading minus for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok.startswith("--") and "=" not in tok and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def _non_interactive_backend() -> None:
    """Agg for every figure the command line writes (it never opens a window)."""
    import matplotlib

    matplotlib.use("Agg")


def main(argv: list[str] | None = None) -> int:
    """Run the ``impulsekit`` command line.

    A library error (:class:`ImpulsekitError`) is printed on stderr, one line per problem.

    Parameters
    ----------
    argv : list of str, optional
        The arguments; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: the command's, 2 for bad input, no command or a failed write (one
        line naming the path), 130 when interrupted, 0 on a broken pipe.
    """
    parser = build_parser()
    args = parser.parse_args(_glue_negative_values(list(sys.argv[1:] if argv is None else argv)))
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    _non_interactive_backend()
    previous = _on_sigterm()
    try:
        return args.func(args)
    except Terminated:
        print(f"impulsekit {args.command}: terminated (SIGTERM); what it was writing is left as it was", file=sys.stderr)
        return 143
    except ImpulsekitError as exc:
        for line in exc.lines():
            print(f"impulsekit {args.command}: {line}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("impulsekit: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. piped into head: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:  # a write the command's own checks could not foresee (disk full, permissions, stdout gone)
        where = f"{exc.filename}: " if exc.filename else "standard output: " if _stdout_failed(exc) else ""
        try:
            print(f"impulsekit {args.command}: {where}{exc.strerror or exc}", file=sys.stderr)
        except OSError:
            pass
        return 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


class Terminated(BaseException):
    """SIGTERM arrived while a command ran: raised in the main thread, so that every ``finally``
    and context manager unwinds (staging folders removed, second processes stopped), like Ctrl-C."""


def _raise_terminated(signum, frame):
    raise Terminated


def _on_sigterm():
    """Make SIGTERM raise :class:`Terminated` for the command's run (main thread only); the previous handler."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_terminated)


def _stdout_failed(exc: OSError) -> bool:
    """Whether ``exc`` came from writing standard output (it names no file)."""
    try:
        sys.stdout.flush()
    except OSError:
        return True
    return exc.errno in (errno.ENOSPC, errno.EIO, errno.EDQUOT)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
