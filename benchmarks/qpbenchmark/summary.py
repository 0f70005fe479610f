"""Median runtimes of qpbenchmark results CSVs, beside its report's shifted geometric means.

``python benchmarks/qpbenchmark/summary.py benchmarks/qpbenchmark/*.csv`` prints, per test set
and settings, each solver's rate of answers found and its median and 90th-percentile runtime
in microseconds (qpbenchmark's report gives success rates and ratios to the best solver only).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd


def summarize(csv: Path) -> str:
    df = pd.read_csv(csv)
    lines = [f"{csv.stem}: {df['problem'].nunique()} problems"]
    for settings, sub in df.groupby("settings"):
        by = sub.groupby("solver")
        found = by["found"].mean() * 100
        med, p90 = by["runtime"].median() * 1e6, by["runtime"].quantile(0.9) * 1e6
        row = ", ".join(
            f"{s} {found[s]:.0f}% {med[s]:.0f}/{p90[s]:.0f} us" for s in sorted(med.index)
        )
        lines.append(f"  {settings:14s} found %, median/p90 runtime: {row}")
    return "\n".join(lines)


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        print(summarize(Path(arg)))
