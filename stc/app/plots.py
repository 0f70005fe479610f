"""The figures of a `stc run`: the generic ones of every run, then the controller's own.

The controller's figure function is the one its paper's module registered in ``sim.plots``
(by controller name); a controller without one gets only the generic figures.
"""

from __future__ import annotations

from pathlib import Path

from stc.config import Config, build_dataclass
from stc.controllers import controller_classes

#: a controller's own figures (phases, windows, rates) need a trajectory: fewer ticks, none
MIN_FIGURE_TICKS = 2


def run_plots(cfg: Config, out: Path, metrics: dict) -> list[str]:
    """The generic figures of every run, then the controller's own (needing a trajectory)."""
    # matplotlib is loaded by the figure modules: only when a run gets as far as its figures
    from sim.plots import controller_plots
    from sim.plots.run import plot_runs

    labels = [cfg.resolver.label, *cfg.compare.closed_loop]
    plots = plot_runs(out, labels)
    ticks = [metrics.get("ticks", 0)] + [metrics.get(f"{lab}/ticks", 0) for lab in labels[1:]]
    plot = controller_plots(cfg.scenario.controller)
    if plot is not None and min(ticks) >= MIN_FIGURE_TICKS:
        _, params_cls = controller_classes(cfg.scenario.controller)
        params = build_dataclass(params_cls, cfg.controller, "controller")
        plots += plot(out, labels, params)
    return plots
