"""CasADi's conic (QP) interface, one backend per plugin, built once per shape.

CasADi's form is ``min 1/2 x^T H x + g^T x  s.t.  lba <= A x <= uba,  lbx <= x <= ubx``. We stack
``[A; G]`` with ``lba = uba = b`` on the equality rows and ``lba = -inf`` on the inequality rows,
and leave ``x`` unbounded. CasADi's multipliers satisfy ``H x + g + A^T lam_a + lam_x = 0`` with
``lam_a > 0`` on an active upper bound: our convention, so ``lam_a`` splits into ``y`` and ``z``.
The previous answer (``x``, ``lam_a``) is passed back as the warm start while the shape holds.

Only plugins whose settings are known to reach ``accuracy`` on the reference problems are offered
(:data:`PLUGIN_OPTIONS`). CasADi's bundled ``daqp`` and ``qrqp`` are left out on purpose: they have
returned ``x = 0`` without an error on stacked-equality cascade problems.

Printing: qpOASES prints its licence banner whenever a solver object is built, whatever its
``printLevel`` (CasADi routes it through Python's ``sys.stdout``, so it is redirected there); the
OSQP plugin's polishing prints straight to fd 1 when no row is active, and HiGHS' QP solver
prints "dimension mismatch" there on some rank-deficient problems (see ``_stdout``).
"""

from __future__ import annotations

import contextlib
import io
from typing import Any

import casadi
import numpy as np

from solvers.qp._stdout import c_stdout_silenced
from solvers.qp.base import GIVEN, QPProblem, QPResult, QPStatus
from solvers.qp.osqp_settings import TIGHT_SETTINGS as OSQP_SETTINGS

#: explicit, tight options per plugin
PLUGIN_OPTIONS: dict[str, dict] = {
    "qpoases": {
        "printLevel": "none",
        "sparse": False,  # dense data; the sparse mode also fails without constraints
        "schur": False,
        "terminationTolerance": 1e-12,  # default ~1.1e-9
        # without it a square equality set (as many rows as free variables) fails to
        # initialise ("Initialisation failed") although the answer is right (fault test 17)
        "enableEqualities": True,
        "error_on_fail": False,
    },
    "osqp": {
        "osqp": {**OSQP_SETTINGS, "verbose": False},
        "error_on_fail": False,
    },
    "proxqp": {
        # CasADi forwards only these keys: ProxQP's eps_dual_inf (see proxsuite_) is out of reach.
        "proxqp": {"eps_abs": 1e-12, "eps_rel": 1e-13, "max_iter": 10_000, "backend": "dense"},
        "error_on_fail": False,
    },
    "highs": {
        "highs": {
            "output_flag": False,
            "primal_feasibility_tolerance": 1e-10,
            "dual_feasibility_tolerance": 1e-10,
            # HiGHS regularises the QP Hessian by 1e-7 by default, which caps the accuracy there.
            "qp_regularization_value": 0.0,
        },
        "error_on_fail": False,
    },
}

# HiGHS' QP solver stops with a scaled dual residual of up to ~7e-9 on frozen cascade levels
# (measured by `stc equiv`, 200 draws), tighter tolerances notwithstanding: it declares 1e-8.
PLUGIN_ACCURACY = {"highs": 1e-8}

_FD1_WITHOUT_EQUALITIES = {"osqp"}
_FD1_ALWAYS = {"highs"}  # HiGHS' QP solver prints "dimension mismatch" to fd 1 on some problems


def _normalise(stats: dict) -> QPStatus:
    unified = str(stats.get("unified_return_status", ""))
    raw = str(stats.get("return_status", "")).lower()
    if stats.get("success") and "inaccurate" not in raw:
        return QPStatus.SOLVED
    if "infeas" in raw or unified == "SOLVER_RET_INFEASIBLE":
        return QPStatus.INFEASIBLE
    if unified == "SOLVER_RET_LIMITED" or "max_iter" in raw or "iteration" in raw:
        return QPStatus.MAX_ITER
    if "inaccurate" in raw:
        return QPStatus.INACCURATE
    return QPStatus.FAILED


class Backend:
    """One CasADi conic plugin.

    Args:
        plugin: the conic plugin name; must be in :data:`PLUGIN_OPTIONS`.
    """

    def __init__(self, plugin: str):
        if plugin not in PLUGIN_OPTIONS:
            raise KeyError(f"no tight options known for CasADi conic plugin {plugin!r}")
        self.plugin = plugin
        self.name = f"casadi:{plugin}"
        self.tolerances = dict(PLUGIN_OPTIONS[plugin])
        self.accuracy = PLUGIN_ACCURACY.get(plugin, 1e-9)

    def solve(self, problem: QPProblem, state: Any = None) -> tuple[QPResult, Any]:
        """Solve ``problem``; ``state`` is ``(shape_key, casadi.Function, warm start)``."""
        key = problem.shape_key
        n, m_eq, m_in = key
        args = {
            "h": problem.P,
            "g": problem.q,
            "a": np.vstack([problem.A, problem.G]),
            "lba": np.concatenate([problem.b, np.full(m_in, -np.inf)]),
            "uba": np.concatenate([problem.b, problem.h]),
        }
        fd1 = self.plugin in _FD1_ALWAYS or (self.plugin in _FD1_WITHOUT_EQUALITIES and m_eq == 0)
        try:
            with (
                contextlib.redirect_stdout(io.StringIO()),
                c_stdout_silenced() if fd1 else contextlib.nullcontext(),
            ):
                if state is not None and state[0] == key:
                    solver, warm = state[1], state[2]
                else:
                    sparsity = {
                        "h": casadi.Sparsity.dense(n, n),
                        "a": casadi.Sparsity.dense(m_eq + m_in, n),
                    }
                    solver = casadi.conic("qp", self.plugin, sparsity, self.tolerances)
                    warm = {}
                out = solver(**args, **warm)
                stats = solver.stats()
                status = _normalise(stats)
                if warm and status not in GIVEN:
                    # qpOASES can fail to initialise from the previous tick's active set when
                    # the rows changed ("Initialisation failed"): the cold start is the answer
                    out = solver(**args)
                    stats = solver.stats()
                    status = _normalise(stats)
            raw = str(stats.get("return_status", stats.get("unified_return_status", "")))
            if status not in GIVEN:
                return QPResult(x=None, status=status, raw_status=raw), (key, solver, {})
            x = np.array(out["x"], dtype=float).reshape(n)
            lam_a = np.array(out["lam_a"], dtype=float).reshape(m_eq + m_in)
        except Exception as exc:  # CasADi raises RuntimeError for anything that goes wrong
            return QPResult(x=None, status=QPStatus.FAILED, raw_status=str(exc)), None
        result = QPResult(
            x=x,
            status=status,
            raw_status=raw,
            y=lam_a[:m_eq].copy(),
            z=lam_a[m_eq:].copy(),
            iterations=int(stats["iter_count"]) if stats.get("iter_count", -1) >= 0 else None,
        )
        return result, (key, solver, {"x0": x, "lam_a0": lam_a})
