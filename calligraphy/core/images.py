"""Images to look at: strokes laid out in a grid, written as PNG files."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import torch


def grid_image(rows: list[torch.Tensor], scale: int = 3, gap: int = 2) -> np.ndarray:
    """Rows of (K, 1, H, W) {0,1} images -> one uint8 image, black ink on white, grey separators."""
    k = max(len(r) for r in rows)
    h, w = rows[0].shape[-2:]
    canvas = np.full((len(rows) * (h + gap) + gap, k * (w + gap) + gap), 160, np.uint8)
    for i, row in enumerate(rows):
        for j, img in enumerate(row):
            y, x = gap + i * (h + gap), gap + j * (w + gap)
            canvas[y : y + h, x : x + w] = (255 * (1.0 - img[0].clamp(0, 1).cpu().numpy())).astype(np.uint8)
    return cv2.resize(canvas, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)


def write_png(path: Path, image: np.ndarray) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), image):
        raise OSError(f"could not write {path}")
    return path
