"""Progress of long jobs (runs, equivalence draws, sweeps): a bar on a terminal, lines otherwise.

On a terminal, rich draws a bar redrawn in place; when stderr is a file or a pipe (CI, a captured
log, ``2> run.log``) a carriage-return bar garbles the capture, so the same progress comes as
plain lines, one every 10 % or every 10 s, whichever is sooner, and one at the end.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:  # rich is imported on the first bar drawn
    from rich.progress import Progress as RichProgress
    from rich.progress import TaskID

#: plain-line mode: a line at least this often (s), and at every tenth of the job
LINE_EVERY_S = 10.0


class Progress:
    """``report(done, total, note="")`` for one job; finished when ``done == total``, or when it
    is closed (``with Progress(label) as bar:`` closes it whatever happens).

    Args:
        label: what is progressing (``"pinv"``, ``"equiv"``, ``"sweep"``).
        stream: where it is shown (stderr by default).
        terminal: force the bar (True) or the lines (False); by default, the bar when ``stream``
            is a terminal.
    """

    def __init__(self, label: str, stream: TextIO | None = None, terminal: bool | None = None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.terminal = self.stream.isatty() if terminal is None else terminal
        self._bar: RichProgress | None = None  # rich's Progress, started on the first report
        self._task: TaskID | None = None  # its task, added with it
        self._last_line = (-1, 0.0)  # (tenth of the job, time) of the last plain line
        self.finished = False

    def __call__(self, done: int, total: int, note: str = "") -> None:
        if self.finished:
            return
        if self.terminal:
            self._draw(done, total, note)
        else:
            self._line(done, total, note)
        if done >= total:
            self.close()

    def _draw(self, done: int, total: int, note: str) -> None:
        bar, task = self._bar, self._task
        if bar is None or task is None:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
            from rich.progress import Progress as RichProgress

            bar = self._bar = RichProgress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TextColumn("{task.fields[note]}"),
                console=Console(file=self.stream),
            )
            bar.start()
            task = self._task = bar.add_task(self.label, total=total, note=note)
        bar.update(task, completed=done, total=total, note=note)

    def _line(self, done: int, total: int, note: str) -> None:
        tenth = int(10 * done / total) if total else 10
        now = time.monotonic()
        last_tenth, last_t = self._last_line
        if done < total and tenth == last_tenth and now - last_t < LINE_EVERY_S:
            return
        self._last_line = (tenth, now)
        pct = 100.0 * done / total if total else 100.0
        extra = f" ({note})" if note else ""
        self.stream.write(f"{self.label}: {done}/{total} ({pct:.0f} %){extra}\n")
        self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the bar (also when the job ends early: an abort, an error)."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
        self.finished = True


def progress(label: str) -> Callable[..., None]:
    """A :class:`Progress` on stderr: the callback the jobs take."""
    return Progress(label)
