"""A URDF file read as XML before it is read as a robot: strict, tree-shaped, URDF elements only.

:func:`strict_xml` parses without recover mode and refuses a DOCTYPE (no entity is expanded);
:func:`declare_foreign_prefixes` and :func:`drop_foreign` let elements of other vocabularies
(``drake:``, ``xacro:`` leftovers) through strict parsing and then drop them with one notice;
:func:`is_tree` refuses what is not a tree of links, naming the line. Each reports into the
spec's :class:`~impulsekit.modeling.spec.checks.Collector`.
"""

from __future__ import annotations

import re

from impulsekit.modeling.spec.checks import Collector, name_list

_PREFIX = re.compile(rb"</?([A-Za-z_][\w.-]*):[A-Za-z_]")


_FOREIGN_NS = "urn:impulsekit:undeclared:"


def declare_foreign_prefixes(data: bytes) -> tuple[bytes, list[str]]:
    """Declare the element prefixes the file uses but never declares (``drake:``, ``xacro:``,
    ``gazebo:`` leftovers), so that strict parsing goes on; their elements are dropped later.

    The declarations go into the ``<robot`` start tag on its own line: no line number moves.

    Parameters
    ----------
    data : bytes
        The file's bytes.

    Returns
    -------
    tuple of (bytes, list of str)
        The bytes with the declarations added, and the prefixes declared.
    """
    used = sorted({m.group(1).decode() for m in _PREFIX.finditer(data)} - {"xml"})
    undeclared = [p for p in used if f"xmlns:{p}=".encode() not in data]
    if not undeclared:
        return data, []
    m = re.search(rb"<robot\b", data)
    if m is None:
        return data, []
    decl = b"".join(f' xmlns:{p}="{_FOREIGN_NS}{p}"'.encode() for p in undeclared)
    return data[:m.end()] + decl + data[m.end():], undeclared


def drop_foreign(col: Collector, root, foreign: list[str], etree) -> bytes | None:
    """Remove every element in a namespace (URDF has none), with one notice.

    Parameters
    ----------
    col : Collector
        Gathers the file's problems and notices.
    root : lxml.etree._Element
        The parsed ``<robot>``.
    foreign : list of str
        The prefixes :func:`declare_foreign_prefixes` declared (named in the notice).
    etree : module
        ``lxml.etree``.

    Returns
    -------
    bytes or None
        The cleaned XML, or None when there was nothing to remove.
    """
    dropped = [el for el in root.iter() if isinstance(el.tag, str) and el.tag.startswith("{")]
    if not dropped:
        return None
    names = sorted({(el.prefix or "?") + ":" + etree.QName(el).localname for el in dropped})
    for el in dropped:
        if el.getparent() is not None:
            el.getparent().remove(el)
    undeclared = f" ({', '.join(p + ':' for p in foreign)} never declared)" if foreign else ""
    col.note(f"ignored {len(dropped)} element(s) outside URDF{undeclared}: {name_list(names)}")
    return etree.tostring(root)


def is_tree(col: Collector, fld: str, root) -> bool:
    """Every link and joint name once, every link the child of at most one joint, no joint its
    own ancestor: a URDF that is not a tree is refused, naming the line (never read as another robot).

    Parameters
    ----------
    col : Collector
        Gathers the file's problems and notices.
    fld : str
        The field the problems are reported under (the file).
    root : lxml.etree._Element
        The parsed ``<robot>``.

    Returns
    -------
    bool
        True for a tree; False after adding each problem to ``col``.
    """
    ok = True
    first: dict[tuple[str, str], int] = {}
    for el in root:
        if el.tag in ("link", "joint") and el.get("name") is not None:
            key = (el.tag, el.get("name"))
            if key in first:
                col.add_text(f"{fld}: line {el.sourceline}", f"unique {el.tag} names",
                             f"a second <{el.tag} name={el.get('name')!r}> (the first at line {first[key]})")
                ok = False
            else:
                first[key] = el.sourceline
    parent_of: dict[str, tuple[str, int]] = {}
    for j in root.findall("joint"):
        par, chi = j.find("parent"), j.find("child")
        if par is None or chi is None:
            continue  # yourdfpy names what is missing
        p, c = par.get("link"), chi.get("link")
        if p is not None and p == c:
            col.add_text(f"{fld}: line {j.sourceline}", f"joint {j.get('name')!r} between two links", f"link {c!r} as its own parent")
            ok = False
        elif c in parent_of:
            col.add_text(f"{fld}: line {j.sourceline}", f"link {c!r} the child of one joint",
                         f"a second parent, joint {j.get('name')!r} (the first is joint {parent_of[c][0]!r} at line {parent_of[c][1]})")
            ok = False
        elif c is not None and p is not None:
            parent_of[c] = (j.get("name"), j.sourceline)
    if not ok:
        return False
    parent_link = {c: root_j for c, root_j in ((c, None) for c in parent_of)}
    for j in root.findall("joint"):
        par, chi = j.find("parent"), j.find("child")
        if par is not None and chi is not None and chi.get("link") in parent_link:
            parent_link[chi.get("link")] = par.get("link")
    for start in parent_link:
        seen, link = {start}, parent_link[start]
        while link in parent_link:
            if link in seen:
                col.add_text(f"{fld}: line {parent_of[start][1]}", "a tree of links (no joint its own ancestor)",
                             f"a loop through link {start!r}")
                return False
            seen.add(link)
            link = parent_link[link]
    return True


def strict_xml(col: Collector, fld: str, data: bytes, etree):
    """The root element of well-formed XML with a <robot name="..."> root and no DOCTYPE.

    Parameters
    ----------
    col : Collector
        Gathers the file's problems and notices.
    fld : str
        The field the problems are reported under (the file).
    data : bytes
        The file's bytes.
    etree : module
        ``lxml.etree``.

    Returns
    -------
    lxml.etree._Element or None
        The ``<robot>`` element, or None after adding the problem to ``col``.
    """
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False, huge_tree=False)
    try:
        tree = etree.fromstring(data, parser).getroottree()
    except etree.XMLSyntaxError as exc:
        line = exc.lineno if exc.lineno else "?"
        msg = (exc.msg or str(exc)).splitlines()[0]
        col.add_text(f"{fld}: line {line}", "well-formed XML", msg)
        return None
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        col.add_text(fld, "a URDF without a DOCTYPE (entity declarations are refused: nothing is expanded)", "a DOCTYPE")
        return None
    root = tree.getroot()
    if root.tag != "robot":
        col.add_text(f"{fld}: line {root.sourceline}", "a <robot name=\"...\"> root element", f"<{root.tag}>")
        return None
    # an empty name falls back to the file name (URDF_NAME_RULE); a missing one is an error
    missing = ([] if root.get("name") is not None else ["no name attribute"]) + ([] if root.find("link") is not None else ["no <link> element"])
    if missing:  # e.g. a xacro stub left empty: say what is not there
        col.add_text(f"{fld}: line {root.sourceline}", "a <robot name=\"...\"> root element holding <link> (and <joint>) elements",
                     "<robot> with " + " and ".join(missing))
        return None
    return root
