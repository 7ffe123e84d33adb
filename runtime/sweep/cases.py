"""The cases of a sweep: every combination of its axes, keyed by what its answer depends on.

A case is a plain JSON-able dict. Its key is a hash of the case's parameters and the model's
spec hash (not of where the model was found, nor of how it is warm-started), so a finished
case is recognised in a results file however the sweep is run. Neighbouring cases with the
same constraint structure go to a worker together as a *chunk*; chunks do not depend on the
number of workers, so the answers do not either.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from impulsekit.optimize import Box, Constraints, InternalBound, Point, Polytope

DEFAULT_CHUNK = 25
MAX_CASES = 100_000  # the largest sweep accepted unless raised: ~0.6 KB a case and ~1.2 KB a result for the table, ~200 MB in all


@dataclass
class Sweep:
    """A validated sweep: plain data (every case is a JSON-able dict).

    Made by :func:`impulsekit.sweep.sweepfile.load_sweep`; :meth:`cases` expands it into cases.

    Parameters
    ----------
    name : str
        The sweep's name.
    source : pathlib.Path
        The sweep file it was read from.
    output : pathlib.Path
        The default results file (JSON lines).
    models : list of dict
        One entry per model: ``name``, ``path`` and the optional ``limits``, ``tool_angle``, ``internal``.
    regions : list of dict
        One entry per contact region: ``name`` and one of ``box``, ``polygon``, ``point`` (base frame, m).
    directions : list
        The contact normals n (base frame), or direction keywords.
    materials : list
        The workpiece effective masses M_c (kg, or ``"soft"``/``"hard"``/``"wall"``).
    speeds : list of float
        Contact speeds |v_I|, m/s.
    restitution : float
        Coefficient of restitution e in [0, 1] (eq. 12).
    starts : int
        Multistart seeds per case solved from scratch.
    warm_starts : int
        Fresh seeds per warm-started case (beside the previous case's optima).
    chunk : int
        The most neighbouring cases one worker solves in a row.
    spec_hash : dict of str to str, optional
        Each model's ``spec_sha256`` from its manifest, by model name.
    repeats : list of str, optional
        The axes' repeated values dropped, one message per axis.
    """

    name: str
    source: Path
    output: Path
    models: list[dict]
    regions: list[dict]
    directions: list
    materials: list
    speeds: list[float]
    restitution: float
    starts: int
    warm_starts: int
    chunk: int
    spec_hash: dict[str, str] = field(default_factory=dict)
    repeats: list[str] = field(default_factory=list)  # the axes' repeated values dropped, one message per axis

    def cases(self) -> list[dict]:
        """Every case, neighbours next to each other: model, region, then direction, then material, then speed.

        Returns
        -------
        list of dict
            One JSON-able dict per case, with its :func:`case_key` under ``"key"``.
        """
        out = []
        for mdl in self.models:
            for reg in self.regions:
                for d in self.directions:
                    for mat in self.materials:
                        for v in self.speeds:
                            case = {
                                "model": mdl["name"], "limits": mdl.get("limits"), "tool_angle": mdl.get("tool_angle"),
                                "internal": mdl.get("internal", []), "region": reg, "direction": d, "material": mat, "speed": v,
                                "restitution": self.restitution, "starts": self.starts, "warm_starts": self.warm_starts,
                                "spec_sha256": self.spec_hash.get(mdl["name"], ""), "model_path": mdl["path"],
                            }
                            case["key"] = case_key(case)
                            out.append(case)
        return out


def case_key(case: dict) -> str:
    """The key of a case: what identifies its result in a results file.

    Parameters
    ----------
    case : dict
        A case of :meth:`Sweep.cases`.

    Returns
    -------
    str
        The first 20 hex digits of the SHA-256 of the case's JSON (without ``key``, ``model_path``
        and ``warm_starts``, which do not change the result).
    """
    body = {k: v for k, v in case.items() if k not in ("key", "model_path", "warm_starts")}
    return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()[:20]


def case_constraints(case: dict) -> Constraints:
    """The posture optimiser's constraints for a case (region, joint limits, tool angle, internal impulses).

    Parameters
    ----------
    case : dict
        A case of :meth:`Sweep.cases`.

    Returns
    -------
    Constraints
        Its region (box, polytope or point, base frame, m), limits, tool angle and internal bounds.
    """
    reg = case["region"]
    region = None
    if "box" in reg:
        b = reg["box"]
        region = Box(tuple(b[0::2]), tuple(b[1::2]))
    elif "polygon" in reg:
        region = Polytope.from_vertices(reg["polygon"])
    elif "point" in reg:
        region = Point(tuple(reg["point"]))
    internal = tuple(InternalBound(it["joint"], force=it.get("force"), moment=it.get("moment")) for it in case.get("internal") or [])
    ta = case.get("tool_angle")
    return Constraints(limits=case.get("limits") or None, region=region, tool_angle=tuple(ta) if ta else None, internal=internal)


def signature(case: dict) -> tuple:
    """Cases with the same signature share a constraint structure: one's optima are good starts for the next.

    Parameters
    ----------
    case : dict
        A case of :meth:`Sweep.cases`.

    Returns
    -------
    tuple
        Model, region, internal bounds, limits, tool angle, and whether the direction follows the tool.
    """
    d = case["direction"]
    return (case["model"], json.dumps(case["region"], sort_keys=True), json.dumps(case.get("internal")), json.dumps(case.get("limits"), sort_keys=True),
            json.dumps(case.get("tool_angle")), isinstance(d, str) and "tool" in d)


def chunks(cases: list[dict], size: int) -> list[list[dict]]:
    """Runs of neighbouring cases (same model and region), at most ``size`` long.

    Parameters
    ----------
    cases : list of dict
        Cases in the order of :meth:`Sweep.cases`.
    size : int
        The longest run.

    Returns
    -------
    list of list of dict
        The runs, in order; together they hold every case once.
    """
    out: list[list[dict]] = []
    for c in cases:
        if out and len(out[-1]) < size and out[-1][-1]["model"] == c["model"] and out[-1][-1]["region"] == c["region"]:
            out[-1].append(c)
        else:
            out.append([c])
    return out
