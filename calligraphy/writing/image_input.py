"""A user's stroke image read and preprocessed exactly as a user data folder's would be (``calligraphy.data.load_image_folder``)."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from calligraphy.core.image_file import ImageFileError, check_image_file, decoder_messages

# the folder loader's data-set-normalisation -> preprocess_image mapping, so a PNG given here is
# treated exactly as the same PNG in a user data folder
from calligraphy.data.folder import PREPROCESS_NORMALISATION
from calligraphy.writing.errors import WriteError
from calligraphy.writing.limits import DEFAULT_LIMITS, WriteLimits
from envs.preprocess import binarize, preprocess_image

# what a stroke image must hold: smaller images, or less ink (a speck of dust, which crop
# normalisation would blow up into a block), make no stroke
MIN_SIDE_PX = 16
MIN_INK_PX = 16
MIN_INK_FRACTION = 5e-4  # of the image's pixels: 8,000 of a 4000x4000 scan


def read_stroke_image(path: str | Path, limits: WriteLimits = DEFAULT_LIMITS) -> np.ndarray:
    """The image file -> HxW uint8 grey, as the folder loader reads it (plus transparency on white);
    its bytes and, from its header, its pixels within ``limits`` before anything decodes it."""
    try:
        path = check_image_file(path, limits.max_image_bytes, limits.max_image_side_px, limits.max_image_pixels)
    except ImageFileError as e:
        raise WriteError(str(e)) from None
    with decoder_messages() as said:
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if gray is not None else None
    if gray is None or gray.size == 0:
        plain = [line for line in said if not line.startswith("[")] or said  # libpng's words before OpenCV's log
        why = f"; the decoder said: {plain[0][:120]}" if said else ""
        raise WriteError(
            f"image {path} is not a readable image (OpenCV cannot decode it: corrupt, or not a {path.suffix} file{why})"
        )
    if raw is not None and raw.ndim == 3 and raw.shape[2] == 4:
        # a drawing tool's transparent background is usually black with alpha 0: put it on white
        # paper, or the whole background would read as ink
        # in uint8 (255 - alpha x ink), not floats: a 50-megapixel image stays a few hundred MB
        alpha = raw[..., 3]
        if alpha.dtype != np.uint8:  # 16-bit, or float in [0, 1]
            alpha = cv2.convertScaleAbs(
                alpha, alpha=255.0 / (np.iinfo(alpha.dtype).max if alpha.dtype.kind in "ui" else 1)
            )
        if alpha.shape != gray.shape:  # the grey image turned by its EXIF orientation, the raw one not
            gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE | cv2.IMREAD_IGNORE_ORIENTATION)
        if int(alpha.min()) < 255:
            gray = 255 - cv2.multiply(255 - gray, alpha, scale=1.0 / 255.0)
    return gray


def border(image: np.ndarray) -> np.ndarray:
    """The pixels of an image's border, all four edges."""
    return np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])


def detect_ink_is_dark(gray: np.ndarray) -> bool:
    """Dark ink on light paper, or the reverse: the border of a stroke image is mostly paper."""
    ring = border(gray)
    level, _ = cv2.threshold(gray, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    return float(np.median(ring)) > level


def preprocess_stroke(
    gray: np.ndarray, normalisation: str, margin: float, resolution: int, invert="auto", where="image"
) -> tuple[np.ndarray, bool]:
    """Grey image -> ((R, R) float32 target in {0, 1}, 1 = ink; whether the ink was dark), in the
    frame of the data set's ``normalisation`` (and crop ``margin``)."""
    if min(gray.shape[:2]) < MIN_SIDE_PX:
        raise WriteError(
            f"{where} is {gray.shape[1]}x{gray.shape[0]} px: too small for a stroke (each side must be >= {MIN_SIDE_PX} px)"
        )
    if int(gray.max()) == int(gray.min()):
        raise WriteError(f"{where} is one flat grey level ({int(gray.min())}): no stroke in it (empty image)")
    if invert == "auto":
        ink_dark = detect_ink_is_dark(gray)
    elif isinstance(invert, bool):
        ink_dark = not invert  # invert=true: light ink on dark paper
    else:
        raise WriteError(f"invert must be auto, true or false, got {invert!r}")
    ink = binarize(gray, ink_is_dark=ink_dark)
    if not ink.any():
        raise WriteError(f"{where} holds no ink after binarisation (empty image)")
    if ink.all():
        raise WriteError(f"{where} is ink everywhere after binarisation (no paper: empty image; wrong invert?)")
    need = max(MIN_INK_PX, int(math.ceil(MIN_INK_FRACTION * ink.size)))
    if int(ink.sum()) < need:
        raise WriteError(
            f"{where} holds {int(ink.sum())} ink pixels after binarisation, less than a stroke's minimum of {need} "
            f"(>= {MIN_INK_PX} px and >= {MIN_INK_FRACTION:.2%} of the image): dust or noise, no stroke"
        )
    target = preprocess_image(
        gray,
        size=resolution,
        normalisation=PREPROCESS_NORMALISATION[normalisation],
        margin=margin,
        ink_is_dark=ink_dark,
    )
    if not target.any():
        raise WriteError(
            f"{where}: the ink is too small to survive the resize to {resolution}x{resolution} (empty image)"
        )
    if target.all():
        raise WriteError(f"{where} is ink everywhere at {resolution}x{resolution} (no paper left: empty image)")
    return target.astype(np.float32), ink_dark
