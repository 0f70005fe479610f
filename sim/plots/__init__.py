"""Figures: the generic ones of every run (``run``) and each paper's own, by controller name.

A paper's figure module registers its entry point for the controller whose logs it reads,
``@register_plots("tracking")`` on a ``plot(out, labels, params) -> [file names]``; nothing
else lists which controllers have figures.
"""

from __future__ import annotations

from stc.registry import Registry

PLOTS = Registry("scenario.controller", ("sim.plots",))


def register_plots(controller: str):
    """Decorator: ``plot(out, labels, params)`` draws the figures of ``controller``'s runs."""
    return PLOTS.register(controller)


def controller_plots(controller: str):
    """The registered figure function of ``controller``, or None when it has none."""
    entry = PLOTS.find(controller)
    return None if entry is None else entry.obj
