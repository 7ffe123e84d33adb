"""Helpers shared by the subcommands: the argument parser class, number lists, JSON on
stdout, output directories and an all-or-nothing file writer.

Nothing here knows a subcommand; every ``impulsekit.cli.<group>`` module imports from here
and never from :mod:`impulsekit.cli` itself (which holds ``main`` and the table of groups).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
from pathlib import Path

from impulsekit.core.errors import InputError, UsageError
from impulsekit.core.jsonout import json_safe

MODEL_HELP = "model name (searched in $IMPULSEKIT_PATH, ./generated, then the bundled models; see impulsekit models) or a model folder"


class Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (argparse's own convention too)
        self.exit(2, f"{self.prog}: error: {message}\n")


def floats(text: str, what: str) -> list[float]:
    """``"0.3,1.2 -0.2"`` -> ``[0.3, 1.2, -0.2]``; finite numbers only, at least one."""
    try:
        vals = [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise UsageError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not vals:
        raise UsageError(f"{what}: expected comma-separated numbers, got nothing")
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{what}: expected finite numbers, got {text!r}")
    return vals


def floats_n(text: str, what: str, n: int | tuple[int, ...]) -> list[float]:
    """:func:`floats` with a required count (one of ``n``)."""
    v = floats(text, what)
    ns = (n,) if isinstance(n, int) else n
    if len(v) not in ns:
        raise InputError(f"{what}: expected {' or '.join(map(str, ns))} numbers, got {len(v)}")
    return v


def fmt(v, digits: int = 6) -> str:
    """A vector as ``[a, b, c]`` with ``digits`` significant digits."""
    return "[" + ", ".join(f"{x:.{digits}g}" for x in v) + "]"


def emit_json(obj) -> None:
    """One JSON object on stdout; inf and nan as the strings "inf" and "nan" (strict JSON)."""
    print(json.dumps(json_safe(obj), indent=2))


def out_dir(args, create: bool = True) -> Path | None:
    """``--out DIR`` checked (not a file); made at once when ``create``, else left to :class:`Writer`."""
    if not args.out:
        return None
    p = Path(args.out)
    if p.exists() and not p.is_dir():
        raise InputError(f"--out: expected a directory, got the file {p}")
    if create:
        p.mkdir(parents=True, exist_ok=True)
    return p


class Writer:
    """Files written to temporaries and moved into place only when everything succeeded."""

    def __init__(self, out: Path | None):
        self.out = out
        self.pending: list[tuple[Path, Path]] = []
        self.tmp = None

    def path(self, name: str) -> Path:
        if self.tmp is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(prefix=".impulsekit-", dir=self.out))
        p = self.tmp / name
        self.pending.append((p, self.out / name))
        return p

    def commit(self) -> list[str]:
        done = []
        for tmp, final in self.pending:
            if tmp.exists():
                os.replace(tmp, final)
                done.append(str(final))
        self.discard()
        return done

    def discard(self) -> None:
        if self.tmp is not None and self.tmp.exists():
            for p in self.tmp.iterdir():
                p.unlink()
            self.tmp.rmdir()
        self.tmp = None
