"""The physical and reference checks of impulsekit.modeling.spec.checks, called directly on spec data.

The bad spec files (test_spec_errors.py) check the same problems through parsing; here each
check's boundary is pinned: what it accepts, what it rejects, and the field it names.
"""

from __future__ import annotations

import math

import pytest

from impulsekit.core.angles import rpy_matrix
from impulsekit.core.errors import SpecError
from impulsekit.modeling.spec.checks import Collector, check_chain_names, check_frame, check_inertia, check_mass, check_planar
from impulsekit.modeling.spec.types import Chain, Frame, Joint, Link


def _diag(a, b, c):
    return ((a, 0.0, 0.0), (0.0, b, 0.0), (0.0, 0.0, c))


def _link(name="l", joint="j", axis=(0.0, 0.0, 1.0), jtype="revolute", rpy=(0.0, 0.0, 0.0)):
    return Link(name, Joint(joint, jtype, axis, (0.0, 0.0, 0.0), rpy), 1.0, (0.0, 0.0, 0.0), _diag(1.0, 1.0, 1.0))


@pytest.mark.parametrize("mass", [1, 2.5, 1e-6])
def test_check_mass_accepts_positive_finite(mass):
    col = Collector("f")
    assert check_mass(col, "m", mass) and not col.problems


@pytest.mark.parametrize("mass", [0, -1.0, math.nan, math.inf, True, "2", None])
def test_check_mass_rejects(mass):
    col = Collector("f")
    assert not check_mass(col, "link.mass", mass, "a positive mass")
    (p,) = col.problems
    assert (p.field, p.expected) == ("link.mass", "a positive mass")


@pytest.mark.parametrize("inertia", [_diag(1, 1, 1), _diag(1, 1, 2), _diag(0.5, 0.5, 1)])
def test_check_inertia_accepts_physical(inertia):
    col = Collector("f")
    check_inertia(col, "i", inertia, 1.0)
    assert not col.problems


def test_check_inertia_accepts_a_rotated_inertia():
    r = rpy_matrix((0.3, -0.7, 1.1))
    d = _diag(0.2, 0.3, 0.4)
    rot = tuple(tuple(sum(r[i][k] * d[k][k] * r[j][k] for k in range(3)) for j in range(3)) for i in range(3))
    col = Collector("f")
    check_inertia(col, "i", rot, 1.0)
    assert not col.problems


@pytest.mark.parametrize(
    "inertia, expected",
    [
        (_diag(-1, 2, 2), "positive semi-definite"),
        (_diag(0, 0, 1), "triangle inequality"),
        (_diag(1, 1, 2.5), "triangle inequality"),
    ],
)
def test_check_inertia_rejects(inertia, expected):
    col = Collector("f")
    check_inertia(col, "link.inertia", inertia, 1.0)
    (p,) = col.problems
    assert p.field == "link.inertia" and expected in p.expected


@pytest.mark.parametrize("inertia", [_diag(0, 0, 0), _diag(0, 1, 1), _diag(1e-12, 2e-3, 2e-3)], ids=["point mass", "slender rod", "near rod"])
def test_check_inertia_accepts_semi_definite(inertia):
    """Issue 13, defect 2: a point mass (0, 0, 0) and a slender rod (0, I, I) are physical."""
    col = Collector("f")
    check_inertia(col, "i", inertia, 1.0)
    assert not col.problems


def test_check_inertia_massless_link_needs_zero_inertia():
    col = Collector("f")
    check_inertia(col, "i", _diag(0, 0, 0), 0.0)
    assert not col.problems
    check_inertia(col, "i", _diag(1, 1, 1), 0.0)
    assert [p.expected for p in col.problems] == ["zero inertia for a massless link"]


def test_check_planar_names_each_out_of_plane_part():
    chain = Chain("c", (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (
        _link("a", "ja", axis=(1.0, 0.0, 0.0)),
        _link("b", "jb", axis=(0.0, 0.0, 1.0), jtype="prismatic"),
        _link("c", "jc", rpy=(0.0, 0.2, 0.0)),
    ))
    col = Collector("f")
    check_planar(col, [chain], (0.0, 0.0, -9.81))
    assert [p.field for p in col.problems] == [
        "gravity", "chain[0].base.rpy", "chain[0].link[0].joint.axis", "chain[0].link[1].joint.axis", "chain[0].link[2].joint.rpy",
    ]


def test_check_chain_names_and_frames():
    chain = Chain("c", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (_link("a", "j"), _link("a", "j")))
    col = Collector("f")
    check_chain_names(col, "chain[0]", chain)
    assert [p.field for p in col.problems] == ["chain[0].link[1].name", "chain[0].link[1].joint.name"]
    col = Collector("f")
    check_frame(col, "contact", Frame("x", "a"), [chain])
    check_frame(col, "contact", Frame("c", "z"), [chain])
    check_frame(col, "contact", Frame("broken", "a"), [chain], broken={"broken"})
    check_frame(col, "contact", Frame("c", "a"), [chain])
    assert [p.field for p in col.problems] == ["contact.chain", "contact.link"]
    with pytest.raises(SpecError) as info:
        col.raise_if_any()
    assert len(info.value.lines()) == 2 and all(line.startswith("f: contact.") for line in info.value.lines())
