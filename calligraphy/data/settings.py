"""What identifies a data set's images, for the caches keyed by it (fitted waypoints, stroke-feature
extractors, the real-vs-real floor); here, not in ``calligraphy.eval``, so that a training run that
reads the fitted waypoints does not load the evaluation's libraries."""

from __future__ import annotations

import hashlib

import numpy as np


def dataset_settings(dataset) -> dict:
    """The settings that fix a data set's images, plus a digest of the images and labels themselves
    (so a folder of the user's images, or a change in rasterisation, gets its own extractor)."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(dataset.images.numpy()).tobytes())
    digest.update(np.ascontiguousarray(dataset.labels.numpy()).tobytes())
    settings = {
        "type": type(dataset).__name__,
        "classes": list(dataset.classes),
        "split": getattr(dataset, "split", None),
        "max_per_class": getattr(dataset, "max_per_class", None),
        "test_fraction": getattr(dataset, "test_fraction", None),
        "seed": getattr(dataset, "seed", None),
        "resolution": int(dataset.images.shape[-1]),
        "normalisation": getattr(dataset, "normalisation", None),
        "margin": getattr(dataset, "margin", None),
        "n": len(dataset.labels),
        "images_sha256": digest.hexdigest(),
    }
    return settings
