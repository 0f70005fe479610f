"""Typed errors of stc.

Every error names what was wrong (the field, the task, the key) and the offending value, so that
a user can fix the input without reading the code. Native errors of wrapped libraries are
re-raised ``from exc`` so that their traceback is kept.
"""

from __future__ import annotations

import importlib
from types import ModuleType


class StcError(Exception):
    """Base class of every error raised by stc."""


class ShapeError(StcError, ValueError):
    """An array has the wrong shape; the message gives the expected and the actual shape."""

    def __init__(self, field: str, expected: str, actual: tuple[int, ...]):
        self.field = field
        self.expected = expected
        self.actual = tuple(actual)
        super().__init__(f"{field}: expected shape {expected}, got {self.actual}")


class NonFiniteError(StcError, ValueError):
    """An array holds NaN or Inf; the message gives the field and the first bad index."""

    def __init__(self, field: str, index: tuple[int, ...], value: float):
        self.field = field
        self.index = tuple(int(i) for i in index)
        self.value = value
        super().__init__(f"{field}: non-finite value {value!r} at index {self.index}")


class ConfigError(StcError, ValueError):
    """A configuration key is unknown, of the wrong type, or out of range."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.detail = message  # the message without the key, to name the key in full higher up
        super().__init__(f"config key {key!r}: {message}")


class ConfigTypeError(ConfigError, TypeError):
    """A configuration key or resolver option has the wrong type (a string or a bool where a
    number is expected, a float where an integer is); also a ``TypeError``."""


class InputTypeError(StcError, TypeError):
    """An argument is of the wrong kind: not a Hierarchy, a complex or string array, ..."""


class InputValueError(StcError, ValueError):
    """An argument has the right type and an impossible value (an empty level, an activation
    that is neither 0 nor 1)."""


class SolverNotFound(StcError, LookupError):
    """A resolver or QP backend name is unknown or its package is not installed."""


class RobotModelError(StcError, ValueError):
    """A robot description (DH table, limits, frame name) is invalid."""


class SolverFailure(StcError, RuntimeError):
    """Raised only where a caller asked for it (``Solution.raise_for_status``)."""


class RunAborted(StcError, RuntimeError):
    """A run was stopped on purpose and safely: repeated solver failures, or a controller's
    abort (000 section 4.4: Level 1 losing row rank at a singular configuration)."""


class CompileError(StcError, RuntimeError):
    """The C compiler is missing or rejected generated source (stc.codegen); carries its
    message."""


class NotCompilable(CompileError, TypeError):
    """A task the compiled stack tick (``stc.codegen.stack_tick``) cannot reproduce: names the
    task, its type and what the compiler takes."""

    def __init__(self, task: str, kind: str, msg: str):
        self.task, self.kind = task, kind
        super().__init__(f"task {task!r} ({kind}): not compilable; {msg}")


class OutputLocked(StcError, RuntimeError):
    """Another stc command holds the ``--out`` folder: two commands writing one folder would mix
    their files (one renaming the other's open log)."""

    def __init__(self, folder: str, pid: int | None):
        self.folder = folder
        self.pid = pid
        holder = f"process {pid}" if pid is not None else "another process (pid not yet written)"
        super().__init__(
            f"--out {folder!r} is in use by {holder}; wait for it to end or use another --out"
        )


class OutOfSpace(StcError, OSError):
    """Less free space under ``--out`` than the bound ``STC_MIN_FREE_MB``, before or during a
    run."""


class Interrupted(StcError):
    """The command was stopped by a signal (SIGTERM, SIGHUP); its files were closed and its
    manifest written with status ``interrupted``."""

    def __init__(self, signame: str, signum: int):
        self.signame = signame
        self.signum = signum
        super().__init__(f"interrupted by {signame}")


class MissingExtra(StcError, ImportError):
    """A feature needs a package of an extra that is not installed; the message names the
    ``pip install 'stc[extra]'`` that brings it."""


def require_extra(module: str, extra: str, feature: str) -> ModuleType:
    """``module``, imported where a feature first needs it, or :class:`MissingExtra` saying that
    ``feature`` needs it and which ``pip install 'stc[extra]'`` brings it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingExtra(f"{feature} needs {module}: pip install 'stc[{extra}]'") from exc


class OutputNotWritable(StcError, OSError):
    """The output folder (``--out``) cannot be created or written; carries the OS's reason."""


class StateError(StcError, RuntimeError):
    """An object was used out of order or its state is inconsistent (a compiled tick stepped
    before its reset, state out of step with the controller's)."""


class CompiledCallError(StcError, RuntimeError):
    """Generated code (stc.codegen) ran and reported an error (CasADi's non-zero return)."""


class RenderUnavailable(StcError, RuntimeError):
    """Offscreen rendering (``stc render``) found no OpenGL backend it could load: no display
    and no EGL or OSMesa library, or a ``MUJOCO_GL`` naming one that is absent."""
