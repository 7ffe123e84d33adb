"""A sweep's results: the JSON-lines file (one finished case a line) and its CSV table.

Reading skips a line torn by an interruption, so a results file is always readable; the
table has one row per case of the sweep, in case order, for the cases that have a result.
"""

from __future__ import annotations

import csv
import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path

from impulsekit.sweep.cases import Sweep

log = logging.getLogger(__name__)

_TABLE_FIELDS = ("status", "success", "impulse", "joints", "contact_point", "direction", "iterations", "seconds", "warm_started")


def read_results(path: Path) -> dict[str, dict]:
    """The finished cases in a results file, by key (a torn last line is ignored).

    Parameters
    ----------
    path : pathlib.Path
        The results file (JSON lines).

    Returns
    -------
    dict of str to dict
        Each record (``key``, ``case``, ``result``) by case key.
    """
    return {rec["key"]: rec for rec in _records(path)}


def read_keys(path: Path) -> set[str]:
    """The keys of the finished cases in a results file (what resuming needs, without the records).

    Parameters
    ----------
    path : pathlib.Path
        The results file (JSON lines).

    Returns
    -------
    set of str
        The case keys.
    """
    return {rec["key"] for rec in _records(path)}


def _records(path: Path) -> Iterator[dict]:
    """The whole, valid records of a results file, one at a time."""
    if not path.exists():
        return
    with open(path) as fh:
        for line in fh:
            if not line.endswith("\n"):
                break
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and "key" in rec and isinstance(rec.get("result"), dict):
                yield rec


def results_file(path: Path) -> bool:
    """Whether the existing ``path`` is a sweep's results file: empty, or its first line a record.

    A record is a JSON object with a ``key`` and a ``result`` object; the first line decides, so
    a user's CSV, notes or a sweep file itself is never taken for one (and never appended to).

    Parameters
    ----------
    path : pathlib.Path
        The file.

    Returns
    -------
    bool
        True for an empty file or one whose first line is a record.
    """
    try:
        with open(path, "rb") as fh:
            first = fh.readline(1 << 20)
    except OSError:
        return False
    if not first:
        return True
    try:
        rec = json.loads(first)
    except ValueError:
        return False
    return isinstance(rec, dict) and "key" in rec and isinstance(rec.get("result"), dict)


def repair_tail(path: Path) -> None:
    """Cut a line torn by an interruption, so that appending starts on a fresh line.

    Parameters
    ----------
    path : pathlib.Path
        The results file; a missing or empty file is left alone.
    """
    if not path.exists() or path.stat().st_size == 0:
        return
    with open(path, "rb+") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        fh.seek(max(0, size - 1))
        if fh.read(1) == b"\n":
            return
        data = path.read_bytes()
        cut = data.rfind(b"\n") + 1
        fh.truncate(cut)
        log.warning("%s: dropped a torn last line (%d bytes) left by an interrupted sweep", path, size - cut)


def _direction_text(d) -> str:
    """A case's direction as plain text: a keyword as given (``+x``, ``tool``), a vector's components separated by spaces."""
    return d if isinstance(d, str) else " ".join(f"{float(v):g}" for v in d)


def write_table(sweep: Sweep, results: Path, table: Path) -> None:
    """One CSV row per case of the sweep (in case order) that has a result.

    Parameters
    ----------
    sweep : Sweep
        The sweep whose cases give the row order.
    results : pathlib.Path
        The results file (JSON lines) to read.
    table : pathlib.Path
        The CSV file to write (atomically, through a temporary file beside it).
    """
    # the table's fields only: a full record (local optima, active constraints) is ten times larger
    recs = {rec["key"]: {"result": {k: rec["result"][k] for k in _TABLE_FIELDS if k in rec["result"]}} for rec in _records(results)}
    tmp = table.with_suffix(".csv.tmp")
    # flat columns, as stroke's and trajectory's CSVs: q_<joint> (the union over the models, in case order),
    # the contact point x_m, y_m[, z_m], the direction used n_x, n_y[, n_z], units in the names
    done = [(c, recs[c["key"]]["result"]) for c in sweep.cases() if c["key"] in recs]
    joints = list(dict.fromkeys(j for _, r in done for j in (r.get("joints") or {})))
    m = max([len(r.get("contact_point") or ()) for _, r in done] + [len(r.get("direction") or ()) for _, r in done] + [2])
    axes = "xyz"[:m]
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["key", "model", "region", "direction", *[f"n_{a}" for a in axes], "material", "speed_m_s", "status", "success", "impulse_Ns",
                    *[f"{a}_m" for a in axes], *[f"q_{j}" for j in joints], "iterations", "solve_time_s", "warm_started"])
        for c, r in done:
            n, pt, q = r.get("direction") or [], r.get("contact_point") or [], r.get("joints") or {}
            w.writerow([c["key"], c["model"], c["region"]["name"], _direction_text(c["direction"]), *[n[i] if i < len(n) else "" for i in range(m)],
                        c["material"], c["speed"], r.get("status"), int(bool(r.get("success"))), "" if r.get("impulse") is None else r["impulse"],
                        *[pt[i] if i < len(pt) else "" for i in range(m)], *[q.get(j, "") for j in joints],
                        r.get("iterations", ""), f"{r.get('seconds', 0.0):.4f}", int(bool(r.get("warm_started")))])
    os.replace(tmp, table)
