"""Tolerances, start counts and IPOPT options shared by the posture and stroke optimisers."""

OK_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
FEAS_TOL = 1e-7
"""Constraint violation accepted at an answer (m, rad, or the constraint's own unit), relative to max(1, |bound|)."""
ACTIVE_TOL = 1e-6
"""A constraint within this distance of its bound (relative to max(1, |bound|)) is reported as active."""
DISTINCT_TOL = 1e-3
"""Two local optima whose postures differ by less than this (rad or m, every joint) are the same."""
PROJECTION_STEPS = 12
SEED_POOL = 4
"""solve: Halton points projected per start wanted; the first feasible ones are the starts."""
DESCEND_STARTS = True
"""solve: move the projected starts downhill (the batched screening descent) before IPOPT."""
SCREEN_TOL = 1e-6
"""solve_points: screened candidates within this violation are ranked and polished."""
POLISH_MARGIN = 0.25
"""solve_points: other basins screened within this fraction of the best objective are polished too."""
POLISH_OPTIONS = {"ipopt.mu_init": 1e-10}
"""solve_points: IPOPT options of the polishes over :data:`IPOPT_OPTIONS` (their starts are feasible and
screened downhill: a barrier started low saves iterations and ends at the same optimum)."""
NEIGHBOUR_RADIUS = 0.1
"""solve_points: an answer is carried to points at most this far away (m) as a further candidate."""
NEIGHBOUR_WINDOW = 256
"""solve_points: how many targets before (forward pass) and after (backward pass) are searched for the nearest."""
SUSPECT_SINGULAR = 1e-4
"""Against a rigid wall, an optimum whose effective mass exceeds 1/SUSPECT_SINGULAR times the arm's
mass is checked for a feasible singular posture nearby (F_imp unbounded)."""

IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.tol": 1e-9,
    "ipopt.max_iter": 200,
    # the starts are projected onto the feasible set: start the barrier low and keep the
    # start close to where it was put
    "ipopt.mu_init": 1e-2,
    "ipopt.bound_push": 1e-4,
    "ipopt.bound_frac": 1e-4,
    "ipopt.constr_viol_tol": 1e-9,
    "calc_lam_p": False,
    # a trial point at a (parallel) singularity evaluates to NaN; IPOPT backs off by itself,
    # and casadi must not print about it (library code logs, the command line prints)
    "show_eval_warnings": False,
}
