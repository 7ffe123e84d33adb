"""The casadi side of derive: casadi SX graphs built from the symbolic model (no sympy is created here).

* :mod:`~impulsekit.modeling.sx.translate`: sympy -> casadi SX, one rule per node type;
* :mod:`~impulsekit.modeling.sx.functions`: the one table of generated functions, and building them;
* :mod:`~impulsekit.modeling.sx.inertia_power`: P* and the velocity terms, contracted in casadi;
* :mod:`~impulsekit.modeling.sx.closure`: closed chains: assembly, mobility, the independent set, and the reduction formulas;
* :mod:`~impulsekit.modeling.sx.reduction`: a closed chain's quantities referenced to its independent joints;
* the impulse's recursive forms: :mod:`~impulsekit.modeling.sx.articulated_world` (the articulated-body
  recursion in world axes) and :mod:`~impulsekit.modeling.sx.articulated_body` (in body-local frames,
  on :mod:`~impulsekit.modeling.sx.spatial_algebra`).
"""
