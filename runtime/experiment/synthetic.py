"""Synthetic testbed data: the model's sawing force seen through a simulated force sensor.

Not a measurement: data to try the analysis on, and to check that it recovers the effective
mass that made the data (``examples/make_synthetic_forces.py`` writes the bundled files).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from impulsekit.analysis import D_SAW, stroke_profile
from impulsekit.core.errors import UnreachableError
from impulsekit.experiment.records import ForceRecord
from impulsekit.experiment.stroke import Stroke
from impulsekit.model import Model
from impulsekit.optimize.policy import posture_solver
from impulsekit.posture import Policy


@dataclass(frozen=True)
class SensorModel:
    """What the synthetic sensor adds to the simulated force.

    Defaults: a small 6-axis F/T sensor in a rig with motor drives nearby.

    Parameters
    ----------
    rate : float, default 1000.0
        Samples per second; each sample is the mean force over the preceding sample period (an
        integrating, i.e. anti-aliased, acquisition).
    bias : tuple of float, default (0.8, -3.2)
        Constant offset per axis, N (preload, gripper and workpiece weight).
    noise : tuple of float, default (0.1, 0.1)
        White Gaussian noise per axis, N rms.
    hum : tuple of float, default (0.03, 0.03)
        Amplitude of mains pickup per axis, N, at ``hum_frequency`` Hz.
    hum_frequency : float, default 50.0
        The mains frequency, Hz.
    resolution : float, default 0.01
        Quantisation step, N.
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

    Parameters
    ----------
    model : Model
        The loaded (planar) model.
    stroke : Stroke
        The stroke (``cycles`` caps the strokes simulated).
    workpiece_mass : float or str
        M_c, kg, or ``"soft"``, ``"hard"``, ``"wall"``.
    duration : float
        The record's length, s.
    sensor : SensorModel, default SensorModel()
        What the sensor adds.
    chip_variability : float, default 0.05
        The relative standard deviation of the chips' impulses.
    feed_force : float, default 2.0
        The downward force during each cut, N.
    policy : Policy or str, optional
        The posture policy.
    d_saw : float, default D_SAW
        Tooth pitch, m.
    seed : int, default 0
        The random generator's seed.
    source : str, default "synthetic"
        The record's source name.

    Returns
    -------
    ForceRecord
        Time (s) and Fx, Fy (N), marked synthetic.

    Raises
    ------
    UnreachableError
        If the stroke is not wholly reachable under the policy.

    Examples
    --------
    One second of the testbed sawing soft material, sampled at 1 kHz; the same seed gives the same record:

    >>> import numpy as np
    >>> import impulsekit as ik
    >>> from impulsekit.experiment import Stroke, synthesize_forces
    >>> m = ik.load("testbed")
    >>> rec = synthesize_forces(m, Stroke(height=-0.25), "soft", duration=1.0, seed=1)
    >>> rec.synthetic, rec.force.shape, float(rec.time[1] - rec.time[0])
    (True, (1001, 2), 0.001)
    >>> bool(np.array_equal(rec.force, synthesize_forces(m, Stroke(height=-0.25), "soft", duration=1.0, seed=1).force))
    True
    """
    start = 0.5 if stroke.start is None else float(stroke.start)
    rng = np.random.default_rng(seed)
    solver = posture_solver(model, policy)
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
    return ForceRecord(source, t, out, ("x", "y"), {"time": "time [s]", "x": "Fx [N]", "y": "Fy [N]"}, {"time": "s", "x": "N", "y": "N"}, synthetic=True)
