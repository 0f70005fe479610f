"""OSQP's settings, shared by every route to it (direct, qpsolvers, CasADi).

Kept apart from ``osqp_`` so that the wrapper backends can use them without importing osqp.
"""

#: the tight settings every OSQP route uses (direct, qpsolvers, CasADi): the defaults, 1e-3, are
#: far too loose. Polishing solves the KKT system of the guessed active set: it turns a 1e-6
#: ADMM answer into a ~1e-14 one when the guess is right, and the answer is checked anyway.
TIGHT_SETTINGS = {
    "eps_abs": 1e-11,
    "eps_rel": 1e-11,
    "max_iter": 100_000,
    "polishing": True,
    "polish_refine_iter": 10,
    # The dual-infeasibility test is ||P dx|| <= eps_dual_inf ||dx|| (with q^T dx < 0): at the
    # default 1e-4 it fires on a strictly convex QP whose P has eigenvalues below 1e-4 (the
    # inequality cascade's native level QPs weigh the free directions by 1e-6, measured). Our
    # QPs are never unbounded (P is definite); 0 is not accepted, 1e-12 leaves the test to an
    # exactly flat direction. Only the verdict "dual infeasible" changes: the iterates do not.
    "eps_dual_inf": 1e-12,
}
