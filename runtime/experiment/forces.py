"""Force files: CSV text to a :class:`~impulsekit.experiment.records.ForceRecord` and back.

A header cell names a column and may carry its unit (``time [ms]``, ``Fx (N)``, ``Fy_kN``);
units are converted to s and N, and a column whose unit is given nowhere is an error, as is
a unit in an option that contradicts the header. Missing force cells drop their row (listed
in the record); anything else the reader cannot use raises a :class:`ForceDataError` naming
the file, the row and the column.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from impulsekit.core.errors import ForceDataError
from impulsekit.experiment.records import ForceRecord

log = logging.getLogger(__name__)

TIME_UNITS = {"s": 1.0, "sec": 1.0, "ms": 1e-3, "msec": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9, "min": 60.0}
"""Time units accepted in headers and options, to seconds."""

FORCE_UNITS = {
    "N": 1.0,
    "mN": 1e-3,
    "kN": 1e3,
    "lbf": 4.4482216152605,  # avoirdupois pound-force
    "kgf": 9.80665,  # kilogram-force (standard gravity)
    "gf": 9.80665e-3,
    "ozf": 0.27801385095378125,
}
"""Force units accepted in headers and options, to newtons (matched case-insensitively)."""

MAX_FORCE = 1e9
"""Largest force component accepted, N, after conversion (1 GN: no sensor reads more; a value
finite in its unit but beyond this, e.g. 1e306 kN, is refused instead of overflowing to inf)."""

MAX_TIME = 1e9
"""Largest time accepted, s, after conversion (about 30 years)."""

MISSING = {"", "nan", "na", "n/a", "null", "none"}
"""Cells read as a missing sample (case-insensitive)."""

_TIME_NAMES = {"t", "time", "times", "timestamp", "elapsed", "elapsedtime"}
_FORCE_NAMES = {ax: {f"f{ax}", f"force{ax}", f"{ax}force"} for ax in "xyz"}


def _lookup_unit(text: str, table: dict[str, float]) -> str | None:
    key = text.strip()
    if key in table:
        return key
    low = {k.lower(): k for k in table}
    return low.get(key.lower())


_BRACKETED = re.compile(r"^(?P<name>.*?)\s*[\[(](?P<unit>[^\])]*)[\])]\s*$")


def _split_header_cell(cell: str) -> tuple[str, str | None]:
    """'Fx [N]', 'Fx (N)', 'Fx/N', 'Fx_N', 'Fx N' -> ('Fx', 'N'); 'Fx' -> ('Fx', None)."""
    cell = cell.strip().strip('"').strip("'").strip()
    m = _BRACKETED.match(cell)
    if m:
        return m.group("name").strip(), m.group("unit").strip()
    for sep in ("/", "_", " "):
        if sep in cell:
            name, _, unit = cell.rpartition(sep)
            if name.strip() and (_lookup_unit(unit, TIME_UNITS) or _lookup_unit(unit, FORCE_UNITS)):
                return name.strip(), unit.strip()
    return cell, None


def _norm(name: str) -> str:
    return re.sub(r"[\s_\-.]", "", name).lower()


def _sniff_delimiter(line: str) -> str | None:
    counts = {d: line.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=lambda d: counts[d])
    return best if counts[best] > 0 else None  # None: whitespace


def _split(line: str, delimiter: str | None) -> list[str]:
    cells = line.split(delimiter) if delimiter else line.split()
    return [c.strip().strip('"').strip("'").strip() for c in cells]


def _as_number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


@dataclass(frozen=True)
class _Columns:
    """The columns of a force file, for look-ups and for messages that name them.

    ``heads`` holds (name, unit or None, raw header cell) per column; ``row`` is the header's
    row in the file (None for a file without a header).
    """

    src: str
    heads: list[tuple[str, str | None, str]]
    header: bool
    row: int | None

    def label(self, k: int) -> str:
        return f'{k + 1} "{self.heads[k][2]}"' if self.header else f"{k + 1}"

    @property
    def listing(self) -> str:
        return ", ".join(h[2] for h in self.heads)

    def resolve(self, ref, what: str) -> int:
        """The column a user named, by 1-based number or by header name."""
        ncol = len(self.heads)
        if isinstance(ref, int) or (isinstance(ref, str) and ref.strip().isdigit()):
            k = int(ref) - 1
            if not 0 <= k < ncol:
                raise ForceDataError(self.src, f"{what}: expected a column number 1..{ncol}, got {ref}", row=self.row)
            return k
        want = _norm(_split_header_cell(str(ref))[0])
        for k, (name, _, raw) in enumerate(self.heads):
            if want in (_norm(name), _norm(raw)):
                return k
        raise ForceDataError(self.src, f"{what}: no column named {ref!r} (columns: {self.listing})", row=self.row)

    def find(self, names: set[str], what: str, required: bool) -> int | None:
        """The one column whose header name is one of ``names`` (None if absent and not required)."""
        hits = [k for k, (name, _, _) in enumerate(self.heads) if _norm(name) in names]
        if len(hits) > 1:
            raise ForceDataError(self.src, f"{what}: several columns could be it ({', '.join(self.heads[k][2] for k in hits)}); "
                                 "choose one with an option", row=self.row)
        if not hits:
            if required:
                if not self.header:
                    raise ForceDataError(self.src, f"{what}: a file without a header needs the columns by number "
                                         "(--time-column, --force-columns)")
                option = "--time-column" if what == "time" else "--force-columns"
                raise ForceDataError(self.src, f"no {what} column (columns: {self.listing}); name it in the header or give {option}",
                                     row=self.row)
            return None
        return hits[0]

    def unit(self, k: int, given: str | None, table: dict[str, float], kind: str, option: str) -> str:
        """Column k's unit: from its header cell, else from the option; both must agree."""
        hu = self.heads[k][1]
        gu = None
        if given is not None:
            gu = _lookup_unit(given, table)
            if gu is None:
                raise ForceDataError(self.src, f"{option}: expected a {kind} unit ({', '.join(table)}), got {given!r}")
        if hu is not None:
            u = _lookup_unit(hu, table)
            if u is None:
                raise ForceDataError(self.src, f"expected a {kind} unit ({', '.join(table)}), got {hu!r}", row=self.row, column=self.label(k))
            if gu is not None and table[gu] != table[u]:
                raise ForceDataError(self.src, f"the header gives the unit {u}, {option} says {gu}", row=self.row, column=self.label(k))
            return u
        if gu is None:
            raise ForceDataError(self.src, f"no unit: name it in the header (e.g. '{self.heads[k][0]} [{next(iter(table))}]') or give {option}",
                                 row=self.row, column=self.label(k))
        return gu


