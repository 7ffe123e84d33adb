"""The 3-D view of an arm in the browser: its posture, contact point and saw direction, the
impulse geometry (Walker's ellipsoid, eq. 15; the normalised impact geometry, eqs. 17-18) as
surfaces, a workspace map, and the posture or stroke of an optimisation.

:func:`view` (``impulsekit.view``) serves a scene with viser, the optional ``view`` extra
(``pip install "impulsekit[view]"``); ``impulsekit view MODEL`` is the same from the command
line. :mod:`impulsekit.viewer.content` computes what is drawn (numpy only),
:mod:`impulsekit.viewer.shapes` builds the meshes, :mod:`impulsekit.viewer.meshes` draws a
URDF's visual meshes, :mod:`impulsekit.viewer.scene` talks to the browser. viser itself is
imported only when a scene is served.

The package is ``viewer`` rather than ``view`` so that ``impulsekit.view`` stays the function.
"""

from __future__ import annotations

from impulsekit.viewer.scene import ArmView, view

__all__ = ["ArmView", "view"]
