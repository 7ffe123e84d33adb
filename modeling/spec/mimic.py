"""Mimic joints in a spec: the TOML ``mimic`` table of a joint, and the checks across chains.

A mimic joint follows another, ``q = multiplier * q_joint + offset`` (URDF ``<mimic>``; a
:class:`~impulsekit.modeling.spec.types.Mimic` on the joint). It is a linear holonomic
constraint: the derivation makes it a dependent joint, a row of the closure
(:mod:`impulsekit.modeling.symbolic.constraints`). This module only reads and checks it: the
joint followed exists, moves, is not the joint itself, and no mimics form a cycle. A URDF's
``<mimic>`` is read by :mod:`~impulsekit.modeling.spec.urdf`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from impulsekit.modeling.spec.checks import Collector, is_number
from impulsekit.modeling.spec.types import Chain, Mimic

KEYS = {"joint", "multiplier", "offset"}
"""The keys of a TOML ``mimic`` table."""


def parse_mimic(col: Collector, fld: str, t: Any) -> Mimic | None:
    """``mimic = { joint = "chain/joint", multiplier = 1.0, offset = 0.0 }`` (URDF's defaults).

    The joint's name is kept as written; :func:`resolve_mimics` qualifies and checks it.

    Parameters
    ----------
    col : Collector
        Gathers the problems found.
    fld : str
        The table's field in messages (e.g. ``chain[0].link[1].joint.mimic``).
    t : object
        The parsed TOML value.

    Returns
    -------
    Mimic or None
        The mimic (multiplier and offset in the two joints' units), or None with a problem.
    """
    if not isinstance(t, dict):
        col.add(fld, 'a table {joint = "chain/joint", multiplier, offset}', t)
        return None
    for k in sorted(set(t) - KEYS):
        col.add_text(f"{fld}.{k}", "one of " + ", ".join(sorted(KEYS)), "an unknown key")
    ok = isinstance(t.get("joint"), str) and bool(t.get("joint"))
    if not ok:
        col.add(f"{fld}.joint", 'the name of the joint it follows, "chain/joint"', t.get("joint"))
    values = []
    for key, default in (("multiplier", 1.0), ("offset", 0.0)):
        v = t.get(key, default)
        if not is_number(v) or not math.isfinite(v):
            col.add(f"{fld}.{key}", "a finite number", v)
            ok = False
        values.append(float(v) if is_number(v) else 0.0)
    return Mimic(t["joint"], values[0], values[1]) if ok else None


def resolve_mimics(col: Collector, chains: list[Chain]) -> list[Chain]:
    """Each mimic's joint as a qualified name, checked, and a note per mimic-dependent joint.

    A name is a qualified ``chain/joint``, or a joint of the mimic joint's own chain. Refused,
    each naming the joint and the problem: a mimic of a missing joint, of a fixed joint, of
    itself, a mimic on a fixed joint, and a cycle of mimics.

    Parameters
    ----------
    col : Collector
        Gathers the problems found and the notes (derive's report).
    chains : list of Chain
        The spec's chains, their joints' mimics as written.

    Returns
    -------
    list of Chain
        The chains with every valid mimic's joint qualified.
    """
    moving = {f"{c.name}/{lk.joint.name}" for c in chains for lk in c.links if lk.joint.moving}
    fixed = {f"{c.name}/{lk.joint.name}" for c in chains for lk in c.links if not lk.joint.moving}
    follows: dict[str, str] = {}
    out = []
    for c in chains:
        links = []
        for lk in c.links:
            mim, me = lk.joint.mimic, f"{c.name}/{lk.joint.name}"
            name = _check(col, me, lk.joint.moving, mim, c.name, moving, fixed) if mim is not None else None
            if name is not None:
                follows[me] = name
                lk = dataclasses.replace(lk, joint=dataclasses.replace(lk.joint, mimic=dataclasses.replace(mim, joint=name)))
            links.append(lk)
        out.append(dataclasses.replace(c, links=tuple(links)))
    _cycles(col, follows)
    for c in out:
        for lk in c.links:
            me, mim = f"{c.name}/{lk.joint.name}", lk.joint.mimic
            if me in follows:
                col.note(f"joint {me!r} is mimic-dependent: {me} = {mim.multiplier:g} * {mim.joint} + {mim.offset:g} "
                         f"(solved from {mim.joint}, not an independent joint)")
    return out


def _check(col: Collector, me: str, is_moving: bool, mim: Mimic, chain: str, moving: set[str], fixed: set[str]) -> str | None:
    """The qualified name of the joint ``me`` follows, or None with a problem."""
    fld = f"joint {me!r}.mimic.joint"
    name = mim.joint if mim.joint in moving | fixed else f"{chain}/{mim.joint}"
    if not is_moving:
        col.add_text(f"joint {me!r}.mimic", "a mimic on a moving joint (a fixed joint follows nothing)", "a fixed joint")
    elif name == me:
        col.add(fld, "another joint than itself to follow", mim.joint)
    elif name in fixed:
        col.add_text(fld, "a moving joint to follow (a fixed joint has no coordinate)", f"{mim.joint!r} (a fixed joint)")
    elif name not in moving:
        col.add_text(fld, "a moving joint named chain/joint: " + ", ".join(sorted(moving)), f"{mim.joint!r} (no such joint)")
    else:
        return name
    return None


def _cycles(col: Collector, follows: dict[str, str]) -> None:
    """One problem per cycle of mimic joints (each joint following the next, the last the first)."""
    reported: set[str] = set()
    for start in follows:
        seen, cur = [start], follows[start]
        while cur in follows and cur not in seen:
            seen.append(cur)
            cur = follows[cur]
        if cur == start and start not in reported:
            reported.update(seen)
            col.add_text(f"joint {start!r}.mimic.joint", "mimic joints that end at a joint following none (no cycle)",
                         "the cycle " + " -> ".join(seen + [start]))
