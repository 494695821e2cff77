"""The picture of ``python -m calligraphy.eval images ... --gallery FILE``: per character image a row, the
input as it was given (its character box, grey, light and all) and each method's writing in that box."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from calligraphy.writing.character_image import ImageStrokes
from calligraphy.writing.image_input import read_stroke_image

GAP = 4  # px between the panels, grey


def input_box(path: Path, strokes: ImageStrokes, size: int) -> np.ndarray:
    """The input image's character box (``strokes.registration.box``) as a size x size grey panel."""
    gray = read_stroke_image(path)
    x0, y0, side = strokes.registration.box
    s = size / side
    m = np.array([[s, 0.0, (0.5 - x0) * s - 0.5], [0.0, s, (0.5 - y0) * s - 0.5]])
    return cv2.warpAffine(gray, m, (size, size), flags=cv2.INTER_AREA, borderValue=255)


def gallery_png(files: list[Path], cuts: list[ImageStrokes], written: dict[str, list[np.ndarray]]) -> bytes:
    """Rows: the input's box | each method's written ink ({0, 1}, one (R, R) per image), black on white."""
    size = next(iter(written.values()))[0].shape[0]
    rows = []
    for i, (path, strokes) in enumerate(zip(files, cuts)):
        panels = [input_box(path, strokes, size)] + [
            np.where(w[i] > 0, 0, 255).astype(np.uint8) for w in written.values()
        ]
        gap = np.full((size, GAP), 160, np.uint8)
        rows.append(np.concatenate([p for panel in panels for p in (panel, gap)][:-1], axis=1))
    sep = np.full((GAP, rows[0].shape[1]), 160, np.uint8)
    image = np.concatenate([r for row in rows for r in (row, sep)][:-1], axis=0)
    ok, png = cv2.imencode(".png", image)
    if not ok:
        raise ValueError("could not encode the gallery PNG")
    return png.tobytes()
