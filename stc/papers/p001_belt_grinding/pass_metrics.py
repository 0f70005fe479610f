"""001's figures of a pass (Tables 1 and 3, Figs. 20 and 34) and the reductions between passes.

Per pass, over the samples from the start of force control (first contact, Assumption 1) to the
end of the pass: the mean, standard deviation and variance of ``|f_x - f_xd|``; and the
peak-to-peak force in the steady part (from ``steady_after_s`` after first contact), 001's
"fluctuation" (5-6 N without learning, about 2 N after ten iterations). The reductions are
001's: ``1 - value(last pass) / value(first pass)``, in percent, the first pass being iteration 0
(the non-iterative law, Table 3's first row).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

STATS = ("mean", "std", "var")
#: 001 section 5: the reductions of mean, std and variance of |force error| after 10 iterations
PAPER_REDUCTIONS_PCT = {"plane": (46.0, 38.0, 62.0), "curved": (51.0, 45.0, 70.0)}


def pass_stats(force: np.ndarray, f_xd: float, steady_from: int) -> dict:
    """Figures of one pass from its force samples (N), force control on throughout.

    Args:
        force: normal force from first contact to the end of the pass.
        f_xd: desired force, N.
        steady_from: index into ``force`` where the steady part begins.
    """
    f = np.asarray(force, dtype=float)
    if f.size == 0:
        nan = float("nan")
        return {"mean": nan, "std": nan, "var": nan, "p2p": nan, "samples": 0}
    e = np.abs(f - f_xd)
    steady = f[steady_from:] if steady_from < f.size else f[-1:]
    return {
        "mean": float(e.mean()),
        "std": float(e.std()),
        "var": float(e.var()),
        "p2p": float(steady.max() - steady.min()),
        "samples": int(f.size),
    }


def reduction_pct(first: float, last: float) -> float:
    """``100 (1 - last / first)``: 001's reduction against the non-iterative pass."""
    return float(100.0 * (1.0 - last / first)) if first else float("nan")


def summarize(per_pass: Sequence[dict], prefix: str = "") -> dict:
    """Flat metrics of a run's passes: lists per pass and the reductions last vs first.

    Keys (with ``prefix``): ``mean_abs_error_N``, ``std_abs_error_N``, ``var_abs_error_N2``,
    ``p2p_steady_N`` (lists, pass 0 first), ``mean_abs_error_N_first``/``_last``,
    ``p2p_steady_N_first``/``_last``, ``reduction_mean_pct``, ``reduction_std_pct``,
    ``reduction_var_pct``, ``reduction_p2p_pct``, ``mean_monotone`` (the mean never rose from
    one pass to the next, Table 3).
    """
    if not per_pass:
        return {f"{prefix}passes": 0}
    col = {k: [p[k] for p in per_pass] for k in (*STATS, "p2p")}
    out = {
        f"{prefix}passes": len(per_pass),
        f"{prefix}mean_abs_error_N": col["mean"],
        f"{prefix}std_abs_error_N": col["std"],
        f"{prefix}var_abs_error_N2": col["var"],
        f"{prefix}p2p_steady_N": col["p2p"],
        f"{prefix}mean_abs_error_N_first": col["mean"][0],
        f"{prefix}mean_abs_error_N_last": col["mean"][-1],
        f"{prefix}p2p_steady_N_first": col["p2p"][0],
        f"{prefix}p2p_steady_N_last": col["p2p"][-1],
    }
    for key in (*STATS, "p2p"):
        out[f"{prefix}reduction_{key}_pct"] = reduction_pct(col[key][0], col[key][-1])
    out[f"{prefix}mean_monotone"] = bool(np.all(np.diff(col["mean"]) <= 0.0))
    return out
