"""The scaling benchmark's arithmetic and text: growth exponents, targets, the table, the plot.

Pure functions of the rows that bench/bench_scaling.py measures (one dict per joint count, as
stored in bench/scaling_rows.json), so that they can be tested on synthetic rows without
deriving anything. A row holds one entry per stage, each with a ``status``:

    {"n": 7, "derive": {"status": "ok", "derive_s": 3.4, "wall_s": 5.0, "rss_mb": 310, "model_mb": 5.0, "c_lines": 46000},
     "direct": {"status": "ok", "ours_instr": 2835, "direct_instr": 2528, ...},
     "make": {"status": "ok", "make_s": 33.9},
     "ctime": {"status": "ok", "best_ns": {"ours": 470, "direct": 424, "pin": 1696}, ...}}

A stage that ran out of time is ``{"status": "timeout", "limit_s": S}`` and is shown as "> S s";
one that was not run is ``{"status": "skipped", "reason": ...}`` ("-"); a failure is
``{"status": "error", "message": ...}`` ("error").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# (key, label, stage, field, unit) of every quantity measured per row
QUANTITIES = [
    ("derive_s", "derive s (in process)", "derive", "derive_s", "s"),
    ("rss_mb", "derive peak RSS MB", "derive", "rss_mb", "MB"),
    ("model_mb", "model MB", "derive", "model_mb", "MB"),
    ("c_lines", "C lines", "derive", "c_lines", "lines"),
    ("make_s", "`make -j2` of the C package s", "make", "make_s", "s"),
    ("ours_instr", "impulse instructions, ours", "direct", "ours_instr", ""),
    ("direct_instr", "impulse instructions, direct SX (CRBA)", "direct", "direct_instr", ""),
    ("direct_sum_instr", "impulse instructions, direct SX (sum over bodies)", "direct", "direct_sum_instr", ""),
    ("ours_ns", "C ns per impulse, ours", "ctime", "ours", "ns"),
    ("direct_ns", "C ns per impulse, direct SX (CRBA)", "ctime", "direct", "ns"),
    ("direct_sum_ns", "C ns per impulse, direct SX (sum over bodies)", "ctime", "direct_sum", "ns"),
    ("pin_ns", "C ns per impulse, Pinocchio C++", "ctime", "pin", "ns"),
]
STAGE_OF = {key: (stage, fld) for key, _, stage, fld, _ in QUANTITIES}
LABEL_OF = {key: label for key, label, *_ in QUANTITIES}
FIT_RANGES = ((6, 12), (6, 20))


def value(row: dict, key: str) -> float | None:
    """The measured number ``key`` (a QUANTITIES key) of one row, or None when not measured."""
    stage, fld = STAGE_OF[key]
    st = row.get(stage) or {}
    if st.get("status") != "ok":
        return None
    v = st.get("best_ns", {}).get(fld) if stage == "ctime" else st.get(fld)
    return None if v is None else float(v)


def cell(row: dict, key: str) -> str:
    """The table text of one quantity: the number, "> S s" past the time limit, "-" not run."""
    stage, _ = STAGE_OF[key]
    st = row.get(stage) or {}
    status = st.get("status")
    if status == "timeout":
        return f"> {st['limit_s']:g} s"
    if status == "memory":
        return f"> {st['limit_mb']:g} MB"
    if status == "error":
        return "error"
    v = value(row, key)
    return "-" if v is None else number(v)


def number(v: float) -> str:
    """Three significant figures (at least), ten thousands as k and millions as M (8.00, 16.6, 2,035, 10.8k, 1.48M)."""
    if v >= 1e6:
        return f"{v / 1e6:.3g}M"
    if v >= 1e4:
        return f"{v / 1e3:.3g}k"
    if v >= 100:
        return f"{v:,.0f}"
    return f"{v:.1f}" if v >= 10 else f"{v:.2f}"


def fit_exponent(ns, ys) -> float:
    """Least-squares slope p of log y = log c + p log n.

    Parameters
    ----------
    ns : sequence of float, shape (k,)
        Joint counts (k >= 2, not all equal).
    ys : sequence of float, shape (k,)
        Positive measurements at those joint counts.

    Returns
    -------
    float
        The growth exponent p (y ~ c n^p).
    """
    x, y = np.log(np.asarray(ns, float)), np.log(np.asarray(ys, float))
    return float(np.polyfit(x, y, 1)[0])


def exponent(rows: list[dict], key: str, lo: int, hi: int) -> float | None:
    """The fitted exponent of ``key`` over the rows with lo <= n <= hi; None unless both ends are measured."""
    pts = [(r["n"], value(r, key)) for r in rows if lo <= r["n"] <= hi]
    pts = [(n, v) for n, v in pts if v is not None and v > 0]
    have = {n for n, _ in pts}
    if lo not in have or hi not in have:
        return None
    return fit_exponent(*zip(*pts, strict=True))


def doubling_exponent(rows: list[dict], key: str = "derive_s", a: int = 6, b: int = 12) -> float | None:
    """log(t_b / t_a) / log(b / a): the issue's derive exponent, log(t12/t6)/log 2."""
    by_n = {r["n"]: value(r, key) for r in rows}
    ta, tb = by_n.get(a), by_n.get(b)
    if not ta or not tb:
        return None
    return math.log(tb / ta) / math.log(b / a)


