"""The result of an experiment's analysis: every window, every estimate, as JSON and CSV.

:class:`ExperimentResult` is what :func:`impulsekit.experiment.analyse.analyse_experiment`
returns and what the plots and the command line read; :func:`title` describes it in one line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from impulsekit.analysis import material_label
from impulsekit.experiment.identify import MassEstimate
from impulsekit.experiment.records import Bias, ForceRecord
from impulsekit.experiment.stroke import Stroke
from impulsekit.model import workpiece_inverse_mass
from impulsekit.posture import Policy


@dataclass
class ExperimentResult:
    """Everything :func:`analyse_experiment` found; ``to_dict`` for JSON.

    Window arrays are (K,) and share ``edges`` (K+1,), s.

    Parameters
    ----------
    model : str
        The model's name.
    policy : Policy
        The posture policy.
    record : ForceRecord
        The force samples.
    stroke : Stroke
        The stroke placed in the record (start and strokes filled in).
    start_detected : bool
        The stroke start was detected from the force.
    direction : ndarray, shape (k,)
        The unit direction the force is projected on (sensor frame).
    window : float
        Window width, s.
    d_saw : float
        Tooth pitch, m.
    chip_interval : float
        dt_c = d_saw / v (eq. 9), s.
    bias : Bias or None
        The sensor offset removed (None: no correction).
    gaps : list of (float, float)
        Stretches where the force is not known, s.
    max_gap : float
        The gap limit, s.
    edges : ndarray, shape (K+1,)
        Window edges, s.
    measured : ndarray, shape (K,)
        Measured window impulses, N s, bias removed, NaN where a gap makes the window unknown.
    cut_fraction : ndarray, shape (K,)
        The part of the window the saw cuts.
    analysed : ndarray of bool, shape (K,)
        Windows inside the analysed strokes.
    fit : ndarray of bool, shape (K,)
        The windows used for fitting (analysed, valid, cutting).
    stroke_index : ndarray of int, shape (K,)
        The stroke each window belongs to.
    model_windows : ndarray, shape (K,)
        The model's window impulses at the identified mass, N s.
    model_nominal : ndarray, shape (K,), or None
        The model's window impulses at ``nominal_mass``, N s (or None).
    nominal_mass : float or str or None
        The effective mass compared with (kg, ``"soft"``, ``"hard"``).
    least_squares : MassEstimate
        The least-squares estimate of M_c.
    per_stroke : list of dict
        The per-stroke fits.
    direct : MassEstimate or None
        The eqs. (8)-(9) estimate as written.
    direct_corrected : MassEstimate or None
        The eqs. (8)-(9) estimate corrected for the arm.
    mean_cutting_force : dict or None
        The mean cutting force behind the direct estimate, N.
    arm_effective_mass : dict
        The arm's effective mass along the stroke over the chips (min, mean, max, kg; direction).
    comparison : dict
        Measured against model (identified and nominal).
    detection : dict, optional
        The stroke detection's diagnostics.
    warnings : list of str, optional
        What the analysis warned about.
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
        """Chips per window: the window width over dt_c."""
        return self.window / self.chip_interval

    @property
    def centres(self) -> np.ndarray:
        """The window centres, (K,), s."""
        return 0.5 * (self.edges[:-1] + self.edges[1:])

    def to_dict(self) -> dict:
        """The result as a JSON-able dict.

        Returns
        -------
        dict
            Model, policy, the forces file (columns, units, sampling, dropped rows, gaps), direction,
            bias, stroke, detection, d_saw, chip interval, windows, the effective-mass estimates and
            the comparison.
        """
        rec = self.record
        b = self.bias
        out = {
            "model": self.model,
            "posture_policy": self.policy.name,
            "forces": {"file": rec.source, "data": rec.kind, "columns": rec.columns, "units": rec.units, "sampling": rec.sampling(),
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
            "nominal_mass": None if self.nominal_mass is None else mass_value(self.nominal_mass),
            "comparison": self.comparison,
            "warnings": list(self.warnings),
        }
        return out

    def to_csv(self, path) -> Path:
        """One row per window: start, end, measured, model (identified, nominal), cut fraction, flags.

        Parameters
        ----------
        path : str or os.PathLike
            The CSV file to write (a ``#`` comment line first); its folder is made.

        Returns
        -------
        pathlib.Path
            The file written.
        """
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


def mass_value(m: float | str) -> float:
    """A workpiece's effective mass in kg (inf for a rigid wall), from kg, "soft", "hard" or "wall".

    Parameters
    ----------
    m : float or str
        The workpiece, kg or ``"soft"``, ``"hard"``, ``"wall"``.

    Returns
    -------
    float
        M_c, kg.
    """
    inv = workpiece_inverse_mass(m)
    return math.inf if inv == 0 else 1.0 / inv


def title(result: ExperimentResult) -> str:
    """A one-line description: model, workpiece, height, policy.

    Parameters
    ----------
    result : ExperimentResult
        The analysed experiment.

    Returns
    -------
    str
        The line (saying when the data are synthetic).
    """
    wp = material_label(result.nominal_mass) if result.nominal_mass is not None else "workpiece of unknown effective mass"
    data = ", synthetic data (not a measurement)" if result.record.synthetic else ""
    return f"{result.model}: {wp}, stroke at y = {result.stroke.height:g} m, posture policy {result.policy.name}{data}"
