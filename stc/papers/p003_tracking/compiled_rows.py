"""The compiled rows of 003's own tasks (:mod:`stc.codegen.stack_rows`), registered on import.

The 003 controller imports this module when ``[controller] compiled = true``, before it builds
its :class:`~stc.codegen.stack_tick.CompiledStack`; it needs CasADi (the ``codegen`` extra).
Only :class:`~stc.papers.p003_tracking.tasks.NullSpaceTask` has a compiler: the default
variant's stack (tracking, then the null space). The barrier variants' ``PlaneTask`` and
:class:`~stc.papers.p003_tracking.tasks.RedundancyBarrierTask` have none, so that those stacks
are refused with ``NotCompilable`` naming the task.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from stc.codegen.stack_rows import Kinematics, TaskRows, register_rows_compiler
from stc.errors import NotCompilable
from stc.measurement import Measurement
from stc.papers.p003_tracking.tasks import NullSpaceTask
from stc.robot import Robot
from stc.tasks.base import TaskBase


@register_rows_compiler(NullSpaceTask)
def null_space_rows(task: NullSpaceTask, kin: Kinematics) -> TaskRows:
    """003 eq. (5), second level: ``B^T qd = b``; ``p = [B (n_driven x k, row-major), b (k)]``,
    both given by the controller each sample (the basis of ``J``'s null space, the RRS's
    performance vector, eq. (26)). Its rows are over the driven joints (``driven``)."""
    if task.shape is None:
        raise NotCompilable(task.name, "NullSpaceTask", "the compiled rows need its shape=")
    nd, k = task.shape
    p = ca.SX.sym(f"p_{task.name}", nd * k + k)
    B = ca.reshape(p[: nd * k], k, nd).T  # stored row-major
    A, b = B.T, p[nd * k :]  # 003 eq. (5)

    def pack(t: TaskBase, robot: Robot, m: Measurement, out: np.ndarray) -> None:
        assert isinstance(t, NullSpaceTask)
        B_now, b_now = t._basis()
        out[: nd * k] = B_now.reshape(nd * k)
        out[nd * k :] = b_now

    return TaskRows(A, b, None, None, p, pack, driven=True)
