"""The dynamics of a loaded model: inertia, gravity, contact kinematics, inverse and forward dynamics.

:class:`DynamicsQuantities` holds the methods of :class:`impulsekit.model.Model` that return the
model quantities behind the impulse (the KIC form of the paper, eqs. 1-4); the model supplies
the plumbing they call (posture checks and assembly, :meth:`~impulsekit.model.Model.evaluate`).
Every method takes one posture or a batch and returns the same leading axis.
"""

from __future__ import annotations

import numpy as np

from impulsekit.inputs import posture_doc


class DynamicsQuantities:
    """The model quantities of :class:`impulsekit.model.Model` (a base class of it: use the model).

    It takes no parameters itself; :class:`~impulsekit.model.Model` is built by
    :func:`impulsekit.model.load`.
    """

    @posture_doc
    def inertia(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The generalised inertia matrix I* (KIC form, eq. 2).

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (n, n) or (N, n, n)
            I*, kg m^2 (mixed units for prismatic joints).

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> I = m.inertia([0.3, 1.2, 0.0])
        >>> print(np.round(I, 4))
        [[1.1559 0.6305 0.3031]
         [0.6305 0.5071 0.2522]
         [0.3031 0.2522 0.1417]]
        >>> bool(np.allclose(I, I.T) and np.all(np.linalg.eigvalsh(I) > 0))  # symmetric positive definite
        True
        >>> m.inertia(np.zeros((4, 3))).shape  # a batch of 4 postures
        (4, 3, 3)
        """
        return self._single("inertia", q, joints, guess, check_limits)

    @posture_doc
    def inertia_power(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The inertia power array P* of eq. (2).

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (n, n, n) or (N, n, n, n)
            ``P[j, k, l]``: the velocity-product term of joint j for joints k, l.
        """
        self.function("inertia_power")  # derived without P* (FunctionNotDerivedError): said before any assembly
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        p = self.evaluate("inertia_power", q=qa)["inertia_power"].reshape(-1, self.n, self.n, self.n)
        return p if batch else p[0]

    @posture_doc
    def gravity(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The joint load holding the arm against gravity.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (n,) or (N, n)
            Joint torques in N m (forces in N for prismatic joints).

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> print(np.round(ik.load("human_arm").gravity([0.3, 1.2, 0.0]), 4))
        [13.1616  0.7166  0.2949]
        """
        return self._single("gravity", q, joints, guess, check_limits)[..., 0]

    @posture_doc
    def contact_jacobian(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The contact point's kinematic influence coefficients G^{v_I}.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (m, n) or (N, m, n)
            Contact velocity per joint velocity in the base frame, m/rad (or m/m).

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> q, qd = np.array([0.3, 1.2, 0.0]), np.array([0.5, -0.2, 0.1])
        >>> G = m.contact_jacobian(q)
        >>> G.shape
        (2, 3)
        >>> v = (m.contact_position(q + 1e-6 * qd) - m.contact_position(q - 1e-6 * qd)) / 2e-6
        >>> bool(np.allclose(G @ qd, v, atol=1e-8))  # v_I = G q', against a central difference
        True
        """
        return self._single("contact_jacobian", q, joints, guess, check_limits)

    @posture_doc
    def contact_hessian(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The contact point's second-order coefficients H^{v_I}.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (m, n, n) or (N, m, n, n)
            ``H[:, k, l] = dG[:, k]/dphi_l`` in the base frame.
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        h = self.evaluate("contact_hessian", q=qa)["contact_hessian"].reshape(-1, self.task_dim, self.n, self.n)
        return h if batch else h[0]

    @posture_doc
    def contact_position(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The contact point in the base frame.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        ndarray, shape (m,) or (N, m)
            Position, m.

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> print(np.round(ik.load("human_arm").contact_position([0.3, 1.2, 0.0]), 4))
        [0.369  0.8556]
        """
        return self._single("contact_position", q, joints, guess, check_limits)[..., 0]

    @posture_doc
    def contact_orientation(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """The contact link's orientation in the base frame.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        float or ndarray
            Planar: the contact link angle in rad (scalar or (N,)); spatial: the rotation matrix,
            shape (3, 3) or (N, 3, 3).
        """
        val = self._single("contact_orientation", q, joints, guess, check_limits)
        return val[..., 0, 0] if self.planar else val

    @posture_doc
    def body_positions(self, q=None, *, joints=None, guess=None, check_limits: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Frame origins and centres of mass in the base frame.

        Parameters
        ----------
        {posture_parameters}

        Returns
        -------
        origins : ndarray, shape (m, frames) or (N, m, frames)
            Joint frame origins, m.
        centres : ndarray, shape (m, links) or (N, m, links)
            Link centres of mass, m.
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        out = self.evaluate("body_positions", q=qa)
        o, c = out["frame_origins"], out["com_positions"]
        return (o, c) if batch else (o[0], c[0])

    @posture_doc
    def inverse_dynamics(self, q, qd, qdd, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """Joint loads T = I* phi'' + phi'^T P* phi' + gravity (eq. 2).

        Parameters
        ----------
        {q}
        qd : array_like, shape (n,) or (N, n)
            Joint velocities, rad/s or m/s.
        qdd : array_like, shape (n,) or (N, n)
            Joint accelerations, rad/s^2 or m/s^2.
        {posture_options}

        Returns
        -------
        ndarray, shape (n,) or (N, n)
            Joint loads, N m (N for prismatic joints).

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> q = [0.3, 1.2, 0.0]
        >>> bool(np.allclose(m.inverse_dynamics(q, [0, 0, 0], [0, 0, 0]), m.gravity(q)))  # at rest: the gravity load
        True
        >>> qdd = np.array([1.0, -0.5, 2.0])
        >>> bool(np.allclose(m.inverse_dynamics(q, [0, 0, 0], qdd), m.inertia(q) @ qdd + m.gravity(q)))  # T = I* q'' + g
        True
        >>> print(np.round(m.inverse_dynamics(q, [0.5, -0.2, 0.1], qdd), 4))
        [14.65    1.6775  0.788 ]
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        out = self.evaluate("inverse_dynamics", q=qa, qd=self._vecn(qd, "qd"), qdd=self._vecn(qdd, "qdd"))["tau"][..., 0]
        return out if batch else out[0]

    @posture_doc
    def forward_dynamics(self, q, qd, tau, *, joints=None, guess=None, check_limits: bool = True) -> np.ndarray:
        """Joint accelerations under joint loads: phi'' = I*^-1 (T - phi'^T P* phi' - gravity).

        Parameters
        ----------
        {q}
        qd : array_like, shape (n,) or (N, n)
            Joint velocities, rad/s or m/s.
        tau : array_like, shape (n,) or (N, n)
            Joint loads, N m (N for prismatic joints).
        {posture_options}

        Returns
        -------
        ndarray, shape (n,) or (N, n)
            Joint accelerations, rad/s^2 or m/s^2.

        Examples
        --------
        >>> import numpy as np
        >>> import impulsekit as ik
        >>> m = ik.load("human_arm")
        >>> q, qd = [0.3, 1.2, 0.0], [0.5, -0.2, 0.1]
        >>> tau = m.inverse_dynamics(q, qd, [1.0, -0.5, 2.0])
        >>> print(np.round(m.forward_dynamics(q, qd, tau), 6))  # inverse dynamics undone
        [ 1.  -0.5  2. ]
        """
        qa, batch = self._q(q, joints=joints, guess=guess, check_limits=check_limits)
        out = self.evaluate("forward_dynamics", q=qa, qd=self._vecn(qd, "qd"), tau=self._vecn(tau, "tau"))["qdd"][..., 0]
        return out if batch else out[0]
