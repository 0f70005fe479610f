"""002's constraint functions (002 eq. (10)-(15), (18)): moved, unchanged, to
:mod:`stc.tasks.geometry`, whose :class:`~stc.tasks.ApproachTask` and
:class:`~stc.tasks.BoundaryTask` give this controller its Level 1; re-exported here (the metrics
and the tests evaluate them on logged states)."""

from stc.tasks.geometry import ConstraintRow, approach_constraint, boundary_constraint, superellipse

__all__ = ["ConstraintRow", "approach_constraint", "boundary_constraint", "superellipse"]
