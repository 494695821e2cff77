"""``fid``: the FID of two random feature sets of each size: ours (the low-rank trace where a set has
no more samples than dimensions) against torchmetrics' eigenvalues of the d x d S1 S2, and their
difference."""

from __future__ import annotations

import statistics
import time

import torch
from torchmetrics.image.fid import FrechetInceptionDistance

from calligraphy.bench.timing import emit
from calligraphy.core.machine import describe
from calligraphy.eval.metrics import Precomputed, fid_from_features

__all__ = ["bench_fid"]


def torchmetrics_fid(a: torch.Tensor, b: torch.Tensor) -> float:
    metric = FrechetInceptionDistance(feature=Precomputed(a.shape[1]))
    metric.set_dtype(torch.float64)
    metric.update(a, real=True)
    metric.update(b, real=False)
    return float(metric.compute())


def bench_fid(args) -> None:
    gen = torch.Generator().manual_seed(0)
    for n in (int(v) for v in args.n.split(",")):
        a = torch.randn(n, args.dim, generator=gen, dtype=torch.float64)
        b = torch.randn(n, args.dim, generator=gen, dtype=torch.float64) * 1.1 + 0.05
        row = {"bench": "fid", "machine": describe(torch.device("cpu")), "n": n, "dim": args.dim}
        for name, fn in (("ours", fid_from_features), ("torchmetrics", torchmetrics_fid)):
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                row[f"fid_{name}"] = fn(a, b)
                times.append(1000 * (time.perf_counter() - t0))
            row[f"{name}_ms"] = round(statistics.median(times), 2)
        row["relative_difference"] = abs(row["fid_ours"] - row["fid_torchmetrics"]) / row["fid_torchmetrics"]
        emit(row, args.json)
