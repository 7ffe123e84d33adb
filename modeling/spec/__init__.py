"""Spec input: TOML (docs/design.md) or a URDF file -> a frozen, validated :class:`ArmSpec`.

The spec is plain data: numbers, strings and tuples, no sympy objects. Every problem in a
file is collected and reported at once (:class:`impulsekit.core.errors.SpecError`), each naming the
file, the field, what was expected and what was found, before anything is derived.

This facade re-exports the public names of its modules:

* :mod:`~impulsekit.modeling.spec.types`: the frozen data (ArmSpec, Chain, Link, Joint, Mimic, Frame, Closure);
* :mod:`~impulsekit.modeling.spec.checks`: physical checks and the problem collector;
* :mod:`~impulsekit.modeling.spec.parse`: TOML (or a URDF file) -> ArmSpec, every problem at once;
* :mod:`~impulsekit.modeling.spec.urdf`: a serial chain from a URDF file (or a tree of chains
  when what it must reach lies on several branches);
* :mod:`~impulsekit.modeling.spec.tree`: chains based on a link of another chain (trees);
* :mod:`~impulsekit.modeling.spec.bases`: moving bases, the planar and floating joint types
  expanded into prismatic and revolute components;
* :mod:`~impulsekit.modeling.spec.mimic`: mimic joints, read and checked across chains;
* :mod:`~impulsekit.modeling.spec.mjcf` and :mod:`~impulsekit.modeling.spec.mjcf_spec`: MJCF read
  with MuJoCo's compiler, as chains (what each MJCF feature becomes) and as a spec;
* :mod:`~impulsekit.modeling.spec.xacro_expand`: a ``.xacro`` file expanded to URDF;
* :mod:`~impulsekit.modeling.spec.armature`: joint armature (reflected rotor inertia).
"""

from impulsekit.core.angles import rpy_matrix  # re-exported: the spec's rotations (core, shared with the viewer)
from impulsekit.modeling.spec.checks import Collector, check_inertia
from impulsekit.modeling.spec.parse import load_spec, parse_spec
from impulsekit.modeling.spec.types import (
    JOINT_ALIASES,
    JOINT_TYPES,
    NAME_RE,
    PART_RE,
    ArmSpec,
    Chain,
    Closure,
    Frame,
    Joint,
    Link,
    Mat3,
    Mimic,
    Vec3,
)
from impulsekit.modeling.spec.urdf import chain_from_urdf

__all__ = [
    "JOINT_ALIASES",
    "JOINT_TYPES",
    "NAME_RE",
    "PART_RE",
    "ArmSpec",
    "Chain",
    "Closure",
    "Collector",
    "Frame",
    "Joint",
    "Link",
    "Mat3",
    "Mimic",
    "Vec3",
    "chain_from_urdf",
    "check_inertia",
    "load_spec",
    "parse_spec",
    "rpy_matrix",
]
