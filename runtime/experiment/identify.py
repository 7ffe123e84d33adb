"""Effective-mass identification: M_c from measured window impulses, with its uncertainty.

Two estimates, both from the windows in which the saw cuts:

- least squares: theta = ln M_c minimises sum_k (measured_k - model_k(theta))^2 (Gauss-Newton,
  the model's derivative by central differences), with a standard uncertainty that combines
  the residual scatter and the sensor offset's standard error carried through the fit; and
  one such fit per stroke, whose chi^2 against the overall fit checks the model;
- the direct estimate of eqs. (8)-(9), from the mean cutting force.

Notes
-----
The direct estimate of eqs. (8)-(9). Eq. (8) with Delta v_c = v gives
M_c = F_c dt_c / v = F_c d_saw / v^2, F_c the mean cutting force. That takes the chip to the
full saw speed, i.e. an infinitely heavy arm. With the plastic impact of eq. (14) the chip
only reaches the common velocity after impact, and F_c dt_c = F_imp = v m_arm M_c / (m_arm + M_c):
eqs. (8)-(9) as written measure the reduced mass of arm and chip, which is smaller than M_c
by the factor m_arm / (m_arm + M_c). Both are reported: the literal value, and the value
corrected for the arm (the M_c whose modelled mean cutting force equals the measured one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from impulsekit.experiment.stroke_model import StrokeModel

Z95 = 1.959963984540054  # two-sided 95 % quantile of the standard normal

LOG_BOUNDS = (math.log(1e-4), math.log(1e4))
"""The effective mass is searched in 1e-4 .. 1e4 kg (ln M_c)."""


@dataclass(frozen=True)
class MassEstimate:
    """An effective-mass estimate, kg: value, standard uncertainty, 95 % interval.

    Parameters
    ----------
    method : str
        How it was estimated.
    mass : float
        The estimate of M_c, kg.
    std : float
        Its standard uncertainty, kg.
    interval : (float, float)
        The 95 % interval, kg.
    details : dict, optional
        Method-specific numbers (windows, iterations, uncertainty parts, ...).
    """

    method: str
    mass: float
    std: float
    interval: tuple[float, float]
    details: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The estimate as a JSON-able dict.

        Returns
        -------
        dict
            ``method``, ``mass``, ``std``, ``interval95`` and the details' entries.
        """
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


def _uncertainty(info: dict, n: int, bias_err: float, width: np.ndarray) -> tuple[float, float]:
    """Standard uncertainty of theta = ln M_c from a fit over n windows of ``width`` s: (from the
    residual scatter, from the bias's standard error ``bias_err`` N).

    s^2 / (J^T J) with s^2 = SSR / (n - 1); a bias error shifts every window by W delta_b, so
    delta_theta = W delta_b sum J / J^T J.
    """
    J = info["jacobian"]
    jj = float(J @ J)
    s_noise = math.sqrt(info["ssr"] / max(n - 1, 1) / jj) if jj > 0 else math.inf
    s_bias = abs(bias_err * float(np.sum(J * width))) / jj if jj > 0 else math.inf
    return s_noise, s_bias


def least_squares(sm: StrokeModel, fit: np.ndarray, y: np.ndarray, width: np.ndarray, theta0: float, bias_err: float,
                  warnings: list[str]) -> tuple[MassEstimate, float]:
    """M_c minimising the squared window errors over the windows ``fit``, and its ln.

    Parameters
    ----------
    sm : StrokeModel
        The model's windowed impulse.
    fit : ndarray of bool, shape (K,)
        The windows fitted.
    y : ndarray, shape (K,)
        The measured window impulses, N s.
    width : ndarray, shape (K,)
        Every window's width, s.
    theta0 : float
        The starting ln M_c.
    bias_err : float
        The offset's standard error along the direction, N.
    warnings : list of str
        Appended to when the fit runs to the search bound (:data:`LOG_BOUNDS`).

    Returns
    -------
    estimate : MassEstimate
        The fit, its uncertainty combining the residual scatter and the offset's error.
    theta : float
        Its ln M_c.
    """
    theta, info = _fit_log_mass(sm, fit, y, theta0)
    n = int(fit.sum())
    s_noise, s_bias = _uncertainty(info, n, bias_err, width[fit])
    s_th = math.hypot(s_noise, s_bias)
    mhat = math.exp(theta)
    if info["at_bound"]:
        warnings.append(f"the least-squares effective mass ran to the search bound ({mhat:.3g} kg): the measured impulse "
                        f"{'exceeds what the arm can deliver against a rigid wall' if theta > 0 else 'is too small for the model'}")
    est = MassEstimate("least squares over the cutting windows", mhat, mhat * s_th, _interval(theta, s_th),
                       {"windows": n, "iterations": info["iterations"], "std_residuals": mhat * s_noise, "std_bias": mhat * s_bias,
                        "residual_rms": math.sqrt(info["ssr"] / n), "at_bound": info["at_bound"]})
    return est, theta


