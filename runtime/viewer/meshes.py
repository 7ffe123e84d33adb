"""A serial model's arm drawn with the visual meshes of the URDF it was derived from.

The model keeps the URDF's link and joint names (``chain/joint``); the manifest does not record
the URDF's path, so the caller names the file (``impulsekit view --urdf``). Before anything is
drawn the URDF is checked against the model: every model joint must be a joint of the URDF, and
the URDF's link frames (yourdfpy's forward kinematics) must sit where the model's
``body_positions`` puts them, so a different robot's URDF is refused rather than drawn wrongly.
Meshes are data (STL, DAE, OBJ read by trimesh); no code from the URDF's folder runs.
"""

from __future__ import annotations

import logging
from functools import partial
from pathlib import Path

import numpy as np

from impulsekit.core.angles import rpy_matrix
from impulsekit.core.errors import InputError

log = logging.getLogger(__name__)


def _wxyz(R: np.ndarray) -> tuple[float, float, float, float]:
    """A rotation (3, 3) as a unit quaternion (w, x, y, z)."""
    w = 0.5 * np.sqrt(max(1.0 + np.trace(R), 1e-12))
    if w > 1e-3:
        return (w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w))
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * np.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 1e-12))
    q = np.zeros(4)
    q[0], q[1 + i], q[1 + j], q[1 + k] = (R[k, j] - R[j, k]) / s, s / 4, (R[j, i] + R[i, j]) / s, (R[k, i] + R[i, k]) / s
    return tuple(float(v) for v in q)


class UrdfArm:
    """The visual meshes of ``urdf`` (a file path) for the serial ``model`` derived from it.

    Parameters
    ----------
    model : impulsekit.model.Model
        A serial model of one chain, derived from ``urdf``.
    urdf : str or pathlib.Path
        The URDF file; its meshes are looked up beside it and in its parent folders
        (``package://`` stripped).

    Raises
    ------
    impulsekit.core.errors.InputError
        The model is not serial with one chain; the file is missing or not a readable URDF;
        a joint or link of the model is not in it; no visual mesh could be loaded; or its link
        frames (at a generic posture) are more than 1e-6 m from where the model puts them
        (not the URDF this model was derived from).
    """

    def __init__(self, model, urdf):
        chains = model.spec.get("chains", [])
        if len(chains) != 1 or model.closed:
            raise InputError(f"--urdf: meshes are drawn for a serial model of one chain; {model.name} has {len(chains)} chains")
        self.model = model
        self.path = Path(urdf)
        if not self.path.is_file():
            raise InputError(f"--urdf {self.path}: no such file")
        import yourdfpy

        try:
            self.urdf = yourdfpy.URDF.load(str(self.path), build_scene_graph=True, load_meshes=True,
                                           filename_handler=partial(yourdfpy.filename_handler_magic, dir=str(self.path.parent)))
        except Exception as exc:  # yourdfpy and lxml raise assorted errors for a bad file
            raise InputError(f"--urdf {self.path}: not a readable URDF ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})") from None
        chain = chains[0]
        self.base = np.eye(4)
        self.base[:3, :3] = np.array(rpy_matrix(chain.get("base_rpy", (0, 0, 0))))
        self.base[:3, 3] = chain.get("base_xyz", (0, 0, 0))
        self.links = [lk["name"] for lk in chain["links"]]
        names = [j.split("/", 1)[-1] for j in model.joints]
        missing = [n for n in names if n not in self.urdf.joint_map]
        if missing:
            raise InputError(f"--urdf {self.path}: joints {', '.join(missing)} of {model.name} are not in this URDF")
        self._index = {n: i for i, n in enumerate(names)}
        self.actuated = list(self.urdf.actuated_joint_names)
        if not self.urdf.scene.geometry:
            raise InputError(f"--urdf {self.path}: no visual mesh could be loaded (mesh files are looked up beside the URDF "
                             "and in its parent folders, package:// stripped)")
        self._check_frames()
        self._viser_urdf = None
        self._root = None

    def cfg(self, q) -> np.ndarray:
        """The URDF's actuated joint values for the model's joints ``q``.

        Parameters
        ----------
        q : array_like, shape (n,)
            The model's joint positions, rad (m for a prismatic joint).

        Returns
        -------
        ndarray, shape (actuated,)
            The URDF's actuated joints, in its order; those the model lacks are 0.
        """
        q = np.asarray(q, float)
        return np.array([q[self._index[n]] if n in self._index else 0.0 for n in self.actuated])

    def link_origins(self, q) -> np.ndarray:
        """The origins of the model's links by the URDF's forward kinematics at ``q``.

        Parameters
        ----------
        q : array_like, shape (n,)
            The model's joint positions, rad (m for a prismatic joint).

        Returns
        -------
        ndarray, shape (3, links)
            The origin of each link of the chain, m, in the model's base frame (the chain's
            base pose applied).
        """
        self.urdf.update_cfg(self.cfg(q))
        root = self.urdf.base_link
        out = [(self.base @ self.urdf.get_transform(name, root))[:3, 3] for name in self.links]
        return np.array(out).T

    def _check_frames(self) -> None:
        lo, hi = self.model.limits[:, 0], self.model.limits[:, 1]
        q = np.where(np.isfinite(lo) & np.isfinite(hi), lo + 0.37 * (hi - lo), 0.3)  # a generic posture, not the zero one
        missing = [n for n in self.links if n not in self.urdf.link_map]
        if missing:
            raise InputError(f"--urdf {self.path}: links {', '.join(missing)} of {self.model.name} are not in this URDF")
        mine = self.model.body_positions(q)[0][:, 1:]
        theirs = self.link_origins(q)
        err = np.linalg.norm(mine - theirs, axis=0)
        if err.max() > 1e-6:
            k = int(np.argmax(err))
            raise InputError(f"--urdf {self.path}: link {self.links[k]} is {err[k]:.3g} m away from where {self.model.name} puts it: "
                             "not the URDF this model was derived from")

    def attach(self, server, root: str, color) -> None:
        """Add the meshes to a viser server under one scene node.

        Parameters
        ----------
        server : viser.ViserServer
            The server to draw on.
        root : str
            The scene node to put the meshes under (placed at the chain's base pose).
        color : sequence of int
            RGB 0-255, for every mesh.
        """
        from viser.extras import ViserUrdf

        self._root = server.scene.add_frame(root, show_axes=False, position=tuple(self.base[:3, 3]), wxyz=_wxyz(self.base[:3, :3]))
        self._viser_urdf = ViserUrdf(server, self.urdf, root_node_name=root, mesh_color_override=tuple(int(c) for c in color))

    def update(self, q) -> None:
        """Move the meshes to the model's joints ``q`` (nothing before :meth:`attach`).

        Parameters
        ----------
        q : array_like, shape (n,)
            The model's joint positions, rad (m for a prismatic joint).
        """
        if self._viser_urdf is not None:
            self._viser_urdf.update_cfg(self.cfg(q))
