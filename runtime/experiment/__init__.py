"""Measured sawing forces to impulse profiles, compared with the model; effective-mass identification.

Paper section 5.2: a force/torque sensor under the workpiece measures the sawing force; the
force is integrated over 10 ms windows into an impulse profile and compared with the simulated
profile of the stroke (Figs. 9, 10). This module is that pipeline for anyone's testbed data
(numpy and the generated model only; no sympy, no scipy).

The stages, each callable on its own:

1. :func:`read_forces` -- a CSV file to a :class:`ForceRecord` (time in s, forces in N), with
   units from the header or from arguments, missing cells and gaps made explicit, and a
   :class:`ForceDataError` naming the file, row and column for anything it cannot read.
2. :func:`estimate_bias` -- the sensor offset from a quiet interval (time-weighted mean, with
   its standard error).
3. :func:`window_impulses` -- the impulse in fixed windows along a direction: the exact
   integral of the piecewise-linear interpolant of the samples, i.e. the trapezoid rule over
   the samples inside each window plus the two partial intervals at its edges, where the force
   is interpolated linearly at the edge (see :func:`cumulative_impulse`).
4. :func:`detect_stroke_start` -- the phase of the sawing cycle in the record.
5. :func:`analyse_experiment` -- the model's windowed profile (from
   :func:`impulsekit.analysis.stroke_profile`) beside the measured one, the effective mass M_c by
   least squares with its uncertainty, and the direct estimate of eqs. (8)-(9).

How the model's per-chip impulse becomes a per-window impulse
-------------------------------------------------------------
The stroke profile gives F_imp(x_j) (eq. 19) for the chip cut at x_j, one chip every
dt_c = d_saw / v (eq. 9), chip j starting at t_j = j dt_c after the start of the stroke. The
chip is sawn off while the saw travels one tooth pitch, so its impulse is taken as delivered
uniformly over [t_j, t_j + dt_c) (the mean force F_c = F_imp / dt_c of eq. 8); the last
chip of a stroke whose length is not a whole number of pitches is cut short at the end of the
stroke. A window [a, b) then collects

    model_k = sum_j F_imp(x_j) |[t_j, t_j + dt_c) n [a, b)| / dt_c,

that is W / dt_c chips for a window wholly inside the stroke. At the paper's testbed speed,
0.1 m/s with a 1 mm pitch, dt_c = 10 ms: the paper's 10 ms window holds exactly one chip, and
the windows here are laid from the start of the stroke so that window and chip boundaries
coincide. On the return stroke nothing is cut (model 0).

The direct estimate of eqs. (8)-(9)
-----------------------------------
Eq. (8) with Delta v_c = v gives M_c = F_c dt_c / v = F_c d_saw / v^2, F_c the mean cutting
force. That takes the chip to the full saw speed, i.e. an infinitely heavy arm. With the
plastic impact of eq. (14) the chip only reaches the common velocity after impact, and
F_c dt_c = F_imp = v m_arm M_c / (m_arm + M_c): eqs. (8)-(9) as written measure the reduced
mass of arm and chip, which is smaller than M_c by the factor m_arm / (m_arm + M_c). Both are
reported: the literal value, and the value corrected for the arm (the M_c whose modelled mean
cutting force equals the measured one).
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from impulsekit.analysis import D_SAW, material_label, stroke_profile
from impulsekit.core.errors import (
    ForceDataError,  # noqa: F401  (re-exported)
    InputError,
    UnreachableError,
)
from impulsekit.model import Model, workpiece_inverse_mass
from impulsekit.posture import Policy, PostureSolver

log = logging.getLogger(__name__)

TESTBED_STROKE = {"x0": 0.30, "x1": 0.40, "speed": 0.1, "period": 2.0}
"""Defaults of a stroke: the paper's testbed (section 5.2; ``impulsekit.studies.paper.TESTBED``)."""

WINDOW = 0.010
"""Default integration window, s (the paper's 10 ms)."""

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

MISSING = {"", "nan", "na", "n/a", "null", "none"}
"""Cells read as a missing sample (case-insensitive)."""

GAP_FACTOR = 4.0
"""A spacing between consecutive samples longer than this many median spacings is a gap."""

Z95 = 1.959963984540054  # two-sided 95 % quantile of the standard normal

_TIME_NAMES = {"t", "time", "times", "timestamp", "elapsed", "elapsedtime"}
_FORCE_NAMES = {ax: {f"f{ax}", f"force{ax}", f"{ax}force"} for ax in "xyz"}

LOG_BOUNDS = (math.log(1e-4), math.log(1e4))
"""The effective mass is searched in 1e-4 .. 1e4 kg (ln M_c)."""


