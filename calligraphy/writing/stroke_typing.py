"""A stroke's type (a cnchar letter) from its centre line, and the order of a character's strokes.

**Type.** A nearest-neighbour vote over the data's own medians (the training split's, 58,000 strokes):
each centre line resampled to ``POINTS`` points by arc length, taken from its start and divided by its
length, plus its length as a share of the character box.  The vote of the ``K`` nearest is the type.
On the test split's 14,487 medians it is right for 98.8% of strokes (``python -m
calligraphy.writing.stroke_typing`` prints the figure); a network of two hidden layers of 128 trained on
the same features (Adam, 20 epochs) scores 98.7%, so the nearest neighbours are kept: nothing to train
or ship.

**Order**, by the usual rules: top before bottom and left before right (a stroke's start, in bands of
``BAND`` of the box), then a horizontal stroke before the vertical one that crosses it (十: 横 first).
Enclosure before closing follows from top-before-bottom: a frame's closing 横 starts lowest.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import torch

from calligraphy.data import load_records
from calligraphy.data.dataset import character_split
from calligraphy.data.raster import resample_polyline

POINTS = 8
K = 5
BAND = 0.125  # top-before-bottom compares starts in bands of this share of the box


def features(polylines: list[np.ndarray]) -> np.ndarray:
    """(N, 2 * POINTS + 1) per centre line (u, v in the character box): its shape and its length."""
    out = []
    for p in polylines:
        q = resample_polyline(np.asarray(p, np.float64), POINTS)
        length = float(np.linalg.norm(np.diff(np.asarray(p, np.float64), axis=0), axis=1).sum())
        out.append(np.concatenate([((q - q[0]) / max(length, 1e-6)).ravel(), [length]]))
    return np.asarray(out, np.float32)


def data_medians(split: str) -> tuple[list[np.ndarray], np.ndarray]:
    """The data's medians (u, v in the character box) of one split and their type letters."""
    recs = load_records()
    in_test = character_split(recs, 0.2, 0)
    idx = np.nonzero(in_test == (split == "test"))[0]
    medians = [np.stack([m[:, 0] / 1024.0, (900.0 - m[:, 1]) / 1024.0], 1) for m in map(recs.median, idx)]
    return medians, recs.types[idx]


@lru_cache(maxsize=1)
def training_set() -> tuple[torch.Tensor, np.ndarray]:
    medians, types = data_medians("train")
    return torch.from_numpy(features(medians)), types


def stroke_types(polylines: list[np.ndarray]) -> list[str]:
    """The type letter of each centre line (u, v in the character box), by the K nearest data medians."""
    train, types = training_set()
    nearest = torch.cdist(torch.from_numpy(features(polylines)), train).topk(K, largest=False).indices.numpy()
    out = []
    for row in nearest:
        letters, counts = np.unique(types[row], return_counts=True)
        out.append(str(letters[np.argmax(counts)]))
    return out


def crosses(a: np.ndarray, b: np.ndarray, tol: float = 0.02) -> bool:
    """Whether two centre lines pass within ``tol`` of each other away from both ends."""
    d = np.linalg.norm(a[:, None] - b[None], axis=-1)
    i, j = np.unravel_index(np.argmin(d), d.shape)
    return bool(d[i, j] < tol and 0 < i < len(a) - 1 and 0 < j < len(b) - 1)


def is_horizontal(p: np.ndarray) -> bool:
    d = p[-1] - p[0]
    return abs(d[0]) > 2 * abs(d[1])


def is_vertical(p: np.ndarray) -> bool:
    d = p[-1] - p[0]
    return abs(d[1]) > 2 * abs(d[0])


def writing_order(polylines: list[np.ndarray]) -> list[int]:
    """Indices of the strokes (u, v centre lines) in writing order."""
    base = sorted(range(len(polylines)), key=lambda k: (int(polylines[k][0][1] / BAND), polylines[k][0][0]))
    order = list(base)
    for h in base:  # a horizontal before each vertical it crosses, where the vertical came first
        if not is_horizontal(polylines[h]):
            continue
        before = [
            v for v in order[: order.index(h)] if is_vertical(polylines[v]) and crosses(polylines[h], polylines[v])
        ]
        if before:
            order.remove(h)
            order.insert(order.index(before[0]), h)
    return order


def main() -> None:
    """Print the nearest-neighbour typing's accuracy on the test split's medians."""
    medians, types = data_medians("test")
    predicted = stroke_types(medians)
    print(f"nearest-neighbour stroke types: {np.mean(np.asarray(predicted) == types):.3f} of {len(types)} test medians")


if __name__ == "__main__":
    main()
