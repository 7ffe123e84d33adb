"""The symbolic KIC model (sympy): the joint ladder, kinematics, dynamics, closure constraints, impulse.

* :mod:`~impulsekit.modeling.symbolic.ladder`: named definitions and small vector algebra;
* :mod:`~impulsekit.modeling.symbolic.kinematics`: frames, G and H of the bodies and the contact point;
* :mod:`~impulsekit.modeling.symbolic.dynamics`: I*, P* and gravity; inverse and forward dynamics;
* :mod:`~impulsekit.modeling.symbolic.constraints`: closure constraints h, A and their second-order KICs;
* :mod:`~impulsekit.modeling.symbolic.impulse`: eqs. (6), (12), (19) and the internal impulses;
* :mod:`~impulsekit.modeling.symbolic.kic`: :class:`SymbolicArm` and :class:`ReducedArm`, composed of the above;
* :mod:`~impulsekit.modeling.symbolic.exact`: the closure in mpmath, for the reference posture's digits.

What is built from these in casadi is :mod:`impulsekit.modeling.sx`.
"""
