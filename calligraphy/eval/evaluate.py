"""Conveniences for ``python -m calligraphy.eval``: the standard extractors, and written images vs the
training set in one call, with the real set's features cached on disk (the Inception pass over
~2,900 training images takes minutes on a CPU and is the same for every run)."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Mapping

import torch
from torch import nn

from calligraphy.core.cache import read_cached
from calligraphy.core.checkpoint import save_atomic, write_json_atomic
from calligraphy.eval.floor import floor
from calligraphy.eval.inception import InceptionFeatures
from calligraphy.eval.metrics import compare, compute_features
from calligraphy.eval.stroke_features import dataset_settings, load_or_train_stroke_features

__all__ = ["cached_floor", "evaluate_images", "make_extractors", "real_features"]


def make_extractors(
    dataset, cache_dir: str | os.PathLike, inception: bool = True, **stroke_kwargs
) -> dict[str, nn.Module]:
    """{"stroke": the data set's cached stroke-feature extractor, "inception": TF-FID Inception}
    (the latter only when ``inception``); ``stroke_kwargs`` go to ``load_or_train_stroke_features``."""
    extractors: dict[str, nn.Module] = {"stroke": load_or_train_stroke_features(dataset, cache_dir, **stroke_kwargs)}
    if inception:
        extractors["inception"] = InceptionFeatures()
    return extractors


def check_features(features, n: int) -> None:
    """A ValueError unless ``features`` is an (n, d) float tensor of finite numbers."""
    if not isinstance(features, torch.Tensor) or features.ndim != 2 or features.shape[0] != n:
        raise ValueError(f"{type(features).__name__} {tuple(getattr(features, 'shape', ()))}, not ({n}, d) features")
    if not features.is_floating_point() or not bool(torch.isfinite(features).all()):
        raise ValueError("features that are not finite numbers")


def check_floor(part) -> None:
    """A ValueError unless ``part`` is the floor's {class: {metric: number or null}}."""
    if not isinstance(part, dict) or not part:
        raise ValueError(f"a {type(part).__name__}, not the floor's classes")
    for values in part.values():
        if not isinstance(values, dict) or not all(v is None or isinstance(v, (int, float)) for v in values.values()):
            raise ValueError("a class whose values are not numbers")


def real_features(
    dataset, extractors: Mapping[str, nn.Module], cache_dir: str | os.PathLike | None = None
) -> dict[str, torch.Tensor]:
    """name -> (N, d) float64 features of ``dataset.images``; cached under ``cache_dir`` per
    (data set, extractor) when given.  An extractor without a ``cache_key`` is never cached."""
    out = {}
    for name, ex in extractors.items():
        key = getattr(ex, "cache_key", None)
        if cache_dir is None or key is None:
            out.update(compute_features(dataset.images, {name: ex}))
            continue
        digest = hashlib.sha256(json.dumps([dataset_settings(dataset), key], sort_keys=True).encode()).hexdigest()[:16]
        path = Path(cache_dir) / f"features_{name}_{digest}.pt"
        cached = read_cached(path, lambda t: check_features(t, len(dataset.images)))
        if cached is not None:
            out[name] = cached
        else:
            out.update(compute_features(dataset.images, {name: ex}))
            save_atomic(out[name], path)
    return out


def evaluate_images(
    real_ds,
    written_images: torch.Tensor,
    written_labels: torch.Tensor,
    extractors: Mapping[str, nn.Module],
    *,
    cache_dir: str | os.PathLike | None = None,
    kid: bool = True,
    seed: int = 0,
) -> dict:
    """``compare`` of the written images against ``real_ds`` (labels index ``real_ds.classes``),
    per class letter (each row also carries the class's Chinese ``name``) and "all"."""
    result = compare(
        None,
        real_ds.labels,
        written_images,
        written_labels,
        list(real_ds.classes),
        extractors,
        real_features=real_features(real_ds, extractors, cache_dir),
        kid=kid,
        seed=seed,
    )
    for letter, name in zip(real_ds.classes, real_ds.class_names):
        result[letter] = {"name": name, **result[letter]}
    return result


def cached_floor(
    dataset, extractors: Mapping[str, nn.Module], cache_dir: str | os.PathLike | None, seed: int = 0
) -> dict:
    """``floor`` (real vs real halves), one extractor at a time, each cached under ``cache_dir`` per
    (data set, extractor, seed): it is the same for every run on that data set, and its 2048-d
    FIDs and KIDs cost about as much as a run's own Inception metrics."""
    feats = real_features(dataset, extractors, cache_dir)
    merged: dict = {}
    for name, ex in extractors.items():
        key = getattr(ex, "cache_key", None)
        path = None
        if cache_dir is not None and key is not None:
            digest = hashlib.sha256(
                json.dumps([dataset_settings(dataset), key, "floor", seed], sort_keys=True).encode()
            ).hexdigest()[:16]
            path = Path(cache_dir) / f"floor_{name}_{digest}.json"
        part = None if path is None else read_cached(path, check_floor, load=lambda p: json.loads(p.read_text()))
        if part is None:
            part = floor(dataset, {name: ex}, seed, features={name: feats[name]})
            if path is not None:
                write_json_atomic(path, part)
        for cls, values in part.items():
            merged.setdefault(cls, {}).update(values)
    return merged