# ----------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class ForceRecord:
    """Force samples along time, in SI units.

    Attributes
    ----------
    source : where the samples came from (a file name)
    time : (N,) s, strictly increasing (not necessarily uniform)
    force : (N, k) N, k = 2 (Fx, Fy) or 3 (Fx, Fy, Fz), in the sensor's frame
    axes : names of the force components, ("x", "y"[, "z"])
    columns : the header cell each quantity was read from, {"time": ..., "x": ..., ...}
    units : the unit each quantity was converted from, {"time": "ms", "x": "N", ...}
    dropped_rows : rows of the file skipped because a force cell was missing
    """

    source: str
    time: np.ndarray
    force: np.ndarray
    axes: tuple[str, ...] = ("x", "y")
    columns: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    dropped_rows: tuple[int, ...] = ()

    def __post_init__(self):
        t = np.asarray(self.time, float)
        f = np.asarray(self.force, float)
        if t.ndim != 1 or f.ndim != 2 or f.shape[0] != t.size or f.shape[1] != len(self.axes):
            raise InputError(f"{self.source}: force record: expected time (N,) and force (N, {len(self.axes)}), got {t.shape}, {f.shape}")
        if t.size < 2 or not np.all(np.diff(t) > 0):
            raise InputError(f"{self.source}: force record: expected at least 2 samples at strictly increasing times")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "force", f)

    @property
    def spacing(self) -> np.ndarray:
        return np.diff(self.time)

    def sampling(self) -> dict:
        """Sample spacing statistics, s: median, min, max, and whether it is uniform (within 1 %)."""
        d = self.spacing
        med = float(np.median(d))
        return {"samples": int(self.time.size), "start": float(self.time[0]), "end": float(self.time[-1]), "median_spacing": med,
                "min_spacing": float(d.min()), "max_spacing": float(d.max()), "rate": 1.0 / med,
                "uniform": bool(d.max() - d.min() <= 0.01 * med)}

    def gaps(self, max_gap: float | None = None) -> list[tuple[float, float]]:
        """(t_before, t_after) of every spacing longer than ``max_gap`` s (default
        ``GAP_FACTOR`` median spacings): stretches where the force is not known."""
        d = self.spacing
        limit = GAP_FACTOR * float(np.median(d)) if max_gap is None else float(max_gap)
        idx = np.nonzero(d > limit)[0]
        return [(float(self.time[i]), float(self.time[i + 1])) for i in idx]

    def with_bias_removed(self, bias: Bias) -> ForceRecord:
        return replace(self, force=self.force - bias.value[None, :])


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
    ``time [ms]``, ``t (s)``, ``Fx [N]``, ``Fy_kN``, ``fz/lbf``. The delimiter is the most
    frequent of ``,`` ``;`` and tab in the header (whitespace if none), unless given.

    Parameters
    ----------
    time_column, force_columns
        Which columns hold time and the force components (Fx, Fy[, Fz]): header names
        (case-insensitive, without the unit) or 1-based column numbers. Default: the column
        named t/time/timestamp and those named Fx, Fy and (if present) Fz (or force_x, ...).
    time_unit, force_unit
        Units for columns whose header gives none (``s``, ``ms``, ``us``; ``N``, ``kN``,
        ``lbf``, ...; see ``TIME_UNITS``, ``FORCE_UNITS``). A column without a unit in the
        header or here is an error: nothing is assumed. A unit here that contradicts the
        header is an error too.
    header
        False for a file without a header row: columns are then given by number.

    Missing samples: an empty (or ``nan``/``NA``) force cell drops its row, which is listed
    in ``dropped_rows``; the trapezoid bridges the hole, and holes longer than the gap limit
    invalidate the windows they touch (:meth:`ForceRecord.gaps`). A missing or non-numeric
    time, a non-numeric or infinite force, a row with the wrong number of cells, and time that
    does not strictly increase are errors (:class:`ForceDataError`, naming row and column).
    """
    src = str(path)
    p = Path(path)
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
    delim = delimiter if delimiter is not None else _sniff_delimiter(lines[0][1])

    if header:
        hrow, hline = lines[0]
        cells = _split(hline, delim)
        if all(_as_number(c) is not None for c in cells):
            raise ForceDataError(src, "expected a header naming the columns (e.g. time [s],Fx [N],Fy [N]), got numbers; "
                                 "for a file without a header give --no-header and the columns by number", row=hrow)
        body = lines[1:]
        heads = [(*_split_header_cell(c), c) for c in cells]  # (name, unit or None, raw)
    else:
        hrow = None
        body = lines
        ncol = len(_split(lines[0][1], delim))
        heads = [(f"column {k + 1}", None, f"column {k + 1}") for k in range(ncol)]
    ncol = len(heads)
    label = lambda k: f'{k + 1} "{heads[k][2]}"' if header else f"{k + 1}"  # noqa: E731
    listing = ", ".join(h[2] for h in heads)

    def resolve(ref, what: str) -> int:
        if isinstance(ref, int) or (isinstance(ref, str) and ref.strip().isdigit()):
            k = int(ref) - 1
            if not 0 <= k < ncol:
                raise ForceDataError(src, f"{what}: expected a column number 1..{ncol}, got {ref}", row=hrow)
            return k
        want = _norm(_split_header_cell(str(ref))[0])
        for k, (name, _, raw) in enumerate(heads):
            if want in (_norm(name), _norm(raw)):
                return k
        raise ForceDataError(src, f"{what}: no column named {ref!r} (columns: {listing})", row=hrow)

    def find(names: set[str], what: str, required: bool) -> int | None:
        hits = [k for k, (name, _, _) in enumerate(heads) if _norm(name) in names]
        if len(hits) > 1:
            raise ForceDataError(src, f"{what}: several columns could be it ({', '.join(heads[k][2] for k in hits)}); choose one with an option",
                                 row=hrow)
        if not hits:
            if required:
                if not header:
                    raise ForceDataError(src, f"{what}: a file without a header needs the columns by number (--time-column, --force-columns)")
                option = "--time-column" if what == "time" else "--force-columns"
                raise ForceDataError(src, f"no {what} column (columns: {listing}); name it in the header or give {option}", row=hrow)
            return None
        return hits[0]

    if time_column is not None:
        kt = resolve(time_column, "time column")
    else:
        kt = find(_TIME_NAMES, "time", True)
    if force_columns is not None:
        refs = list(force_columns)
        if len(refs) not in (2, 3):
            raise ForceDataError(src, f"force columns: expected 2 or 3 (Fx, Fy[, Fz]), got {len(refs)}")
        kf = [resolve(r, f"force column {ax}") for r, ax in zip(refs, "xyz")]
    else:
        kf = [find(_FORCE_NAMES[ax], f"force F{ax}", ax != "z") for ax in "xyz"]
        kf = [k for k in kf if k is not None]
    axes = tuple("xyz"[: len(kf)])
    used = [kt, *kf]
    if len(set(used)) != len(used):
        raise ForceDataError(src, f"the same column is used twice (columns {', '.join(str(k + 1) for k in used)})", row=hrow)

    def unit_of(k: int, given: str | None, table: dict[str, float], kind: str, option: str) -> str:
        hu = heads[k][1]
        gu = None
        if given is not None:
            gu = _lookup_unit(given, table)
            if gu is None:
                raise ForceDataError(src, f"{option}: expected a {kind} unit ({', '.join(table)}), got {given!r}")
        if hu is not None:
            u = _lookup_unit(hu, table)
            if u is None:
                raise ForceDataError(src, f"expected a {kind} unit ({', '.join(table)}), got {hu!r}", row=hrow, column=label(k))
            if gu is not None and table[gu] != table[u]:
                raise ForceDataError(src, f"the header gives the unit {u}, {option} says {gu}", row=hrow, column=label(k))
            return u
        if gu is None:
            raise ForceDataError(src, f"no unit: name it in the header (e.g. '{heads[k][0]} [{next(iter(table))}]') or give {option}",
                                 row=hrow, column=label(k))
        return gu

    tu = unit_of(kt, time_unit, TIME_UNITS, "time", "--time-unit")
    fus = [unit_of(k, force_unit, FORCE_UNITS, "force", "--force-unit") for k in kf]

    times: list[float] = []
    forces: list[list[float]] = []
    dropped: list[int] = []
    last_t = -math.inf
    last_row = None
    for row, line in body:
        cells = _split(line, delim)
        if len(cells) != ncol and not (len(cells) > ncol and all(c == "" for c in cells[ncol:])):
            raise ForceDataError(src, f"expected {ncol} cells{' as in the header' if header else ''}, got {len(cells)}", row=row)
        tcell = cells[kt]
        if tcell.lower() in MISSING:
            raise ForceDataError(src, "expected a time, got an empty cell", row=row, column=label(kt))
        tv = _as_number(tcell)
        if tv is None:
            raise ForceDataError(src, f"expected a number, got {tcell!r}", row=row, column=label(kt))
        if not math.isfinite(tv):
            raise ForceDataError(src, f"expected a finite time, got {tcell!r}", row=row, column=label(kt))
        tv *= TIME_UNITS[tu]
        if not tv > last_t:
            raise ForceDataError(
                src, f"expected time to increase strictly, got {tcell} {tu} after {_fmt_time(last_t, tu)} {tu} in row {last_row}",
                row=row, column=label(kt))
        vals = []
        missing = False
        for k, u in zip(kf, fus):
            c = cells[k]
            if c.lower() in MISSING:
                missing = True
                continue
            v = _as_number(c)
            if v is None:
                raise ForceDataError(src, f"expected a number, got {c!r}", row=row, column=label(k))
            if not math.isfinite(v):
                raise ForceDataError(src, f"expected a finite force, got {c!r}", row=row, column=label(k))
            vals.append(v * FORCE_UNITS[u])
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
                             row=hrow if header and not body else None)
    if dropped:
        log.info("%s: %d rows with a missing force cell dropped (first: row %d)", src, len(dropped), dropped[0])
    columns = {"time": heads[kt][2], **{ax: heads[k][2] for ax, k in zip(axes, kf)}}
    units = {"time": tu, **{ax: u for ax, u in zip(axes, fus)}}
    return ForceRecord(src, np.array(times), np.array(forces), axes, columns, units, tuple(dropped))


def _fmt_time(t_s: float, unit: str) -> str:
    return f"{t_s / TIME_UNITS[unit]:.10g}"


def format_forces_csv(record: ForceRecord, comments: list[str] = (), time_unit: str = "s", decimals: int = 4) -> str:
    """A record as CSV text: ``# comments``, a header with units, one row per sample (forces in N)."""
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
    """Write :func:`format_forces_csv` to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(format_forces_csv(record, comments, time_unit, decimals))
    return path


# ----------------------------------------------------------------------------- integration


def cumulative_impulse(time: np.ndarray, force: np.ndarray, at) -> np.ndarray:
    """Integral of the force from ``time[0]`` to each of ``at`` (s), N s.

    The force between samples is the straight line joining them, so this is the trapezoid rule
    over the samples up to the last one before ``at`` plus the partial interval to ``at``,
    where the force is interpolated linearly. It is exact for forces that are piecewise linear
    between samples (and for piecewise-constant forces whose jumps lie midway between two
    samples). ``force`` is (N,) or (N, k); ``at`` must lie within [time[0], time[-1]].
    """
    t = np.asarray(time, float)
    f = np.asarray(force, float)
    a = np.asarray(at, float)
    if np.any(a < t[0] - 1e-9 * max(1.0, abs(t[0]))) or np.any(a > t[-1] + 1e-9 * max(1.0, abs(t[-1]))):
        raise InputError(f"integration limits: expected times within the record {t[0]:g}..{t[-1]:g} s")
    a = np.clip(a, t[0], t[-1])
    dt = np.diff(t)
    seg = 0.5 * (f[1:] + f[:-1]) * (dt if f.ndim == 1 else dt[:, None])
    c = np.concatenate([np.zeros((1,) + f.shape[1:]), np.cumsum(seg, axis=0)])
    k = np.clip(np.searchsorted(t, a, side="right") - 1, 0, t.size - 2)
    h = a - t[k]
    frac = h / (t[k + 1] - t[k])
    if f.ndim == 2:
        h, frac = h[..., None], frac[..., None]
    fa = f[k] + (f[k + 1] - f[k]) * frac
    return c[k] + 0.5 * (f[k] + fa) * h


def window_edges(t_first: float, t_last: float, width: float, anchor: float) -> np.ndarray:
    """Edges ``anchor + k width`` of every whole window inside [t_first, t_last], s."""
    if not (width > 0 and math.isfinite(width)):
        raise InputError(f"window: expected a positive duration in s, got {width}")
    eps = 1e-9
    k0 = math.ceil((t_first - anchor) / width - eps)
    k1 = math.floor((t_last - anchor) / width + eps)
    if k1 - k0 < 1:
        raise InputError(f"window: {width:g} s is longer than the record ({t_last - t_first:g} s)")
    return np.clip(anchor + np.arange(k0, k1 + 1) * width, t_first, t_last)


def window_impulses(time: np.ndarray, force_n: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Impulse in each window [edges[k], edges[k+1]], N s (see :func:`cumulative_impulse`)."""
    return np.diff(cumulative_impulse(time, force_n, edges))


