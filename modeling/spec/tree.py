"""Trees of chains: a chain whose base sits on a link of another chain (``base = { chain, link, xyz, rpy }``).

A torso with two arms is three chains, the arms based on the torso's chest link: the torso's
joints up to that link move both arms, so they are ancestors of every arm body in the
kinematics (:mod:`impulsekit.modeling.symbolic.kinematics`). This module checks the references
of such a spec: the base chain exists, the base link is one of its links, the base chain
comes earlier in the file (joints are ordered by chain in file order, so every joint inboard
of a body has a lower index), and no chain is based, through others, on itself.
It also reads the tables that say so (``base = { chain, link }``, a URDF chain's ``tips``) and
renames what names a URDF chain that derived as a tree (:func:`resolve_split`). It derives
nothing and reads no file.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import Any

from impulsekit.modeling.spec.checks import Collector
from impulsekit.modeling.spec.types import PART_RE, Chain


def check_tree(col: Collector, chains: list[Chain], fields: dict[str, str], broken: Iterable[str] = ()) -> None:
    """Report every chain whose base names a missing chain or link, a later chain, or a cycle.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    chains : list of Chain
        The model's chains in file order.
    fields : dict of str to str
        Each chain's name to its field in the file (e.g. ``chain[2]``), for messages.
    broken : iterable of str, optional
        Names of chains whose own problems are already reported (a base on one is not
        reported again).
    """
    broken = set(broken)
    order = {c.name: i for i, c in enumerate(chains)}
    by_name = {c.name: c for c in chains}
    cyclic = _cycles(chains)
    for i, ch in enumerate(chains):
        if not ch.base_chain:
            continue
        fld = f"{fields.get(ch.name, f'chain[{i}]')}.base"
        if ch.name in cyclic:
            if cyclic[ch.name] is not None:  # one line per cycle, on its first chain in the file
                col.add_text(f"{fld}.chain", "chains that form a tree (no chain based, through others, on itself)",
                             "the cycle " + " -> ".join(repr(n) for n in cyclic[ch.name]))
            continue
        parent = by_name.get(ch.base_chain)
        if parent is None:
            if ch.base_chain not in broken:
                others = [c.name for c in chains if c.name != ch.name]
                col.add(f"{fld}.chain", ("another chain: " + ", ".join(others)) if others else "another chain", ch.base_chain)
            continue
        if order[ch.base_chain] > i:
            col.add_text(f"{fld}.chain", "a chain that comes earlier in the file (joints are ordered by chain, a base chain first)",
                         f"{ch.base_chain!r}, which comes after {ch.name!r}: move its [[chain]] table up")
        if ch.base_link not in {lk.name for lk in parent.links}:
            col.add(f"{fld}.link", f"a link of chain {parent.name!r}: " + ", ".join(lk.name for lk in parent.links), ch.base_link)


def _cycles(chains: list[Chain]) -> dict[str, list[str] | None]:
    """Every chain on a cycle of base references: the first one (file order) maps to the cycle, the others to None."""
    base = {c.name: c.base_chain for c in chains if c.base_chain}
    out: dict[str, list[str] | None] = {}
    for c in chains:
        path, cur = [], c.name
        while cur in base and cur not in path:
            path.append(cur)
            cur = base[cur]
        if cur in path and c.name == cur and c.name not in out:
            cycle = path[path.index(cur):] + [cur]
            out[c.name] = cycle
            out.update({n: None for n in cycle if n != c.name and n not in out})
    return out



def frame_links(data: dict, chain: str) -> list[str]:
    """The links the raw contact and closure tables of a parsed TOML name on ``chain`` (strings only, file order).

    Parameters
    ----------
    data : dict
        The parsed TOML.
    chain : str
        A chain's name.

    Returns
    -------
    list of str
        Each named link once.
    """
    tables = [data.get("contact")] + [cl.get(e) for cl in (data.get("closure") or []) if isinstance(cl, dict) for e in ("a", "b")]
    out: list[str] = []
    for t in tables:
        if isinstance(t, dict) and t.get("chain") == chain and isinstance(t.get("link"), str) and t["link"] not in out:
            out.append(t["link"])
    return out


def resolve_split(splits: dict[str, list[Chain]], chains: list[Chain], frames: list, independent):
    """Frames, bases and independent joints naming a URDF chain that derived as a tree, renamed to the chain holding the link or joint.

    Parameters
    ----------
    splits : dict of str to list of Chain
        A [[chain]] table's name to the chains its URDF tree became (trunk first).
    chains : list of Chain
        Every chain of the spec.
    frames : list of Frame or None
        The contact and closure frames.
    independent : object
        The raw ``independent`` value (a list of ``"chain/joint"`` names is renamed; anything
        else is returned as it is, for the checks to report).

    Returns
    -------
    chains : list of Chain
        With ``base_chain`` renamed where a base names a link of a split chain.
    frames : list of Frame or None
        Renamed likewise.
    independent : object
        ``"table/joint"`` renamed to ``"branch/joint"``.
    """
    owner = {(table, lk.name): c.name for table, parts in splits.items() for c in parts for lk in c.links}
    joint_owner = {(table, lk.joint.name): c.name for table, parts in splits.items() for c in parts for lk in c.links}
    out_chains = [dataclasses.replace(c, base_chain=owner.get((c.base_chain, c.base_link), c.base_chain)) for c in chains]
    out_frames = [f if f is None else dataclasses.replace(f, chain=owner.get((f.chain, f.link), f.chain)) for f in frames]
    if isinstance(independent, list) and all(isinstance(v, str) for v in independent):
        renamed = []
        for v in independent:
            table, _, joint = v.partition("/")
            renamed.append(f"{joint_owner[(table, joint)]}/{joint}" if (table, joint) in joint_owner else v)
        independent = renamed
    return out_chains, out_frames, independent


def parse_base_link(col: Collector, fld: str, base: dict) -> tuple[str, str]:
    """A branch's ``base = { chain, link }`` (both or neither), or ``("", "")`` for a base fixed in the world.

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The base table's field (e.g. ``chain[1].base``).
    base : dict
        The parsed base table.

    Returns
    -------
    tuple of (str, str)
        ``(chain, link)``; ``("", "")`` without them or with a problem.
    """
    if "chain" not in base and "link" not in base:
        return "", ""
    out = []
    for k in ("chain", "link"):
        v = base.get(k)
        if not isinstance(v, str) or not v:
            col.add(f"{fld}.{k}", "a name (a branch's base gives both the chain and the link it sits on)", v)
            v = ""
        out.append(v)
    return (out[0], out[1]) if all(out) else ("", "")


def parse_tips(col: Collector, fld: str, t: Any) -> list[str] | dict[str, str] | None:
    """``tips = ["link", ...]`` or ``tips = { branch = "link" }``: the URDF links a chain reaches (a tree when they branch).

    Parameters
    ----------
    col : Collector
        Gathers the problems of the file.
    fld : str
        The field (e.g. ``chain[0].tips``).
    t : object
        The parsed value.

    Returns
    -------
    list of str, dict of str to str, or None
        The link names, or branch names to link names; None with a problem.
    """
    if isinstance(t, list) and all(isinstance(v, str) for v in t):
        return list(t)
    if isinstance(t, dict) and all(isinstance(v, str) for v in t.values()) and all(PART_RE.match(k) for k in t):
        return dict(t)
    col.add(fld, "a list of URDF link names, or a table {branch = \"link\"} of plain branch names", t)
    return None
