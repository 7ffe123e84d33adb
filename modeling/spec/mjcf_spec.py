"""An MJCF file as a spec: alone on the command line, or as ``[[chain]] mjcf = "robot.xml"`` in a TOML spec.

Both go through the TOML spec's chain builder, so an MJCF chain takes every key a URDF chain
takes (``tip``, ``tips``, ``lock``, ``limits``, ``armature``, trees, closures). An MJCF file
alone becomes the spec of one chain ``arm`` from the world to the contact body (``--contact-link``,
else ``--tip``, else the only leaf body), with the file's gravity, its ``<connect>``/``<weld>``
equalities as closures and a ``freejoint`` base floating unless ``--base fixed``
(:mod:`~impulsekit.modeling.spec.mjcf` says what each MJCF feature becomes).
"""

from __future__ import annotations

from pathlib import Path

from impulsekit.core.errors import Problem, SpecError
from impulsekit.modeling.spec.checks import Collector, name_list
from impulsekit.modeling.spec.mjcf import mjcf_chains, read_mjcf
from impulsekit.modeling.spec.types import Chain, Vec3
from impulsekit.modeling.spec.urdf_tree import build_tree, leaves, path_to

MJCF_NAME_RULE = ("the MJCF's <mujoco model>, lower-cased, every run of characters other than a-z, 0-9 and _ "
                  "replaced by _, prefixed with arm_ unless it starts with a letter (the file name if the model has none)")
"""How an MJCF spec's model name is made (derive prints it)."""


def mjcf_chain_tables(col: Collector, fld: str, path: Path, chain_name: str, tips: list[str], names: dict[str, str] | None,
                      lock: dict[str, float] | None, frames, base: str, base_axis: Vec3) -> list[Chain] | None:
    """A [[chain]] table's ``mjcf = "file"``: its chains, the reader, what was skipped and the notes recorded in ``col``.

    Parameters
    ----------
    col : Collector
        Gathers the problems, notes, readers and skipped items.
    fld : str
        The field (``chain[i].mjcf``).
    path : pathlib.Path
        The MJCF file.
    chain_name : str
        The chain's name.
    tips : list of str
        Bodies the chains must reach.
    names : dict of str to str or None
        A branch name for a tip.
    lock : dict of str to float or None
        Postures of the joints off the chains.
    frames : sequence of str
        Bodies the spec's frames name on this chain.
    base : str
        The chain table's base type.
    base_axis : Vec3
        A planar base's plane normal.

    Returns
    -------
    list of Chain or None
        The chains, or None with problems.
    """
    chs, mj = mjcf_chains(col, fld, path, chain_name, tips, names, lock, frames, base, base_axis)
    if mj is None:
        return None
    col.readers.append(mj.reader)
    col.skipped.extend(mj.skipped)
    col.notes.extend(mj.notes)
    return chs


def mjcf_spec_data(path: Path, contact_link: str | None, contact_xyz: Vec3 | None, tip: str | None, base: str | None
                   ) -> tuple[dict, str, tuple[str, ...]]:
    """The TOML data of an MJCF file alone: one chain ``arm`` from the world body to the contact body.

    Parameters
    ----------
    path : pathlib.Path
        The MJCF file.
    contact_link : str or None
        The body carrying the contact point (default: the tip).
    contact_xyz : Vec3 or None
        The contact point in that body's frame, m (default its origin).
    tip : str or None
        The body the chain runs to (default the contact body, else the only leaf body).
    base : {"fixed", "planar", "floating"} or None
        The joint between the world and the robot's body of the world (None: a freejoint
        floating, else fixed).

    Returns
    -------
    data : dict
        The spec as parsed TOML (without ``name``) for :func:`~impulsekit.modeling.spec.parse.parse_spec`.
    model_name : str
        ``<mujoco model>`` (the file's stem when it has none).
    notes : tuple of str
        What reading did beyond the chain's own notes (loops left locked).

    Raises
    ------
    SpecError
        The file cannot be read or compiled, or names no such body.
    """
    src = str(path)
    col = Collector(src)
    end = tip or contact_link
    mj = read_mjcf(col, "mjcf", path, base or "auto", end)
    col.raise_if_any()
    assert mj is not None
    tree, _ = build_tree(mj.robot)
    bodies = [lk.name for lk in mj.robot.links if ":" not in lk.name]
    if end is None:
        ends = [e for e in leaves(tree, bodies) if e != "world"] if tree is not None else []
        if len(ends) != 1:
            raise SpecError([Problem(src, "--contact-link", "the body carrying the contact point (--contact-link BODY; "
                                     "--tip BODY for the chain's end)", f"none given, and the model has {len(ends)} leaf bodies: {name_list(ends, 8)}")])
        end = ends[0]
    for opt, body in (("--tip", tip), ("--contact-link", contact_link)):
        if body is not None and body not in bodies:
            raise SpecError([Problem(src, opt, "a body of the MJCF: " + name_list([b for b in bodies if b != "world"], 12), body)])
    btype = base or "fixed"
    if base is None and tree is not None:  # a freejoint on the way to the tip: a floating base
        if any(j.type == "floating" for j in path_to(tree, end)):
            btype = "floating"
    chain = {"name": "arm", "mjcf": path.name, "tip": end, "base": {"type": btype}}
    on_path = {j.child for j in path_to(tree, end)} if tree is not None else set()
    closures = []
    for c in mj.closures:  # a loop wholly off the chain is locked with its bodies at qpos0, where it holds
        if c["a"]["link"] in on_path or c["b"]["link"] in on_path:
            closures.append({"type": c["type"], "a": {"chain": "arm", **c["a"]}, "b": {"chain": "arm", **c["b"]}})
        else:
            col.note(f"{c['type']} closure between bodies {c['a']['link']!r} and {c['b']['link']!r} (both off the chain): "
                     "locked at qpos0 with them, where it holds")
    data = {"gravity": list(mj.gravity), "chain": [chain],
            "contact": {"chain": "arm", "link": contact_link or end, "xyz": list(contact_xyz or (0.0, 0.0, 0.0))},
            **({"closure": closures} if closures else {})}
    return data, mj.model_name, tuple(col.notes)
