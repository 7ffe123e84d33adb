"""The end-to-end analysis of a sawing experiment (paper section 5.2, Figs. 9, 10).

A force record and a stroke in, an :class:`~impulsekit.experiment.result.ExperimentResult`
out: the sensor offset, the stroke's phase, the measured impulse per window beside the
model's, and the effective mass identified from them (least squares, per stroke, and the
direct estimate of eqs. (8)-(9)). Each step is a function of the modules it calls; this one
only checks what they do not and passes their results along.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace

import numpy as np

from impulsekit.analysis import D_SAW
from impulsekit.core.errors import InputError
from impulsekit.experiment.identify import check_strokes_agree, direct_estimates, least_squares, per_stroke
from impulsekit.experiment.records import GAP_FACTOR, Bias, ForceRecord, estimate_bias, project
from impulsekit.experiment.result import ExperimentResult, mass_value
from impulsekit.experiment.stroke import Stroke, detect_stroke_start
from impulsekit.experiment.stroke_model import StrokeModel
from impulsekit.experiment.windows import cumulative_impulse, window_edges, window_impulses
from impulsekit.model import Model
from impulsekit.posture import Policy, PostureSolver

log = logging.getLogger(__name__)

WINDOW = 0.010
"""Default integration window, s (the paper's 10 ms)."""


@dataclass(frozen=True)
class _Windows:
    """The measured windows of a record, laid from the start of the first stroke.

    ``edges`` (K+1,) s; ``measured`` (K,) N s with NaN where the window touches a gap;
    ``valid`` the windows touching no gap; ``analysed`` those inside the analysed strokes;
    ``stroke_index`` the stroke each analysed window belongs to (0-based; -1 outside).
    """

    edges: np.ndarray
    measured: np.ndarray
    valid: np.ndarray
    analysed: np.ndarray
    stroke_index: np.ndarray

    @property
    def width(self) -> np.ndarray:
        return self.edges[1:] - self.edges[:-1]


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

    Parameters
    ----------
    model : Model
        A planar model whose contact point saws (the testbed of Table 2).
    record : ForceRecord
        The measured forces (:func:`read_forces`), sensor frame, N over s.
    stroke : Stroke
        The sawing stroke; ``start=None`` detects it (:func:`detect_stroke_start`).
    window : float, default 0.01
        Integration window, s (10 ms).
    direction : array_like, shape (2,), optional
        The cutting direction in the sensor's frame, along which the force is integrated
        (default: the stroke's direction, +x for x1 > x0). Reverse it if the sensor reports the
        reaction on itself rather than the force on the workpiece.
    quiet : "auto", tuple of float or None, default "auto"
        The sensor offset: ``"auto"`` estimates it over the record before the first cut (ending
        2 windows / chip intervals before it, at least 0.1 s long), ``(t0, t1)`` over that
        interval (s), ``None`` applies no correction.
    max_gap : float, optional
        A spacing between samples longer than this (s) is a gap; windows touching one are left
        out (default ``GAP_FACTOR`` median spacings).
    nominal_mass : float or str, optional
        An effective mass (kg, ``"soft"``, ``"hard"``) to compare with, e.g. the paper's.
    policy : Policy or str, optional
        Posture policy of the model (default straight_wrist).
    d_saw : float, default 1e-3
        Tooth pitch, m (the paper's 1 mm).
    solver : PostureSolver, optional
        A prepared posture solver (overrides ``policy``).

    Returns
    -------
    ExperimentResult
        Windows, measured and model impulses (N s), the least-squares and direct mass
        estimates (kg, with uncertainties) and warnings.

    Raises
    ------
    InputError
        A spatial model, or a window or stroke that does not fit the record.

    Examples
    --------
    Synthetic sensor data of the testbed sawing soft material (M_c = 0.35 kg), identified back:

    >>> import impulsekit as ik
    >>> from impulsekit.experiment.analyse import analyse_experiment
    >>> from impulsekit.experiment.stroke import Stroke
    >>> from impulsekit.experiment.synthetic import synthesize_forces
    >>> m = ik.load("testbed")
    >>> rec = synthesize_forces(m, Stroke(height=-0.25), "soft", duration=2.6, seed=1)
    >>> res = analyse_experiment(m, rec, Stroke(height=-0.25))
    >>> est = res.least_squares
    >>> est.interval[0] < 0.35 < est.interval[1], est.std < 0.01
    (True, True)
    """
    if not model.planar:
        raise InputError(f"{model.name}: experiments compare with stroke profiles, which are for planar models")
    warnings: list[str] = []
    dt_c = _check_window(window, stroke, d_saw, warnings)
    if direction is None:
        direction = (stroke.sign, 0.0)
    d, _ = project(record, direction)
    gap_limit = _gap_limit(record, max_gap)
    gaps = record.gaps(gap_limit)

    # 1. the sensor offset, 2. the stroke start and the strokes analysed
    stroke, detected, detection, bias, fn = _offset_and_strokes(record, stroke, d, quiet, window, dt_c, warnings)
    # 3. measured windows, 4. the model beside them
    win = _measure(record.time, fn, window, stroke, gaps)
    sm = StrokeModel(model, stroke, win.edges, stroke.start, stroke.cycles, policy=policy, d_saw=d_saw, solver=solver)
    fit, full, ret = _window_roles(record, win, sm, gaps, gap_limit, warnings)
    # 5. the direct estimate, 6. least squares and per-stroke fits
    direct, corrected, fc_info, ls, per = _identify(record, d, stroke, bias, fn, win, sm, fit, full, ret, warnings)
    # 7. comparison
    mwin = sm.windows(ls.mass)
    nominal, comparison = _comparison(sm, win.measured, mwin, fit, ret, nominal_mass)
    meff = sm.arm_effective_mass()
    arm = {"min": float(meff.min()), "mean": float(meff.mean()), "max": float(meff.max()), "direction": list(sm.direction)}
    for w in warnings:
        log.warning("%s: %s", record.source, w)
    return ExperimentResult(
        model.name, sm.policy, record, stroke, detected, d, float(window), float(d_saw), dt_c, bias, gaps, gap_limit, win.edges,
        win.measured, sm.cut_fraction, win.analysed, fit, win.stroke_index, mwin, nominal, nominal_mass, ls, per, direct, corrected,
        fc_info, arm, comparison, detection, warnings,
    )


def _offset_and_strokes(record: ForceRecord, stroke: Stroke, d: np.ndarray, quiet, window: float, dt_c: float,
                        warnings: list[str]) -> tuple[Stroke, bool, dict, Bias | None, np.ndarray]:
    """The stroke placed in the record (start and strokes filled in), whether its start was
    detected, the detection's diagnostics, the sensor offset (or None) and the force along
    ``d`` with the offset removed, N."""
    # an explicit interval first (then detection sees clean data); "auto" needs the stroke
    # start, and detection does not depend on the offset
    bias = _given_bias(record, quiet)
    fn = (record.force - (bias.value if bias is not None else 0.0)) @ d
    stroke, detected, detection = _place_strokes(record.time, fn, stroke, warnings)
    if quiet == "auto":
        bias = _auto_bias(record, stroke.start, window, dt_c)
        fn = (record.force - bias.value) @ d
    if bias is not None:
        log.info("%s: bias %s N +- %s N from %.4g..%.4g s (%d samples)", record.source, np.round(bias.value, 4).tolist(),
                 np.round(bias.stderr, 4).tolist(), *bias.interval, bias.samples)
    return stroke, detected, detection, bias, fn


def _identify(record: ForceRecord, d: np.ndarray, stroke: Stroke, bias: Bias | None, fn: np.ndarray, win: _Windows, sm: StrokeModel,
              fit: np.ndarray, full: np.ndarray, ret: np.ndarray, warnings: list[str]) -> tuple:
    """The effective mass: (direct, direct corrected for the arm, mean cutting force, least
    squares, per-stroke fits); the direct ones None without two windows wholly inside a cut."""
    bias_err = bias.along(d)[1] if bias is not None else 0.0
    # direct estimate, eqs. (8)-(9): F_c = mean force over the windows wholly inside a cut
    direct = corrected = fc_info = None
    if full.sum() >= 2:
        fc_info = _mean_cutting_force(win, full, bias_err)
        _check_cutting_force(record, d, fc_info, stroke.start, bias, fn, win, ret, warnings)
        direct, corrected, theta0 = direct_estimates(sm, full, win.width, fc_info["value"], fc_info["std"])
    else:
        warnings.append("no window lies wholly inside a cut: no direct estimate")
        theta0 = math.log(0.5)
    # least squares over the cutting windows; per-stroke fits as a consistency check
    y = np.where(fit, win.measured, 0.0)
    ls, theta = least_squares(sm, fit, y, win.width, theta0, bias_err, warnings)
    starts = [stroke.start + c * stroke.period for c in range(stroke.cycles)]
    per = per_stroke(sm, fit, y, win.width, win.stroke_index, starts, theta, bias_err)
    check_strokes_agree(per, ls, warnings)
    return direct, corrected, fc_info, ls, per


def _check_window(window: float, stroke: Stroke, d_saw: float, warnings: list[str]) -> float:
    """Check the window width against the period and the chip interval; the chip interval dt_c, s (eq. 9)."""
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
    return dt_c


def _gap_limit(record: ForceRecord, max_gap: float | None) -> float:
    """The longest spacing between samples that is not a gap, s."""
    med = float(np.median(record.spacing))
    gap_limit = GAP_FACTOR * med if max_gap is None else float(max_gap)
    if not gap_limit > 0:
        raise InputError(f"max gap: expected a positive duration in s, got {max_gap}")
    return gap_limit


def _given_bias(record: ForceRecord, quiet) -> Bias | None:
    """The offset over an interval the user gave (None for "auto", which needs the stroke start, or for none)."""
    if isinstance(quiet, (tuple, list)):
        return estimate_bias(record, tuple(quiet))
    if quiet not in ("auto", None, "none"):
        raise InputError(f"quiet: expected 'auto', None or an interval (t0, t1) in s, got {quiet!r}")
    return None


def _place_strokes(t: np.ndarray, fn: np.ndarray, stroke: Stroke, warnings: list[str]) -> tuple[Stroke, bool, dict]:
    """The stroke with its start and number of strokes filled in, whether the start was
    detected, and the detection's diagnostics."""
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
    return replace(stroke, start=start, cycles=cycles), detected, detection


def _auto_bias(record: ForceRecord, start: float, window: float, dt_c: float) -> Bias:
    """The offset over the record before the first cut, ending 2 windows / chip intervals before it."""
    t = record.time
    margin = 2.0 * max(window, dt_c)
    q1 = start - margin
    if q1 - t[0] < 0.1 or int(np.sum(t <= q1)) < 10:
        raise InputError(f"quiet: the record has {max(q1 - t[0], 0):.3g} s before the first cut at {start:g} s (less {margin:g} s margin), "
                         "too little to estimate the sensor offset; give --quiet T0:T1 (a stretch without cutting) or --quiet none")
    return estimate_bias(record, (float(t[0]), q1), automatic=True)


def _measure(t: np.ndarray, fn: np.ndarray, window: float, stroke: Stroke, gaps: list[tuple[float, float]]) -> _Windows:
    """The measured impulse in windows laid from the start of the first stroke over the whole record."""
    start = stroke.start
    edges = window_edges(float(t[0]), float(t[-1]), window, start)
    measured = window_impulses(t, fn, edges)
    a, b = edges[:-1], edges[1:]
    valid = np.ones(a.size, dtype=bool)
    for g0, g1 in gaps:
        valid &= ~((a < g1) & (b > g0))
    measured = np.where(valid, measured, np.nan)
    end = start + stroke.cycles * stroke.period
    analysed = (a >= start - 1e-9) & (b <= end + 1e-9)
    stroke_index = np.where(analysed, np.floor((a - start) / stroke.period + 1e-9), -1).astype(int)
    return _Windows(edges, measured, valid, analysed, stroke_index)


def _window_roles(record: ForceRecord, win: _Windows, sm: StrokeModel, gaps: list, gap_limit: float,
                  warnings: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Masks of the windows to fit (analysed, valid, cutting), of those wholly inside a cut, and
    of those on the return stroke."""
    ok = win.analysed & win.valid
    fit = ok & (sm.cut_fraction > 1e-9)
    if fit.sum() < 2:
        raise InputError(f"{record.source}: fewer than 2 windows with cutting and data to fit (gaps: {len(gaps)})")
    full = ok & (sm.cut_fraction > 1 - 1e-9)
    ret = ok & (sm.cut_fraction <= 1e-9)
    if np.any(win.analysed & ~win.valid):
        warnings.append(f"{int(np.sum(win.analysed & ~win.valid))} analysed windows touch a gap in the data (> {gap_limit * 1e3:.3g} ms) "
                        "and are left out")
    return fit, full, ret


def _mean_cutting_force(win: _Windows, full: np.ndarray, bias_err: float) -> dict:
    """F_c of eq. (8): the mean force over the windows wholly inside a cut, N, with its standard
    uncertainty from the windows' scatter and the offset's standard error ``bias_err``."""
    fwin = win.measured[full] / win.width[full]
    fc = float(np.mean(fwin))
    fc_scatter = float(np.std(fwin, ddof=1) / math.sqrt(fwin.size))
    fc_err = math.hypot(fc_scatter, bias_err)
    return {"value": fc, "std": fc_err, "std_scatter": fc_scatter, "std_bias": bias_err, "windows": int(full.sum())}


def _check_cutting_force(record: ForceRecord, d: np.ndarray, fc_info: dict, start: float, bias: Bias | None, fn: np.ndarray,
                         win: _Windows, ret: np.ndarray, warnings: list[str]) -> None:
    """Refuse a cutting force that is not clearly positive or an offset interval that is not
    quiet; warn of a force on the return stroke."""
    fc, fc_err = fc_info["value"], fc_info["std"]
    if not fc > 3 * fc_err:
        # a reversed signal with a 50 % duty cycle looks like a shifted normal one to the
        # (offset-blind) detection; only the offset-corrected level tells them apart
        raise InputError(f"{record.source}: the mean cutting force along the direction {d.tolist()} is {fc:.3g} +- {fc_err:.2g} N over "
                         f"the cuts from {start:.4g} s, not clearly positive; is the direction reversed (a sensor may report "
                         "the reaction on itself), or the stroke start or the offset wrong?")
    if bias is None:
        return
    # the offset must hold still over the quiet interval: a level that moves by a good
    # part of the cutting force means cutting inside it (a wrong start or interval, or a
    # reversed direction, which makes the return stroke look like the cut to the
    # offset-blind detection when cut and return take equally long)
    q = np.linspace(*bias.interval, 5)
    lv = np.diff(cumulative_impulse(record.time, fn, q)) / np.diff(q)
    if float(lv.max() - lv.min()) > 0.1 * fc:
        raise InputError(f"{record.source}: the quiet interval {bias.interval[0]:.4g}..{bias.interval[1]:.4g} s is not quiet: its level "
                         f"along {d.tolist()} moves by {lv.max() - lv.min():.3g} N (quarters: {', '.join(f'{x:.3g}' for x in lv)} N), "
                         f"against a cutting force of {fc:.3g} N; is the direction reversed (a sensor may report the reaction "
                         "on itself), or the stroke start or --quiet wrong?")
    if ret.any():
        f_ret = float(np.mean(win.measured[ret] / win.width[ret]))
        if abs(f_ret) > 0.2 * fc:
            warnings.append(f"the return strokes carry a mean force of {f_ret:.3g} N along the direction ({f_ret / fc:.0%} of the cutting "
                            "force); the model has none there (friction on the return stroke? a wrong start or offset?)")


def _comparison(sm: StrokeModel, measured: np.ndarray, mwin: np.ndarray, fit: np.ndarray, ret: np.ndarray,
                nominal_mass: float | str | None) -> tuple[np.ndarray | None, dict]:
    """The model at the nominal mass (or None), and how the model at the identified and at the
    nominal mass match the measured windows."""
    nominal = None
    comparison = {"identified": _compare(measured, mwin, fit)}
    if nominal_mass is not None:
        nominal = sm.windows(nominal_mass)
        comparison["nominal"] = _compare(measured, nominal, fit) | {"mass": mass_value(nominal_mass)}
    if ret.any():
        comparison["return_stroke_rms"] = float(np.sqrt(np.mean(measured[ret] ** 2)))
    return nominal, comparison


def _compare(measured: np.ndarray, model: np.ndarray, rows: np.ndarray) -> dict:
    y, m = measured[rows], model[rows]
    r = y - m
    mean = float(np.mean(y))
    rms = float(np.sqrt(np.mean(r**2)))
    return {"windows": int(rows.sum()), "rms_error": rms, "relative_rms_error": rms / mean if mean else math.nan,
            "max_abs_error": float(np.max(np.abs(r))), "mean_measured": mean, "mean_model": float(np.mean(m)),
            "mean_ratio_model_over_measured": float(np.sum(m) / np.sum(y)) if np.sum(y) else math.nan}