def read_forces(
    path: str | Path,
    *,
    time_column: str | int | None = None,
    force_columns: list[str | int] | tuple[str | int, ...] | None = None,
    time_unit: str | None = None,
    force_unit: str | None = None,
    header: bool = True,
    delimiter: str | None = None,
) -> ForceRecord:
    """Read time and forces from a CSV file.

    Lines starting with ``#`` and blank lines are skipped anywhere. The first other line is the
    header unless ``header=False``. A header cell names a column and may carry its unit:
    ``time [ms]``, ``t (s)``, ``Fx [N]``, ``Fy_kN``, ``fz/lbf``.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.
    time_column : str or int, optional
        Which column holds time: a header name (case-insensitive, without the unit) or a 1-based
        column number. Default: the column named t/time/timestamp.
    force_columns : list or tuple of str or int, optional
        Which columns hold the force components (Fx, Fy[, Fz]), as for ``time_column``. Default:
        those named Fx, Fy and (if present) Fz (or force_x, ...).
    time_unit : str, optional
        Unit for a time column whose header gives none (``s``, ``ms``, ``us``; see ``TIME_UNITS``).
    force_unit : str, optional
        Unit for force columns whose header gives none (``N``, ``kN``, ``lbf``, ...; see
        ``FORCE_UNITS``). A column without a unit in the header or here is an error: nothing is
        assumed. A unit here that contradicts the header is an error too.
    header : bool, default True
        False for a file without a header row: columns are then given by number.
    delimiter : str, optional
        The cell delimiter; default the most frequent of ``,`` ``;`` and tab in the header
        (whitespace if none).

    Returns
    -------
    ForceRecord
        Time in s and forces in N, with the columns and units read and the dropped rows.

    Raises
    ------
    ForceDataError
        A missing or non-numeric time, a non-numeric or infinite force, a row with the wrong
        number of cells, and time that does not strictly increase (naming row and column).

    Notes
    -----
    Missing samples: an empty (or ``nan``/``NA``) force cell drops its row, which is listed in
    ``dropped_rows``; the trapezoid bridges the hole, and holes longer than the gap limit
    invalidate the windows they touch (:meth:`ForceRecord.gaps`).

    Examples
    --------
    A 30 ms pulse with time in ms (converted to s) and a constant -1 N on y:

    >>> import tempfile
    >>> from pathlib import Path
    >>> from impulsekit.experiment import read_forces
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     csv = Path(tmp) / "forces.csv"
    ...     _ = csv.write_text("time [ms],Fx [N],Fy [N]\\n0,0,-1\\n10,2,-1\\n20,2,-1\\n30,0,-1\\n")
    ...     rec = read_forces(csv)
    >>> rec.time.tolist(), rec.axes, rec.units["time"]
    ([0.0, 0.01, 0.02, 0.03], ('x', 'y'), 'ms')
    >>> rec.force[:, 0].tolist()
    [0.0, 2.0, 2.0, 0.0]
    """
    src = str(path)
    lines = _content_lines(src, Path(path))
    delim = delimiter if delimiter is not None else _sniff_delimiter(lines[0][1])
    cols, body = _header(src, lines, delim, header)
    kt, kf = _choose_columns(cols, time_column, force_columns)
    axes = tuple("xyz"[: len(kf)])
    tu = cols.unit(kt, time_unit, TIME_UNITS, "time", "--time-unit")
    fus = [cols.unit(k, force_unit, FORCE_UNITS, "force", "--force-unit") for k in kf]
    times, forces, dropped = _samples(cols, body, delim, kt, tu, kf, fus)
    if dropped:
        log.info("%s: %d rows with a missing force cell dropped (first: row %d)", src, len(dropped), dropped[0])
    columns = {"time": cols.heads[kt][2], **{ax: cols.heads[k][2] for ax, k in zip(axes, kf)}}
    units = {"time": tu, **{ax: u for ax, u in zip(axes, fus)}}
    return ForceRecord(src, np.array(times), np.array(forces), axes, columns, units, tuple(dropped), synthetic=_says_synthetic(Path(path)))


