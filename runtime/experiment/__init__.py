"""Measured sawing forces to impulse profiles, compared with the model; effective-mass identification.

Paper section 5.2: a force/torque sensor under the workpiece measures the sawing force; the
force is integrated over 10 ms windows into an impulse profile and compared with the simulated
profile of the stroke (Figs. 9, 10). This package is that pipeline for anyone's testbed data
(numpy and the generated model only; no sympy, no scipy).

The stages, each callable on its own:

1. :func:`read_forces` (``forces``) -- a CSV file to a :class:`ForceRecord` (``records``;
   time in s, forces in N), with units from the header or from arguments, missing cells and
   gaps made explicit, and a :class:`ForceDataError` naming the file, row and column for
   anything it cannot read.
2. :func:`estimate_bias` (``records``) -- the sensor offset from a quiet interval
   (time-weighted mean, with its standard error).
3. :func:`window_impulses` (``windows``) -- the impulse in fixed windows along a direction:
   the exact integral of the piecewise-linear interpolant of the samples, i.e. the trapezoid
   rule over the samples inside each window plus the two partial intervals at its edges,
   where the force is interpolated linearly at the edge (see :func:`cumulative_impulse`).
4. :func:`detect_stroke_start` (``stroke``) -- the phase of the sawing cycle in the record.
5. :func:`analyse_experiment` (``analyse``) -- the model's windowed profile (``stroke_model``,
   from :func:`impulsekit.analysis.stroke_profile`; how chips become windows is explained
   there) beside the measured one, the effective mass M_c by least squares with its
   uncertainty, and the direct estimate of eqs. (8)-(9), as written and corrected for the
   arm (``identify``); the result is an :class:`ExperimentResult` (``result``).

:func:`synthesize_forces` (``synthetic``) simulates a sensor's record of the testbed.
"""

from impulsekit.core.errors import ForceDataError
from impulsekit.experiment.analyse import WINDOW, analyse_experiment
from impulsekit.experiment.forces import FORCE_UNITS, MISSING, TIME_UNITS, format_forces_csv, read_forces, write_forces_csv
from impulsekit.experiment.identify import LOG_BOUNDS, Z95, MassEstimate
from impulsekit.experiment.records import GAP_FACTOR, Bias, ForceRecord, estimate_bias, project
from impulsekit.experiment.result import ExperimentResult, title
from impulsekit.experiment.stroke import TESTBED_STROKE, Stroke, detect_stroke_start
from impulsekit.experiment.stroke_model import StrokeModel
from impulsekit.experiment.synthetic import SensorModel, synthesize_forces
from impulsekit.experiment.windows import cumulative_impulse, window_edges, window_impulses

__all__ = [
    "FORCE_UNITS", "GAP_FACTOR", "LOG_BOUNDS", "MISSING", "TESTBED_STROKE", "TIME_UNITS", "WINDOW", "Z95",
    "Bias", "ExperimentResult", "ForceDataError", "ForceRecord", "MassEstimate", "SensorModel", "Stroke", "StrokeModel",
    "analyse_experiment", "cumulative_impulse", "detect_stroke_start", "estimate_bias", "format_forces_csv", "project",
    "read_forces", "synthesize_forces", "title", "window_edges", "window_impulses", "write_forces_csv",
]
