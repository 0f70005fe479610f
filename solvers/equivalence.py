"""Cross-validation of the cascade backends against the pinv resolver on random hierarchies.

For each draw the pinv answer (000 eq. (6)-(7)) is the reference; every cascade backend solves
the same hierarchy with the same ``rtol`` and its relative disagreement
(:func:`solvers.draws.relative_disagreement`) is recorded. A backend that returns no answer on a
draw counts as a failure on that draw, and failures make the check fail like a disagreement does.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from solvers.draws import PROFILE_SETS, draw_hierarchy, relative_disagreement
from solvers.pinv import PinvResolver
from solvers.qp import available
from solvers.registry import CascadeLike, capabilities, cascade_resolver, compiled_cascades
from stc.errors import ConfigError
from stc.validate import int_option


def resolver_key(backend: str, form: str) -> str:
    return f"cascade:{backend}" + ("" if form == "reduced" else f":{form}")


def cascades_to_check(
    backends: Iterable[str], forms: Iterable[str], rtol: float, inequality_rows: bool
) -> tuple[dict[str, CascadeLike], dict[str, dict]]:
    """``(resolvers, skipped)``: each backend's cascade in the forms it declares (daqp-c: the
    reduced form only), keyed by :func:`resolver_key`; with ``inequality_rows``, a backend
    whose capabilities do not declare them is ``{"skipped": reason}`` instead."""
    resolvers: dict[str, CascadeLike] = {}
    skipped: dict[str, dict] = {}
    for b in backends:
        caps = capabilities(b)
        for f in forms:
            if f not in caps.forms:
                continue
            if inequality_rows and not caps.inequality_rows:
                skipped[resolver_key(b, f)] = {"skipped": "capabilities: no inequality_rows"}
            else:
                resolvers[resolver_key(b, f)] = cascade_resolver(b, rtol=rtol, form=f)
    return resolvers, skipped


def run_equivalence(
    draws: int = 200,
    seed: int = 0,
    rtol: float = 1e-2,
    backends: Iterable[str] | None = None,
    forms: Iterable[str] = ("reduced", "frozen"),
    progress: Callable[[int, int], None] | None = None,
    profile: str = "default",
) -> dict:
    """Run ``draws`` seeded hierarchies (the profiles of ``profile`` in turn, see
    :data:`solvers.draws.PROFILE_SETS`) through pinv and every backend.

    Returns a dict ``{key: {"draws", "failures", "max_rel", "median_rel", "max_rel_truncated",
    "truncated_draws", "median_solve_us", "worst_profile", "first_failure"}}``. Profiles with
    inequality rows run only the resolvers whose capabilities declare ``inequality_rows``; the
    others get an entry ``{"skipped": reason}``, and a draw the pinv reference itself does not
    solve (its active-set loop) is a failure of the entry ``"pinv"``.

    Raises:
        ConfigError: no draw, a negative seed, an unknown profile, or no resolver to check (a
            check of nothing would pass whatever the resolvers do).
    """
    int_option("equiv.draws", draws, 1)
    int_option("equiv.seed", seed, 0)
    if profile not in PROFILE_SETS:
        raise ConfigError(
            "equiv.profile", f"must be one of {sorted(PROFILE_SETS)}, got {profile!r}"
        )
    profiles = PROFILE_SETS[profile]
    rng = np.random.default_rng(seed)
    backends = list(backends) if backends is not None else available() + compiled_cascades()
    forms = list(forms)
    pinv = PinvResolver(rtol=rtol)
    exact = PinvResolver(rtol=0.0)
    rows = profile == "inequality"  # draws with inequality rows
    resolvers, skipped = cascades_to_check(backends, forms, rtol, rows)
    if not resolvers:
        raise ConfigError(
            "equiv.backend",
            f"no resolver to check for backends {backends} and forms {forms} (each backend "
            "solves the forms its capabilities declare: a compiled cascade the reduced one only)",
        )
    rel: dict[str, list[float]] = {k: [] for k in resolvers}
    rel_trunc: dict[str, list[float]] = {k: [] for k in resolvers}
    times: dict[str, list[float]] = {k: [] for k in resolvers}
    failures = dict.fromkeys(resolvers, 0)
    first_failure: dict[str, str] = {}
    worst_profile: dict[str, tuple[float, str]] = {k: (0.0, "") for k in resolvers}
    n_trunc, ref_failures, ref_first = 0, 0, ""
    for d in range(draws):
        kind = profiles[d % len(profiles)]
        h = draw_hierarchy(rng, kind, rtol)
        reference = pinv.solve(h)
        if not reference.found:  # nothing to compare with: the check fails on this draw
            ref_failures += 1
            ref_first = ref_first or f"draw {d} ({kind}): {reference.message}"
            if progress:
                progress(d + 1, draws)
            continue
        ref = reference.x
        truncated = relative_disagreement(exact.solve(h).x, ref) > 1e-6
        n_trunc += truncated
        for key, r in resolvers.items():
            sol = r.solve(h)
            if not sol.found:
                failures[key] += 1
                first_failure.setdefault(key, f"draw {d} ({kind}): {sol.message}")
                continue
            e = relative_disagreement(sol.x, ref)
            rel[key].append(e)
            times[key].append(sol.solve_time_s)
            if truncated:
                rel_trunc[key].append(e)
            if e > worst_profile[key][0]:
                worst_profile[key] = (e, kind)
        if progress:
            progress(d + 1, draws)
    out = {}
    for key in resolvers:
        values = rel[key]
        out[key] = {
            "draws": draws,
            "failures": failures[key],
            "max_rel": float(max(values)) if values else float("inf"),
            "median_rel": float(np.median(values)) if values else float("inf"),
            "max_rel_truncated": float(max(rel_trunc[key])) if rel_trunc[key] else 0.0,
            "truncated_draws": n_trunc,
            "median_solve_us": float(np.median(times[key]) * 1e6) if times[key] else None,
            "worst_profile": worst_profile[key][1],
            "accuracy": resolvers[key].accuracy,
        }
        if key in first_failure:
            out[key]["first_failure"] = first_failure[key]
    if ref_failures:
        out["pinv"] = {
            "draws": draws,
            "failures": ref_failures,
            "max_rel": 0.0,
            "median_rel": 0.0,
            "max_rel_truncated": 0.0,
            "truncated_draws": n_trunc,
            "median_solve_us": None,
            "worst_profile": "",
            "accuracy": CERTIFIED_ACCURACY,
            "first_failure": ref_first,
        }
    return {**out, **skipped}


#: the QP accuracy every certified backend declares
CERTIFIED_ACCURACY = 1e-9


def backend_tolerance(entry: dict, tolerance: float) -> float:
    """The bound a backend is held to: the tolerance, scaled up if it declares a looser accuracy.

    A backend accepted at a k times looser QP accuracy than the certified 1e-9 (HiGHS: 1e-8)
    cannot be expected to agree more tightly; it is held to k times the tolerance, and the table
    shows the bound that applied.
    """
    return tolerance * max(1.0, entry.get("accuracy", 0.0) / CERTIFIED_ACCURACY)


def passes(entry: dict, tolerance: float) -> bool:
    """A backend passes when it answered every draw and never disagreed beyond its bound (a
    backend skipped for its capabilities is not checked)."""
    if "skipped" in entry:
        return True
    return entry["failures"] == 0 and entry["max_rel"] <= backend_tolerance(entry, tolerance)


def format_table(results: dict, tolerance: float) -> str:
    """A plain-text table, one backend a row, worst first."""
    head = f"{'resolver':34s} {'draws':>5s} {'fail':>4s} {'max_rel':>9s} {'median':>9s} "
    head += f"{'trunc_max':>9s} {'med_us':>8s} {'bound':>7s}  verdict"
    lines = [head, "-" * len(head)]
    checked = [k for k in results if "skipped" not in results[k]]
    order = sorted(checked, key=lambda k: (-results[k]["failures"], -results[k]["max_rel"]))
    for k in order:
        e = results[k]
        us = f"{e['median_solve_us']:8.1f}" if e["median_solve_us"] is not None else "       -"
        verdict = "ok" if passes(e, tolerance) else "FAIL"
        lines.append(
            f"{k:34s} {e['draws']:5d} {e['failures']:4d} {e['max_rel']:9.2e} "
            f"{e['median_rel']:9.2e} {e['max_rel_truncated']:9.2e} {us} "
            f"{backend_tolerance(e, tolerance):7.0e}  {verdict}"
        )
    for k in results:
        if "skipped" in results[k]:
            lines.append(f"{k:34s} skipped ({results[k]['skipped']})")
    return "\n".join(lines)