def _says_synthetic(p: Path) -> bool:
    """The ``#`` comment lines before the first content line mention synthetic data."""
    for ln in p.read_text(encoding="utf-8-sig").splitlines():
        ln = ln.strip()
        if ln and not ln.startswith("#"):
            return False
        if "synthetic" in ln.lower():
            return True
    return False


def _content_lines(src: str, p: Path) -> list[tuple[int, str]]:
    """(row number, stripped text) of every line that is neither blank nor a ``#`` comment."""
    if not p.exists():
        raise ForceDataError(src, "no such file")
    if p.is_dir():
        raise ForceDataError(src, "expected a CSV file, got a directory")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ForceDataError(src, f"not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    lines = [(i, ln.strip()) for i, ln in enumerate(text.splitlines(), 1)]
    if not lines:
        raise ForceDataError(src, "the file is empty: expected a header row and at least 2 samples")
    lines = [(i, ln) for i, ln in lines if ln and not ln.startswith("#")]
    if not lines:
        raise ForceDataError(src, "only comments and blank lines: expected a header row and at least 2 samples")
    return lines


def _header(src: str, lines: list[tuple[int, str]], delim: str | None, header: bool) -> tuple[_Columns, list[tuple[int, str]]]:
    """The columns (from the header row, or numbered without one) and the data lines after it."""
    if not header:
        ncol = len(_split(lines[0][1], delim))
        return _Columns(src, [(f"column {k + 1}", None, f"column {k + 1}") for k in range(ncol)], False, None), lines
    hrow, hline = lines[0]
    cells = _split(hline, delim)
    if all(_as_number(c) is not None for c in cells):
        raise ForceDataError(src, "expected a header naming the columns (e.g. time [s],Fx [N],Fy [N]), got numbers; "
                             "for a file without a header give --no-header and the columns by number", row=hrow)
    return _Columns(src, [(*_split_header_cell(c), c) for c in cells], True, hrow), lines[1:]


def _choose_columns(cols: _Columns, time_column, force_columns) -> tuple[int, list[int]]:
    """0-based indices of the time column and of the 2 or 3 force columns."""
    if time_column is not None:
        kt = cols.resolve(time_column, "time column")
    else:
        kt = cols.find(_TIME_NAMES, "time", True)
    if force_columns is not None:
        refs = list(force_columns)
        if len(refs) not in (2, 3):
            raise ForceDataError(cols.src, f"force columns: expected 2 or 3 (Fx, Fy[, Fz]), got {len(refs)}")
        kf = [cols.resolve(r, f"force column {ax}") for r, ax in zip(refs, "xyz")]
    else:
        kf = [cols.find(_FORCE_NAMES[ax], f"force F{ax}", ax != "z") for ax in "xyz"]
        kf = [k for k in kf if k is not None]
    used = [kt, *kf]
    if len(set(used)) != len(used):
        raise ForceDataError(cols.src, f"the same column is used twice (columns {', '.join(str(k + 1) for k in used)})", row=cols.row)
    return kt, kf


def _samples(cols: _Columns, body: list[tuple[int, str]], delim: str | None, kt: int, tu: str, kf: list[int],
             fus: list[str]) -> tuple[list[float], list[list[float]], list[int]]:
    """Times (s), forces (N) and the rows dropped for a missing force cell; at least 2 samples."""
    src, ncol = cols.src, len(cols.heads)
    times: list[float] = []
    forces: list[list[float]] = []
    dropped: list[int] = []
    last_t = -math.inf
    last_row = None
    for row, line in body:
        cells = _split(line, delim)
        if len(cells) != ncol and not (len(cells) > ncol and all(c == "" for c in cells[ncol:])):
            raise ForceDataError(src, f"expected {ncol} cells{' as in the header' if cols.header else ''}, got {len(cells)}", row=row)
        tv = _time_cell(cols, row, cells[kt], kt, tu)
        if not tv > last_t:
            raise ForceDataError(
                src, f"expected time to increase strictly, got {cells[kt]} {tu} after {_fmt_time(last_t, tu)} {tu} in row {last_row}",
                row=row, column=cols.label(kt))
        vals, missing = _force_cells(cols, row, cells, kf, fus)
        last_t, last_row = tv, row
        if missing:
            dropped.append(row)
            continue
        times.append(tv)
        forces.append(vals)
    if len(times) < 2:
        what = "no data rows" if not body else f"{len(times)} usable sample{'s' if len(times) != 1 else ''}"
        if dropped:
            what += f" ({len(dropped)} rows miss a force cell: rows {', '.join(map(str, dropped[:5]))}{', ...' if len(dropped) > 5 else ''})"
        raise ForceDataError(src, f"{what}: expected at least 2 samples (rows with time and every force component)",
                             row=cols.row if cols.header and not body else None)
    return times, forces, dropped


def _time_cell(cols: _Columns, row: int, tcell: str, kt: int, tu: str) -> float:
    """One row's time, s."""
    if tcell.lower() in MISSING:
        raise ForceDataError(cols.src, "expected a time, got an empty cell", row=row, column=cols.label(kt))
    tv = _as_number(tcell)
    if tv is None:
        raise ForceDataError(cols.src, f"expected a number, got {tcell!r}", row=row, column=cols.label(kt))
    if not math.isfinite(tv):
        raise ForceDataError(cols.src, f"expected a finite time, got {tcell!r}", row=row, column=cols.label(kt))
    ts = tv * TIME_UNITS[tu]
    if not abs(ts) <= MAX_TIME:
        raise ForceDataError(cols.src, f"expected a time within +-{MAX_TIME:g} s (the bound MAX_TIME), got {tcell} {tu}", row=row, column=cols.label(kt))
    return ts


def _force_cells(cols: _Columns, row: int, cells: list[str], kf: list[int], fus: list[str]) -> tuple[list[float], bool]:
    """One row's forces, N, and whether a cell is missing (every present cell is still checked)."""
    vals = []
    missing = False
    for k, u in zip(kf, fus):
        c = cells[k]
        if c.lower() in MISSING:
            missing = True
            continue
        v = _as_number(c)
        if v is None:
            raise ForceDataError(cols.src, f"expected a number, got {c!r}", row=row, column=cols.label(k))
        if not math.isfinite(v):
            raise ForceDataError(cols.src, f"expected a finite force, got {c!r}", row=row, column=cols.label(k))
        vn = v * FORCE_UNITS[u]
        if not abs(vn) <= MAX_FORCE:  # also catches a value that overflows to inf in newtons
            raise ForceDataError(cols.src, f"expected a force within +-{MAX_FORCE:g} N (the bound MAX_FORCE), got {c} {u}", row=row, column=cols.label(k))
        vals.append(vn)
    return vals, missing


def _fmt_time(t_s: float, unit: str) -> str:
    return f"{t_s / TIME_UNITS[unit]:.10g}"


def format_forces_csv(record: ForceRecord, comments: list[str] = (), time_unit: str = "s", decimals: int = 4) -> str:
    """A record as CSV text: ``# comments``, a header with units, one row per sample (forces in N).

    Parameters
    ----------
    record : ForceRecord
        The samples.
    comments : list of str, default ()
        Comment lines written first, each as ``# text`` (an empty one as ``#``).
    time_unit : str, default "s"
        The time column's unit (a key of ``TIME_UNITS``).
    decimals : int, default 4
        Decimals of the force cells (a negative zero is written as zero).

    Returns
    -------
    str
        The CSV text, newline-terminated.
    """
    scale = TIME_UNITS[time_unit]
    lines = [f"# {c}" if c else "#" for c in comments]
    lines.append(",".join([f"time [{time_unit}]"] + [f"F{ax} [N]" for ax in record.axes]))
    zero = f"{0.0:.{decimals}f}"

    def cell(v: float) -> str:
        txt = f"{v:.{decimals}f}"
        return zero if txt == "-" + zero else txt

    for t, f in zip(record.time, record.force):
        lines.append(",".join([f"{t / scale:.10g}"] + [cell(v) for v in f]))
    return "\n".join(lines) + "\n"


def write_forces_csv(record: ForceRecord, path: str | Path, comments: list[str] = (), time_unit: str = "s", decimals: int = 4) -> Path:
    """Write :func:`format_forces_csv` to ``path``.

    Parameters
    ----------
    record : ForceRecord
        The samples.
    path : str or pathlib.Path
        The CSV file to write; its folder is made.
    comments : list of str, default ()
        Comment lines written first.
    time_unit : str, default "s"
        The time column's unit.
    decimals : int, default 4
        Decimals of the force cells.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(format_forces_csv(record, comments, time_unit, decimals))
    return path
