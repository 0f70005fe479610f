"""C export of the 000 control tick: a CasADi graph of one tick, compiled and called by ctypes.

- :mod:`stc.codegen.tick_000`: the SX graph of one whole tick, its state included;
- :mod:`stc.codegen.solve_000`: the pinv answer of the 000 hierarchy in closed form, and the
  certificate (``valid``) that the pinv would take the same rank decisions;
- :mod:`stc.codegen.layout`: the flat state and its exchange with the Python controller;
- :mod:`stc.codegen.compile`: C generation, the compile cache, ctypes calls, a C-side timer;
- :mod:`stc.codegen.compiled_tick`: ``CompiledTick000``, a drop-in for ``SurfaceTreatment``
  that falls back to the Python tick wherever the certificate fails.

See docs/codegen.md.
"""
