"""xacro in (issue 28 item 3): a xacro with an argument, an include and $(find pkg) derives the model of its expanded URDF.

The reference URDF is written out by hand here (the expansion a reader would do), not by xacro.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

import impulsekit as ik
from impulsekit.cli import main
from impulsekit.core.errors import SpecError
from impulsekit.modeling.spec import load_spec

pytest.importorskip("xacro")

_INERTIAL = '<inertial><origin xyz="{c} 0 0"/><mass value="{m}"/><inertia ixx="0.001" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>'

LINK_MACRO = """<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="segment" params="name parent length mass">
    <link name="${name}">
      <inertial><origin xyz="${length/2} 0 0"/><mass value="${mass}"/>
        <inertia ixx="0.001" iyy="${mass*length*length/12}" izz="${mass*length*length/12}" ixy="0" ixz="0" iyz="0"/></inertial>
    </link>
    <joint name="${name}_joint" type="revolute"><parent link="${parent}"/><child link="${name}"/>
      <origin xyz="${length_of_parent} 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="3"/></joint>
  </xacro:macro>
</robot>
"""

ROBOT = """<?xml version="1.0"?>
<robot name="twolink" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:arg name="forearm" default="0.3"/>
  <xacro:property name="length_of_parent" value="0"/>
  <xacro:include filename="$(find twolink_description)/urdf/segment.xacro"/>
  <link name="base"/>
  <xacro:segment name="upper" parent="base" length="0.4" mass="2.0"/>
  <xacro:property name="length_of_parent" value="0.4"/>
  <xacro:segment name="fore" parent="upper" length="$(arg forearm)" mass="1.0"/>
</robot>
"""


def _expanded(forearm: float) -> str:
    """The URDF that ROBOT expands to with forearm := value (by hand)."""
    def seg(name, parent, offset, length, mass):
        i = mass * length * length / 12
        return (f'<link name="{name}">{_INERTIAL.format(c=length / 2, m=mass, i=i)}</link>'
                f'<joint name="{name}_joint" type="revolute"><parent link="{parent}"/><child link="{name}"/>'
                f'<origin xyz="{offset} 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="3"/></joint>')
    return f'<robot name="twolink"><link name="base"/>{seg("upper", "base", 0, 0.4, 2.0)}{seg("fore", "upper", 0.4, forearm, 1.0)}</robot>'


@pytest.fixture()
def package(tmp_path) -> tuple[Path, Path]:
    pkg = tmp_path / "ws" / "twolink_description"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "urdf" / "segment.xacro").write_text(LINK_MACRO)
    robot = pkg / "urdf" / "twolink.urdf.xacro"
    robot.write_text(ROBOT)
    return pkg, robot


def test_a_xacro_with_an_argument_and_an_include_derives_the_model_of_its_expanded_urdf(package, tmp_path, monkeypatch):
    pkg, robot = package
    urdf = tmp_path / "twolink.urdf"
    urdf.write_text(_expanded(0.35))
    want = load_spec(urdf, contact_link="fore", contact_xyz=(0.35, 0.0, 0.0))
    got = load_spec(robot, contact_link="fore", contact_xyz=(0.35, 0.0, 0.0), xacro_args={"forearm": "0.35"},
                    package_paths={"twolink_description": str(pkg)})
    assert got.to_dict() == want.to_dict() and got.spec_hash() == want.spec_hash()
    assert got.reader.startswith("xacro 2.") and "urdf (yourdfpy" in got.reader
    default = load_spec(robot, package_paths={"twolink_description": str(pkg)}, contact_link="fore")
    assert default.chains[0].links[-1].mass == 1.0 and default.chains[0].links[-1].com[0] == pytest.approx(0.15)  # forearm's default 0.3
    # through the CLI as a user runs it, $(find) resolved through ROS_PACKAGE_PATH
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(pkg.parent))
    out = io.StringIO()
    with contextlib.redirect_stderr(out), contextlib.redirect_stdout(out):
        code = main(["derive", str(robot), "--xacro-arg", "forearm:=0.35", "--contact-link", "fore", "--contact-xyz", "0.35,0,0",
                     "--out", str(tmp_path / "twolink"), "--quiet"])
    assert code == 0, out.getvalue()
    assert "twolink: read with xacro 2." in out.getvalue()
    assert ik.load(tmp_path / "twolink").manifest["spec_sha256"] == want.spec_hash()


@pytest.mark.parametrize(("edit", "message"), [
    (lambda t: t.replace("urdf/segment.xacro", "urdf/missing.xacro"), "No such file or directory: "),
    (lambda t: t.replace('length="0.4" mass="2.0"', 'length="${upper_length}" mass="2.0"'), "upper_length"),
    (lambda t: t.replace("$(find twolink_description)", "$(find other_description)"),
     "$(find other_description): expected a package folder (--package-path other_description=DIR, or a folder of ROS_PACKAGE_PATH"),
])
def test_what_does_not_expand_is_one_line_naming_it(package, tmp_path, monkeypatch, edit, message):
    pkg, robot = package
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    robot.write_text(edit(ROBOT))
    with pytest.raises(SpecError) as exc:
        load_spec(robot, contact_link="fore", package_paths={"twolink_description": str(pkg)})
    text = str(exc.value)
    assert message in text and len(text.splitlines()) == 1, text
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["derive", str(robot), "--package-path", f"twolink_description={pkg}", "--contact-link", "fore",
                     "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert message in err.getvalue() and not (tmp_path / "o").exists()