def project(record: ForceRecord, direction) -> tuple[np.ndarray, np.ndarray]:
    """(unit direction (k,), force along it (N,), N). A 2-D direction on a 3-axis record gets n_z = 0."""
    d = np.asarray(direction, float).ravel()
    k = record.force.shape[1]
    if d.size == 2 and k == 3:
        d = np.r_[d, 0.0]
    if d.size == 3 and k == 2:
        if abs(d[2]) > 0:
            raise InputError(f"direction: {record.source} has no Fz, expected a direction with n_z = 0, got {d.tolist()}")
        d = d[:2]
    if d.size != k or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-12:
        raise InputError(f"direction: expected a non-zero vector of {k} components, got {np.asarray(direction).tolist()}")
    d = d / np.linalg.norm(d)
    return d, record.force @ d


# ----------------------------------------------------------------------------- bias


@dataclass(frozen=True)
class Bias:
    """Sensor offset (N, per axis) estimated over ``interval`` (s) as the time-weighted mean.

    ``stderr`` is the standard error of that mean assuming uncorrelated sample noise:
    the samples' standard deviation over sqrt(samples).
    """

    value: np.ndarray
    stderr: np.ndarray
    std: np.ndarray
    interval: tuple[float, float]
    samples: int
    automatic: bool = False

    def along(self, d: np.ndarray) -> tuple[float, float]:
        """(bias, its standard error) along the unit direction d, N."""
        return float(self.value @ d), float(math.sqrt(np.sum((self.stderr * d) ** 2)))


def estimate_bias(record: ForceRecord, interval: tuple[float, float], automatic: bool = False) -> Bias:
    """The sensor offset from a quiet interval [t0, t1] (s) of the record."""
    t0, t1 = (float(v) for v in interval)
    t = record.time
    if not t1 > t0:
        raise InputError(f"quiet interval: expected T0 < T1, got {t0:g}..{t1:g} s")
    if t0 < t[0] - 1e-9 or t1 > t[-1] + 1e-9:
        raise InputError(f"quiet interval: {t0:g}..{t1:g} s is not inside the record {record.source} ({t[0]:g}..{t[-1]:g} s)")
    sel = (t >= t0) & (t <= t1)
    n = int(sel.sum())
    if n < 2:
        raise InputError(f"quiet interval: {t0:g}..{t1:g} s holds {n} samples of {record.source}, expected at least 2")
    c = cumulative_impulse(t, record.force, [t0, t1])
    value = (c[1] - c[0]) / (t1 - t0)
    std = np.std(record.force[sel], axis=0, ddof=1)
    return Bias(value, std / math.sqrt(n), std, (t0, t1), n, automatic)


# ----------------------------------------------------------------------------- strokes


@dataclass(frozen=True)
class Stroke:
    """A periodic horizontal sawing stroke (the paper's testbed: 0.1 m/s, 2 s period).

    The saw cuts from ``x0`` to ``x1`` at height ``height`` (m, the model's base frame) at
    ``speed`` m/s, then returns without cutting; one cycle takes ``period`` s. ``start`` is
    the time (s, the record's clock) at which the first analysed cut begins (None: detect it
    from the force), ``cycles`` the number of strokes analysed (None: every stroke whose
    cut lies wholly inside the record).
    """

    height: float
    x0: float = TESTBED_STROKE["x0"]
    x1: float = TESTBED_STROKE["x1"]
    speed: float = TESTBED_STROKE["speed"]
    period: float = TESTBED_STROKE["period"]
    start: float | None = None
    cycles: int | None = None

    def __post_init__(self):
        for name in ("height", "x0", "x1", "speed", "period"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"stroke: {name}: expected a finite number, got {v!r}")
        if not self.speed > 0:
            raise InputError(f"stroke: speed: expected a positive speed in m/s, got {self.speed:g}")
        if self.x0 == self.x1:
            raise InputError(f"stroke: x: expected X0 != X1, got {self.x0:g}, {self.x1:g}")
        if self.period < self.cut_duration - 1e-12:
            raise InputError(f"stroke: period: expected at least the cutting time {self.cut_duration:g} s "
                             f"({abs(self.x1 - self.x0):g} m at {self.speed:g} m/s), got {self.period:g} s")
        if self.start is not None and not math.isfinite(self.start):
            raise InputError(f"stroke: start: expected a finite time in s, got {self.start}")
        if self.cycles is not None and not (isinstance(self.cycles, int) and self.cycles >= 1):
            raise InputError(f"stroke: cycles: expected a positive whole number, got {self.cycles!r}")

    @property
    def cut_duration(self) -> float:
        return abs(self.x1 - self.x0) / self.speed

    @property
    def sign(self) -> float:
        return 1.0 if self.x1 > self.x0 else -1.0

    def describe(self) -> str:
        return (f"y = {self.height:g} m, x {self.x0:g} -> {self.x1:g} m at {self.speed:g} m/s, period {self.period:g} s")


