"""The data set's ``crop`` normalisation of a batch of binary images, in torch on their device.

``envs.preprocess.fit_to_square`` then ``resize_binary`` crop one image on the host (OpenCV): the ink's
bounding box centred on a square canvas whose side is the box's longer side over ``1 - 2 * margin``,
area-averaged to ``size`` and re-binarised at half coverage.  Here the same crop is two matrix products a
batch (``rows @ image @ cols^T``, each weight the overlap of an output pixel's cell with an input pixel),
with no host test: a GPU's training states are cropped where they were written, and a CUDA graph replays it.
"""

from __future__ import annotations

import torch

__all__ = ["crop_to_square"]


def _first_and_end(any_ink: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, N) bool -> (B,) index of the first True and one past the last (0 and N where none)."""
    n = any_ink.shape[1]
    first = any_ink.int().argmax(1)
    end = n - any_ink.flip(1).int().argmax(1)
    return first, end


def _area_weights(start: torch.Tensor, scale: torch.Tensor, size: int, n: int) -> torch.Tensor:
    """(B, size, n): output pixel i covers the input interval [start + i scale, start + (i + 1) scale);
    its weight on input pixel r is the overlap with [r, r + 1) over ``scale`` (an area average)."""
    i = torch.arange(size, device=start.device, dtype=torch.float64)
    r = torch.arange(n, device=start.device, dtype=torch.float64)
    lo = start[:, None, None] + i[None, :, None] * scale[:, None, None]
    hi = lo + scale[:, None, None]
    overlap = (torch.minimum(hi, r + 1) - torch.maximum(lo, r)).clamp_min(0.0)
    return overlap / scale[:, None, None]


def crop_to_square(images: torch.Tensor, margin: float, size: int) -> torch.Tensor:
    """(B, 1, H, W) binary -> (B, 1, size, size) float {0, 1}: each image's ink cropped as the data set
    crops a stroke (``fit_to_square`` then ``resize_binary``: the same pixels, reductions and enlargements,
    tests/test_pathwise.py); an image without ink stays empty."""
    ink = images[:, 0] > 0.5
    top, bottom = _first_and_end(ink.any(2))
    left, right = _first_and_end(ink.any(1))
    h, w = bottom - top, right - left
    side = torch.ceil(torch.maximum(h, w).double() / (1.0 - 2.0 * margin))
    y0 = torch.div(side.long() - h, 2, rounding_mode="floor")
    x0 = torch.div(side.long() - w, 2, rounding_mode="floor")
    scale = side / size  # canvas pixels per output pixel
    rows = _area_weights((top - y0).double(), scale, size, ink.shape[1])
    cols = _area_weights((left - x0).double(), scale, size, ink.shape[2])
    area = rows @ ink.double() @ cols.transpose(1, 2)
    out = (area >= 0.5).to(images.dtype)
    return torch.where(ink.flatten(1).any(1)[:, None, None], out, torch.zeros_like(out))[:, None]
