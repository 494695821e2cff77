"""Fitted waypoints as a cached data product: a data set's strokes fitted once per (data set, robot,
fit settings), like the real-vs-real floor, and reused by every run that needs them (the ``fit``
row of the evaluation, behaviour cloning)."""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path

import torch

from calligraphy.core.cache import cache_dir, read_cached
from calligraphy.core.checkpoint import save_atomic
from calligraphy.data.settings import dataset_settings
from calligraphy.fit.optimise import FitConfig, FitResult, fit_strokes
from envs import WriterConfig

__all__ = ["fitted"]


def _key(dataset, writer: WriterConfig, config: FitConfig) -> str:
    blob = json.dumps(
        [dataset_settings(dataset), writer.output_settings(), asdict(config)], sort_keys=True, default=str
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def check_fitted(saved, n: int) -> None:
    """A ValueError unless ``saved`` holds the fit of ``n`` images: actions (n, 3 x waypoints), ious (n,)."""
    actions, iou, start = saved["actions"], saved["iou"], saved["start_iou"]
    if not all(isinstance(t, torch.Tensor) for t in (actions, iou, start)):
        raise TypeError("not tensors")
    if actions.ndim != 2 or actions.shape[0] != n or actions.shape[1] % 3 or iou.shape != (n,) or start.shape != (n,):
        raise ValueError(f"shapes {tuple(actions.shape)}, {tuple(iou.shape)}, {tuple(start.shape)} for {n} images")
    if not bool(torch.isfinite(actions).all()):
        raise ValueError("actions that are not finite")


def fitted(
    dataset,
    writer: WriterConfig | None = None,
    config: FitConfig | None = None,
    device="cpu",
    cache: str | os.PathLike | None = None,
) -> FitResult:
    """``fit_strokes`` of every image of ``dataset``, read from the cache when it was fitted before."""
    writer, config = writer or WriterConfig(), config or FitConfig()
    path = Path(cache if cache is not None else cache_dir()) / f"fitted_{_key(dataset, writer, config)}.pt"
    saved = read_cached(path, lambda s: check_fitted(s, len(dataset.images)))
    if saved is not None:
        return FitResult(actions=saved["actions"], iou=saved["iou"], start_iou=saved["start_iou"])
    result = fit_strokes(dataset.images, writer, config, device)
    save_atomic({"actions": result.actions, "iou": result.iou, "start_iou": result.start_iou}, path)
    return result


def fitted_waypoints(dataset, writer=None, config=None, device="cpu", cache=None) -> torch.Tensor:
    """(N, n, 3) float32 (u, v, z) in [0, 1]: the waypoints fitted to each of ``dataset``'s images by
    gradient descent through the differentiable writer, from the images alone; fitted once per
    (data set, robot ``writer``, fit ``config``) and cached (``fitted``)."""
    result = fitted(dataset, writer, config, device, cache)
    return result.actions.reshape(len(dataset), -1, 3).float()
