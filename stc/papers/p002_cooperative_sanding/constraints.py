"""002's constraint functions (002 eq. (10)-(15), (18)): moved, unchanged, to
:mod:`stc.tasks.geometry`, which the task library and this controller share; re-exported here."""

from stc.tasks.geometry import ConstraintRow, approach_constraint, boundary_constraint, superellipse

__all__ = ["ConstraintRow", "approach_constraint", "boundary_constraint", "superellipse"]
