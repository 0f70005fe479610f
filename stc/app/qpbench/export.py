"""`stc export RUN_DIR --format qpbenchmark`: every level QP of a run, as a qpbenchmark test set.

The main run's recorded hierarchies (``<label>.hierarchies.npz``, :mod:`stc.app.qpbench.record`)
are solved again, tick by tick, by a :class:`solvers.cascade.CascadeResolver` whose backend is a
:class:`~stc.app.qpbench.capture.CapturingBackend`: each level's QP is captured exactly as the
cascade poses it to a backend (the form and variant of the run's resolver, ``reduced`` for a pinv
run; equilibrated to order 1), while a real backend (``daqp`` unless told) answers it so that the
next level is posed from a real answer. Written under ``DIR``:

* ``problems/<name>.npz``: one ``qpsolvers.Problem`` per distinct QP (``Problem.save``), named
  ``t<tick>_l<level>`` (level 1 the highest). Bitwise-identical QPs (same ``P, q, A, b, G, h``)
  are written once, under the name of their first tick; ``index.json`` lists the rest.
* ``answers.npz``: the cascade's own answer to each problem (the delegate backend's ``x``).
* ``index.json``: per problem its tick, level, shape, status and duplicates; the summary.
* ``<module>.py``: a qpbenchmark test set (``qpbenchmark.TestSet``) that loads ``problems/``;
  ``python DIR/<module>.py run`` runs the benchmark and writes ``DIR/results/<module>.{csv,md}``.
"""

from __future__ import annotations

import hashlib
import json
import re
import time
from pathlib import Path

import numpy as np

from stc import __version__
from stc.app.qpbench import record
from stc.app.qpbench.capture import capturing_cascade
from stc.app.run_folder import label_file
from stc.atomic import write_json_atomic, write_text_atomic
from stc.errors import InputValueError, require_extra

#: the delegate backend when the run's own resolver is not a cascade (pinv)
DEFAULT_BACKEND = "daqp"
#: qpbenchmark's runtime tolerance for these problems (s): generous, not the control tick, so
#: that a shared machine's preemption does not count as a solver failure
RUNTIME_S = 1.0


def find_recording(run_dir: Path) -> Path:
    """The main run's ``<label>.hierarchies.npz`` (the manifest names the main resolver)."""
    try:
        label = json.loads((run_dir / "manifest.json").read_text())["resolver"]
        path = run_dir / f"{label_file(label)}{record.SUFFIX}"
        if path.is_file():
            return path
    except (OSError, ValueError, KeyError, TypeError):
        pass
    found = sorted(run_dir.glob(f"*{record.SUFFIX}"))
    if len(found) != 1:
        raise InputValueError(
            f"{str(run_dir)!r}: expected one *{record.SUFFIX} (a run folder of `stc run`), "
            f"found {len(found)}"
        )
    return found[0]


def _qpsolvers():
    return require_extra("qpsolvers", "qpbench", "the qpbenchmark export")


def module_name(scenario: str) -> str:
    """The test-set module's name: ``stc_<scenario>``, a Python identifier."""
    return "stc_" + re.sub(r"[^a-z0-9_]", "_", scenario.lower())


def class_name(module: str) -> str:
    """The class qpbenchmark looks for in ``module.py`` (its own rule, ``load_test_set``)."""
    return module.title().replace("_", "")


def levels_solved(hierarchy, ranks, qp_native: bool) -> list[int]:
    """Indices of the levels the cascade hands to its backend, in order (its skip rules: a
    level of rank 0 has no QP, unless the QP-native variant carries inequality rows there)."""
    out, rows = [], 0
    for i, lv in enumerate(hierarchy.levels):
        if qp_native:
            rows += lv.split()[2].shape[0]
        if ranks[i] > 0 or (qp_native and rows):
            out.append(i)
    return out