def detect_stroke_start(time: np.ndarray, force_n: np.ndarray, stroke: Stroke) -> tuple[float, int, dict]:
    """Find the first cutting stroke in a record: (start s, strokes present, diagnostics).

    The phase phi in [time[0], time[0] + period) maximises the mean impulse inside boxes
    [phi + c period, phi + c period + cut time] lying wholly inside the record (a matched
    filter with the stroke's on/off pattern; a constant sensor offset adds the same amount
    to every phase, so the bias need not be known). Each box is then a stroke that is present
    if its mean force exceeds that over its own return part by at least half the largest such
    excess; the start is the first present box, and the strokes counted are the consecutive
    present ones from there.
    """
    t, f = np.asarray(time, float), np.asarray(force_n, float)
    P, Tc = stroke.period, stroke.cut_duration
    span = t[-1] - t[0]
    if span < Tc:
        raise InputError(f"stroke: the record ({span:g} s) is shorter than one cut ({Tc:g} s)")
    if P - Tc < 1e-3 * P:
        raise InputError("stroke: start=auto needs a return stroke (a period longer than the cut) to find the phase; give start=T")
    med = float(np.median(np.diff(t)))
    step = min(med / 4.0, Tc / 400.0)
    phases = t[0] + np.arange(0.0, P, step)
    nbox = int(math.floor(span / P)) + 1
    starts = phases[:, None] + P * np.arange(nbox)[None, :]
    ok = starts + Tc <= t[-1] + 1e-12
    s = np.where(ok, starts, t[0])
    imp = cumulative_impulse(t, f, np.clip(s + Tc, t[0], t[-1])) - cumulative_impulse(t, f, s)
    count = ok.sum(axis=1)
    score = np.where(count > 0, np.where(ok, imp, 0.0).sum(axis=1) / np.maximum(count, 1), -np.inf)
    i = int(np.argmax(score))
    boxes = starts[i][ok[i]]
    cut_mean, ret_mean = [], []
    for b in boxes:
        cut_mean.append(float((cumulative_impulse(t, f, b + Tc) - cumulative_impulse(t, f, b)) / Tc))
        r1 = min(b + P, t[-1])
        ret_mean.append(float((cumulative_impulse(t, f, r1) - cumulative_impulse(t, f, b + Tc)) / (r1 - b - Tc)) if r1 > b + Tc + med else math.nan)
    cut_mean, ret_mean = np.array(cut_mean), np.array(ret_mean)
    global_ret = np.nanmean(ret_mean) if np.isfinite(ret_mean).any() else 0.0
    excess = cut_mean - np.where(np.isfinite(ret_mean), ret_mean, global_ret)
    present = excess > 0.5 * excess.max() if excess.max() > 0 else np.zeros(len(boxes), dtype=bool)
    if not present.any():
        raise InputError(f"stroke: found no cutting stroke in the record (no {Tc:g} s stretch with more force than its return stroke); "
                         "check --direction (a sensor may report the reaction) or give start=T")
    first = int(np.argmax(present))
    n = 0
    while first + n < len(boxes) and present[first + n]:
        n += 1
    diag = {"phase_step": step, "cutting_force": float(np.mean(cut_mean[first:first + n])),
            "return_force": float(np.nanmean(ret_mean[first:first + n])) if np.isfinite(ret_mean[first:first + n]).any() else math.nan,
            "boxes": int(len(boxes)), "present": int(present.sum())}
    return float(boxes[first]), n, diag


# ----------------------------------------------------------------------------- the model side


class StrokeModel:
    """The model's windowed impulse for a stroke, as a function of the effective mass M_c.

    The chips' times, positions and reachability come from :func:`stroke_profile`; their
    postures are solved once (the same :class:`PostureSolver` the profile uses, so the same
    postures), and F_imp(x_j; M_c) is then the generated eq.-(19) function at those postures.
    ``A`` maps chip impulses to window impulses (module docstring).
    """

    def __init__(self, model: Model, stroke: Stroke, edges: np.ndarray, start: float, cycles: int,
                 policy: Policy | str | None = None, d_saw: float = D_SAW, solver: PostureSolver | None = None):
        if not (d_saw > 0 and math.isfinite(d_saw)):
            raise InputError(f"d_saw: expected a positive tooth pitch in m, got {d_saw}")
        self.model, self.stroke = model, stroke
        self.solver = solver or PostureSolver(model, policy)
        self.policy = self.solver.policy
        self.chip_interval = d_saw / stroke.speed  # eq. (9)
        prof = stroke_profile(model, stroke.height, stroke.x0, stroke.x1, speed=stroke.speed, period=stroke.period,
                              workpiece_mass="soft", solver=self.solver, d_saw=d_saw)
        cut = prof.cutting
        tj, xj = prof.time[cut], prof.position[cut]
        width = np.minimum(self.chip_interval, stroke.cut_duration - tj)
        keep = width > 1e-9 * self.chip_interval  # the stroke's end point starts no chip
        if not np.all(prof.reachable[cut]):
            bad = xj[~prof.reachable[cut]]
            raise UnreachableError(f"stroke {stroke.describe()}: x = {bad.min():g}..{bad.max():g} m is not reachable by {model.name} "
                                   f"under policy {self.policy.name}")
        self.chip_time, self.chip_x, self.chip_width = tj[keep], xj[keep], width[keep]
        ik = self.solver.solve(np.c_[self.chip_x, np.full(self.chip_x.size, stroke.height)])
        self.q = ik.q
        self.direction = (stroke.sign, 0.0) if model.task_dim == 2 else (stroke.sign, 0.0, 0.0)
        a, b = edges[:-1], edges[1:]
        A = np.zeros((a.size, self.chip_time.size))
        for c in range(cycles):
            s = start + c * stroke.period + self.chip_time
            e = s + self.chip_width
            A += np.clip(np.minimum(e[None, :], b[:, None]) - np.maximum(s[None, :], a[:, None]), 0.0, None)
        self.cut_fraction = A.sum(axis=1) / (b - a)  # the part of each window the saw is cutting
        self.A = A / self.chip_interval
        self._cache: dict[float, np.ndarray] = {}

    def chip_impulses(self, mass: float | str) -> np.ndarray:
        """F_imp of every chip (eq. 19), N s, for a workpiece effective mass in kg."""
        key = 1.0 / workpiece_inverse_mass(mass) if workpiece_inverse_mass(mass) > 0 else math.inf
        if key not in self._cache:
            self._cache[key] = np.asarray(self.model.impulse(self.q, self.direction, speed=self.stroke.speed, workpiece_mass=key), float)
        return self._cache[key]

    def windows(self, mass: float | str) -> np.ndarray:
        """The model's impulse in every window, N s."""
        return self.A @ self.chip_impulses(mass)

    def windows_log(self, theta: float) -> np.ndarray:
        return self.windows(math.exp(theta))

    def jacobian_log(self, theta: float, h: float = 1e-5) -> np.ndarray:
        """d windows / d ln M_c by central differences, N s."""
        return (self.windows_log(theta + h) - self.windows_log(theta - h)) / (2 * h)

    def arm_effective_mass(self) -> np.ndarray:
        """The arm's effective mass along the stroke at each chip, kg."""
        return np.asarray(self.model.effective_mass(self.q, self.direction), float)


# ----------------------------------------------------------------------------- identification


