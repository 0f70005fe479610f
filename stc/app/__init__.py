"""The application: the ``stc`` command and its jobs (run, sweep, bench, design, equiv).

The one layer that wires the formulation (``stc``), the resolvers (``solvers``) and the plant
(``sim``) together; none of those three imports it.
"""