def _key(p) -> bytes:
    h = hashlib.sha1()
    for a in (p.P, p.q, p.A, p.b, p.G, p.h):
        h.update(repr(a.shape).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.digest()


def export_qpbenchmark(
    run_dir,
    out,
    backend: str | None = None,
    form: str | None = None,
    qp_native: bool | None = None,
    module: str | None = None,
    every: int = 1,
    progress=None,
) -> dict:
    """Write the run's level QPs and a qpbenchmark test set under ``out``; return the summary.

    ``backend``, ``form`` and ``qp_native`` default to the run's own resolver (a pinv run: the
    reduced equality cascade on :data:`DEFAULT_BACKEND`). ``every``: pose the QPs of every
    ``every``-th tick only (a level's QP depends on its own tick alone, so a stride keeps a long
    run's set small without changing one QP). ``progress(done, total)`` is called as it goes.
    """
    qpsolvers = _qpsolvers()
    t0 = time.perf_counter()
    run_dir, out = Path(run_dir), Path(out)
    source = find_recording(run_dir)
    hierarchies, x_rec, found, meta = record.load(source)
    if meta.get("format") != record.FORMAT:
        raise InputValueError(f"{source}: format {meta.get('format')!r}, expected {record.FORMAT}")
    cascade_run = meta["method"] == "cascade"
    backend = backend or (meta["backend"] if cascade_run else DEFAULT_BACKEND)
    form = form or meta["form"]
    qp_native = bool(meta["qp_native"] if qp_native is None else qp_native)
    module = module or module_name(meta["scenario"])
    if not (isinstance(every, int) and every >= 1):
        raise InputValueError(f"every must be an integer >= 1, got {every!r}")
    if not module.isidentifier():
        raise InputValueError(f"test-set module name {module!r} is not a Python identifier")
    problems_dir = out / "problems"
    results = out / "results"
    if results.is_dir() and any(results.iterdir()):
        raise InputValueError(
            f"{str(out)!r} holds qpbenchmark results of an earlier export ({results}); "
            "qpbenchmark would reuse them for problems of the same name: export to a fresh folder"
        )
    problems_dir.mkdir(parents=True, exist_ok=True)
    results.mkdir(exist_ok=True)  # qpbenchmark writes its CSV and report there
    for stale in problems_dir.glob("*.npz"):
        stale.unlink()

    options = {"rtol": meta["rtol"], "form": form, "qp_native": qp_native}
    if meta.get("accuracy"):
        options["accuracy"] = meta["accuracy"]
    resolver, capture = capturing_cascade(backend, **options)
    agree, failed, unmapped = [], 0, 0
    per_tick: list[tuple[int, list[int]]] = []
    for i, h in enumerate(hierarchies):
        if progress is not None:
            progress(i + 1, len(hierarchies))
        if i % every:
            continue
        capture.start_tick(i)
        before = len(capture.captured)
        sol = resolver.solve(h)
        calls = len(capture.captured) - before
        lv = levels_solved(h, sol.level_ranks, qp_native)[:calls]
        if len(lv) != calls:
            unmapped += calls - len(lv)
        per_tick.append((i, lv))
        if not sol.found:
            failed += 1
        elif found[i] and not qp_native:
            scale = max(1.0, float(np.abs(x_rec[i]).max()))
            agree.append(float(np.abs(sol.x - x_rec[i]).max()) / scale)

    levels = {i: lv for i, lv in per_tick}
    first: dict[bytes, dict] = {}
    entries, answers = [], {}
    for c in capture.captured:
        lv = levels[c.tick]
        level = lv[c.call] + 1 if c.call < len(lv) else None
        name = f"t{c.tick:05d}_" + (f"l{level}" if level is not None else f"q{c.call}")
        key = _key(c.problem)
        if key in first:
            first[key]["duplicates"].append(name)
            continue
        p = c.problem
        qp = qpsolvers.Problem(
            p.P,
            p.q,
            p.G if p.G.shape[0] else None,
            p.h if p.G.shape[0] else None,
            p.A if p.A.shape[0] else None,
            p.b if p.A.shape[0] else None,
        )
        qp.save(str(problems_dir / f"{name}.npz"))
        if c.x is not None:
            answers[name] = c.x
        entry = {
            "name": name,
            "tick": c.tick,
            "level": level,
            "n": int(p.P.shape[0]),
            "m_eq": int(p.A.shape[0]),
            "m_in": int(p.G.shape[0]),
            "status": c.status,
            "duplicates": [],
        }
        first[key] = entry
        entries.append(entry)
    np.savez(out / "answers.npz", **answers)

    per_level: dict[str, int] = {}
    for e in entries:
        k = str(e["level"])
        per_level[k] = per_level.get(k, 0) + 1
    summary = {
        "stc": __version__,
        "run_dir": str(run_dir),
        "recording": source.name,
        "scenario": meta["scenario"],
        "run_resolver": meta["resolver"],
        "Ts": meta["Ts"],
        "ticks": len(hierarchies),
        "every": every,
        "ticks_posed": len(per_tick),
        "cascade": {"backend": backend, **options},
        "qps_posed": len(capture.captured),
        "problems": len(entries),
        "duplicates": len(capture.captured) - len(entries),
        "problems_per_level": per_level,
        "unmapped_qps": unmapped,
        "failed_ticks": failed,
        # the export's cascade against the run's own answers, max |dx| / max(1, |x|) over ticks
        "max_disagreement_with_run": max(agree) if agree else None,
        "module": f"{module}.py",
        "test_set_class": class_name(module),
        "wall_s": time.perf_counter() - t0,
    }
    write_json_atomic(out / "index.json", {"summary": summary, "problems": entries})
    write_text_atomic(out / f"{module}.py", _test_set_source(module, summary))
    return summary


def _test_set_source(module: str, s: dict) -> str:
    c = s["cascade"]
    variant = "QP-native" if c["qp_native"] else f"{c['form']} form"
    title = f"stc control-tick QPs: {s['scenario']} ({variant})"
    description = (
        f"Every level QP a task-priority cascade ({variant}, rtol {c['rtol']:g}, equilibrated "
        f"to order 1) posed to its backend at {s['ticks_posed']} of the {s['ticks']} control ticks "
        f"(every {s['every']}, Ts = {s['Ts']:g} s) "
        f"of the stc '{s['scenario']}' scenario, closed loop in MuJoCo (run resolver "
        f"{s['run_resolver']}): {s['qps_posed']} QPs, {s['problems']} distinct ones (bitwise "
        f"duplicates written once). Made by stc {s['stc']} `stc export --format qpbenchmark`."
    )
    return _TEMPLATE.format(
        module=module,
        cls=class_name(module),
        title=json.dumps(title),
        description=json.dumps(description),
        runtime=RUNTIME_S,
    )


_TEMPLATE = '''#!/usr/bin/env python3
"""qpbenchmark test set written by `stc export --format qpbenchmark`: {module}.

Run it with ``python {module}.py run --author NAME`` (or ``qpbenchmark {module}.py run``); the
results go to ``results/{module}.csv`` and the report to ``results/{module}.md``.
"""

import os
from typing import Iterator

import qpbenchmark
from qpbenchmark.benchmark import main
from qpbenchmark.problem import Problem

HERE = os.path.dirname(os.path.abspath(__file__))


class {cls}(qpbenchmark.TestSet):
    """Control-tick QPs of a task-priority cascade: small and dense, one per level and tick."""

    @property
    def description(self) -> str:
        return {description}

    @property
    def title(self) -> str:
        return {title}

    @property
    def sparse_only(self) -> bool:
        return False  # small dense problems: every solver qpsolvers has

    def define_tolerances(self, runtime: float = {runtime}) -> None:
        """qpbenchmark's four tolerance groups, with a runtime limit of {runtime} s per QP."""
        super().define_tolerances(runtime=runtime)

    def __init__(self):
        super().__init__()
        self.data_dir = os.path.join(HERE, "problems")

    def __iter__(self) -> Iterator[Problem]:
        for fname in sorted(os.listdir(self.data_dir)):
            if fname.endswith(".npz"):
                yield Problem.load(os.path.join(self.data_dir, fname))


if __name__ == "__main__":
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    main(
        test_set_path=os.path.abspath(__file__),
        results_path=os.path.join(HERE, "results", "{module}.csv"),
    )
'''
