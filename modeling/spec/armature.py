"""Joint armature (reflected rotor inertia) in a spec: read from TOML, switched off, listed.

A motor driving a joint through a gearbox of ratio N spins its rotor (inertia J_r about its own
axis) N times as fast as the joint, so its kinetic energy is 1/2 J_r N^2 phi'^2: the joint's
diagonal entry of I* gains the armature a = J_r N^2 (kg m^2 for a revolute joint, kg for a
prismatic one). Through stiff gearing the rotor takes part in an impact with the rest of the
arm, so the effective mass along n is 1 / (n^T G (I* + diag(a))^-1 G^T n) (through G for a
closed chain or a mimic joint: a dependent joint's armature is reflected onto the independent
ones as its link inertia is). A compliant drive (series elastic, a human muscle) decouples the
rotor during the impact's few milliseconds; ``armature = false`` at the top of a TOML spec,
or ``impulsekit derive --no-armature``, gives that link-only model (the paper's).

TOML: ``armature = 0.01`` (or ``rotor_inertia = 1e-5`` and ``gear_ratio = 100``) in a
``[chain.link.joint]`` table, or ``armature = { joint = 0.01, other = { rotor_inertia = 1e-5,
gear_ratio = 100 } }`` on a ``[[chain]]`` (for the joints of a URDF or MJCF chain, whose own
value it replaces). MJCF gives ``armature`` itself (:mod:`~impulsekit.modeling.spec.mjcf`); a
URDF has none.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from impulsekit.modeling.spec.checks import Collector, is_number
from impulsekit.modeling.spec.types import ArmSpec, Chain

ARMATURE_KEYS = ("armature", "rotor_inertia", "gear_ratio")
"""The keys of a joint table (or of a chain's ``armature`` entry) that give a joint's armature."""


def _nonneg(col: Collector, fld: str, x: Any, what: str) -> float | None:
    if not is_number(x) or isinstance(x, bool) or not math.isfinite(x) or x < 0:
        col.add(fld, what, x)
        return None
    return float(x)


def parse_armature(col: Collector, fld: str, t: dict) -> float | None:
    """A joint's armature from ``armature`` or ``rotor_inertia`` and ``gear_ratio`` in ``t`` (0 when none is given).

    Parameters
    ----------
    col : Collector
        Gathers the problems.
    fld : str
        The table's field (e.g. ``chain[0].link[1].joint``).
    t : dict
        The joint table (or a chain's ``armature`` entry given as a table).

    Returns
    -------
    float or None
        kg m^2 (revolute) or kg (prismatic); None with a problem.
    """
    has = [k for k in ARMATURE_KEYS if k in t]
    if not has:
        return 0.0
    if "armature" in t:
        if "rotor_inertia" in t or "gear_ratio" in t:
            col.add_text(f"{fld}.armature", "either armature or rotor_inertia and gear_ratio (armature = rotor_inertia * gear_ratio^2)",
                         "both")
            return None
        return _nonneg(col, f"{fld}.armature", t["armature"], "a non-negative armature, kg m^2 (revolute) or kg (prismatic)")
    if "rotor_inertia" not in t or "gear_ratio" not in t:
        missing = "gear_ratio" if "rotor_inertia" in t else "rotor_inertia"
        col.add_text(f"{fld}.{missing}", "rotor_inertia and gear_ratio together (armature = rotor_inertia * gear_ratio^2)", "nothing")
        return None
    j = _nonneg(col, f"{fld}.rotor_inertia", t["rotor_inertia"], "a non-negative rotor inertia, kg m^2")
    n = t["gear_ratio"]
    if not is_number(n) or isinstance(n, bool) or not math.isfinite(n) or n == 0:
        col.add(f"{fld}.gear_ratio", "a finite, non-zero gear ratio (motor turns per joint turn, or per metre)", n)
        return None
    return None if j is None else j * float(n) ** 2


def chain_armature(col: Collector, fld: str, chs: list[Chain], table: Any) -> list[Chain]:
    """``armature = { joint = value | {rotor_inertia, gear_ratio} }`` on a [[chain]]: each named joint's armature replaced.

    Parameters
    ----------
    col : Collector
        Gathers the problems.
    fld : str
        The field (``chain[i].armature``).
    chs : list of Chain
        The chains the table made (several for a URDF tree).
    table : object
        The TOML value.

    Returns
    -------
    list of Chain
        The chains with the armatures set (unchanged where a problem was found).
    """
    if not isinstance(table, dict):
        col.add(fld, "a table {joint = armature} (kg m^2 or kg), or {joint = {rotor_inertia, gear_ratio}}", table)
        return chs
    names = {lk.joint.name for ch in chs for lk in ch.links if lk.joint.moving}
    values: dict[str, float] = {}
    for k in sorted(table):
        v = table[k]
        if k not in names:
            col.add(f"{fld}.{k}", "a moving joint of this chain: " + ", ".join(sorted(names)), "an unknown joint")
            continue
        if isinstance(v, dict):
            for extra in sorted(set(v) - {"rotor_inertia", "gear_ratio"}):
                col.add_text(f"{fld}.{k}.{extra}", "rotor_inertia and gear_ratio", "an unknown key")
            a = parse_armature(col, f"{fld}.{k}", {x: v[x] for x in ("rotor_inertia", "gear_ratio") if x in v}) if v else None
            if not v:
                col.add_text(f"{fld}.{k}", "rotor_inertia and gear_ratio", "an empty table")
        else:
            a = _nonneg(col, f"{fld}.{k}", v, "a non-negative armature, kg m^2 (revolute) or kg (prismatic)")
        if a is not None:
            values[k] = a
    return [dataclasses.replace(ch, links=tuple(
        dataclasses.replace(lk, joint=dataclasses.replace(lk.joint, armature=values[lk.joint.name]))
        if lk.joint.moving and lk.joint.name in values else lk for lk in ch.links)) for ch in chs]


def without_armature(spec: ArmSpec) -> ArmSpec:
    """The link-only model of ``spec``: every joint's armature 0 (``--no-armature``, ``armature = false``).

    Parameters
    ----------
    spec : ArmSpec
        The spec.

    Returns
    -------
    ArmSpec
        ``spec`` itself when no joint has an armature (so its hash is unchanged), else a copy
        with every armature 0 and a note saying what was left out.
    """
    given = [(name, a) for name, a in zip(spec.joints, spec.armatures) if a != 0.0]
    if not given:
        return spec
    chains = tuple(dataclasses.replace(ch, links=tuple(
        dataclasses.replace(lk, joint=dataclasses.replace(lk.joint, armature=0.0)) for lk in ch.links)) for ch in spec.chains)
    note = (f"armature left out (--no-armature or armature = false: the link-only model) of {len(given)} joint(s): "
            + ", ".join(f"{n} {a:.6g}" for n, a in given[:8]) + (" ..." if len(given) > 8 else ""))
    return dataclasses.replace(spec, chains=chains, notes=spec.notes + (note,))


def check_armature_switch(col: Collector, data: dict) -> bool:
    """The top-level ``armature`` key of a TOML spec: absent or true (armatures as given), false (the link-only model).

    Parameters
    ----------
    col : Collector
        Gathers the problems.
    data : dict
        The parsed TOML.

    Returns
    -------
    bool
        Whether the armatures are kept.
    """
    v = data.get("armature", True)
    if not isinstance(v, bool):
        col.add("armature", "true or false (false: every joint's armature left out, the link-only model)", v)
        return True
    return v
