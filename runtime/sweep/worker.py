"""The worker side of a sweep: solving a chunk of neighbouring cases, each warm-started.

Runs in the caller's process, in a spawned local process or on a Dask worker; each process
loads a model and builds its optimiser once. The first case of a chunk starts from ``starts``
Halton seeds, each following one from the distinct local optima of the case before (if it
shares its constraint structure) plus ``warm_starts`` fresh seeds.
"""

from __future__ import annotations

import time

import numpy as np

from impulsekit.core.errors import ImpulsekitError
from impulsekit.model import load
from impulsekit.optimize import PostureOptimizer
from impulsekit.sweep.cases import case_constraints, signature

_MODELS: dict[str, object] = {}
_OPTIMIZERS: dict[str, object] = {}


def _optimizer(where: str):
    if where not in _OPTIMIZERS:
        _MODELS[where] = load(where)
        _OPTIMIZERS[where] = PostureOptimizer(_MODELS[where])
    return _OPTIMIZERS[where]


def run_case(case: dict, initial=None) -> dict:
    """Solve one case with the posture optimiser.

    Parameters
    ----------
    case : dict
        A case of :meth:`~impulsekit.sweep.cases.Sweep.cases`.
    initial : array_like, shape (k, n), optional
        Postures to start from (warm); then ``warm_starts`` fresh seeds are used instead of ``starts``.

    Returns
    -------
    dict
        The result's ``to_dict()``, with ``warm_started``.
    """
    opt = _optimizer(case.get("model_path") or case["model"])
    warm = initial is not None and len(initial) > 0
    starts = case["warm_starts"] if warm else case["starts"]
    res = opt.solve(case_constraints(case), direction=case["direction"], speed=case["speed"], workpiece_mass=case["material"],
                    restitution=case["restitution"], starts=starts, initial=initial if warm else None)
    d = res.to_dict()
    d["warm_started"] = bool(warm)
    return d


def run_chunk(cases: list[dict]) -> list[dict]:
    """Solve neighbouring cases in order, each warm-started from the local optima of the one before.

    A case with another :func:`~impulsekit.sweep.cases.signature` starts cold; a case that
    raises an :class:`ImpulsekitError` gets an ``"error"`` result.

    Parameters
    ----------
    cases : list of dict
        A run of neighbouring cases (:func:`~impulsekit.sweep.cases.chunks`).

    Returns
    -------
    list of dict
        One record per case, in order: ``key``, ``case`` and ``result`` (with ``wall_seconds``).
    """
    out = []
    prev_sig, prev_optima = None, None
    for case in cases:
        sig = signature(case)
        initial = prev_optima if sig == prev_sig else None
        t0 = time.perf_counter()
        try:
            res = run_case(case, initial)
        except ImpulsekitError as exc:  # a case the file could not rule out (e.g. a region of the wrong dimension for this model)
            res = {"status": "error", "success": False, "message": str(exc), "impulse": None}
        res["wall_seconds"] = time.perf_counter() - t0
        out.append({"key": case["key"], "case": case, "result": res})
        optima = [o["q"] for o in res.get("local_optima") or []][:4]
        prev_sig, prev_optima = sig, (np.asarray(optima) if optima else None)
    return out
