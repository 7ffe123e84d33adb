"""Workspace impulse maps, impulse geometry and sawing-stroke profiles (paper section 4, 5.1).

Everything is evaluated in batch through the model's generated functions; postures come
from a named :class:`~impulsekit.posture.Policy`. One module a concept:
:mod:`~impulsekit.analysis.maps` (maps over a plane, 3-D grids), :mod:`~impulsekit.analysis.geometry`
(the impulse geometry of eqs. 15-18), :mod:`~impulsekit.analysis.profiles` (stroke profiles) and
:mod:`~impulsekit.analysis.points` (F_imp at contact points under a policy, which they share).
"""

from __future__ import annotations

from impulsekit.analysis.geometry import ImpulseGeometry, impulse_geometry, sphere_directions
from impulsekit.analysis.maps import ImpulseMap, ImpulseVolume, grid, impulse_map, impulse_volume
from impulsekit.analysis.points import impulse_at_points, material_label, policy_along, saw_direction
from impulsekit.analysis.profiles import D_SAW, StrokeProfile, stroke_profile
from impulsekit.planes import intervals  # noqa: F401  (for the studies, as before)

__all__ = [
    "D_SAW",
    "ImpulseGeometry",
    "ImpulseMap",
    "ImpulseVolume",
    "StrokeProfile",
    "grid",
    "impulse_at_points",
    "impulse_geometry",
    "impulse_map",
    "impulse_volume",
    "material_label",
    "policy_along",
    "sphere_directions",
    "stroke_profile",
    "saw_direction",
]