@dataclass(frozen=True)
class Verdict:
    """One target of issue 14 and how this run measured against it (``ok`` None: not measured)."""

    target: str
    measured: str
    ok: bool | None


def _at(rows: list[dict], n: int) -> dict | None:
    return next((r for r in rows if r["n"] == n), None)


def _limit_verdict(rows: list[dict], key: str, n: int, limit: float, what: str) -> Verdict:
    r = _at(rows, n)
    if r is None:
        return Verdict(f"{what} <= {limit:g} s at {n} joints", "not in this run", None)
    v = value(r, key)
    stage = r.get(STAGE_OF[key][0]) or {}
    if v is None:
        failed = stage.get("status") in ("timeout", "memory", "error")
        return Verdict(f"{what} <= {limit:g} s at {n} joints", cell(r, key), False if failed else None)
    return Verdict(f"{what} <= {limit:g} s at {n} joints", f"{v:.3g} s", v <= limit)


def _ratio_verdict(rows: list[dict], lo: int, hi: int, what: str, bound: float, ratio, better: str) -> Verdict:
    """``ratio(row)`` at every measured row in [lo, hi] against ``bound`` (better: "le" or "ge")."""
    vals = [(r["n"], ratio(r)) for r in rows if lo <= r["n"] <= hi]
    got = [(n, x) for n, x in vals if x is not None]
    sign = "<=" if better == "le" else ">="
    target = f"{what} {sign} {bound:g} at {lo}-{hi} joints" if lo != hi else f"{what} {sign} {bound:g} at {lo} joints"
    if not got:
        return Verdict(target, "not measured", None)
    worst = max(got, key=lambda t: t[1]) if better == "le" else min(got, key=lambda t: t[1])
    ok = all((x <= bound) if better == "le" else (x >= bound) for _, x in got)
    missing = [n for n, x in vals if x is None]
    text = f"worst {worst[1]:.2f} (n = {worst[0]}) of {len(got)} measured" + (f"; not measured at {missing}" if missing else "")
    return Verdict(target, text, ok)


def ratio(row: dict, num: str, den: str) -> float | None:
    """value(num) / value(den) for one row, or None when either is missing."""
    a, b = value(row, num), value(row, den)
    return None if a is None or b is None or b == 0 else a / b


def verdicts(rows: list[dict]) -> list[Verdict]:
    """Every issue-14 target this benchmark can measure, in the issue's order."""
    out = []
    p = doubling_exponent(rows)
    out.append(Verdict("derive growth exponent log(t12/t6)/log 2 <= 2.5", "not measured" if p is None else f"{p:.2f}", None if p is None else p <= 2.5))
    out.append(_limit_verdict(rows, "derive_s", 30, 60.0, "derive"))
    r60 = _at(rows, 60)
    if r60 is not None:
        v, rss = value(r60, "derive_s"), value(r60, "rss_mb")
        ok = v is not None and v <= 300 and rss is not None and rss <= 2048
        out.append(Verdict("derive at 60 joints <= 300 s within 2 GB", f"{cell(r60, 'derive_s')} s, {cell(r60, 'rss_mb')} MB", ok))
    out.append(_limit_verdict(rows, "make_s", 7, 10.0, "`make` of the C package"))
    out.append(_limit_verdict(rows, "make_s", 12, 60.0, "`make` of the C package"))
    out.append(_ratio_verdict(rows, 3, 20, "impulse instructions ours / direct SX", 1.0, lambda r: ratio(r, "ours_instr", "direct_instr"), "le"))
    out.append(_ratio_verdict(rows, 3, 20, "C time ours / direct SX", 1.1, lambda r: ratio(r, "ours_ns", "direct_ns"), "le"))
    out.append(_ratio_verdict(rows, 6, 7, "C speed-up over Pinocchio C++", 4.0, lambda r: ratio(r, "pin_ns", "ours_ns"), "ge"))
    out.append(_ratio_verdict(rows, 12, 20, "C speed-up over Pinocchio C++", 1.5, lambda r: ratio(r, "pin_ns", "ours_ns"), "ge"))
    return out


