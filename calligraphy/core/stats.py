"""Mean and 95% confidence interval over seeds: the one number each table cell reports."""

from __future__ import annotations

import math
from typing import Iterable

from scipy import stats

__all__ = ["mean_ci"]


def mean_ci(values: Iterable[float | None], level: float = 0.95) -> dict:
    """{"n", "mean", "std", "half_width", "values"} over the finite values (None and NaN are dropped:
    a seed that lacks a metric is not a zero).

    ``half_width`` is the Student-t interval, t_{(1+level)/2, n-1} * std(ddof=1) / sqrt(n): with a
    handful of seeds the normal 1.96 would understate it (t is 4.30 for n = 3).  With one value
    there is no spread to estimate, so std and half_width are None, and with none the mean is None.
    """
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    n = len(vals)
    out = {"n": n, "mean": None, "std": None, "half_width": None, "values": vals}
    if n == 0:
        return out
    out["mean"] = sum(vals) / n
    if n == 1:
        return out
    std = math.sqrt(sum((v - out["mean"]) ** 2 for v in vals) / (n - 1))
    out["std"] = std
    out["half_width"] = float(stats.t.ppf(0.5 + level / 2, n - 1)) * std / math.sqrt(n)
    return out
