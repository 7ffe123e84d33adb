"""Reading URDF: what published robot files carry beside URDF is ignored with a notice; what is
not a tree is refused (tests/data/bad_specs/urdf_*.urdf, run by tests/test_bad_inputs.py)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

import impulsekit as ik
from impulsekit.cli import main

DATA = Path(__file__).resolve().parents[2] / "data"


def test_elements_in_foreign_or_undeclared_namespaces_are_ignored_with_one_notice(tmp_path, capsys):
    src = DATA / "urdf" / "foreign_namespaces.urdf"
    assert main(["derive", str(src), "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    notices = [ln for ln in err.splitlines() if "outside URDF" in ln]
    assert len(notices) == 1 and "drake:acceleration" in notices[0] and "xacro:property" in notices[0], err
    # the same robot as the file with those elements cut out by hand
    text = src.read_text()
    plain = re.sub(r"<drake:acceleration[^>]*/>", "", re.sub(r"\s*<xacro:property[^>]*/>", "", text))
    (tmp_path / "foreign.urdf").write_text(plain)
    assert main(["derive", str(tmp_path / "foreign.urdf"), "--out", str(tmp_path / "b")]) == 0
    assert "outside URDF" not in capsys.readouterr().err
    a, b = ik.load(tmp_path / "a"), ik.load(tmp_path / "b")
    assert a.joints == b.joints == ("arm/shoulder", "arm/elbow")
    np.testing.assert_array_equal(a.joint_limits, [[-2.0, 2.0], [-2.5, 2.5]])
    q = np.array([[0.3, -0.7], [1.1, 0.4]])
    np.testing.assert_array_equal(a.inertia(q), b.inertia(q))


def test_a_massless_link_with_a_tiny_inertia_is_read_as_massless_with_a_notice(tmp_path, capsys):
    """Bolt's foot (example-robot-data): mass 0, inertia 5.7e-7 kg m^2. Read as massless, named in
    a notice, the same model as with the inertia written as zero; a tiny inertia that is no rigid
    body's (tests/data/bad_specs/urdf_massless_triangle.urdf) stays refused."""
    src = DATA / "urdf" / "massless_tiny_inertia.urdf"
    assert main(["derive", str(src), "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    assert "link 'foot': mass 0 with an inertia of at most 5.7e-07 kg m^2" in err and "read as massless" in err, err
    (tmp_path / "tiny_foot.urdf").write_text(src.read_text().replace('ixx="5.7e-7" iyy="5.7e-7" izz="5.7e-7"', 'ixx="0" iyy="0" izz="0"'))
    assert main(["derive", str(tmp_path / "tiny_foot.urdf"), "--out", str(tmp_path / "b")]) == 0
    assert "read as massless" not in capsys.readouterr().err
    a, b = ik.load(tmp_path / "a"), ik.load(tmp_path / "b")
    q = np.array([[0.3, -0.7], [1.1, 0.4]])
    np.testing.assert_array_equal(a.inertia(q), b.inertia(q))
