"""The floor (design.md 5): the metrics between two random halves of the real images, per class.

No method can expect to score below it: it is the distance between two samples of the real data
themselves.  A method is judged by its distance to the floor, not to zero.  Each half holds n/2
images of a class, and FID grows as sets shrink, so the floor of n/2-image halves sits slightly
above what two n-image sets of the same distribution would score.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import torch
from torch import nn

from calligraphy.eval.metrics import compare, compute_features

__all__ = ["floor", "split_halves"]


def split_halves(labels: torch.Tensor, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """Indices of two disjoint halves, each class split in two at random (seeded)."""
    labels = torch.as_tensor(labels).cpu().numpy()
    rng = np.random.default_rng(seed)
    a, b = [], []
    for k in np.unique(labels):
        idx = rng.permutation(np.nonzero(labels == k)[0])
        a.append(idx[: len(idx) // 2])
        b.append(idx[len(idx) // 2 : 2 * (len(idx) // 2)])  # equal halves: an odd one out is dropped
    cat = lambda parts: torch.from_numpy(np.sort(np.concatenate(parts))).long()  # noqa: E731
    return cat(a), cat(b)


def floor(
    dataset,
    extractors: Mapping[str, nn.Module],
    seed: int = 0,
    *,
    features: Mapping[str, torch.Tensor] | None = None,
    kid: bool = True,
) -> dict:
    """``compare`` between two random halves of ``dataset``'s images (per class and "all").

    ``features`` (name -> (N, d) of the whole data set, from ``compute_features``) are reused when
    given, so several seeds cost one Inception pass.
    """
    feats = dict(features) if features is not None else compute_features(dataset.images, extractors)
    a, b = split_halves(dataset.labels, seed)
    labels = dataset.labels.cpu()
    return compare(
        None,
        labels[a],
        None,
        labels[b],
        list(dataset.classes),
        extractors,
        real_features={n: f[a] for n, f in feats.items()},
        fake_features={n: f[b] for n, f in feats.items()},
        kid=kid,
        seed=seed,
    )