@dataclass(frozen=True)
class MassEstimate:
    """An effective-mass estimate, kg: value, standard uncertainty, 95 % interval."""

    method: str
    mass: float
    std: float
    interval: tuple[float, float]
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"method": self.method, "mass": self.mass, "std": self.std, "interval95": list(self.interval), **self.details}


def _fit_log_mass(sm: StrokeModel, rows: np.ndarray, measured: np.ndarray, theta0: float) -> tuple[float, dict]:
    """Gauss-Newton on theta = ln M_c for sum_k (measured_k - model_k(theta))^2 over ``rows``."""
    lo, hi = LOG_BOUNDS
    theta = min(max(theta0, lo), hi)
    y = measured[rows]
    r = y - sm.windows_log(theta)[rows]
    ssr = float(r @ r)
    it = 0
    while it < 60:
        it += 1
        J = sm.jacobian_log(theta)[rows]
        jj = float(J @ J)
        if jj <= 0:
            break
        step = float(J @ r) / jj
        lam = 1.0
        while True:
            cand = min(max(theta + lam * step, lo), hi)
            rc = y - sm.windows_log(cand)[rows]
            sc = float(rc @ rc)
            if sc <= ssr or lam < 1e-6:
                break
            lam *= 0.5
        moved = abs(cand - theta)
        if sc <= ssr:
            theta, r, ssr = cand, rc, sc
        if moved < 1e-10 or lam < 1e-6:
            break
    J = sm.jacobian_log(theta)[rows]
    return theta, {"iterations": it, "ssr": ssr, "jacobian": J, "residuals": r,
                   "at_bound": bool(theta <= lo + 1e-9 or theta >= hi - 1e-9)}


def _chi2_quantile(dof: int, z: float) -> float:
    """Quantile of the chi-square distribution at the normal quantile z (Wilson-Hilferty)."""
    a = 2.0 / (9.0 * dof)
    return dof * (1.0 - a + z * math.sqrt(a)) ** 3


def _interval(theta: float, sigma: float) -> tuple[float, float]:
    return (math.exp(theta - Z95 * sigma), math.exp(theta + Z95 * sigma)) if math.isfinite(sigma) else (0.0, math.inf)


def _solve_log_mass(fun, target: float, theta0: float) -> float:
    """theta with fun(theta) = target for an increasing fun (secant-safeguarded bisection in LOG_BOUNDS)."""
    lo, hi = LOG_BOUNDS
    flo, fhi = fun(lo) - target, fun(hi) - target
    if flo >= 0:
        return lo
    if fhi <= 0:
        return hi
    th = min(max(theta0, lo), hi)
    for _ in range(200):
        v = fun(th) - target
        if abs(v) <= 1e-14 * max(abs(target), 1e-300):
            break
        if v > 0:
            hi, fhi = th, v
        else:
            lo, flo = th, v
        nxt = lo - flo * (hi - lo) / (fhi - flo)
        th = nxt if lo < nxt < hi and abs(nxt - th) > 1e-15 else 0.5 * (lo + hi)
        if hi - lo < 1e-13:
            break
    return th


# ----------------------------------------------------------------------------- analysis


@dataclass
class ExperimentResult:
    """Everything :func:`analyse_experiment` found; ``to_dict`` for JSON.

    Window arrays (K,) share ``edges`` (K+1,), s: ``measured`` (N s, bias removed, NaN where a
    gap makes the window unknown), ``model`` at the identified mass, ``model_nominal`` at
    ``nominal_mass`` (or None), ``cut_fraction`` the part of the window the saw cuts,
    ``analysed`` windows inside the analysed strokes, ``fit`` the windows used for fitting
    (analysed, valid, cutting).
    """

    model: str
    policy: Policy
    record: ForceRecord
    stroke: Stroke
    start_detected: bool
    direction: np.ndarray
    window: float
    d_saw: float
    chip_interval: float
    bias: Bias | None
    gaps: list
    max_gap: float
    edges: np.ndarray
    measured: np.ndarray
    cut_fraction: np.ndarray
    analysed: np.ndarray
    fit: np.ndarray
    stroke_index: np.ndarray
    model_windows: np.ndarray
    model_nominal: np.ndarray | None
    nominal_mass: float | str | None
    least_squares: MassEstimate
    per_stroke: list
    direct: MassEstimate | None
    direct_corrected: MassEstimate | None
    mean_cutting_force: dict | None
    arm_effective_mass: dict
    comparison: dict
    detection: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    @property
    def chips_per_window(self) -> float:
        return self.window / self.chip_interval

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.edges[:-1] + self.edges[1:])

    def to_dict(self) -> dict:
        rec = self.record
        b = self.bias
        out = {
            "model": self.model,
            "posture_policy": self.policy.name,
            "forces": {"file": rec.source, "columns": rec.columns, "units": rec.units, "sampling": rec.sampling(),
                       "dropped_rows": len(rec.dropped_rows), "first_dropped_rows": list(rec.dropped_rows[:10]),
                       "gaps": [list(g) for g in self.gaps], "max_gap": self.max_gap},
            "direction": self.direction.tolist(),
            "bias": None if b is None else {"value": b.value.tolist(), "stderr": b.stderr.tolist(), "std": b.std.tolist(),
                                            "interval": list(b.interval), "samples": b.samples, "automatic": b.automatic,
                                            "along_direction": b.along(self.direction)[0]},
            "stroke": {"height": self.stroke.height, "x0": self.stroke.x0, "x1": self.stroke.x1, "speed": self.stroke.speed,
                       "period": self.stroke.period, "start": self.stroke.start, "start_detected": self.start_detected,
                       "cycles": self.stroke.cycles, "cut_duration": self.stroke.cut_duration},
            "detection": self.detection,
            "d_saw": self.d_saw,
            "chip_interval": self.chip_interval,
            "window": {"width": self.window, "chips_per_window": self.chips_per_window, "windows": int(self.measured.size),
                       "analysed": int(self.analysed.sum()), "fit": int(self.fit.sum()),
                       "invalid": int((self.analysed & ~np.isfinite(self.measured)).sum()),
                       "method": "trapezoid over the samples in each window, force interpolated linearly at the window edges; "
                                 "windows laid from the start of the first stroke"},
            "effective_mass": {
                "least_squares": self.least_squares.to_dict(),
                "per_stroke": self.per_stroke,
                "direct_eq8_9": None if self.direct is None else self.direct.to_dict(),
                "direct_arm_corrected": None if self.direct_corrected is None else self.direct_corrected.to_dict(),
            },
            "mean_cutting_force": self.mean_cutting_force,
            "arm_effective_mass": self.arm_effective_mass,
            "nominal_mass": None if self.nominal_mass is None else _mass_value(self.nominal_mass),
            "comparison": self.comparison,
            "warnings": list(self.warnings),
        }
        return out

    def to_csv(self, path) -> Path:
        """One row per window: start, end, measured, model (identified, nominal), cut fraction, flags."""
        path = Path(path)
        lines = [f"# impulse per {self.window * 1e3:g} ms window along {self.direction.tolist()} from {self.record.source}; "
                 f"model {self.model}, policy {self.policy.name}, stroke {self.stroke.describe()}, start {self.stroke.start:.6f} s; "
                 f"identified M_c = {self.least_squares.mass:.6g} kg",
                 "start_s,end_s,measured_Ns,model_Ns,model_nominal_Ns,cut_fraction,analysed,fit"]
        nom = self.model_nominal if self.model_nominal is not None else np.full(self.measured.size, np.nan)
        for k in range(self.measured.size):
            cells = [f"{self.edges[k]:.6f}", f"{self.edges[k + 1]:.6f}", _num(self.measured[k]), _num(self.model_windows[k]),
                     _num(nom[k]), f"{self.cut_fraction[k]:.6g}", str(int(self.analysed[k])), str(int(self.fit[k]))]
            lines.append(",".join(cells))
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("\n".join(lines) + "\n")
        return path


