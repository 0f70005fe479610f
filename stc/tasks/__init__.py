"""A task library for strict hierarchies with sliding-mode rows.

Each task owns its target, gains and state; ``task.compute(robot, measurement)`` returns its
rows for this tick as a :class:`stc.hierarchy.Task`, in acceleration form (the unknown is
``qdd``): equality rows ``J qdd = qdd_ref - Jdot qd`` (:class:`FrameTask`,
:class:`PostureTask`), an equality SMC row (:class:`ForceTask`, 000 eq. (27)), a hand-guided
admittance (:class:`AdmittanceTask`, 002 eq. (20)-(22)) or switching rows active while
``phi > 0`` (:class:`JointLimitTask`, :class:`JointSpeedLimitTask`, :class:`ApproachTask`,
:class:`BoundaryTask`, :class:`PlaneTask`; 002 eq. (9), (17)).
:class:`Stack` turns lists of them into a :class:`stc.hierarchy.Hierarchy`, one level per list::

    stack = Stack([[JointLimitTask(margin=0.1, gain=2.0)],
                   [FrameTask("tool", kp=10.0, kd=6.0, target=T)],
                   [PostureTask(kp=1.0, kd=2.0)]])
    qdd = resolver.solve(stack.hierarchy(robot, measurement)).x

With ``form="velocity"`` (:class:`FrameTask`, the limits, :class:`PlaneTask`) the
unknown is ``qd`` instead (003's kinematic level, eq. (5)): ``J qd = v_ref + K_p e`` (003 eq.
(18)) and constraint rows ``phi <= 0`` on the commanded velocity (003 eq. (17), (25);
:mod:`stc.tasks.velocity`). A stack holds one form.
"""

from stc.tasks.admittance import AdmittanceTask
from stc.tasks.base import TaskBase
from stc.tasks.constraints import ApproachTask, BoundaryTask, ForceTask, PlaneTask
from stc.tasks.frame import FrameTask
from stc.tasks.limits import JointLimitTask, JointSpeedLimitTask
from stc.tasks.posture import PostureTask
from stc.tasks.stack import Stack

__all__ = [
    "AdmittanceTask",
    "ApproachTask",
    "BoundaryTask",
    "ForceTask",
    "FrameTask",
    "JointLimitTask",
    "JointSpeedLimitTask",
    "PlaneTask",
    "PostureTask",
    "Stack",
    "TaskBase",
]
