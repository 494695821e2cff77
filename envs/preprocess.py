"""Image preprocessing shared by the simulated camera and by user image folders (paper, section 3.4).

The paper's camera module does three things to a frame: crop the fixed board area, binarise, and
scale to the discriminator's input size.  Scans of a textbook go through the same binarise/resize
steps, optionally cropped to their ink (normalisation ``crop``), so the robot's writing and a user's
images meet the networks in the same form.  Everything here is plain OpenCV on numpy arrays.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["binarize", "fit_to_square", "flatten_paper", "resize_binary", "preprocess_image", "to_gray_uint8"]


def to_gray_uint8(image: np.ndarray) -> np.ndarray:
    """Any grayscale/BGR(A) image, uint8 or float in [0, 1], to HxW uint8."""
    image = np.asarray(image)
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[..., 0]
    if image.ndim == 3 and image.shape[2] in (3, 4):
        code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        image = cv2.cvtColor(image, code)
    if image.ndim != 2:
        raise ValueError(f"expected an HxW or HxWx{{1,3,4}} image, got shape {tuple(image.shape)}")
    if image.dtype != np.uint8:
        image = np.clip(np.asarray(image, dtype=np.float64) * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return image


PAPER_WINDOW = 0.3  # of the shorter side: the paper's level is read over windows this wide, wider than any
# stroke (a stroke is at most 24% of its character's box thick, calligraphy/writing/skeleton_graph.py)
PAPER_SIZE = 256  # px of the longer side at which the paper's level is estimated: light varies slowly
PAPER_FLOOR = 0.3  # the light on the paper falls to at most this share of its brightest: darker is ink (a blot
# wider than the window would otherwise be taken for paper in shadow)


def flatten_paper(gray: np.ndarray, ink_is_dark: bool = True) -> np.ndarray:
    """A uint8 image with the paper's level divided out: uneven light, a shadow, a grey or yellowed sheet.

    The paper's level at each pixel is the image closed (dark ink) or opened (light ink) over windows of
    ``PAPER_WINDOW`` of the shorter side, which removes every stroke and keeps the light; it is estimated
    on a copy of ``PAPER_SIZE`` px and resized back, and kept above ``PAPER_FLOOR`` of its brightest.  The image divided by it has paper at 255 (dark ink)
    and ink at its contrast to the paper around it, so one global threshold (Otsu's) then separates
    them under any light.  An image on clean white paper comes back as it was."""
    g = to_gray_uint8(gray)
    g = g if ink_is_dark else 255 - g
    h, w = g.shape
    f = min(1.0, PAPER_SIZE / max(h, w))
    small = cv2.resize(g, (max(1, round(w * f)), max(1, round(h * f))), interpolation=cv2.INTER_AREA) if f < 1 else g
    k = max(3, int(PAPER_WINDOW * min(small.shape)) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    paper = cv2.morphologyEx(small, cv2.MORPH_CLOSE, kernel)
    paper = cv2.blur(paper, (k, k)) if k < min(small.shape) else paper  # the closing's blocks smoothed
    paper = cv2.resize(paper, (w, h), interpolation=cv2.INTER_LINEAR) if f < 1 else paper
    paper = np.maximum(paper.astype(np.float32), PAPER_FLOOR * float(np.percentile(paper, 99)))
    flat = g.astype(np.float32) * 255.0 / np.maximum(paper, g.astype(np.float32)).clip(1.0)
    out = np.clip(flat + 0.5, 0, 255).astype(np.uint8)
    return out if ink_is_dark else 255 - out


def binarize(gray: np.ndarray, ink_is_dark: bool = True, threshold: int | None = None) -> np.ndarray:
    """Binarise a uint8 image to {0, 1} with 1 = ink.

    Otsu's threshold by default, so uneven exposure between frames does not need a hand-tuned level;
    a fixed ``threshold`` (0..255) may be given instead.
    """
    gray = to_gray_uint8(gray)
    flag = cv2.THRESH_BINARY_INV if ink_is_dark else cv2.THRESH_BINARY
    if threshold is None:
        if int(gray.max()) == int(gray.min()):  # flat image: Otsu is undefined, and there is no ink
            return np.zeros(gray.shape, np.uint8)
        _, out = cv2.threshold(gray, 0, 1, flag | cv2.THRESH_OTSU)
    else:
        _, out = cv2.threshold(gray, int(threshold), 1, flag)
    return out.astype(np.uint8)


def fit_to_square(ink: np.ndarray, margin: float) -> np.ndarray:
    """Crop a {0,1} image to its ink's bounding box and centre it on a square canvas.

    The longer side of the box spans ``1 - 2 * margin`` of the canvas; the aspect ratio is kept.
    This is the raster twin of the data set's ``crop`` normalisation of vector outlines.
    """
    ys, xs = np.nonzero(ink)
    if len(xs) == 0:
        raise ValueError("image holds no ink (blank after binarisation)")
    box = ink[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
    h, w = box.shape
    side = int(np.ceil(max(h, w) / (1.0 - 2.0 * margin)))
    canvas = np.zeros((side, side), np.uint8)
    y0, x0 = (side - h) // 2, (side - w) // 2
    canvas[y0 : y0 + h, x0 : x0 + w] = box
    return canvas


def resize_binary(ink: np.ndarray, size: int) -> np.ndarray:
    """Area-average a {0,1} image to ``size`` x ``size`` and re-binarise at half coverage."""
    small = cv2.resize(ink.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA)
    return (small >= 0.5).astype(np.float32)


def preprocess_image(
    image: np.ndarray,
    size: int = 32,
    normalisation: str = "crop",
    margin: float = 0.125,
    ink_is_dark: bool = True,
    threshold: int | None = None,
) -> np.ndarray:
    """Photo or scan of a stroke -> float32 (size, size) in {0, 1}, 1 = ink.

    ``normalisation``: ``crop`` fits the ink's bounding box with ``margin`` (as the data set does);
    ``none`` keeps the frame as it is (the camera already cropped the board area).
    """
    if normalisation not in ("crop", "none"):
        raise ValueError(f"unknown normalisation {normalisation!r}; expected 'crop' or 'none'")
    ink = binarize(image, ink_is_dark=ink_is_dark, threshold=threshold)
    if not ink.any():
        raise ValueError("image holds no ink (blank after binarisation)")
    if normalisation == "crop":
        ink = fit_to_square(ink, margin)
    return resize_binary(ink, size)
