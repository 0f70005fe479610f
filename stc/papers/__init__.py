"""One package per reproduced paper, each holding that paper's whole formulation.

- ``p000_polishing``: adaptive sliding-mode force control for surface treatment (Sawyer).
- ``p001_belt_grinding``: sliding-mode iterative learning force control for belt grinding.
- ``p002_cooperative_sanding``: cooperative sanding with approach and boundary constraints (KR6).
- ``p003_tracking``: integrated sliding-mode algorithms for trajectory tracking (PUMA-560).

Each package's controller registers itself (``stc.controllers.register_controller``); the
paper's plant and scene are in ``sim``, its reproduction notes in ``docs/reproduction.md`` (000) and
``docs/reproduction_00N.md``.
"""
