"""The symbolic KIC model (sympy): the joint ladder, kinematics, dynamics, closure constraints."""
