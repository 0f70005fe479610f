"""A controller's stack, solved each tick with Python rows or with rows from one compiled call.

Every controller whose hierarchy is a :class:`stc.tasks.Stack` (the generic ``stack``, 000's
``surface_treatment``, 001's ``belt_grinding``, 002's ``cooperative_sanding`` with a stack per
mode, 003's ``tracking``) takes the same two ``[controller]`` options:

- ``compiled`` (default ``false``): the rows of every level from one compiled C call
  (:class:`stc.codegen.stack_tick.CompiledStack`), with the pinv solve in the same call where
  the resolver has one (``solve_fused``); a task the compiler does not take is refused at build
  (``NotCompilable`` naming it), never left to the certificate;
- ``check_every`` (default ``100``): certify one tick in this many against the Python rows (the
  first after a reset always); where they differ, the Python rows answer.

With ``compiled = false`` nothing changes: the Python rows, ``resolver.solve(stack.hierarchy)``,
bit for bit as before the option existed, and the tick log has no ``compiled`` keys.
"""

from __future__ import annotations

from stc.errors import ConfigError
from stc.hierarchy import Resolver, Solution
from stc.measurement import Measurement
from stc.robot import Robot
from stc.tasks import Stack
from stc.validate import bool_option


def check_compiled_options(compiled, check_every) -> None:
    """``ConfigError`` naming ``controller.compiled`` or ``controller.check_every``."""
    bool_option("controller.compiled", compiled)
    if isinstance(check_every, bool) or not isinstance(check_every, int):
        raise ConfigError("controller.check_every", f"must be an int >= 1, got {check_every!r}")
    if check_every < 1:
        raise ConfigError("controller.check_every", f"must be >= 1, got {check_every!r}")


class StackSolve:
    """``solve(resolver, m)``: the stack's hierarchy solved, from Python or compiled rows.

    Args:
        stack: the controller's stack (its tasks are read and advanced at every call).
        robot: the robot.
        compiled: rows from one compiled call (module docstring).
        check_every: with ``compiled``, the certificate's period.

    Raises:
        NotCompilable: with ``compiled``, a task the compiler does not take (naming it).
        CompileError: with ``compiled``, no C compiler, or it failed.
    """

    def __init__(self, stack: Stack, robot: Robot, compiled: bool = False, check_every: int = 100):
        self.stack, self.robot = stack, robot
        self.compiled = None
        if compiled:
            from stc.codegen.stack_tick import CompiledStack  # CasADi only when asked for

            self.compiled = CompiledStack(stack, robot, check_every)

    def reset(self) -> None:
        """After the stack's own reset: the compiled rows certify their next tick."""
        if self.compiled is not None:
            self.compiled.reset()

    def solve(self, resolver: Resolver, m: Measurement) -> Solution:
        """This tick's solve; the stateful tasks advance once, as ``stack.hierarchy`` does."""
        if self.compiled is None:
            return resolver.solve(self.stack.hierarchy(self.robot, m))
        return self.compiled.solve(resolver, self.robot, m)  # fused with pinv where it can

    def hierarchy(self, m: Measurement):
        """This tick's hierarchy (the stateful tasks advance), for a controller that reads its
        rows besides solving them (003 reads the tracking level's ``b``)."""
        if self.compiled is None:
            return self.stack.hierarchy(self.robot, m)
        return self.compiled.hierarchy(self.robot, m)

    def info(self) -> dict:
        """The tick log's ``compiled`` (whether the compiled rows answered) and
        ``compiled_failures`` (the certificate's count); nothing with Python rows."""
        if self.compiled is None:
            return {}
        return {"compiled": self.compiled.last_compiled,
                "compiled_failures": self.compiled.failures}  # fmt: skip