def _num(v: float) -> str:
    return "" if not np.isfinite(v) else repr(float(v))


def _mass_value(m: float | str) -> float:
    inv = workpiece_inverse_mass(m)
    return math.inf if inv == 0 else 1.0 / inv


def _compare(measured: np.ndarray, model: np.ndarray, rows: np.ndarray) -> dict:
    y, m = measured[rows], model[rows]
    r = y - m
    mean = float(np.mean(y))
    rms = float(np.sqrt(np.mean(r**2)))
    return {"windows": int(rows.sum()), "rms_error": rms, "relative_rms_error": rms / mean if mean else math.nan,
            "max_abs_error": float(np.max(np.abs(r))), "mean_measured": mean, "mean_model": float(np.mean(m)),
            "mean_ratio_model_over_measured": float(np.sum(m) / np.sum(y)) if np.sum(y) else math.nan}


def analyse_experiment(
    model: Model,
    record: ForceRecord,
    stroke: Stroke,
    *,
    window: float = WINDOW,
    direction=None,
    quiet: str | tuple[float, float] | None = "auto",
    max_gap: float | None = None,
    nominal_mass: float | str | None = None,
    policy: Policy | str | None = None,
    d_saw: float = D_SAW,
    solver: PostureSolver | None = None,
) -> ExperimentResult:
    """Measured impulse profile, the model's beside it, and the identified effective mass.

    Parameters
    ----------
    model : a planar model whose contact point saws (the testbed of Table 2)
    record : the measured forces (:func:`read_forces`), sensor frame
    stroke : the sawing stroke; ``start=None`` detects it (:func:`detect_stroke_start`)
    window : integration window, s (default 10 ms)
    direction : the cutting direction in the sensor's frame, along which the force is
        integrated (default: the stroke's direction, +x for x1 > x0). Reverse it if the
        sensor reports the reaction on itself rather than the force on the workpiece.
    quiet : the sensor offset: ``"auto"`` estimates it over the record before the first cut
        (ending 2 windows / chip intervals before it, at least 0.1 s long), ``(t0, t1)`` over
        that interval (s), ``None`` applies no correction
    max_gap : a spacing between samples longer than this (s) is a gap; windows touching one
        are left out (default ``GAP_FACTOR`` median spacings)
    nominal_mass : an effective mass (kg, ``"soft"``, ``"hard"``) to compare with, e.g. the paper's
    policy : posture policy of the model (default straight_wrist)
    d_saw : tooth pitch, m (the paper's 1 mm)

    Least squares: theta = ln M_c minimises sum_k (measured_k - model_k)^2 over the windows in
    which the saw cuts (Gauss-Newton, derivative by central differences of the model). Its
    standard uncertainty combines the residual scatter, s^2 / (J^T J) with
    s^2 = SSR / (n - 1), and the bias's standard error carried through the fit (a bias error
    shifts every window by W delta_b: delta_theta = W delta_b sum J / J^T J). It assumes
    independent window errors; checked over seeded synthetic data (z-scores with standard
    deviation 0.9-1.0 for windows of 1, 1.5 and 2 chip intervals). For windows shorter than a
    chip interval the force ripple inside a chip counts as noise and the uncertainty is
    conservative (about 3 times too large at 0.7 chip intervals). It does not include errors
    of the model itself (posture policy, link parameters, stroke geometry or speed); the
    per-stroke fits and their chi^2 are the check on those. The stroke start is detected
    (or given) and held fixed.
    """
    if not model.planar:
        raise InputError(f"{model.name}: experiments compare with stroke profiles, which are for planar models")
    warnings: list[str] = []
    if not (window > 0 and math.isfinite(window)):
        raise InputError(f"window: expected a positive duration in s, got {window}")
    if window > stroke.period:
        raise InputError(f"window: {window:g} s is longer than the sawing period {stroke.period:g} s (10 ms is 10ms or 0.01)")
    dt_c = d_saw / stroke.speed
    if window < dt_c * (1 - 1e-9):
        warnings.append(f"the window ({window * 1e3:g} ms) is shorter than the chip interval ({dt_c * 1e3:g} ms): the measured profile "
                        "resolves the force within a chip, which the impulse model does not describe")
    elif abs(window / dt_c - round(window / dt_c)) > 1e-6:
        warnings.append(f"the window ({window * 1e3:g} ms) is not a whole number of chip intervals ({dt_c * 1e3:g} ms): "
                        "the windows see the force ripple of partial chips (more scatter, no bias)")
    if direction is None:
        direction = (stroke.sign, 0.0)
    d, _ = project(record, direction)
    t = record.time
    med = float(np.median(record.spacing))
    gap_limit = GAP_FACTOR * med if max_gap is None else float(max_gap)
    if not gap_limit > 0:
        raise InputError(f"max gap: expected a positive duration in s, got {max_gap}")
    gaps = record.gaps(gap_limit)

    # 1. the sensor offset: an explicit interval first (then detection sees clean data);
    #    "auto" needs the stroke start, and detection does not depend on the offset
    bias = None
    if isinstance(quiet, (tuple, list)):
        bias = estimate_bias(record, tuple(quiet))
    elif quiet not in ("auto", None, "none"):
        raise InputError(f"quiet: expected 'auto', None or an interval (t0, t1) in s, got {quiet!r}")
    fn = (record.force - (bias.value if bias is not None else 0.0)) @ d

    # 2. the stroke start and the strokes analysed
    detection: dict = {}
    if stroke.start is None:
        start, present, detection = detect_stroke_start(t, fn, stroke)
        cycles = present if stroke.cycles is None else min(stroke.cycles, present)
        if stroke.cycles is not None and stroke.cycles > present:
            warnings.append(f"{stroke.cycles} strokes requested, {present} found in the record")
        detected = True
    else:
        start = float(stroke.start)
        if not (t[0] - 1e-9 <= start < t[-1]):
            raise InputError(f"stroke: start: {start:g} s is not inside the record ({t[0]:g}..{t[-1]:g} s)")
        whole = int(math.floor((t[-1] - start - stroke.cut_duration) / stroke.period + 1e-9)) + 1
        if whole < 1:
            raise InputError(f"stroke: no whole cut ({stroke.cut_duration:g} s) between start {start:g} s and the end of the record {t[-1]:g} s")
        cycles = whole if stroke.cycles is None else stroke.cycles
        if cycles > whole:
            warnings.append(f"{cycles} strokes requested, the record holds {whole} whole cuts after {start:g} s")
            cycles = whole
        detected = False
    stroke = replace(stroke, start=start, cycles=cycles)

    if quiet == "auto":
        margin = 2.0 * max(window, dt_c)
        q1 = start - margin
        if q1 - t[0] < 0.1 or int(np.sum(t <= q1)) < 10:
            raise InputError(f"quiet: the record has {max(q1 - t[0], 0):.3g} s before the first cut at {start:g} s (less {margin:g} s margin), "
                             "too little to estimate the sensor offset; give --quiet T0:T1 (a stretch without cutting) or --quiet none")
        bias = estimate_bias(record, (float(t[0]), q1), automatic=True)
        fn = (record.force - bias.value) @ d
    if bias is not None:
        log.info("%s: bias %s N +- %s N from %.4g..%.4g s (%d samples)", record.source, np.round(bias.value, 4).tolist(),
                 np.round(bias.stderr, 4).tolist(), *bias.interval, bias.samples)
    bias_n, bias_n_err = bias.along(d) if bias is not None else (0.0, 0.0)

    # 3. measured windows, laid from the start of the first stroke over the whole record
    edges = window_edges(float(t[0]), float(t[-1]), window, start)
    measured = window_impulses(t, fn, edges)
    a, b = edges[:-1], edges[1:]
    valid = np.ones(a.size, dtype=bool)
    for g0, g1 in gaps:
        valid &= ~((a < g1) & (b > g0))
    measured = np.where(valid, measured, np.nan)
    end = start + cycles * stroke.period
    analysed = (a >= start - 1e-9) & (b <= end + 1e-9)
    stroke_index = np.where(analysed, np.floor((a - start) / stroke.period + 1e-9), -1).astype(int)

    # 4. the model
    sm = StrokeModel(model, stroke, edges, start, cycles, policy=policy, d_saw=d_saw, solver=solver)
    fit = analysed & valid & (sm.cut_fraction > 1e-9)
    if fit.sum() < 2:
        raise InputError(f"{record.source}: fewer than 2 windows with cutting and data to fit (gaps: {len(gaps)})")
    full = analysed & valid & (sm.cut_fraction > 1 - 1e-9)
    ret = analysed & valid & (sm.cut_fraction <= 1e-9)
    if np.any(analysed & ~valid):
        warnings.append(f"{int(np.sum(analysed & ~valid))} analysed windows touch a gap in the data (> {gap_limit * 1e3:.3g} ms) and are left out")

    # 5. direct estimate, eqs. (8)-(9): F_c = mean force over the windows wholly inside a cut
    direct = corrected = None
    fc_info = None
    v = stroke.speed
    if full.sum() >= 2:
        fwin = measured[full] / (b[full] - a[full])
        fc = float(np.mean(fwin))
        fc_scatter = float(np.std(fwin, ddof=1) / math.sqrt(fwin.size))
        fc_err = math.hypot(fc_scatter, bias_n_err)
        fc_info = {"value": fc, "std": fc_err, "std_scatter": fc_scatter, "std_bias": bias_n_err, "windows": int(full.sum())}
        if not fc > 3 * fc_err:
            # a reversed signal with a 50 % duty cycle looks like a shifted normal one to the
            # (offset-blind) detection; only the offset-corrected level tells them apart
            raise InputError(f"{record.source}: the mean cutting force along the direction {d.tolist()} is {fc:.3g} +- {fc_err:.2g} N over "
                             f"the cuts from {start:.4g} s, not clearly positive; is the direction reversed (a sensor may report "
                             "the reaction on itself), or the stroke start or the offset wrong?")
        if bias is not None:
            # the offset must hold still over the quiet interval: a level that moves by a good
            # part of the cutting force means cutting inside it (a wrong start or interval, or a
            # reversed direction, which makes the return stroke look like the cut to the
            # offset-blind detection when cut and return take equally long)
            q = np.linspace(*bias.interval, 5)
            lv = np.diff(cumulative_impulse(t, fn, q)) / np.diff(q)
            if float(lv.max() - lv.min()) > 0.1 * fc:
                raise InputError(f"{record.source}: the quiet interval {bias.interval[0]:.4g}..{bias.interval[1]:.4g} s is not quiet: its level "
                                 f"along {d.tolist()} moves by {lv.max() - lv.min():.3g} N (quarters: {', '.join(f'{x:.3g}' for x in lv)} N), "
                                 f"against a cutting force of {fc:.3g} N; is the direction reversed (a sensor may report the reaction "
                                 "on itself), or the stroke start or --quiet wrong?")
        if ret.any() and bias is not None:
            f_ret = float(np.mean(measured[ret] / (b[ret] - a[ret])))
            if abs(f_ret) > 0.2 * fc:
                warnings.append(f"the return strokes carry a mean force of {f_ret:.3g} N along the direction ({f_ret / fc:.0%} of the cutting "
                                "force); the model has none there (friction on the return stroke? a wrong start or offset?)")
        m_lit = fc * dt_c / v  # eq. (8) with Delta v_c = v and eq. (9)
        s_lit = fc_err * dt_c / v
        direct = MassEstimate("eqs. (8)-(9): M_c = F_c dt_c / v", m_lit, s_lit, (max(m_lit - Z95 * s_lit, 0.0), m_lit + Z95 * s_lit),
                              {"note": "takes the chip to the full saw speed (an infinitely heavy arm): estimates the reduced mass of arm and chip"})
        # corrected for the arm: the M_c whose modelled mean cutting force is the measured one
        wfull = (b[full] - a[full])

        def fmodel(th: float) -> float:
            return float(np.mean(sm.windows_log(th)[full] / wfull))

        th_c = _solve_log_mass(fmodel, fc, math.log(m_lit))
        slope = (fmodel(th_c + 1e-5) - fmodel(th_c - 1e-5)) / 2e-5
        s_th = fc_err / slope if slope > 0 else math.inf
        at_bound = th_c <= LOG_BOUNDS[0] + 1e-9 or th_c >= LOG_BOUNDS[1] - 1e-9
        corrected = MassEstimate("eqs. (8)-(9) with the arm's finite effective mass (eq. 14)", math.exp(th_c), math.exp(th_c) * s_th,
                                 _interval(th_c, s_th), {"at_bound": at_bound})
        theta0 = th_c
    else:
        warnings.append("no window lies wholly inside a cut: no direct estimate")
        theta0 = math.log(0.5)

    # 6. least squares over the cutting windows
    y = np.where(fit, measured, 0.0)
    theta, info = _fit_log_mass(sm, fit, y, theta0)
    J = info["jacobian"]
    n = int(fit.sum())
    jj = float(J @ J)
    s2 = info["ssr"] / max(n - 1, 1)
    s_noise = math.sqrt(s2 / jj) if jj > 0 else math.inf
    s_bias = abs(bias_n_err * float(np.sum(J * (b[fit] - a[fit])))) / jj if jj > 0 else math.inf
    s_th = math.hypot(s_noise, s_bias)
    mhat = math.exp(theta)
    if info["at_bound"]:
        warnings.append(f"the least-squares effective mass ran to the search bound ({mhat:.3g} kg): the measured impulse "
                        f"{'exceeds what the arm can deliver against a rigid wall' if theta > 0 else 'is too small for the model'}")
    ls = MassEstimate("least squares over the cutting windows", mhat, mhat * s_th, _interval(theta, s_th),
                      {"windows": n, "iterations": info["iterations"], "std_residuals": mhat * s_noise, "std_bias": mhat * s_bias,
                       "residual_rms": math.sqrt(info["ssr"] / n), "at_bound": info["at_bound"]})

    # per-stroke fits: a consistency check (strokes should agree within their uncertainties)
    per = []
    for c in range(cycles):
        rows = fit & (stroke_index == c)
        if rows.sum() < 3:
            continue
        th_c, inf_c = _fit_log_mass(sm, rows, y, theta)
        Jc = inf_c["jacobian"]
        jjc = float(Jc @ Jc)
        sn = math.sqrt(inf_c["ssr"] / max(rows.sum() - 1, 1) / jjc) if jjc > 0 else math.inf
        sb = abs(bias_n_err * float(np.sum(Jc * (b[rows] - a[rows])))) / jjc if jjc > 0 else math.inf
        per.append({"stroke": c + 1, "start": start + c * stroke.period, "windows": int(rows.sum()), "mass": math.exp(th_c),
                    "std": math.exp(th_c) * math.hypot(sn, sb), "std_residuals": math.exp(th_c) * sn})
    if len(per) >= 2:
        # the bias error is common to all strokes: the strokes are compared by their residual part
        k = len(per) - 1
        chi2 = sum(((p["mass"] - mhat) / (p["std_residuals"] or math.inf)) ** 2 for p in per)
        limit = _chi2_quantile(k, 3.090232306167813)  # 99.9 %
        ls.details["per_stroke_chi2"] = chi2
        ls.details["per_stroke_dof"] = k
        if chi2 > limit:
            warnings.append(f"the strokes disagree more than their noise allows (chi^2 = {chi2:.3g} for {k} dof, 99.9 % limit {limit:.3g}): "
                            "model mismatch or conditions changing between strokes")

    # 7. comparison
    mwin = sm.windows(mhat)
    nominal = None
    comparison = {"identified": _compare(measured, mwin, fit)}
    if nominal_mass is not None:
        nominal = sm.windows(nominal_mass)
        comparison["nominal"] = _compare(measured, nominal, fit) | {"mass": _mass_value(nominal_mass)}
    if ret.any():
        comparison["return_stroke_rms"] = float(np.sqrt(np.mean(measured[ret] ** 2)))
    meff = sm.arm_effective_mass()
    arm = {"min": float(meff.min()), "mean": float(meff.mean()), "max": float(meff.max()), "direction": list(sm.direction)}
    for w in warnings:
        log.warning("%s: %s", record.source, w)
    return ExperimentResult(
        model.name, sm.policy, record, stroke, detected, d, float(window), float(d_saw), dt_c, bias, gaps, gap_limit, edges, measured,
        sm.cut_fraction, analysed, fit, stroke_index, mwin, nominal, nominal_mass, ls, per, direct, corrected, fc_info, arm, comparison,
        detection, warnings,
    )


