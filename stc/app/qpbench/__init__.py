"""`stc export --format qpbenchmark`: a run's control-tick QPs as a qpbenchmark test set.

:mod:`.record` saves the main run's hierarchies in the run folder (``stc run``);
:mod:`.capture` records each QP a cascade hands its backend; :func:`export_qpbenchmark` poses
them again from a run folder and writes qpsolvers problems and the test-set module.
"""

from __future__ import annotations


def export_qpbenchmark(run_dir, out, **options) -> dict:
    """See :func:`stc.app.qpbench.export.export_qpbenchmark` (imported on call: qpsolvers is
    an extra)."""
    from stc.app.qpbench.export import export_qpbenchmark as export

    return export(run_dir, out, **options)
