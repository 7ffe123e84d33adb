"""Designing the arm, not only its posture: sensitivities of the impulse to a parametric model's parameters, and design optimisation.

A model derived from a spec with a ``[parameters]`` table takes the parameters as the input
``p`` of every generated function (:mod:`impulsekit.parameters`). This package differentiates
through ``p`` with casadi:

* :mod:`~impulsekit.design.sensitivity`: dF/dp with the posture fixed (a closed chain's dependent
  joints following the closure), and with the posture re-optimised at a task point (the envelope
  theorem through the posture NLP's multipliers);
* :mod:`~impulsekit.design.problem`: maximise the mean impulse over task points, each with its own
  posture, over the parameters and the postures together, under joint limits, effort limits and
  budgets (IPOPT, exact derivatives, multi-start);
* :mod:`~impulsekit.design.quantities`: the parameters' casadi symbols, the derived parameters,
  the total mass and budget expressions, read from the manifest (no sympy).
"""


from impulsekit.design.problem import DesignProblem, DesignResult, design
from impulsekit.design.sensitivity import Sensitivity, impulse_sensitivity, optimal_impulse_sensitivity

__all__ = ["DesignProblem", "DesignResult", "Sensitivity", "design", "impulse_sensitivity", "optimal_impulse_sensitivity"]