def title(result: ExperimentResult) -> str:
    """A one-line description: model, workpiece, height, policy."""
    wp = material_label(result.nominal_mass) if result.nominal_mass is not None else "workpiece of unknown effective mass"
    return f"{result.model}: {wp}, stroke at y = {result.stroke.height:g} m, posture policy {result.policy.name}"


# ----------------------------------------------------------------------------- synthetic data


@dataclass(frozen=True)
class SensorModel:
    """What the synthetic sensor adds to the simulated force (defaults: a small 6-axis F/T
    sensor in a rig with motor drives nearby).

    rate : samples per second; each sample is the mean force over the preceding sample
        period (an integrating, i.e. anti-aliased, acquisition)
    bias : constant offset per axis, N (preload, gripper and workpiece weight)
    noise : white Gaussian noise per axis, N rms
    hum : amplitude of mains pickup per axis, N, at ``hum_frequency`` Hz
    resolution : quantisation step, N
    """

    rate: float = 1000.0
    bias: tuple[float, ...] = (0.8, -3.2)
    noise: tuple[float, ...] = (0.1, 0.1)
    hum: tuple[float, ...] = (0.03, 0.03)
    hum_frequency: float = 50.0
    resolution: float = 0.01


def synthesize_forces(
    model: Model,
    stroke: Stroke,
    workpiece_mass: float | str,
    duration: float,
    *,
    sensor: SensorModel = SensorModel(),
    chip_variability: float = 0.05,
    feed_force: float = 2.0,
    policy: Policy | str | None = None,
    d_saw: float = D_SAW,
    seed: int = 0,
    source: str = "synthetic",
) -> ForceRecord:
    """Simulated sensor data of a sawing experiment (not a measurement).

    The cutting force along the stroke is the model's: chip j of every stroke delivers
    F_imp(x_j) (:func:`stroke_profile` at ``workpiece_mass``) times a factor 1 + eps_j,
    eps_j ~ N(0, ``chip_variability``^2) (chips are not all alike), as a half-sine pulse over
    its interval [t_j, t_j + dt_c). The saw presses down with ``feed_force`` N during each cut
    (an assumption: the frictionless model says nothing about it), so the sensor's y axis sees
    -feed_force. Nothing acts on the return stroke. The sensor then averages over each
    sample period, adds ``sensor.bias``, noise and hum, and quantises. The strokes begin at
    ``stroke.start`` (default 0.5 s) and repeat until ``duration``.
    """
    start = 0.5 if stroke.start is None else float(stroke.start)
    rng = np.random.default_rng(seed)
    solver = PostureSolver(model, policy)
    prof = stroke_profile(model, stroke.height, stroke.x0, stroke.x1, speed=stroke.speed, period=stroke.period,
                          workpiece_mass=workpiece_mass, solver=solver, d_saw=d_saw)
    cut = prof.cutting
    if not np.all(prof.reachable[cut]):
        raise UnreachableError(f"stroke {stroke.describe()} is not wholly reachable by {model.name} under policy {solver.policy.name}")
    dt_c = d_saw / stroke.speed
    tj, fj = prof.time[cut], prof.impulse[cut]
    wj = np.minimum(dt_c, stroke.cut_duration - tj)
    keep = wj > 1e-9 * dt_c
    tj, fj, wj = tj[keep], fj[keep], wj[keep]
    n_cyc = int(math.ceil((duration - start) / stroke.period)) if duration > start else 0
    if stroke.cycles is not None:
        n_cyc = min(n_cyc, stroke.cycles)
    h = 1.0 / sensor.rate
    n = int(math.floor(duration * sensor.rate + 1e-9)) + 1
    t = np.arange(n) * h
    s = (start + stroke.period * np.arange(n_cyc)[:, None] + tj[None, :]).ravel()
    w = np.tile(wj, n_cyc)
    J = (np.tile(fj, n_cyc) * (1.0 + chip_variability * rng.standard_normal(s.size)))

    def pulses(at: np.ndarray) -> np.ndarray:
        # cumulative impulse of half-sine pulses: J (1 - cos(pi u)) / 2 on u = (t - s) / w in [0, 1]
        u = np.clip((at[:, None] - s[None, :]) / w[None, :], 0.0, 1.0)
        return (J[None, :] * 0.5 * (1.0 - np.cos(math.pi * u))).sum(axis=1)

    def feed(at: np.ndarray) -> np.ndarray:
        c0 = start + stroke.period * np.arange(n_cyc)
        return -feed_force * np.clip(at[:, None] - c0[None, :], 0.0, stroke.cut_duration).sum(axis=1)

    fx = np.zeros(n)
    fy = np.zeros(n)
    for lo in range(0, n, 2048):  # bounded memory: samples x chips per block
        tt = t[lo:lo + 2048]
        fx[lo:lo + 2048] = (pulses(tt) - pulses(tt - h)) / h
        fy[lo:lo + 2048] = (feed(tt) - feed(tt - h)) / h
    clean = np.c_[stroke.sign * fx, fy]
    k = clean.shape[1]
    bias = np.resize(np.asarray(sensor.bias, float), k)
    noise = np.resize(np.asarray(sensor.noise, float), k)
    hum = np.resize(np.asarray(sensor.hum, float), k)
    phase = rng.uniform(0.0, 2 * math.pi, k)
    out = clean + bias[None, :] + noise[None, :] * rng.standard_normal((n, k)) \
        + hum[None, :] * np.sin(2 * math.pi * sensor.hum_frequency * t[:, None] + phase[None, :])
    if sensor.resolution > 0:
        out = np.round(out / sensor.resolution) * sensor.resolution
    return ForceRecord(source, t, out, ("x", "y"), {"time": "time [s]", "x": "Fx [N]", "y": "Fy [N]"}, {"time": "s", "x": "N", "y": "N"})