def mark(ok: bool | None) -> str:
    return "not measured" if ok is None else ("PASS" if ok else "**MISSED**")


def pair(row: dict, a: str, b: str, c: str | None = None) -> str:
    return " / ".join(cell(row, k) for k in (a, b, c) if k is not None)


def main_table(rows: list[dict]) -> list[str]:
    """The issue's table, one line per joint count."""
    out = [
        "| joints | derive s | model MB | C lines | `make` of the C package s | impulse instructions, ours / direct CasADi SX (CRBA + LDL^T) "
        "| C ns per impulse, ours / direct SX / Pinocchio C++ |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=lambda r: r["n"]):
        out.append(f"| {r['n']}{' (unfinished)' if r.get('partial') else ''} | {cell(r, 'derive_s')} | {cell(r, 'model_mb')} | {cell(r, 'c_lines')} | {cell(r, 'make_s')} "
                   f"| {pair(r, 'ours_instr', 'direct_instr')} | {pair(r, 'ours_ns', 'direct_ns', 'pin_ns')} |")  # fmt: skip
    return out


def ratio_table(rows: list[dict]) -> list[str]:
    """Ratios to the direct build and to Pinocchio C++, and the derive's peak memory and start-up."""
    out = ["| joints | instructions ours / direct | C time ours / direct | C speed-up over Pinocchio (Pinocchio / ours) "
           "| C speed-up of direct over Pinocchio | sum over bodies: instructions, C ns | derive peak RSS MB | derive child wall s (with start-up) |",
           "|---|---|---|---|---|---|---|---|"]  # fmt: skip

    def fmt(x: float | None) -> str:
        return "-" if x is None else f"{x:.2f}"

    for r in sorted(rows, key=lambda r: r["n"]):
        d = r.get("derive") or {}
        wall = f"{d['wall_s']:.3g}" if d.get("status") == "ok" else cell(r, "derive_s")
        out.append(f"| {r['n']} | {fmt(ratio(r, 'ours_instr', 'direct_instr'))} | {fmt(ratio(r, 'ours_ns', 'direct_ns'))} "
                   f"| {fmt(ratio(r, 'pin_ns', 'ours_ns'))} | {fmt(ratio(r, 'pin_ns', 'direct_ns'))} | {pair(r, 'direct_sum_instr', 'direct_sum_ns')} "
                   f"| {cell(r, 'rss_mb')} | {wall} |")  # fmt: skip
    return out


def exponent_table(rows: list[dict]) -> list[str]:
    """Fitted growth exponents (log-log least squares) of every quantity over 6-12 and 6-20 joints."""
    head = " | ".join(f"{lo}-{hi} joints" for lo, hi in FIT_RANGES)
    out = [f"| quantity | {head} |", "|---|" + "---|" * len(FIT_RANGES)]
    for key, label, *_ in QUANTITIES:
        vals = [exponent(rows, key, lo, hi) for lo, hi in FIT_RANGES]
        out.append(f"| {label} | " + " | ".join("-" if v is None else f"{v:.2f}" for v in vals) + " |")
    p = doubling_exponent(rows)
    out.append(f"| derive, log(t12/t6)/log 2 (the target's measure) | {'-' if p is None else f'{p:.2f}'} | |")
    return out


def verdict_table(rows: list[dict]) -> list[str]:
    out = ["| target (issue 14) | measured | result |", "|---|---|---|"]
    out += [f"| {v.target} | {v.measured} | {mark(v.ok)} |" for v in verdicts(rows)]
    return out


def problems(rows: list[dict]) -> list[str]:
    """One line per stage that failed or disagreed (timeouts are results, not problems)."""
    out = []
    for r in sorted(rows, key=lambda r: r["n"]):
        for stage in ("derive", "direct", "make", "ctime"):
            st = r.get(stage) or {}
            if st.get("status") == "error":
                out.append(f"{r['n']} joints, {stage}: {st.get('message', 'failed')}")
            for msg in st.get("errors", []):
                out.append(f"{r['n']} joints, {stage}: {msg}")
    return out
