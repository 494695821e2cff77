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

from calligraphy.core.cache import cache_dir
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
    if path.is_file():
        saved = torch.load(path, map_location="cpu", weights_only=True)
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