def per_stroke(sm: StrokeModel, fit: np.ndarray, y: np.ndarray, width: np.ndarray, stroke_index: np.ndarray, starts: list[float],
               theta: float, bias_err: float) -> list[dict]:
    """One least-squares fit per stroke that has at least 3 of the windows ``fit``.

    Parameters
    ----------
    sm : StrokeModel
        The model's windowed impulse.
    fit : ndarray of bool, shape (K,)
        The windows fitted.
    y : ndarray, shape (K,)
        The measured window impulses, N s.
    width : ndarray, shape (K,)
        Every window's width, s.
    stroke_index : ndarray of int, shape (K,)
        The stroke c each window belongs to.
    starts : list of float
        The time stroke c begins at, ``starts[c]``, s.
    theta : float
        The overall fit's ln M_c, each fit's start.
    bias_err : float
        The offset's standard error along the direction, N.

    Returns
    -------
    list of dict
        Per fitted stroke: ``stroke`` (1-based), ``start``, ``windows``, ``mass``, ``std`` and
        ``std_residuals`` (kg).
    """
    per = []
    for c, t0 in enumerate(starts):
        rows = fit & (stroke_index == c)
        if rows.sum() < 3:
            continue
        th_c, inf_c = _fit_log_mass(sm, rows, y, theta)
        sn, sb = _uncertainty(inf_c, rows.sum(), bias_err, width[rows])
        per.append({"stroke": c + 1, "start": t0, "windows": int(rows.sum()), "mass": math.exp(th_c),
                    "std": math.exp(th_c) * math.hypot(sn, sb), "std_residuals": math.exp(th_c) * sn})
    return per


def check_strokes_agree(per: list[dict], overall: MassEstimate, warnings: list[str]) -> None:
    """Check the per-stroke fits against the overall one.

    With two or more per-stroke fits, their chi^2 about the overall mass goes into
    ``overall.details``; above its 99.9 % quantile it is a warning. The strokes are compared by
    the residual part of their uncertainty (the bias error is common to all).

    Parameters
    ----------
    per : list of dict
        The per-stroke fits (:func:`per_stroke`).
    overall : MassEstimate
        The overall least-squares fit; its ``details`` get ``per_stroke_chi2`` and ``per_stroke_dof``.
    warnings : list of str
        Appended to when the strokes disagree.
    """
    if len(per) < 2:
        return
    # the bias error is common to all strokes: the strokes are compared by their residual part
    k = len(per) - 1
    chi2 = sum(((p["mass"] - overall.mass) / (p["std_residuals"] or math.inf)) ** 2 for p in per)
    limit = _chi2_quantile(k, 3.090232306167813)  # 99.9 %
    overall.details["per_stroke_chi2"] = chi2
    overall.details["per_stroke_dof"] = k
    if chi2 > limit:
        warnings.append(f"the strokes disagree more than their noise allows (chi^2 = {chi2:.3g} for {k} dof, 99.9 % limit {limit:.3g}): "
                        "model mismatch or conditions changing between strokes")


def direct_estimates(sm: StrokeModel, full: np.ndarray, width: np.ndarray, fc: float, fc_err: float) -> tuple[MassEstimate, MassEstimate, float]:
    """The eqs. (8)-(9) estimate from the mean cutting force, as written and corrected for the arm.

    Parameters
    ----------
    sm : StrokeModel
        The model's windowed impulse.
    full : ndarray of bool, shape (K,)
        The windows wholly inside a cut.
    width : ndarray, shape (K,)
        Every window's width, s.
    fc : float
        The mean cutting force over ``full``, N.
    fc_err : float
        Its standard error, N.

    Returns
    -------
    direct : MassEstimate
        M_c = F_c dt_c / v (eqs. 8-9 as written: the reduced mass of arm and chip).
    corrected : MassEstimate
        The M_c whose modelled mean cutting force is ``fc`` (the arm's finite effective mass, eq. 14).
    theta : float
        The corrected estimate's ln M_c (module docstring).
    """
    v = sm.stroke.speed
    dt_c = sm.chip_interval
    m_lit = fc * dt_c / v  # eq. (8) with Delta v_c = v and eq. (9)
    s_lit = fc_err * dt_c / v
    direct = MassEstimate("eqs. (8)-(9): M_c = F_c dt_c / v", m_lit, s_lit, (max(m_lit - Z95 * s_lit, 0.0), m_lit + Z95 * s_lit),
                          {"note": "takes the chip to the full saw speed (an infinitely heavy arm): estimates the reduced mass of arm and chip"})
    # corrected for the arm: the M_c whose modelled mean cutting force is the measured one
    wfull = width[full]

    def fmodel(th: float) -> float:
        return float(np.mean(sm.windows_log(th)[full] / wfull))

    th_c = _solve_log_mass(fmodel, fc, math.log(m_lit))
    slope = (fmodel(th_c + 1e-5) - fmodel(th_c - 1e-5)) / 2e-5
    s_th = fc_err / slope if slope > 0 else math.inf
    at_bound = th_c <= LOG_BOUNDS[0] + 1e-9 or th_c >= LOG_BOUNDS[1] - 1e-9
    corrected = MassEstimate("eqs. (8)-(9) with the arm's finite effective mass (eq. 14)", math.exp(th_c), math.exp(th_c) * s_th,
                             _interval(th_c, s_th), {"at_bound": at_bound})
    return direct, corrected, th_c
